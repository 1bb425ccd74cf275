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
        "k,t,x0,x1,u0,tau_sc,tau_ca,data_loss,feedback_loss,family,set_index,branch,certified,solve_ns,tx_bits"
    );
    assert_eq!(trace.lines().count(), 31);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run/summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["steps"], 30);
    assert_eq!(s["seed"], 5);
    // Provenance: schema, version, and the sha256 of the inputs (checked against
    // coreutils' sha256sum, an independent implementation).
    assert_eq!(s["schema"], "netmpc.summary");
    assert_eq!(s["schema_version"], 2);
    let p = &s["provenance"];
    assert_eq!(p["netmpc_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(p["seeds"], serde_json::json!([5]));
    assert_eq!(p["shard"], "0/1");
    assert_eq!(p["design_sha256"], sha256sum(&fixture()));
    assert_eq!(p["scenario_sha256"], sha256sum(&d.join("s.toml")));
    assert!(p["design_content_hash"].as_str().unwrap().len() > 10);
    assert!(p["machine"]["cpus"].as_u64().unwrap() >= 1);
    let html = std::fs::read_to_string(d.join("run/report.html")).unwrap();
    assert!(html.contains(p["design_sha256"].as_str().unwrap()));
    assert!(html.contains("<svg") && html.contains("id=\"claims\""));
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
fn campaign_shards_merge_with_checks() {
    let d = tmp("camp");
    std::fs::write(d.join("s.toml"), SCENARIO).unwrap();
    let camp = |extra: &[&str], out: &str| {
        bin()
            .arg("campaign")
            .arg(fixture())
            .arg("--scenario")
            .arg(d.join("s.toml"))
            .args(["--threads", "2"])
            .args(extra)
            .arg("--out")
            .arg(d.join(out))
            .output()
            .unwrap()
    };
    let run = |extra: &[&str], out: &str| {
        let o = camp(extra, out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let k = ["--runs", "6", "--seed", "3"];
    run(&k, "all");
    run(&[&k[..], &["--shard", "0/2"]].concat(), "s0");
    run(&[&k[..], &["--shard", "1/2"]].concat(), "s1");
    run(&["--runs", "6", "--seed", "4", "--shard", "1/2"], "x1");
    let read = |p: &str| std::fs::read_to_string(d.join(p)).unwrap();
    let all = read("all/runs.csv");
    assert_eq!(all.lines().count(), 7);
    // Every shard's CSV has its header, and a manifest.
    for s in ["s0", "s1"] {
        assert!(read(&format!("{s}/runs.csv")).starts_with("run,seed,"));
        let m: serde_json::Value =
            serde_json::from_str(&read(&format!("{s}/manifest.json"))).unwrap();
        assert_eq!(m["runs"], 6);
        assert_eq!(m["shard_count"], 2);
        assert_eq!(m["base_seed"], 3);
        assert!(m["design_hash"].as_str().unwrap().starts_with("blake3:"));
        assert!(m["scenario_hash"].as_str().unwrap().starts_with("blake3:"));
    }
    let merge = |dirs: &[&str], out: &str| {
        bin()
            .args(["campaign", "--merge"])
            .args(dirs.iter().map(|x| d.join(x)))
            .arg("--out")
            .arg(d.join(out))
            .output()
            .unwrap()
    };
    let o = merge(&["s1", "s0"], "m");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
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
    assert_eq!(seeds(&all), seeds(&read("m/runs.csv")));
    // Provenance of the shards and of the merge: every seed once, K, the shard.
    let prov = |p: &str| -> serde_json::Value {
        let v: serde_json::Value = serde_json::from_str(&read(p)).unwrap();
        assert_eq!(v["schema"], "netmpc.campaign");
        assert_eq!(v["schema_version"], 2);
        v["provenance"].clone()
    };
    let p0 = prov("s0/campaign.json");
    assert_eq!(p0["shard"], "0/2");
    assert_eq!(p0["runs"], 6);
    assert_eq!(p0["base_seed"], 3);
    assert_eq!(p0["seeds"].as_array().unwrap().len(), 3);
    assert_eq!(p0["design_sha256"], sha256sum(&fixture()));
    let pm = prov("m/campaign.json");
    assert_eq!(pm["shard"], "0/1");
    let mut ms: Vec<String> = pm["seeds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.to_string())
        .collect();
    ms.sort();
    assert_eq!(ms, seeds(&all));
    let a: serde_json::Value = serde_json::from_str(&read("all/campaign.json")).unwrap();
    let m: serde_json::Value = serde_json::from_str(&read("m/campaign.json")).unwrap();
    for k in [
        "runs",
        "steps",
        "escapes",
        "input_violations",
        "uncertified_steps",
        "failed_runs",
        "runs_started_inside",
        "failed_runs_started_inside",
    ] {
        assert_eq!(a[k], m[k], "{k}");
    }
    assert_eq!(a["runs"], 6);
    // Duplicated, missing and mixed shards are refused, and write nothing.
    for (dirs, want) in [
        (&["s0", "s1", "s1"][..], "given twice"),
        (&["s0"][..], "missing shard(s) 1/2"),
        (&["s0", "x1"][..], "base_seed"),
    ] {
        let o = merge(dirs, "bad");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(want), "{dirs:?}: {err}");
        assert!(!d.join("bad").exists());
    }
    // --runs 0 is an error, and leaves no directory.
    let o = camp(&["--runs", "0"], "zero");
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--runs 0"));
    assert!(!d.join("zero").exists());
    std::fs::remove_dir_all(&d).ok();
}

/// `sha256:<hex>` of a file by coreutils' `sha256sum` (independent of netmpc's).
fn sha256sum(p: &std::path::Path) -> String {
    let o = std::process::Command::new("sha256sum")
        .arg(p)
        .output()
        .unwrap();
    let t = String::from_utf8(o.stdout).unwrap();
    format!("sha256:{}", t.split_whitespace().next().unwrap())
}
