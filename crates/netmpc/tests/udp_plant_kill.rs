//! `kill -9` of the plant node during `netmpc run`: the plant's log is durable per
//! sample, and `netmpc run` still writes `summary.json`/`trace.csv` from what the logs
//! hold, marked incomplete, and exits non-zero.
#[path = "udp_common.rs"]
mod common;
use common::*;
use std::process::Command;
use std::time::{Duration, Instant};

#[cfg(unix)]
#[test]
fn killed_plant_still_gives_an_incomplete_summary() {
    let dir = tmp("plantkill");
    let design = small_design(&dir);
    let scen = fixture("small-scenario.toml");
    let out = dir.join("udp");
    let child = Command::new(BIN)
        .arg("run")
        .arg("--design")
        .arg(&design)
        .arg("--scenario")
        .arg(&scen)
        .arg("--out")
        .arg(&out)
        .args(["--speed", "5"])
        .env("OPENBLAS_NUM_THREADS", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the nodes, then for some plant samples, then SIGKILL the plant.
    let t0 = Instant::now();
    let nodes = out.join("nodes.json");
    while !nodes.exists() {
        assert!(t0.elapsed() < Duration::from_secs(60), "no nodes.json");
        std::thread::sleep(Duration::from_millis(20));
    }
    let pid = json(&nodes)["plant"]["pid"].as_u64().unwrap();
    let log = out.join("nodes/plant.jsonl");
    loop {
        let rows = std::fs::read_to_string(&log)
            .unwrap_or_default()
            .lines()
            .count();
        if rows >= 30 {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "plant not running");
        std::thread::sleep(Duration::from_millis(10));
    }
    let st = Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let o = child.wait_with_output().unwrap();
    assert!(!o.status.success(), "a killed plant must fail the run");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("plant process failed"), "{err}");
    // The log held every sample the plant completed (flushed per row)...
    let logged = std::fs::read_to_string(&log).unwrap().lines().count() as u64;
    let s = json(&out.join("summary.json"));
    assert!(s["incomplete"].as_str().unwrap().contains("plant"), "{s}");
    assert_eq!(s["udp"]["plant_completed"], false);
    // ...and the summary counts what the log holds.
    let steps = s["steps"].as_u64().unwrap();
    assert!(
        steps >= 30 && steps <= logged && steps + 1 >= logged,
        "steps {steps}, logged {logged}"
    );
    assert!(out.join("INCOMPLETE").exists());
    assert!(out.join("trace.csv").exists());
}
