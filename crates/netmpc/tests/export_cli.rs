//! `netmpc export --lang rust`: the generated module (checked in as
//! `tests/export/robot_f32.rs`, compiled into this test) equals what the command writes
//! for the robot fixture, and the core design built from its constants steps bit-for-bit
//! like the host controller (`load_core`, as `netmpc node controller` loads it) at the
//! same precision, on one packet sequence with losses, duplicates and late packets.
//!
//! Regenerate after a format change:
//! `netmpc export crates/netmpc-design/tests/fixtures/designs/robot.json --precision f32 -o DIR`
//! and copy `DIR/design.rs` to `crates/netmpc/tests/export/robot_f32.rs`.
// Generated text: compared byte for byte with the command output, so not reformatted.
#[rustfmt::skip]
#[path = "export/robot_f32.rs"]
mod exported;
#[path = "export/replay.rs"]
mod replay;

use netmpc_core::auth::NoAuth;
use netmpc_core::controller::{Controller, ControllerSettings};
use netmpc_core::predict::Compensation;
use netmpc_design::artifact::{DesignArtifact, FamilyId};
use netmpc_design::to_core::load_core;
use std::path::PathBuf;
use std::process::Command;

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../netmpc-design/tests/fixtures/designs/robot.json")
}

#[test]
fn export_writes_the_checked_in_module() {
    let out = std::env::temp_dir().join(format!("netmpc-export-{}", std::process::id()));
    let o = Command::new(env!("CARGO_BIN_EXE_netmpc"))
        .args(["export", "--lang", "rust", "--precision", "f32", "-o"])
        .arg(&out)
        .arg(fixture())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got = std::fs::read_to_string(out.join("design.rs")).unwrap();
    let want = include_str!("export/robot_f32.rs");
    let _ = std::fs::remove_dir_all(&out);
    assert!(
        got == want,
        "netmpc export output differs from tests/export/robot_f32.rs"
    );
}

#[test]
fn export_refuses_a_tampered_design() {
    let dir = std::env::temp_dir().join(format!("netmpc-export-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(fixture()).unwrap();
    let bad = dir.join("bad.json");
    // Any edit of a field invalidates the content hash.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["tau_max"] = serde_json::json!(v["tau_max"].as_u64().unwrap() + 1);
    std::fs::write(&bad, serde_json::to_string(&v).unwrap()).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_netmpc"))
        .args(["export", "-o"])
        .arg(dir.join("out"))
        .arg(&bad)
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.json"), "{err}");
}

#[test]
fn exported_design_steps_bit_for_bit_like_the_host() {
    let text = std::fs::read_to_string(fixture()).unwrap();
    let a: DesignArtifact = serde_json::from_str(&text).unwrap();
    assert!(a.family(FamilyId::Dd).len() > 1);
    let host = load_core::<f32, 5, 2, 16, 51>(&a).unwrap();
    let gen = Box::new(exported::design().unwrap());
    let seq = replay::packets(&a, 300);
    for comp in [Compensation::None, Compensation::Predict] {
        let s = ControllerSettings::<f32>::default().compensation(comp);
        let mut hc = Controller::new(&*host, s).unwrap();
        let mut gc = Controller::new(&*gen, s).unwrap();
        let (mut sent, mut solved) = (0, 0);
        for (t, arrived) in seq.iter().enumerate() {
            let (mut ho, mut go) = ([0u8; 128], [0u8; 128]);
            let (hr, hn) = hc.step_datagrams(&*host, t as u32, arrived, &NoAuth, &mut ho);
            let (gr, gn) = gc.step_datagrams(&*gen, t as u32, arrived, &NoAuth, &mut go);
            assert_eq!(hn, gn, "t={t}: datagram lengths");
            assert_eq!(ho[..hn], go[..gn], "t={t}: command datagrams differ");
            let bits = |c: &Option<netmpc_core::codec::Command<f32, 2>>| {
                c.as_ref()
                    .map(|c| c.u().iter().map(|v| v.to_bits()).collect::<Vec<_>>())
            };
            assert_eq!(bits(&hr.command), bits(&gr.command), "t={t}: inputs differ");
            assert_eq!(hr.branch, gr.branch, "t={t}");
            assert_eq!(hr.certified, gr.certified, "t={t}");
            sent += usize::from(hn > 0);
            solved += usize::from(hr.socp.is_some());
        }
        // The sequence exercises the SOCP and sends commands (not a vacuous comparison).
        assert!(
            sent > 100 && solved > 50,
            "{comp:?}: sent {sent}, solved {solved}"
        );
    }
}

#[test]
fn replay_file_round_trips_and_host_lines_are_the_exported_designs() {
    let text = std::fs::read_to_string(fixture()).unwrap();
    let a: DesignArtifact = serde_json::from_str(&text).unwrap();
    let seq = replay::packets(&a, 300);
    let file = replay::encode(&seq);
    assert_eq!(replay::decode(&file).as_ref(), Some(&seq));
    assert_eq!(
        replay::decode(&file[..file.len() - 1]),
        None,
        "truncated file"
    );
    // The reference lines the C program and the firmware are compared with: the host
    // design's equal the exported module's (both modes, 300 samples each).
    let host = replay::lines(&*load_core::<f32, 5, 2, 16, 51>(&a).unwrap(), &seq);
    let gen = replay::lines(&*Box::new(exported::design().unwrap()), &seq);
    assert_eq!(host.lines().count(), 600);
    assert!(host == gen, "host and exported lines differ");
}

/// A design with a performance gain in `T_0` (`robot_wide.json`, from
/// `examples/robot/robot-wide.toml`): the exported module carries the gain, and the
/// recorded packet sequence of the round-trip checks (`scripts/test-capi`) takes the
/// predictive controller into `T_0` with it, so the C API check covers that path.
#[test]
fn export_carries_the_performance_gain_and_the_replay_uses_it() {
    let fixture = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../netmpc-design/tests/fixtures/designs/robot_wide.json");
    let out = std::env::temp_dir().join(format!("netmpc-export-wide-{}", std::process::id()));
    let o = Command::new(env!("CARGO_BIN_EXE_netmpc"))
        .args(["export", "--lang", "rust", "--precision", "f32", "-o"])
        .arg(&out)
        .arg(&fixture)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got = std::fs::read_to_string(out.join("design.rs")).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    assert!(
        got.contains("pub const PERFORMANCE_GAIN: Option<[Scalar; NU * NX]> = Some(["),
        "no performance gain in the exported module"
    );
    let a = DesignArtifact::load(&fixture).unwrap();
    let d = load_core::<f32, 5, 2, 16, 51>(&a).unwrap();
    let seq = replay::packets(&a, 300);
    let settings = ControllerSettings::<f32>::default().compensation(Compensation::Predict);
    let mut c = Controller::new(&*d, settings).unwrap();
    let mut used = 0;
    for (t, arrived) in seq.iter().enumerate() {
        let mut buf = [0u8; 128];
        let (o, _) = c.step_datagrams(&*d, t as u32, arrived, &NoAuth, &mut buf);
        used += o.performance.is_some_and(|th| th > 0.0) as usize;
    }
    // Every 10th measurement of the replay lies in T_0 (at half its radius): at least half
    // of those 30 take the gain (measured: 31 uses, counting predicted states that land in
    // T_0 after other measurements).
    assert!(
        used >= 15,
        "the replay used the performance gain {used} times"
    );
}
