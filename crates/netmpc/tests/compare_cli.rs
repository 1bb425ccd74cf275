//! `netmpc compare` end to end on the Kothare antenna (a design computed here with
//! `netmpc design`, about a second).
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_netmpc")
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("netmpc-compare-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const SCENARIO: &str = r#"
name = "kothare-compare"
duration = 15.0
seed = 7

[plant]
kind = "polytopic"
alpha = "random_vertex"
initial_state = [0.3, -0.2]

[channel.sc]
delay = { dist = "uniform", min = 0, max = 4 }
loss = { kind = "bernoulli", p = 0.1 }

[channel.ca]
delay = { dist = "uniform", min = 0, max = 1 }
loss = { kind = "bernoulli", p = 0.05 }
"#;

fn setup(name: &str) -> (PathBuf, PathBuf, PathBuf) {
    let dir = tmp(name);
    let design = dir.join("design.json");
    let out = Command::new(bin())
        .env("OPENBLAS_NUM_THREADS", "1")
        .args(["design", "--quiet", "--threads", "1", "--output"])
        .arg(&design)
        .arg(root().join("examples/textbook/kothare_antenna.toml"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "design failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sc = dir.join("scenario.toml");
    std::fs::write(&sc, SCENARIO).unwrap();
    (dir, design, sc)
}

fn column(csv: &str, name: &str) -> Vec<String> {
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = head.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(k).unwrap().to_string())
        .collect()
}

#[test]
fn compare_writes_both_columns_on_identical_channels() {
    let (dir, design, sc) = setup("one");
    let out_dir = dir.join("out");
    let out = Command::new(bin())
        .env("OPENBLAS_NUM_THREADS", "1")
        .arg("compare")
        .arg(&design)
        .arg("--scenario")
        .arg(&sc)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("comparison.json")).unwrap())
            .unwrap();
    for scheme in ["ncs_mpc", "ncs_mpc_predictive", "mpc_ndc"] {
        let o = &v[scheme];
        for f in [
            "bits_per_step",
            "bits_per_step_with_header",
            "actuator_memory_bytes",
            "controller_memory_bytes",
            "iae",
            "ise",
            "settling_time_s",
            "input_violations",
            "escapes",
            "infeasible_solves",
        ] {
            assert!(o.get(f).is_some(), "{scheme}.{f} missing");
        }
        assert!(o["cpu_step_ns"]["p50"].as_u64().unwrap() > 0);
        assert!(
            o["cpu_step_ns"]["p99"].as_u64().unwrap() >= o["cpu_step_ns"]["p50"].as_u64().unwrap()
        );
        assert_eq!(o["input_violations"].as_u64(), Some(0), "{scheme}");
    }
    // Payloads: NCS-MPC 32-bit stamp + m = 1 f32; MPC-NDC stamp + 33 f32.
    assert_eq!(v["ncs_mpc"]["packet_payload_bits"].as_u64(), Some(64));
    assert_eq!(
        v["mpc_ndc"]["packet_payload_bits"].as_u64(),
        Some(32 + 33 * 32)
    );
    // Identical channels and plant: same measurement ages at every sample, same x(0).
    let a = std::fs::read_to_string(out_dir.join("ncs_mpc_trace.csv")).unwrap();
    let b = std::fs::read_to_string(out_dir.join("mpc_ndc_trace.csv")).unwrap();
    assert_eq!(column(&a, "tau_sc"), column(&b, "tau_sc"));
    assert_eq!(column(&a, "x0")[0], column(&b, "x0")[0]);
    assert_eq!(column(&a, "x1")[0], column(&b, "x1")[0]);
    assert!(
        column(&a, "tau_sc")
            .iter()
            .collect::<std::collections::BTreeSet<_>>()
            .len()
            > 3
    );
    let md = std::fs::read_to_string(out_dir.join("comparison.md")).unwrap();
    assert!(
        md.contains("| metric | NCS-MPC (paper) | NCS-MPC (predictive) | MPC-NDC |"),
        "{md}"
    );
    // The predictive column has the paper's 96-bit-class payload too, and its own trace
    // on the same channel tape.
    assert_eq!(
        v["ncs_mpc_predictive"]["packet_payload_bits"].as_u64(),
        Some(64)
    );
    let c = std::fs::read_to_string(out_dir.join("ncs_mpc_predictive_trace.csv")).unwrap();
    assert_eq!(column(&a, "tau_sc"), column(&c, "tau_sc"));
    for f in [
        "compare_states.png",
        "compare_states.svg",
        "compare_inputs.png",
        "compare_inputs.svg",
    ] {
        assert!(
            std::fs::metadata(out_dir.join(f)).unwrap().len() > 1000,
            "{f}"
        );
    }
}

#[test]
fn compare_campaign_writes_runs_and_aggregates() {
    let (dir, design, sc) = setup("campaign");
    let out_dir = dir.join("out");
    let out = Command::new(bin())
        .env("OPENBLAS_NUM_THREADS", "1")
        .arg("compare")
        .arg(&design)
        .arg("--scenario")
        .arg(&sc)
        .arg("--out")
        .arg(&out_dir)
        .args(["--runs", "3", "--seed", "5", "--no-plots"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(out_dir.join("compare_runs.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * 3);
    let seeds: std::collections::BTreeSet<String> = column(&csv, "seed").into_iter().collect();
    assert_eq!(seeds.len(), 3);
    let g: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out_dir.join("compare_aggregate.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(g["runs"].as_u64(), Some(3));
    let wins = g["ncs_mpc"]["iae_wins"].as_u64().unwrap()
        + g["ncs_mpc_predictive"]["iae_wins"].as_u64().unwrap()
        + g["mpc_ndc"]["iae_wins"].as_u64().unwrap()
        + g["iae_ties"].as_u64().unwrap();
    assert_eq!(wins, 3);
    // The worst IAE is at least the mean and the median.
    for s in ["ncs_mpc", "ncs_mpc_predictive", "mpc_ndc"] {
        let worst = g[s]["worst_iae"].as_f64().unwrap();
        assert!(worst >= g[s]["mean_iae"].as_f64().unwrap() - 1e-12);
        assert!(worst >= g[s]["median_iae"].as_f64().unwrap() - 1e-12);
    }
    // The median ratio is the median of the per-run ratios in the CSV.
    let iae = column(&csv, "iae");
    let scheme = column(&csv, "scheme");
    let mut ratios: Vec<f64> = (0..3)
        .map(|r| {
            let pick = |name: &str| -> f64 {
                (0..9)
                    .filter(|k| scheme[*k] == name)
                    .map(|k| iae[k].parse::<f64>().unwrap())
                    .nth(r)
                    .unwrap()
            };
            pick("ncs_mpc_predictive") / pick("mpc_ndc")
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    let med = g["median_iae_ratio_predictive_to_ndc"].as_f64().unwrap();
    assert!(
        (med - ratios[1]).abs() <= 1e-9 * med.abs().max(1.0),
        "{med} vs {ratios:?}"
    );
}

#[test]
fn compare_rejects_zero_runs_and_missing_files() {
    let out = Command::new(bin())
        .args([
            "compare",
            "/nonexistent/design.json",
            "--scenario",
            "/nonexistent/s.toml",
            "--out",
        ])
        .arg(tmp("bad"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/design.json"));
    let out = Command::new(bin())
        .args([
            "compare",
            "x.json",
            "--scenario",
            "s.toml",
            "--out",
            "o",
            "--runs",
            "0",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--runs"));
}
