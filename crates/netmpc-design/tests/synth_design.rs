//! End-to-end design of the textbook plant (examples/textbook/double_integrator.toml)
//! with a small N: nesting, input admissibility, and infeasible cases naming the step.
#![allow(clippy::needless_range_loop)] // matrix index loops read better here
use netmpc_design::matrix::Mat;
use netmpc_design::model::Model;
use netmpc_design::model_file::load_model;
use netmpc_design::synth::{design, DesignError, DesignSettings};
use std::path::PathBuf;

fn textbook(n: usize) -> Model {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/textbook/double_integrator.toml");
    let mut m = load_model(&p).expect("textbook model loads");
    m.options.horizon = n;
    m.options.iod.delay_budget = None; // automatic budget (the file may fix one)
    m
}

fn settings() -> DesignSettings {
    DesignSettings::default().certify(false)
}

#[test]
fn textbook_designs_nested_and_admissible() {
    let m = textbook(4);
    let out = design(&m, &settings(), &|_| {}).expect("textbook design succeeds");
    let a = &out.artifact;
    a.check_structure().unwrap();
    for f in [&a.dd, &a.iod] {
        assert_eq!(f.sets.len(), 5);
        for i in 0..f.sets.len() {
            let w = f.sets[i].clone().try_inverse().unwrap();
            if i > 0 {
                // Nested: P_{i-1} - P_i >= 0 (E_{i-1} inside E_i).
                let d = &f.sets[i - 1] - &f.sets[i];
                let e = ((&d + d.transpose()) * 0.5).symmetric_eigenvalues().min();
                assert!(e > -1e-7 * f.sets[i - 1].norm(), "set {i} not nested: {e}");
            }
            // K_i E_i inside the ball U: ||K_i W_i K_i'|| <= r^2.
            let kwk: Mat = &f.gains[i] * &w * f.gains[i].transpose();
            let r = 1.0; // u_radius of the example
            assert!(
                kwk.symmetric_eigenvalues().max() <= r * r * (1.0 + 1e-5),
                "set {i}: {kwk}"
            );
        }
    }
    assert!(out.summary.families.iter().all(|f| f.n_reached == 4));
}

#[test]
fn exact_budget_too_large_names_step_and_largest() {
    let mut m = textbook(2);
    m.options.dd.delay_budget = Some(500);
    match design(&m, &settings(), &|_| {}) {
        Err(DesignError::Step {
            step,
            reason,
            largest,
        }) => {
            assert!(step.starts_with("dd sequence step"), "{step}");
            assert!(reason.contains("h_d = 500"), "{reason}");
            assert!(largest.is_some_and(|h| h < 500));
        }
        other => panic!("expected a step error, got {other:?}"),
    }
}

#[test]
fn impossible_network_is_a_model_error() {
    let mut m = textbook(2);
    m.network.tau_c_max = 5; // 2 * 5 > mati = 8: (23)-(24) cannot both hold
    m.network.tau_max = None;
    assert!(matches!(
        design(&m, &settings(), &|_| {}),
        Err(DesignError::Model(_))
    ));
}

/// The full robot design of paper section 5 (about 10 s in release on the project
/// machine), checked for substance, not only its size: every claim re-checks (the
/// solver-free `verify` with sampling) and agrees with the stored record, every
/// deterministic claim is proved (none marginal), `tau_max = 10` (`docs/results.md`), each
/// family grows at every step until it stops (then only copies follow, recorded in
/// `copies`), grows for at least 45 of the 50 steps (issue 11; DD 47, IOD 50 since the
/// relaxed retry at the same tightening and the blend of a failed step, docs/theory.md
/// §13; on an AMD EPYC machine DD stopped at 31 before the blend), `T_N^DD` covers at least
/// 0.1 m of path error `e_x` (docs/results.md: about 0.2 m), and the coverage of the
/// paper's `x0` is the measured 0.240 (DD) / 0.233 (IOD) within 2 % (a regression guard,
/// not the issue's target 0.6, which `robot-wide.toml` meets).
#[test]
fn robot_full_design() {
    let a = robot_design("robot.toml");
    let x0 = [0.5, 0.3, 0.0, std::f64::consts::FRAC_PI_3, 0.0];
    let c = netmpc_design::synth::coverage::point_coverage(&a, &x0);
    for (t, want) in c.t.iter().zip([0.2405, 0.2333]) {
        assert!((t / want - 1.0).abs() < 0.02, "coverage {:?}", c.t);
    }
    let wn = a.dd.sets[50].clone().try_inverse().unwrap();
    assert!(
        wn[(0, 0)].sqrt() >= 0.1,
        "T_N^DD reaches {} m in e_x",
        wn[(0, 0)].sqrt()
    );
}

/// `examples/robot/robot-wide.toml`, the robot with weak guaranteed-cost rows and a wider
/// `e_omega` bound (docs/tuning.md, "Worked example"): the same checks as
/// [`robot_full_design`], and issue 11's coverage target, `T_N` of each family holds
/// `0.6 x0` (measured 0.717 / 0.697; 0.636 / 0.619 with `robot.toml`'s `e_omega <= 3`).
/// Its IOD step 1 has almost no interior: before the step-1 rescue (`sequence.rs`, "Step 1
/// without interior") the design failed there with `insufficient_progress`.
#[test]
fn robot_wide_design_covers_six_tenths_of_x0() {
    let (a, summary) = robot_design_with_summary("robot-wide.toml");
    let x0 = [0.5, 0.3, 0.0, std::f64::consts::FRAC_PI_3, 0.0];
    let c = netmpc_design::synth::coverage::point_coverage(&a, &x0);
    assert!(c.t.iter().all(|t| *t >= 0.6), "coverage {:?}", c.t);
    // The summary names the bounds `T_N` touches, and marks the PLDI's (docs/tuning.md,
    // "Which bound of x_max binds"): `e_v` is one, `e_omega` (widened to 5) is not.
    for f in &summary.families {
        assert!(
            f.frozen_names
                .iter()
                .any(|s| s == "e_v (x_max[2] = 0.3, a PLDI bound)"),
            "{:?}",
            f.frozen_names
        );
        assert!(
            f.frozen_names
                .iter()
                .all(|s| !s.starts_with("e_omega") || s == "e_omega (x_max[4] = 5)"),
            "{:?}",
            f.frozen_names
        );
    }
    // Its `[design.performance]` gain is stored (and re-checked by `robot_design`).
    assert!(a.performance.is_some());
    assert!(a.claims.iter().any(|c| c.name == "performance.gain"));
}

/// Design `examples/robot/NAME`, re-check every claim without the solver (with sampling),
/// and check the growth: `tau_max = 10`, each family grows at every step until it stops
/// (then only copies follow, recorded in `copies`), for at least 45 of the 50 steps.
fn robot_design(name: &str) -> netmpc_design::artifact::DesignArtifact {
    robot_design_with_summary(name).0
}

/// [`robot_design`], with the design summary.
fn robot_design_with_summary(
    name: &str,
) -> (
    netmpc_design::artifact::DesignArtifact,
    netmpc_design::synth::DesignSummary,
) {
    use netmpc_design::artifact::ClaimStatus;
    use netmpc_design::certify::{certify, CertifySettings};
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/robot")
        .join(name);
    let m = load_model(&p).unwrap();
    let out = design(&m, &DesignSettings::default(), &|_| {}).unwrap();
    let (a, summary) = (out.artifact, out.summary);
    assert_eq!(a.dd.sets.len(), 51);
    assert_eq!(a.iod.sets.len(), 51);
    assert_eq!(a.tau_max, 10);
    let r = certify(&a, &CertifySettings::default().with_samples(200));
    assert!(r.all_hold(), "{:?}", r.failures());
    assert!(r.compare_with_stored(&a.claims).is_empty());
    assert_eq!(r.count(ClaimStatus::Marginal), 0);
    for f in [&a.dd, &a.iod] {
        assert_eq!(f.copies, f.detect_copies());
        let first_copy = f.copies.first().map(|c| c[0]).unwrap_or(f.sets.len());
        if let Some(c) = f.copies.first() {
            assert_eq!(f.copies.len(), 1, "copies form one tail run");
            assert_eq!(c[1], f.sets.len() - 1);
        }
        assert!(
            first_copy > 45,
            "grows for at least 45 steps (stops at {first_copy})"
        );
        for i in 1..first_copy {
            // log det W_i > log det W_{i-1}: the set grows at every step.
            let (d0, d1) = (f.sets[i - 1].determinant(), f.sets[i].determinant());
            assert!(d1 < d0 * (1.0 - 1e-9), "step {i}: det P {d1:e} vs {d0:e}");
        }
    }
    (a, summary)
}

/// With `tau_c_max = 0` the tau_max search error names the range it searched and the
/// conditions, not "every h >= tau_c_max = 0" next to "h in [1, ..]".
#[test]
fn tau_max_search_error_reads_correctly_with_tau_c_max_0() {
    // A 5x-per-sample unstable Jordan block, controllable (PBH holds) through a tiny
    // input gain: no delay-robust terminal law exists.
    let text = r#"
name = "unstabilizable"
sampling_time = 0.1
u_radius = 1.0
x_max = [2.0, 1.0]
[[vertex]]
phi = [[5.0, 1.0], [0.0, 5.0]]
g = [[0.0], [0.001]]
[[vertex]]
phi = [[5.0, 1.0], [0.0, 5.0]]
g = [[0.0], [0.002]]
[network]
mati = 4
tau_c_max = 0
[design]
horizon = 2
"#;
    let m = netmpc_design::model_file::parse_model(text, "unstabilizable.toml").unwrap();
    match design(&m, &settings(), &|_| {}) {
        Err(DesignError::Step { step, reason, .. }) => {
            assert!(step.contains("h in [1, 2]"), "{step}");
            assert!(!reason.contains("h >= tau_c_max"), "{reason}");
            assert!(reason.contains("every h in [1, 2]"), "{reason}");
            assert!(
                reason.contains("tau_c_max = 0") && reason.contains("mati = 4"),
                "{reason}"
            );
        }
        other => panic!("expected a step error, got {other:?}"),
    }
}

/// The design summary reports the margins `verify` reports (one definition).
#[test]
fn summary_margins_are_the_verify_margins() {
    let m = textbook(3);
    let out = design(&m, &DesignSettings::default(), &|_| {}).expect("design");
    let claims = &out.artifact.claims;
    let text = out.summary.to_text();
    for f in &out.summary.families {
        let fam = f.family.as_str();
        let lmi = claims
            .iter()
            .find(|c| c.name == format!("{fam}.terminal.lmi"))
            .expect("terminal claim");
        assert_eq!(f.terminal_margin, lmi.margin, "{fam}");
        assert_eq!(f.margin_source, "verify");
        let step_min = claims
            .iter()
            .filter(|c| {
                c.name
                    .strip_prefix(&format!("{fam}.seq.step"))
                    .is_some_and(|r| r.parse::<usize>().is_ok())
            })
            .map(|c| c.margin)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(f.min_sequence_margin, step_min, "{fam}");
        assert!(text.contains(&format!("({fam}.terminal.lmi)")), "{text}");
    }
}
