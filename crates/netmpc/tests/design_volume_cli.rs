//! `netmpc design --volume-objective`: both forms of the volume objective design the
//! antenna with the same claims and sets equal to the solver's accuracy (docs/theory.md
//! §3, "One-step controllable sequences", paragraph "The volume objective"); an unknown
//! form is refused by name and nothing is written.
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("netmpc-volume-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn design(form: &str, out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_netmpc"))
        .args(["design", "--quiet", "--volume-objective", form])
        .arg(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../examples/textbook/kothare_antenna.toml"),
        )
        .arg("-o")
        .arg(out)
        .env("OPENBLAS_NUM_THREADS", "1")
        .output()
        .unwrap()
}

fn sets(out: &Path) -> (Vec<Vec<Vec<f64>>>, serde_json::Value) {
    let a: serde_json::Value = serde_json::from_slice(&std::fs::read(out).unwrap()).unwrap();
    let mut s = Vec::new();
    for f in ["dd", "iod"] {
        for p in a[f]["sets"].as_array().unwrap() {
            s.push(
                p.as_array()
                    .unwrap()
                    .iter()
                    .map(|r| {
                        r.as_array()
                            .unwrap()
                            .iter()
                            .map(|v| v.as_f64().unwrap())
                            .collect()
                    })
                    .collect(),
            );
        }
    }
    let statuses: Vec<_> = a["claims"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["status"].clone())
        .collect();
    (s, serde_json::Value::Array(statuses))
}

/// `log vol E(P) = -log det(P) / 2` (+ a constant).
fn log_volume(p: &[Vec<f64>]) -> f64 {
    let n = p.len();
    let m = nalgebra::DMatrix::from_fn(n, n, |i, j| p[i][j]);
    -m.cholesky().unwrap().l().diagonal().map(f64::ln).sum()
}

#[test]
fn both_forms_design_the_same_sets() {
    let d = tmp("both");
    let (g, l) = (d.join("g.json"), d.join("l.json"));
    for (form, out) in [("geomean", &g), ("logdet", &l)] {
        let o = design(form, out);
        assert!(
            o.status.success(),
            "{form}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let ((sg, cg), (sl, cl)) = (sets(&g), sets(&l));
    assert_eq!(cg, cl, "the same claim statuses");
    assert_eq!(sg.len(), sl.len());
    // Log-volumes (the objective) to the solver's accuracy, accumulated over the 20 steps
    // of each family; the entries to 2e-3 of the largest (the objective is flat at its
    // maximiser, so W is less accurate than its volume). Measured on the AMD EPYC machine,
    // 2026-12-25: 6.9e-5 and 1.1e-4.
    let (mut worst, mut worst_vol) = (0.0f64, 0.0f64);
    for (a, b) in sg.iter().zip(&sl) {
        let big = b.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = a
            .iter()
            .flatten()
            .zip(b.iter().flatten())
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        worst = worst.max(diff / big);
        worst_vol = worst_vol.max((log_volume(a) - log_volume(b)).abs());
    }
    eprintln!("largest relative set difference {worst:.1e}, log-volume {worst_vol:.1e}");
    assert!(worst < 2e-3, "{worst:e}");
    assert!(worst_vol < 5e-4, "{worst_vol:e}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn unknown_form_is_refused_by_name() {
    let d = tmp("bad");
    let out = d.join("d.json");
    let o = design("trace", &out);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--volume-objective"), "{err}");
    assert!(err.contains("\"geomean\" or \"logdet\""), "{err}");
    assert!(!out.exists(), "nothing written");
    let _ = std::fs::remove_dir_all(&d);
}
