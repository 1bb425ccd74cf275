//! Shared helpers of the UDP tests (included with `#[path]` by each `udp_*.rs`).
#![allow(dead_code)]
use std::path::{Path, PathBuf};
use std::process::Command;

pub const BIN: &str = env!("CARGO_BIN_EXE_netmpc");

pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../netmpc-net/tests/fixtures")
        .join(name)
}

/// A fresh temporary directory for one test.
pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("netmpc-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Design the small test plant (0.4 s) into `dir/design.json`.
pub fn small_design(dir: &Path) -> PathBuf {
    let out = dir.join("design.json");
    let st = Command::new(BIN)
        .args(["design", "--quiet", "--threads", "1"])
        .arg(fixture("small.toml"))
        .arg("-o")
        .arg(&out)
        .env("OPENBLAS_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "design failed: {}",
        String::from_utf8_lossy(&st.stderr)
    );
    out
}

pub fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// `netmpc run` with extra arguments; panics with the children's stderr on failure.
pub fn run(design: &Path, scenario: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let o = Command::new(BIN)
        .arg("run")
        .arg("--design")
        .arg(design)
        .arg("--scenario")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(extra)
        .env("OPENBLAS_NUM_THREADS", "1")
        .output()
        .unwrap();
    if !o.status.success() {
        let mut logs = String::new();
        if let Ok(rd) = std::fs::read_dir(out.join("nodes")) {
            for e in rd.flatten() {
                if e.path().extension().is_some_and(|x| x == "err") {
                    logs += &format!(
                        "--- {}\n{}",
                        e.path().display(),
                        std::fs::read_to_string(e.path()).unwrap_or_default()
                    );
                }
            }
        }
        panic!(
            "netmpc run failed: {}\n{}\n{logs}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
    }
    json(&out.join("summary.json"))
}

/// Rows of `trace.csv` as maps column -> text.
pub fn trace(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    lines
        .map(|l| {
            head.iter()
                .cloned()
                .zip(l.split(',').map(str::to_string))
                .collect()
        })
        .collect()
}
