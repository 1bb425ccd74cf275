//! `--compensation window` from the command line (docs/online.md, "Window countdown
//! controller"): the robot's LK design fixture under `examples/robot/window.toml` runs the
//! countdown with every certified claim checked on the true window, in the simulator and
//! over UDP; a design without a
//! window sequence, or the paper's actuator, is refused with a message that says what to
//! change, and nothing is written.
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_netmpc"))
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("netmpc-window-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn robot_countdown_runs_certified_and_checked() {
    let out = tmp("robot");
    let o = bin()
        .arg("simulate")
        .arg(repo("crates/netmpc-sim/tests/fixtures/robot_lk.json"))
        .arg("--scenario")
        .arg(repo("examples/robot/window.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--no-plots")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["scheme"], "ncs-mpc-window");
    assert_eq!(s["compensation"], "window");
    assert_eq!(s["escapes"], 0);
    assert_eq!(s["input_violations"], 0);
    let steps = s["steps"].as_u64().unwrap();
    let checks = s["window_claim_checks"].as_u64().unwrap();
    let uncertified = s["uncertified_steps"].as_u64().unwrap();
    assert_eq!(steps, 3000);
    assert!(checks >= steps - 10, "{checks} claims checked of {steps}");
    assert!(uncertified <= 10, "{uncertified} uncertified");
    assert!(s["controller_branches"]["w.countdown"].as_u64().unwrap() >= steps - 10);
}

/// Over real UDP (`netmpc run`: plant, controller and two relays as processes) the
/// countdown's claims are checked as in the simulator: from the plant's true states and
/// applied commands and the controller's reports, merged after the run.
#[test]
fn udp_countdown_claims_are_checked_on_the_true_window() {
    let out = tmp("udp");
    let o = bin()
        .arg("run")
        .arg("--design")
        .arg(repo("crates/netmpc-sim/tests/fixtures/robot_lk.json"))
        .arg("--scenario")
        .arg(repo("examples/robot/window.toml"))
        .arg("--out")
        .arg(&out)
        .args(["--duration", "4", "--speed", "4"])
        .env("OPENBLAS_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["scheme"], "ncs-mpc-window");
    assert_eq!(s["steps"], 400);
    assert_eq!(s["escapes"], 0);
    assert_eq!(s["input_violations"], 0);
    let checks = s["window_claim_checks"].as_u64().unwrap();
    let certified = 400 - s["uncertified_steps"].as_u64().unwrap();
    // Every certified command is checked unless its chain broke in flight (a late
    // command over real UDP); on loopback nearly all are.
    assert!(
        checks > 0 && checks <= certified,
        "{checks} checked, {certified} certified"
    );
    assert!(
        checks * 10 >= certified * 9,
        "{checks} checked, {certified} certified"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_design_without_a_window_sequence_is_refused_with_what_to_change() {
    let out = tmp("nowindow");
    let o = bin()
        .arg("simulate")
        .arg(repo(
            "crates/netmpc-design/tests/fixtures/designs/textbook.json",
        ))
        .arg("--scenario")
        .arg(repo("examples/textbook/window-within-margin.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--no-plots")
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no LK window sequence") && err.contains("sequence = \"lk\""),
        "{err}"
    );
    assert!(!out.join("summary.json").exists());
}

#[test]
fn the_papers_actuator_is_refused() {
    // `delivery = "last_seen"` in the scenario: the countdown needs fixed playback.
    let sc = std::fs::read_to_string(repo("examples/robot/window.toml"))
        .unwrap()
        .replace("delivery = \"playback\"", "delivery = \"last_seen\"")
        .replace("playback_delay = 0", "");
    let dir = tmp("lastseen-sc");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("s.toml");
    std::fs::write(&p, sc).unwrap();
    let o = bin()
        .arg("simulate")
        .arg(repo("crates/netmpc-sim/tests/fixtures/robot_lk.json"))
        .arg("--scenario")
        .arg(&p)
        .arg("--out")
        .arg(tmp("lastseen-out"))
        .arg("--no-plots")
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("fixed playback"), "{err}");
}
