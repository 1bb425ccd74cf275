//! `netmpc design --cover`: the summary reports, per family, the largest `t` with `t x` in
//! `T_N`, equal to the closed form `1 / sqrt(x' P_N x)` of the written design; malformed
//! points are refused with a message naming the option.
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_netmpc"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("netmpc-cover-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/textbook/kothare_antenna.toml")
}

fn quad(p: &serde_json::Value, x: &[f64]) -> f64 {
    let mut s = 0.0;
    for (i, xi) in x.iter().enumerate() {
        for (j, xj) in x.iter().enumerate() {
            s += xi * p[i][j].as_f64().unwrap() * xj;
        }
    }
    s
}

#[test]
fn cover_reports_the_closed_form_scale_per_family() {
    let d = tmp("ok");
    let (out, sum) = (d.join("d.json"), d.join("s.json"));
    let o = bin()
        .args(["design", "--quiet", "--cover", "0.5,-pi/4"])
        // The same point twice (written another way) is reported once.
        .args(["--cover", "0.5,-0.7853981633974483"])
        .arg(model())
        .arg("-o")
        .arg(&out)
        .arg("--summary-json")
        .arg(&sum)
        .env("OPENBLAS_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("coverage (largest t"), "{stdout}");
    let a: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&sum).unwrap()).unwrap();
    let x = [0.5, -std::f64::consts::FRAC_PI_4];
    assert_eq!(
        s["coverage"].as_array().unwrap().len(),
        1,
        "{}",
        s["coverage"]
    );
    let c = &s["coverage"][0];
    for (k, fam) in ["dd", "iod"].iter().enumerate() {
        let sets = a[fam]["sets"].as_array().unwrap();
        let t = 1.0 / quad(sets.last().unwrap(), &x).sqrt();
        let got = c["t"][k].as_f64().unwrap();
        assert!((got - t).abs() <= 1e-9 * t, "{fam}: {got} vs {t}");
        // The terminal set's coverage, and the nesting: T_0 inside T_N.
        let t0 = 1.0 / quad(sets.first().unwrap(), &x).sqrt();
        let got0 = c["t_terminal"][k].as_f64().unwrap();
        assert!((got0 - t0).abs() <= 1e-9 * t0, "{fam}: {got0} vs {t0}");
        assert!(got0 <= got * (1.0 + 1e-12), "{fam}: T_0 {got0} > T_N {got}");
    }
    // The growth report is there too.
    assert!(stdout.contains("growing steps"), "{stdout}");
}

#[test]
fn malformed_cover_points_are_refused() {
    let d = tmp("bad");
    for (arg, what) in [
        ("1,2,3", "3 entries, the plant has 2 states"),
        ("0,0", "the point is zero"),
        ("1,abc", "entry 1 (\"abc\") is not a number"),
    ] {
        let o = bin()
            .args(["design", "--quiet", "--cover", arg])
            .arg(model())
            .arg("-o")
            .arg(d.join("d.json"))
            .output()
            .unwrap();
        assert!(!o.status.success(), "{arg}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains("--cover") && e.contains(what), "{arg}: {e}");
        assert!(!d.join("d.json").exists());
    }
}
