//! The analytic design of `certify::analytic`: every certified check holds, and the
//! margins match their closed forms (discs `E(I / w_i)`, zero gains).
use netmpc_design::artifact::{ClaimStatus, DesignArtifact};
use netmpc_design::certify::{analytic::analytic_design, certify, CertReport, CertifySettings};
use netmpc_design::matrix::Mat;
use netmpc_design::model::InputSet;

const A: [f64; 2] = [0.2, 0.3];

fn settings() -> CertifySettings {
    CertifySettings::default().with_samples(300)
}

fn margin(r: &CertReport, name: &str) -> f64 {
    r.get(name)
        .unwrap_or_else(|| panic!("no check {name}"))
        .margin
}

/// Disc radius^2 `w_i` of a stored set `I / w_i`.
fn w(a: &DesignArtifact, dd: bool, i: usize) -> f64 {
    let f = if dd { &a.dd } else { &a.iod };
    1.0 / f.sets[i][(0, 0)]
}

#[test]
fn every_check_of_the_analytic_design_holds() {
    let a = analytic_design(4);
    let r = certify(&a, &settings());
    assert!(r.all_hold(), "failures: {:#?}", r.failures());
    assert!(r.compare_with_stored(&a.claims).is_empty());
    assert!(r.count(ClaimStatus::Certified) > 60);
    // Sampled and free-model checks are never reported as certified.
    for c in &r.checks {
        if c.name.contains(".sampled") || c.name == "iod.delay_robust" {
            assert_eq!(c.status, ClaimStatus::Empirical, "{}", c.name);
        }
    }
    assert_eq!(
        r.get("dd.delay_robust").unwrap().status,
        ClaimStatus::Certified
    );
}

#[test]
fn razumikhin_margin_matches_closed_form() {
    // Per vertex the LMI is q * ([[0.25, 0, a], [0, 0.25, 0], [a, 0, 1]] (x) I): the
    // extreme eigenvalues are (1.25 -+ sqrt(0.5625 + 4 a^2)) / 2; worst vertex a = 0.3.
    let r = certify(&analytic_design(4), &settings());
    let s = (0.5625f64 + 4.0 * 0.09).sqrt();
    let expect = (1.25 - s) / (1.25 + s);
    assert!((margin(&r, "iod.terminal.lmi") - expect).abs() < 1e-12);
}

#[test]
fn descriptor_margin_matches_hand_built_scalar_lmi() {
    // Everything is a multiple of I_2, so the 8x8 LMI is a 4x4 scalar LMI (x) I_2.
    let (h, eps, q, pb, sb, rb) = (2.0, 1.0, 1.0, 1.75, 0.5, 0.01);
    let worst = A
        .iter()
        .map(|a| {
            let aj = a - 1.0;
            let m = Mat::from_row_slice(
                4,
                4,
                &[
                    2.0 * aj * q + sb - rb,
                    pb - q + eps * q * aj,
                    0.0,
                    rb,
                    pb - q + eps * q * aj,
                    -2.0 * eps * q + pb + h * h * rb,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    -(sb + rb),
                    rb,
                    rb,
                    0.0,
                    rb,
                    -2.0 * rb,
                ],
            );
            let e = m.symmetric_eigenvalues();
            let mx = e.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let sc = e.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            -mx / sc
        })
        .fold(f64::INFINITY, f64::min);
    let r = certify(&analytic_design(4), &settings());
    assert!(worst > 0.0);
    assert!((margin(&r, "dd.terminal.lmi") - worst).abs() < 1e-12);
}

#[test]
fn sequence_and_condition_margins_match_disc_ratios() {
    let a = analytic_design(4);
    let r = certify(&a, &settings());
    // Step 1 of DD: gauge^2 = a^2 w_1 / w_0 against c_j^2.
    let step1 = A
        .iter()
        .enumerate()
        .map(|(j, aj)| {
            let c = 1.0 - a.dd.radii[0][j];
            1.0 - aj * aj * w(&a, true, 1) / w(&a, true, 0) / (c * c)
        })
        .fold(f64::INFINITY, f64::min);
    assert!((margin(&r, "dd.seq.step1") - step1).abs() < 1e-12);
    assert!(
        (margin(&r, "dd.seq.nesting.step1") - (1.0 - w(&a, true, 0) / w(&a, true, 1))).abs()
            < 1e-12
    );
    assert!((margin(&r, "iod.seq.xop.set1") - (1.0 - w(&a, false, 1) / 100.0)).abs() < 1e-12);
    // Radii were stored with a 1e-7 pad over the exact requirement.
    assert!((margin(&r, "dd.radii.step2") - 1e-7).abs() < 1e-12);
    assert!((margin(&r, "iod.radii.step3") - 1e-7).abs() < 1e-12);
    // (21) and (22).
    let nn = a.iod.sets.len() - 1;
    assert!((margin(&r, "cond21") - (1.0 - w(&a, true, 0) / w(&a, false, nn))).abs() < 1e-12);
    let img = 0.09 * w(&a, true, 0).max(w(&a, false, 0));
    let ts = a.t_sup.index;
    assert!((margin(&r, "cond22.tsup") - (1.0 - img / w(&a, false, ts))).abs() < 1e-12);
    assert_eq!(margin(&r, "cond24"), 1.0);
    // Global increments: max |(a - 1) x + B u|^2 = 8^2 + 8.1^2 against D = 130 I.
    assert!((margin(&r, "dd.increment.contains") - (1.0 - 129.61 / 130.0)).abs() < 1e-12);
}

#[test]
fn sampled_checks_are_deterministic_and_can_be_disabled() {
    let a = analytic_design(4);
    let r1 = certify(&a, &settings().with_seed(7));
    let r2 = certify(&a, &settings().with_seed(7));
    assert_eq!(r1, r2);
    let r0 = certify(&a, &settings().with_samples(0));
    assert!(r0.get("dd.sampled.step1").is_none());
    assert!(r0.all_hold());
}

#[test]
fn ball_input_uses_the_sound_bound_or_falls_back_to_sampling() {
    let mut a = analytic_design(4);
    a.model.input = InputSet::Ball { u_radius: 1.0 };
    // Triangle bound (sqrt(128) + 0.1)^2 / 130 > 1 although the true max is 129.61 / 130.
    // With one input the ball is the interval [-1, 1] and is enumerated exactly: the
    // containment and the delay claim are certified with the exact margin.
    let r = certify(&a, &settings());
    assert!(r.all_hold(), "{:#?}", r.failures());
    let c = r.get("dd.increment.contains").unwrap();
    assert_eq!(c.status, ClaimStatus::Certified);
    assert!((c.margin - (1.0 - 129.61 / 130.0)).abs() < 1e-12);
    assert_eq!(
        r.get("dd.delay_robust").unwrap().status,
        ClaimStatus::Certified
    );
    // With D = 131 I the sound bound holds: certified again (radii need recomputing, so
    // only the containment is asserted).
    a.dd.increment_shape = Some(Mat::identity(2, 2) * 131.0);
    let r = certify(&a, &settings());
    let c = r.get("dd.increment.contains").unwrap();
    assert_eq!(c.status, ClaimStatus::Certified);
    assert!((c.margin - (1.0 - 129.61 / 131.0)).abs() < 1e-12);
}

/// `certified` needs a proof with a rounding-error bound (issue 17, docs/theory.md §5
/// "Rigorous certificates"): a terminal set equal to its level set to the last bit, or
/// exceeding it by one rounding (the old `verify` certified margins down to -1e-9), is
/// only `marginal`; nesting of two identical sets likewise. With a clear margin the same
/// claims are certified.
#[test]
fn claims_within_the_rounding_error_are_marginal_not_certified() {
    let mut a = analytic_design(4);
    let (lp, ls) = (
        a.dd.terminal.lk_p.clone().unwrap(),
        a.dd.terminal.lk_s.clone().unwrap(),
    );
    let h = a.dd.terminal.delay as f64;
    // T_0 = E(P + h S) exactly, then 1 ulp larger than allowed.
    a.dd.sets[0] = &lp + &ls * h;
    let r = certify(&a, &settings());
    let t0 = r.get("dd.terminal.t0").unwrap();
    assert_eq!(t0.status, ClaimStatus::Marginal, "{t0:?}");
    assert_eq!(
        r.get("dd.terminal.invariance").unwrap().status,
        ClaimStatus::Marginal
    );
    a.dd.sets[0] = (&lp + &ls * h) * (1.0 - 1e-15);
    let t0 = certify(&a, &settings())
        .get("dd.terminal.t0")
        .unwrap()
        .clone();
    assert!(t0.margin < 0.0 && t0.margin >= -1e-9, "{t0:?}");
    assert_eq!(t0.status, ClaimStatus::Marginal, "{t0:?}");
    // A clear margin is proved.
    a.dd.sets[0] = (&lp + &ls * h) * (1.0 + 1e-6);
    let t0 = certify(&a, &settings())
        .get("dd.terminal.t0")
        .unwrap()
        .clone();
    assert_eq!(t0.status, ClaimStatus::Certified, "{t0:?}");
}
