//! The `extern "C"` entry points (prototypes in the header's API section, docs/deploy.md,
//! "The C API"). Each one checks its pointers and lengths, then calls the core's state
//! machine on the statics: the design, one controller, one actuator (`slot`).
use crate::design::{self, Design, Scalar, NU, NV, NX};
use crate::ffi::{
    ActuatorResult, ActuatorSettingsC, Checked, ControllerResult, ControllerSettingsC, Datagram,
};
use crate::slot::Slot;
use crate::status::{code, Status};
use netmpc_core::actuator::{Actuator, PLAYBACK_SLOTS};
use netmpc_core::auth::NoAuth;
use netmpc_core::codec::{EncodeOptions, PacketError, ScalarWidth, MAX_HEADER_LEN, STAMP_LEN};
use netmpc_core::controller::Controller;
use netmpc_core::outcome::ActuatorBranch;
use netmpc_core::sensor::{Sensor, SensorError};

type Ctl = Controller<Scalar, NX, NU, NV>;
type Act = Actuator<Scalar, NU, PLAYBACK_SLOTS>;

/// `NETMPC_MAX_DATAGRAM` of the header: header with sequence, stamp, `max(n, m)` values of
/// 8 bytes, no MAC.
pub const MAX_DATAGRAM: usize = MAX_HEADER_LEN + STAMP_LEN + 8 * if NX > NU { NX } else { NU };

static DESIGN: Slot<Design> = Slot::new();
static CONTROLLER: Slot<Ctl> = Slot::new();
static ACTUATOR: Slot<Act> = Slot::new();

/// `ptr[..len]`, or [`Status::Null`] (an empty array may be NULL).
unsafe fn slice<'a, T>(ptr: *const T, len: usize) -> Result<&'a [T], Status> {
    if len == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(Status::Null);
    }
    Ok(core::slice::from_raw_parts(ptr, len))
}

/// `ptr[..len]` writable, or [`Status::Null`].
unsafe fn slice_mut<'a, T>(ptr: *mut T, len: usize) -> Result<&'a mut [T], Status> {
    if len == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(Status::Null);
    }
    Ok(core::slice::from_raw_parts_mut(ptr, len))
}

/// Whether the NUL-terminated `hash` is [`design::CONTENT_HASH`] (reads at most one byte
/// past its length).
unsafe fn hash_matches(hash: *const core::ffi::c_char) -> bool {
    let want = design::CONTENT_HASH.as_bytes();
    let p = hash.cast::<u8>();
    for (i, w) in want.iter().enumerate() {
        if *p.add(i) != *w {
            return false;
        }
    }
    *p.add(want.len()) == 0
}

/// `netmpc_init`: builds the compiled-in design, after checking the header's hash.
#[no_mangle]
pub unsafe extern "C" fn netmpc_init(design_hash: *const core::ffi::c_char) -> i32 {
    if design_hash.is_null() {
        return Status::Null.code();
    }
    if !hash_matches(design_hash) {
        return Status::DesignHash.code();
    }
    // SAFETY: `design_into` writes the slot before it returns `Ok`.
    code(DESIGN.init_in_place(|slot| {
        design::design_into(slot)
            .map(|_| ())
            .map_err(|_| Status::Design)
    }))
}

/// `netmpc_controller_settings_default`.
#[no_mangle]
pub unsafe extern "C" fn netmpc_controller_settings_default(s: *mut ControllerSettingsC) {
    if let Some(s) = s.as_mut() {
        *s = ControllerSettingsC::defaults();
    }
}

/// `netmpc_controller_init`: a fresh controller for the design (`s` NULL: defaults).
#[no_mangle]
pub unsafe extern "C" fn netmpc_controller_init(s: *const ControllerSettingsC) -> i32 {
    let settings = match s.as_ref() {
        Some(s) => s.to_core(),
        None => ControllerSettingsC::defaults().to_core(),
    };
    code(CONTROLLER.init(|| {
        let settings = settings?;
        let d = DESIGN.lock()?;
        Ctl::new(&*d, settings).map_err(|_| Status::Settings)
    }))
}

/// `netmpc_controller_step`: one sample (decode, step, encode into `out`).
#[no_mangle]
pub unsafe extern "C" fn netmpc_controller_step(
    t: u32,
    arrived: *const Datagram,
    count: usize,
    out: *mut u8,
    out_cap: usize,
    result: *mut ControllerResult,
) -> i32 {
    code(controller_step(t, arrived, count, out, out_cap, result))
}

unsafe fn controller_step(
    t: u32,
    arrived: *const Datagram,
    count: usize,
    out: *mut u8,
    out_cap: usize,
    result: *mut ControllerResult,
) -> Result<(), Status> {
    let result = result.as_mut().ok_or(Status::Null)?;
    let arrived = Checked::all(slice(arrived, count)?)?;
    if out_cap < MAX_DATAGRAM {
        // Refused before the step: the controller state does not advance.
        return Err(Status::Length);
    }
    let out = slice_mut(out, out_cap)?;
    let d = DESIGN.lock()?;
    let mut c = CONTROLLER.lock()?;
    let (o, len) = c.step_datagrams(&*d, t, arrived, &NoAuth, out);
    *result = ControllerResult {
        branch: o.branch.index() as u32,
        certified: u32::from(o.certified),
        reasons: u32::from(o.reasons.bits()),
        has_command: u32::from(o.command.is_some()),
        age: o.age.unwrap_or(u32::MAX),
        issued_at: o.issued_at,
        socp_ran: u32::from(o.socp.is_some()),
        socp_solved: u32::from(o.socp.is_some_and(|s| s.status.is_accepted())),
        socp_iterations: o.socp.map_or(0, |s| s.iterations),
        reserved: 0,
        out_len: len,
        u: o.command.map_or([0.0; NU], |c| {
            let mut u = [0.0; NU];
            for (d, s) in u.iter_mut().zip(c.u()) {
                *d = *s;
            }
            u
        }),
    };
    Ok(())
}

/// `netmpc_actuator_settings_default`.
#[no_mangle]
pub unsafe extern "C" fn netmpc_actuator_settings_default(s: *mut ActuatorSettingsC) {
    if let Some(s) = s.as_mut() {
        *s = ActuatorSettingsC::defaults();
    }
}

/// `netmpc_actuator_init`: a fresh actuator for the design's `m` inputs.
#[no_mangle]
pub unsafe extern "C" fn netmpc_actuator_init(s: *const ActuatorSettingsC) -> i32 {
    let settings = match s.as_ref() {
        Some(s) => s.to_core(),
        None => ActuatorSettingsC::defaults().to_core(),
    };
    code(ACTUATOR.init(|| {
        let settings = settings?;
        let m = DESIGN.lock()?.m();
        Act::new(m, settings).map_err(|_| Status::Settings)
    }))
}

/// `netmpc_actuator_step`: one actuator sample; the input to apply into `u[..NU]`.
#[no_mangle]
pub unsafe extern "C" fn netmpc_actuator_step(
    t: u32,
    arrived: *const Datagram,
    count: usize,
    u: *mut Scalar,
    u_len: usize,
    result: *mut ActuatorResult,
) -> i32 {
    code(actuator_step(t, arrived, count, u, u_len, result))
}

unsafe fn actuator_step(
    t: u32,
    arrived: *const Datagram,
    count: usize,
    u: *mut Scalar,
    u_len: usize,
    result: *mut ActuatorResult,
) -> Result<(), Status> {
    let result = result.as_mut().ok_or(Status::Null)?;
    let arrived = Checked::all(slice(arrived, count)?)?;
    if u_len < NU {
        return Err(Status::Length);
    }
    let u = slice_mut(u, u_len)?;
    let mut a = ACTUATOR.lock()?;
    let o = a.step_datagrams(t, arrived, &NoAuth, u);
    *result = ActuatorResult {
        branch: match o.branch {
            ActuatorBranch::S1_1 => 0,
            ActuatorBranch::S1_2 => 1,
            ActuatorBranch::S1_2_Zero => 2,
        },
        stored: u32::from(o.stored),
        has_applied_seq: u32::from(o.applied_seq.is_some()),
        applied_seq: o.applied_seq.unwrap_or(0),
        received: o.received,
        undecodable: o.undecodable,
    };
    Ok(())
}

/// `netmpc_sensor_encode`: the measurement datagram of `x[..n]` at `t`.
#[no_mangle]
pub unsafe extern "C" fn netmpc_sensor_encode(
    t: u32,
    x: *const Scalar,
    n: usize,
    applied: i64,
    wire: u32,
    out: *mut u8,
    out_cap: usize,
    out_len: *mut usize,
) -> i32 {
    code(sensor_encode(t, x, n, applied, wire, out, out_cap, out_len))
}

#[allow(clippy::too_many_arguments)]
unsafe fn sensor_encode(
    t: u32,
    x: *const Scalar,
    n: usize,
    applied: i64,
    wire: u32,
    out: *mut u8,
    out_cap: usize,
    out_len: *mut usize,
) -> Result<(), Status> {
    let out_len = out_len.as_mut().ok_or(Status::Null)?;
    if n != NX {
        return Err(Status::Length);
    }
    let x = slice(x, n)?;
    let out = slice_mut(out, out_cap)?;
    let applied = match applied {
        -1 => None,
        a => Some(u32::try_from(a).map_err(|_| Status::Settings)?),
    };
    let width = match wire {
        0 => ScalarWidth::F32,
        1 => ScalarWidth::F64,
        _ => return Err(Status::Settings),
    };
    let mut s = Sensor::<Scalar, NX>::new(n, EncodeOptions::default().width(width))
        .map_err(|_| Status::Length)?;
    *out_len = s
        .measure_applied_into(t, x, applied, &NoAuth, out)
        .map_err(|e| match e {
            SensorError::Packet(PacketError::NonFinite) => Status::Value,
            SensorError::Packet(PacketError::DimensionOutOfRange) => Status::Length,
            SensorError::Encode(_) => Status::Encode,
        })?;
    Ok(())
}

/// `netmpc_design_bytes`: static storage of the design.
#[no_mangle]
pub extern "C" fn netmpc_design_bytes() -> usize {
    Design::storage_bytes()
}

/// `netmpc_controller_bytes`: static storage of the controller state.
#[no_mangle]
pub extern "C" fn netmpc_controller_bytes() -> usize {
    Ctl::state_bytes()
}

/// `netmpc_actuator_bytes`: static storage of the actuator state.
#[no_mangle]
pub extern "C" fn netmpc_actuator_bytes() -> usize {
    Act::state_bytes()
}

/// `netmpc_status_str`: a constant NUL-terminated description (unknown codes say so).
#[no_mangle]
pub extern "C" fn netmpc_status_str(s: i32) -> *const core::ffi::c_char {
    let text = Status::ALL
        .iter()
        .find(|x| x.code() == s)
        .map_or("unknown status\0", |x| x.describe());
    text.as_ptr().cast()
}
