//! The checks that used to certify within a tolerance (issue 17): `F.increment.contains`
//! and `prediction.contains` are proved with a rounding-error bound
//! (`certify/containment.rs`), and so is `F.predictive_margin`
//! (`certify/prediction_proof.rs`). A claim that holds only within the tolerance or the
//! rounding error is `marginal`, never `certified`. On the shipped robot fixture the proofs succeed (certified, margins
//! unchanged); the same fixture with the shapes shrunk until the containment fails by
//! 5e-10 (inside the 1e-9 tolerance) gives `marginal`.
#[path = "support/prediction.rs"]
mod prediction_support;

use netmpc_design::artifact::{ClaimStatus, DesignArtifact, FamilyId};
use netmpc_design::certify::coords::Scaled;
use netmpc_design::certify::eig::sym;
use netmpc_design::certify::prediction::{
    family_pred_radii, gamma, gamma_float, pred_radius_terms, predictive_margin, step_gauges,
};
use netmpc_design::certify::sequence::FamilyScaled;
use netmpc_design::certify::{certify, CertifySettings};
use prediction_support::analytic_with_bound;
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

/// The predictive margin is proved with rounding-error bounds
/// (`certify/prediction_proof.rs`), not decided at the tolerance: on the robot (margin 0,
/// slack about 1e-5) it is certified whatever the tolerance, also with the tolerance
/// raised above the slack (which used to make it marginal).
#[test]
fn predictive_margin_is_proved_not_decided_at_the_tolerance() {
    let a = robot();
    for fam in ["dd", "iod"] {
        let name = format!("{fam}.predictive_margin");
        let (s, m, d) = claim(&a, &settings(), &name);
        assert_eq!(s, ClaimStatus::Certified, "{d}");
        assert!(
            m > 0.0 && d.contains("proved for a = 0 with rounding-error bounds"),
            "{d}"
        );
        let (s2, m2, d2) = claim(&a, &settings().with_tol(2.0 * m), &name);
        assert_eq!((s2, m2), (s, m), "{d2}");
    }
}

/// The analytic design with its bound has DD margin `a >= 1`, proved. Scaling `d_p` until
/// the binding step holds with a slack below the rounding error (`g + a rho = 1` to the
/// last bits, the float margin still `a`) leaves a margin that floating point accepts but
/// no rounding-error bound proves: `marginal`, with the smaller proved age in the detail.
#[test]
fn predictive_margin_within_rounding_is_marginal() {
    let base = analytic_with_bound();
    let st = settings();
    let (s, slack, d) = claim(&base, &st, "dd.predictive_margin");
    let m = base.dd.certified_predictive_margin;
    assert!(m >= 1, "{d}");
    assert_eq!(s, ClaimStatus::Certified, "{d}");
    assert!(
        d.contains(&format!("proved for a = {m} with rounding-error bounds")),
        "{d}"
    );
    // rho scales with sqrt(d_p); the binding slack s = 1 - g - m rho -> 0 at
    // rho' = rho + s / m, i.e. d_p scaled by (1 + s / (m rho))^2. Search the last scaling
    // whose float margin is still m.
    let sc = Scaled::new(&base).0;
    let fs = FamilyScaled::new(FamilyId::Dd, &base.dd, &sc);
    let (g, _) = step_gauges(&fs, &sc, st.tol);
    let float = |lambda: f64| {
        let d_p = base.prediction.as_ref().unwrap().d_p.clone() * lambda;
        let rho = family_pred_radii(&fs, &sc, &sym(&sc.cov(&d_p)));
        predictive_margin(&g, &rho, base.prediction.as_ref().unwrap().a_max, true)
    };
    let (lo, hi) = (1.0f64, 4.0f64);
    assert_eq!(float(lo).margin, m);
    assert!(float(hi).margin < m, "scaling by 4 doubles rho");
    let (mut lo, mut hi) = (lo, hi);
    while hi.to_bits() - lo.to_bits() > 1 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if float(mid).margin == m {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let pm = float(lo);
    assert_eq!(pm.margin, m);
    assert!((0.0..1e-14).contains(&pm.slack), "slack {:e}", pm.slack);
    let mut a = base.clone();
    a.prediction.as_mut().unwrap().d_p *= lo;
    // the design would store the radii of the scaled d_p (the controller subtracts them)
    let d_p = a.prediction.as_ref().unwrap().d_p.clone();
    a.dd.pred_radii = family_pred_radii(&fs, &sc, &sym(&sc.cov(&d_p)));
    let (s, slack2, d) = claim(&a, &st, "dd.predictive_margin");
    assert_eq!(s, ClaimStatus::Marginal, "{d}");
    assert!(slack2 < slack && slack2 >= 0.0, "{slack2:e}");
    assert!(
        d.contains(&format!("NOT proved with rounding-error bounds at a = {m}"))
            && d.contains(&format!("proved only for a <= {}", m - 1)),
        "{d}"
    );
}

/// The robot fixture's prediction record restored the two ways a design can store it:
/// `outward = true` as the design now does (`gamma` and every `rho_{k,j}` rounded outward,
/// `docs/theory.md` §7), `false` with the plain floating-point values.
fn restored(outward: bool) -> DesignArtifact {
    let mut a = robot();
    let sc = Scaled::new(&a).0;
    let pr = a.prediction.clone().expect("robot fixture has a bound");
    let d_hat = sym(&sc.cov(&pr.d_shape));
    let a_nom_hat = sc.state_map(&pr.a_nom);
    let g = if outward {
        gamma(&a_nom_hat, &d_hat, pr.a_max)
    } else {
        gamma_float(&a_nom_hat, &d_hat, pr.a_max)
    }
    .expect("gamma");
    let d_p = &pr.d_shape * (g * g);
    let d_p_hat = sym(&sc.cov(&d_p));
    for id in [FamilyId::Dd, FamilyId::Iod] {
        let fs = FamilyScaled::new(id, a.family(id), &sc);
        let rho: Vec<Vec<f64>> = if outward {
            family_pred_radii(&fs, &sc, &d_p_hat)
        } else {
            fs.l.iter()
                .map(|l| {
                    let (im, own) = pred_radius_terms(l.as_ref().unwrap(), &sc.a, &d_p_hat);
                    im.into_iter().map(|v| v + own).collect()
                })
                .collect()
        };
        match id {
            FamilyId::Dd => a.dd.pred_radii = rho,
            FamilyId::Iod => a.iod.pred_radii = rho,
        }
    }
    let p = a.prediction.as_mut().unwrap();
    p.gamma = g;
    p.d_p = d_p;
    a
}

const CONSISTENCY: [&str; 4] = [
    "prediction.gamma",
    "prediction.d_p",
    "dd.pred_radii",
    "iod.pred_radii",
];

/// `gamma`, `d_p` and every `rho_{k,j}` stored as plain floats agree with the recomputed
/// values to the last bit, yet are not proved upper bounds of the exact numbers: each is
/// `marginal` (they used to be `certified` at the relative tolerance 1e-6). Rounded
/// outward as the design stores them, each is proved with a rounding-error bound.
#[test]
fn prediction_consistency_claims_are_proved_not_decided_at_the_tolerance() {
    let st = settings();
    let r = certify(&restored(false), &st);
    for name in CONSISTENCY {
        let c = r.get(name).unwrap();
        assert_eq!(c.status, ClaimStatus::Marginal, "{name}: {}", c.detail);
        assert!(c.detail.contains("NOT proved"), "{name}: {}", c.detail);
    }
    let a = restored(true);
    let r = certify(&a, &st);
    for name in CONSISTENCY.iter().chain(&["prediction.nominal"]) {
        let c = r.get(name).unwrap();
        assert_eq!(c.status, ClaimStatus::Certified, "{name}: {}", c.detail);
        assert!(c.margin > 0.0, "{name}: {}", c.margin);
    }
    assert!(r
        .get("dd.pred_radii")
        .unwrap()
        .detail
        .contains("recomputed"));
    // one stored rho lowered by 1e-8 (relative, inside rtol): not an upper bound, marginal
    let mut b = a.clone();
    b.dd.pred_radii[3][1] *= 1.0 - 1e-8;
    let (s, _, d) = claim(&b, &st, "dd.pred_radii");
    assert_eq!(s, ClaimStatus::Marginal, "{d}");
    assert!(d.contains("NOT proved an upper bound for 1 of"), "{d}");
    // d_p lowered by 1e-8 still dominates gamma_c^2 D for the proved gamma_c (the outward
    // rounding leaves 0.9 f of slack); d_p = gamma_float^2 d_shape does not
    let mut b = a.clone();
    b.prediction.as_mut().unwrap().d_p *= 1.0 - 1e-8;
    assert_eq!(claim(&b, &st, "prediction.d_p").0, ClaimStatus::Certified);
    let plain = restored(false).prediction.unwrap();
    let mut b = a.clone();
    b.prediction.as_mut().unwrap().d_p = plain.d_p.clone();
    let (s, _, d) = claim(&b, &st, "prediction.d_p");
    assert_ne!(s, ClaimStatus::Certified, "{d}");
    assert!(d.contains("NOT proved"), "{d}");
    // gamma lowered to the float value times (1 - 5e-7): below the exact max (inside
    // rtol), marginal
    let g = plain.gamma;
    let mut b = a.clone();
    b.prediction.as_mut().unwrap().gamma = g * (1.0 - 5e-7);
    let (s, _, d) = claim(&b, &st, "prediction.gamma");
    assert_eq!(s, ClaimStatus::Marginal, "{d}");
}

/// `prediction.nominal` is certified when `a_nom`, `b_nom` are the vertex means within
/// the a-priori rounding bound of a mean; an entry off by 1e-10 (relative, inside rtol)
/// is outside that bound: `marginal`.
#[test]
fn nominal_model_off_by_more_than_the_rounding_of_a_mean_is_marginal() {
    let st = settings();
    let a = robot();
    assert_eq!(
        claim(&a, &st, "prediction.nominal").0,
        ClaimStatus::Certified
    );
    let mut b = a.clone();
    b.prediction.as_mut().unwrap().a_nom[(0, 0)] *= 1.0 + 1e-10;
    let (s, _, d) = claim(&b, &st, "prediction.nominal");
    assert_eq!(s, ClaimStatus::Marginal, "{d}");
    assert!(d.contains("NOT within the a-priori rounding bound"), "{d}");
}

/// What the controller relies on (`DesignArtifact::family_claims_certified`, read from the
/// stored claims): a design whose radii are stored as plain floats, re-certified and its
/// claims stored, has `F.pred_radii` marginal, so neither global-model family of the robot
/// certifies its commands; stored outward as the design does, both do.
#[test]
fn marginal_radii_make_the_commands_uncertified() {
    let st = settings();
    for (outward, expect) in [(false, false), (true, true)] {
        let mut a = restored(outward);
        a.claims = certify(&a, &st).to_claims();
        for id in [FamilyId::Dd, FamilyId::Iod] {
            assert_eq!(
                a.family_claims_certified(id),
                expect,
                "{id:?}, outward {outward}"
            );
        }
    }
}
