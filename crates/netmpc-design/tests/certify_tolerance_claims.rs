//! The three checks that used to certify within a tolerance (issue 17): `F.increment.contains`
//! and `prediction.contains` are now proved with a rounding-error bound
//! (`certify/containment.rs`), and `F.predictive_margin` is certified only when its slack
//! exceeds the tolerance. A claim that holds only within the tolerance is `marginal`, never
//! `certified`. On the shipped robot fixture the proofs succeed (certified, margins
//! unchanged); the same fixture with the shapes shrunk until the containment fails by
//! 5e-10 (inside the 1e-9 tolerance) gives `marginal`.
use netmpc_design::artifact::{ClaimStatus, DesignArtifact};
use netmpc_design::certify::{certify, CertifySettings};
use std::path::PathBuf;

fn robot() -> DesignArtifact {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/designs/robot.json");
    assert!(p.exists(), "fixture {} is missing", p.display());
    DesignArtifact::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn settings() -> CertifySettings {
    CertifySettings::default()
        .with_samples(50)
        .with_sim_steps(20)
}

fn claim(a: &DesignArtifact, st: &CertifySettings, name: &str) -> (ClaimStatus, f64, String) {
    let r = certify(a, st);
    let c = r.get(name).unwrap_or_else(|| panic!("no claim {name}"));
    (c.status, c.margin, c.detail.clone())
}

#[test]
fn shipped_containments_are_proved() {
    let a = robot();
    let st = settings();
    for name in [
        "dd.increment.contains",
        "iod.increment.contains",
        "prediction.contains",
    ] {
        let (s, m, d) = claim(&a, &st, name);
        assert_eq!(s, ClaimStatus::Certified, "{name}: {d}");
        assert!(m > 0.0 && d.contains("rounding-error bound"), "{name}: {d}");
    }
}

/// `E(D)` shrunk by `(1 - m0) / (1 + 5e-10)`: the largest squared gauge becomes
/// `1 + 5e-10`, margin `-5e-10` (within the tolerance 1e-9): marginal, not certified.
#[test]
fn containment_failing_within_the_tolerance_is_marginal() {
    let base = robot();
    let st = settings();
    let (_, m0, _) = claim(&base, &st, "dd.increment.contains");
    let mut a = base.clone();
    let d = a.dd.increment_shape.as_mut().expect("global model");
    *d *= (1.0 - m0) / (1.0 + 5e-10);
    let (s, m, detail) = claim(&a, &st, "dd.increment.contains");
    assert!((-1e-9..0.0).contains(&m), "margin {m:e}");
    assert_eq!(s, ClaimStatus::Marginal, "{detail}");
    // prediction.contains likewise
    let (_, m0, _) = claim(&base, &st, "prediction.contains");
    let mut a = base.clone();
    let pr = a.prediction.as_mut().expect("prediction record");
    pr.d_shape *= (1.0 - m0) / (1.0 + 5e-10);
    let (s, m, detail) = claim(&a, &st, "prediction.contains");
    assert!((-1e-9..0.0).contains(&m), "margin {m:e}");
    assert_eq!(s, ClaimStatus::Marginal, "{detail}");
}

/// The predictive margin's slack (about 1e-5 on the robot) is evaluated without a
/// rounding-error bound: certified only above the tolerance. With the tolerance raised
/// above the slack, the same claim is marginal.
#[test]
fn predictive_margin_within_the_tolerance_is_marginal() {
    let a = robot();
    let (s, m, d) = claim(&a, &settings(), "dd.predictive_margin");
    assert_eq!(s, ClaimStatus::Certified, "{d}");
    assert!(m > 1e-9, "{m:e}");
    let (s, _, d) = claim(&a, &settings().with_tol(2.0 * m), "dd.predictive_margin");
    assert_eq!(s, ClaimStatus::Marginal, "{d}");
}
