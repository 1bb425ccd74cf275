//! `netmpc simulate` and `netmpc campaign` end to end on a real design fixture.
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_netmpc"))
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fixture() -> PathBuf {
    root().join("crates/netmpc-sim/tests/fixtures/kothare.json")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("netmpc-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const SCENARIO: &str = r#"
duration = 3.0
seed = 5
[plant]
kind = "polytopic"
alpha = "adversarial"
initial_state = { boundary = "either", scale = 0.9 }
[channel.sc]
delay = { dist = "uniform", min = 0, max = 2 }
"#;

#[test]
fn simulate_writes_trace_summary_and_figures() {
    let d = tmp("sim");
    std::fs::write(d.join("s.toml"), SCENARIO).unwrap();
    let out = bin()
        .args(["simulate"])
        .arg(fixture())
        .arg("--scenario")
        .arg(d.join("s.toml"))
        .arg("--out")
        .arg(d.join("run"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let trace = std::fs::read_to_string(d.join("run/trace.csv")).unwrap();
    assert_eq!(
        trace.lines().next().unwrap(),
        "t,x0,x1,u0,tau_sc,tau_ca,data_loss,feedback_loss,family,index,branch,certified,solve_ns,tx_bits"
    );
    assert_eq!(trace.lines().count(), 31);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run/summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["steps"], 30);
    assert_eq!(s["seed"], 5);
    assert_eq!(s["input_violations"], 0);
    for f in ["states", "inputs", "network", "set_index", "sets"] {
        for ext in ["png", "svg"] {
            let p = d.join(format!("run/{f}.{ext}"));
            assert!(
                std::fs::metadata(&p)
                    .map(|m| m.len() > 1000)
                    .unwrap_or(false),
                "{}",
                p.display()
            );
        }
    }
    // --seed overrides the scenario's seed.
    let out = bin()
        .arg("simulate")
        .arg(fixture())
        .arg("--scenario")
        .arg(d.join("s.toml"))
        .args(["--seed", "77", "--no-plots", "--out"])
        .arg(d.join("run2"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run2/summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["seed"], 77);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn bad_scenario_is_a_precise_error() {
    let d = tmp("bad");
    std::fs::write(d.join("s.toml"), SCENARIO.replace("max = 2", "max = -2")).unwrap();
    let out = bin()
        .arg("simulate")
        .arg(fixture())
        .arg("--scenario")
        .arg(d.join("s.toml"))
        .arg("--out")
        .arg(d.join("run"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("s.toml") && err.contains("channel.sc.delay.max"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn campaign_shards_merge_by_concatenation() {
    let d = tmp("camp");
    std::fs::write(d.join("s.toml"), SCENARIO).unwrap();
    let run = |extra: &[&str], out: &str| {
        let o = bin()
            .arg("campaign")
            .arg(fixture())
            .arg("--scenario")
            .arg(d.join("s.toml"))
            .args(["--runs", "6", "--seed", "3", "--threads", "2"])
            .args(extra)
            .arg("--out")
            .arg(d.join(out))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&[], "all");
    run(&["--shard", "0/2"], "s0");
    run(&["--shard", "1/2"], "s1");
    let read = |p: &str| std::fs::read_to_string(d.join(p)).unwrap();
    let all = read("all/runs.csv");
    assert_eq!(all.lines().count(), 7);
    let s1 = read("s1/runs.csv");
    assert!(!s1.starts_with("run,"), "only shard 0 writes the header");
    let merged = read("s0/runs.csv") + &s1;
    std::fs::write(d.join("merged.csv"), &merged).unwrap();
    // Same rows (by seed) as the unsharded campaign.
    let seeds = |t: &str| {
        let mut v: Vec<String> = t
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(1).unwrap().to_string())
            .collect();
        v.sort();
        v
    };
    assert_eq!(seeds(&all), seeds(&merged));
    let o = bin()
        .args(["campaign", "--merge"])
        .arg(d.join("merged.csv"))
        .arg("--out")
        .arg(d.join("m"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a: serde_json::Value = serde_json::from_str(&read("all/campaign.json")).unwrap();
    let m: serde_json::Value = serde_json::from_str(&read("m/campaign.json")).unwrap();
    for k in [
        "runs",
        "steps",
        "escapes",
        "input_violations",
        "uncertified_steps",
        "failed_runs",
    ] {
        assert_eq!(a[k], m[k], "{k}");
    }
    assert_eq!(a["runs"], 6);
    std::fs::remove_dir_all(&d).ok();
}
