//! The C API's checks (docs/deploy.md, "The C API"): NULL pointers, short buffers, bad
//! settings, a foreign design hash and calls before initialisation return their status
//! codes and change nothing; a sensor packet goes through the controller and its command
//! through the actuator like through the core's state machines. One test: the library
//! state is static, so the checks run in order.
use netmpc_capi::design::{self, Scalar, NU, NX};
use netmpc_capi::*;
use netmpc_core::auth::NoAuth;
use netmpc_core::controller::{Controller, ControllerSettings};
use std::ptr::{null, null_mut};

const OK: i32 = Status::Ok as i32;

fn hash() -> Vec<u8> {
    let mut h = design::CONTENT_HASH.as_bytes().to_vec();
    h.push(0);
    h
}

fn zero_result() -> ControllerResult {
    ControllerResult {
        branch: 0,
        certified: 0,
        reasons: 0,
        has_command: 0,
        age: 0,
        issued_at: 0,
        socp_ran: 0,
        socp_solved: 0,
        socp_iterations: 0,
        reserved: 0,
        out_len: 0,
        u: [0.0; NU],
    }
}

#[test]
fn every_entry_point_checks_its_input() {
    unsafe {
        let mut r = zero_result();
        let mut out = [0u8; 128];
        // Before netmpc_init.
        assert_eq!(
            netmpc_controller_init(null()),
            Status::NotInitialised as i32
        );
        assert_eq!(
            netmpc_controller_step(0, null(), 0, out.as_mut_ptr(), out.len(), &mut r),
            Status::NotInitialised as i32
        );
        // The design hash.
        assert_eq!(netmpc_init(null()), Status::Null as i32);
        assert_eq!(netmpc_init(c"abc".as_ptr()), Status::DesignHash as i32);
        let mut longer = hash();
        longer.insert(longer.len() - 1, b'0');
        assert_eq!(
            netmpc_init(longer.as_ptr().cast()),
            Status::DesignHash as i32
        );
        assert_eq!(netmpc_init(hash().as_ptr().cast()), OK);

        // Settings.
        let mut s = std::mem::zeroed::<ControllerSettingsC>();
        netmpc_controller_settings_default(&mut s);
        netmpc_controller_settings_default(null_mut()); // a no-op, not a crash
        assert_eq!(s.to_core(), Ok(ControllerSettings::<Scalar>::default()));
        for bad in [
            ControllerSettingsC {
                compensation: 2,
                ..s
            },
            ControllerSettingsC { wire: 9, ..s },
            ControllerSettingsC { send_seq: 2, ..s },
            ControllerSettingsC {
                playback_delay: -2,
                ..s
            },
        ] {
            assert_eq!(
                netmpc_controller_init(&bad),
                Status::Settings as i32,
                "{bad:?}"
            );
        }
        assert_eq!(netmpc_controller_init(&s), OK);

        // A measurement packet from the sensor side.
        let x: [Scalar; NX] = [0.001, -0.002, 0.0005, 0.001, 0.0];
        let mut pkt = [0u8; 128];
        let mut len = 0usize;
        let enc = |x: *const Scalar, n: usize, out: *mut u8, cap: usize, len: *mut usize| {
            netmpc_sensor_encode(3, x, n, -1, 0, out, cap, len)
        };
        assert_eq!(
            enc(x.as_ptr(), NX - 1, pkt.as_mut_ptr(), 128, &mut len),
            Status::Length as i32
        );
        assert_eq!(
            enc(null(), NX, pkt.as_mut_ptr(), 128, &mut len),
            Status::Null as i32
        );
        assert_eq!(
            enc(x.as_ptr(), NX, pkt.as_mut_ptr(), 128, null_mut()),
            Status::Null as i32
        );
        assert_eq!(
            enc(x.as_ptr(), NX, pkt.as_mut_ptr(), 4, &mut len),
            Status::Encode as i32
        );
        let nan = [Scalar::NAN; NX];
        assert_eq!(
            enc(nan.as_ptr(), NX, pkt.as_mut_ptr(), 128, &mut len),
            Status::Value as i32
        );
        assert_eq!(enc(x.as_ptr(), NX, pkt.as_mut_ptr(), 128, &mut len), OK);
        assert!(len > 0 && len <= MAX_DATAGRAM);

        // Step arguments.
        let one = [Datagram {
            data: pkt.as_ptr(),
            len,
        }];
        let o = out.as_mut_ptr();
        assert_eq!(
            netmpc_controller_step(3, one.as_ptr(), 1, o, 128, null_mut()),
            Status::Null as i32
        );
        assert_eq!(
            netmpc_controller_step(3, null(), 1, o, 128, &mut r),
            Status::Null as i32
        );
        let holey = [Datagram {
            data: null(),
            len: 3,
        }];
        assert_eq!(
            netmpc_controller_step(3, holey.as_ptr(), 1, o, 128, &mut r),
            Status::Null as i32
        );
        assert_eq!(
            netmpc_controller_step(3, one.as_ptr(), 1, null_mut(), 128, &mut r),
            Status::Null as i32
        );
        assert_eq!(
            netmpc_controller_step(3, one.as_ptr(), 1, o, MAX_DATAGRAM - 1, &mut r),
            Status::Length as i32
        );

        // None of the refused calls stepped the controller: this first step equals the
        // core's first step on the same design.
        assert_eq!(
            netmpc_controller_step(3, one.as_ptr(), 1, o, 128, &mut r),
            OK
        );
        let d = design::design().unwrap();
        let mut c = Controller::new(&d, ControllerSettings::default()).unwrap();
        let mut want = [0u8; 128];
        let (wo, wn) = c.step_datagrams(&d, 3, &[&pkt[..len]], &NoAuth, &mut want);
        assert_eq!(r.out_len, wn);
        assert_eq!(out[..r.out_len], want[..wn]);
        assert_eq!(r.branch as usize, wo.branch.index());
        assert_eq!(r.has_command, 1);
        let bits = |u: &[Scalar]| u.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&r.u), bits(wo.command.unwrap().u()));

        // The actuator applies that command.
        let mut a = std::mem::zeroed::<ActuatorSettingsC>();
        netmpc_actuator_settings_default(&mut a);
        assert_eq!(
            netmpc_actuator_init(&ActuatorSettingsC {
                playback_delay: 32,
                ..a
            }),
            Status::Settings as i32
        );
        assert_eq!(
            netmpc_actuator_init(&ActuatorSettingsC { apply: 5, ..a }),
            Status::Settings as i32
        );
        assert_eq!(netmpc_actuator_init(&a), OK);
        let mut ar = std::mem::zeroed::<ActuatorResult>();
        let mut u = [0.0 as Scalar; NU];
        let cmd = [Datagram {
            data: out.as_ptr(),
            len: r.out_len,
        }];
        assert_eq!(
            netmpc_actuator_step(4, cmd.as_ptr(), 1, u.as_mut_ptr(), NU - 1, &mut ar),
            Status::Length as i32
        );
        assert_eq!(
            netmpc_actuator_step(4, cmd.as_ptr(), 1, null_mut(), NU, &mut ar),
            Status::Null as i32
        );
        assert_eq!(
            netmpc_actuator_step(4, cmd.as_ptr(), 1, u.as_mut_ptr(), NU, &mut ar),
            OK
        );
        assert_eq!((ar.branch, ar.received, ar.stored), (0, 1, 1));
        assert_eq!(bits(&u), bits(&r.u));
        // A corrupted datagram is rejected by the decoder, and the stored input held.
        let mut bad = out;
        bad[0] ^= 0xff;
        let cmd = [Datagram {
            data: bad.as_ptr(),
            len: r.out_len,
        }];
        assert_eq!(
            netmpc_actuator_step(5, cmd.as_ptr(), 1, u.as_mut_ptr(), NU, &mut ar),
            OK
        );
        assert_eq!((ar.branch, ar.undecodable), (1, 1));
        assert_eq!(bits(&u), bits(&r.u));

        // Sizes and descriptions.
        assert_eq!(netmpc_design_bytes(), design::Design::storage_bytes());
        assert!(netmpc_controller_bytes() > 0 && netmpc_actuator_bytes() > 0);
        let text = |s: i32| {
            std::ffi::CStr::from_ptr(netmpc_status_str(s))
                .to_str()
                .unwrap()
        };
        assert_eq!(text(0), "ok");
        assert_eq!(text(99), "unknown status");
        assert!(text(Status::Busy as i32).contains("another"));
    }
}
