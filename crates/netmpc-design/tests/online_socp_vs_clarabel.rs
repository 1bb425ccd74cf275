//! The online SOCP of `netmpc-core` (paper (25)-(27)) against Clarabel's conic solve of the
//! same problem (`to_core::socp_reference`), on random states drawn from designs: states
//! in `T_i \ T_{i-1}` of random sets of both families, 10 % of them within 1e-9 of the
//! boundary of `T_i`, targets `T_{i-1}`, and all three tightening variants.
//!
//! Checks: the objective `J = s^2` agrees with Clarabel's within the bound cited for each
//! design (objectives, not `u`: the optimum is flat, DEPENDENCY-NOTES); the core's `u`
//! satisfies (27) and `u in U` within 1e-9 (f64), evaluated independently with nalgebra,
//! and reports primal residual 0; every returned `u` is in U; the fallback is used only
//! where the core says so. The core's `AlmostSolved` results (relaxed tolerance, re-checked
//! against (27)) are compared like `Solved` and counted; Clarabel's `AlmostSolved` results
//! (reduced accuracy at these tight tolerances) are compared with their own bound and
//! counted; any other Clarabel status fails. f32 is checked on the same instances
//! (constraints within 1e-5, its own gap bound, `AlmostSolved` and fallbacks counted).
//! Every drawn instance is accounted for (compared, core fallback, or in `T_0`). On real
//! designs the lookup by bisection must agree with the linear scan unless the design
//! violates nesting (counted). A missing fixture fails.
//!
//! The instances are seeded and the run is deterministic, so every count is asserted
//! exactly and every gap against the figure cited in BENCHMARKS.md ("Online controller
//! step", Correctness), the measured value rounded up in its second digit ([`Expect`]).
//! Measured with
//! `cargo test --release -p netmpc-design --test online_socp_vs_clarabel -- --nocapture`
//! (2026-12-15, robot fixture `6f8af1e4...`): 15,500 compared (robot 7,000, textbook
//! 4,000, synthetic box 3,000, ball 1,500), core fallbacks 0, core `AlmostSolved` 4 (robot
//! 2, box 1, ball 1); max relative gap of J against Clarabel `Solved` 4.25e-9 (textbook;
//! robot 1.80e-9, box 2.15e-9, ball 2.37e-9); Clarabel `AlmostSolved` 44 (textbook 23, box
//! 8, ball 10, robot 3), their gap at most 1.15e-8; max violation of (27) 0; f32 max
//! relative gap 1.0e-4 (textbook), f32 `AlmostSolved` 12, f32 fallbacks 5.
//! Since then the working set and its closed-form first round changed the counts; the
//! figures asserted now are those of [`Expect`] below (2026-12-22: synthetic box 1,885 of
//! 3,000 in closed form; the robot fixture made that day, robot 6,626 of 7,000 in closed
//! form, robot `AlmostSolved` 0 in f64 and f32, Clarabel `AlmostSolved` 1; every gap within
//! the bounds above).
#[path = "support/synthetic_design.rs"]
mod synthetic_design;

use netmpc_core::design::{DefaultDesign, Family};
use netmpc_core::lookup::{find_set, find_set_linear, Membership};
use netmpc_core::socp::{OnlineProblem, OnlineSolver, SocpStatus, Tightening};
use netmpc_design::artifact::{DesignArtifact, FamilyId};
use netmpc_design::model::InputSet;
use netmpc_design::to_core::sampling::{draw_instances, Instance};
use netmpc_design::to_core::socp_reference::ReferenceSocp;
use netmpc_design::to_core::{load_core, CoreLoadError};
use std::path::PathBuf;

/// The figures each design must reproduce. The instances are seeded and the run is
/// deterministic, so the counts are asserted exactly (a fallback is a listed instance,
/// never a rate) and the gaps against the bound cited for them (BENCHMARKS.md, "Online
/// controller step", Correctness; the measured figure rounded up in its second digit).
/// Regenerate with
/// `cargo test --release -p netmpc-design --test online_socp_vs_clarabel -- --nocapture`.
struct Expect {
    /// Instances compared (core `Solved` or `AlmostSolved`, Clarabel `Solved`).
    compared: usize,
    /// Instances where the core returned `AlmostSolved` (compared, counted).
    core_almost_solved: usize,
    /// Instances (by index) where the core fell back (`used_fallback`).
    core_fallback_at: &'static [usize],
    /// Instances where Clarabel ended `AlmostSolved` (compared with their own bound).
    ref_almost_solved: usize,
    /// Largest relative gap of `J` against Clarabel's `Solved` result.
    rel_gap_max: f64,
    /// Largest relative gap of `J` against Clarabel's `AlmostSolved` result.
    almost_rel_gap_max: f64,
    /// f32: instances ending `AlmostSolved` (compared) and falling back.
    f32_almost_solved: usize,
    f32_fallback: usize,
    /// Largest relative gap of the f32 `J` (accepted f32 results).
    f32_rel_gap_max: f64,
    /// f64 instances the closed form of the one-vertex round solved (0 iterations).
    closed_form: usize,
}

// The counts below are those of the working-set solve (`socp/working_set.rs`, since
// 2026-12-22) with its first round in closed form (`socp/box_qp.rs`, box inputs only:
// the ball and textbook designs, whose input set is a ball, always iterate). The f64 gaps against Clarabel's `Solved` results are those of the full
// solve before it (2.2e-9, 2.4e-9, 1.8e-9, 4.3e-9). f32: the fallbacks are 2 over the
// four designs (5 before: a failed working-set solve is retried on every vertex); the largest f32 gap rose on the synthetic box design from
// 9.5e-5 to 2.0e-4, an `AlmostSolved` f32 result (relaxed tolerance `stall_tol_rel`,
// 1.2e-3 in f32).

/// Synthetic box design (seed 7), 3,000 instances, seed 1: measured max gap 2.15e-9,
/// Clarabel AlmostSolved gap 2.1e-11, f32 gap 2.0e-4; 1,885 end in the closed form.
const SYNTHETIC_BOX: Expect = Expect {
    compared: 3000,
    core_almost_solved: 3,
    core_fallback_at: &[],
    ref_almost_solved: 8,
    rel_gap_max: 2.2e-9,
    almost_rel_gap_max: 5e-11,
    f32_almost_solved: 9,
    f32_fallback: 0,
    f32_rel_gap_max: 2.1e-4,
    closed_form: 1885,
};
/// Synthetic ball design (seed 11), 1,500 instances, seed 2: measured 2.37e-9, 6.4e-11,
/// f32 8.2e-5.
const SYNTHETIC_BALL: Expect = Expect {
    compared: 1500,
    core_almost_solved: 0,
    core_fallback_at: &[],
    ref_almost_solved: 10,
    rel_gap_max: 2.4e-9,
    almost_rel_gap_max: 6.5e-11,
    f32_almost_solved: 1,
    f32_fallback: 1,
    f32_rel_gap_max: 8.3e-5,
    closed_form: 0,
};
/// `tests/fixtures/designs/robot.json`, 7,000 instances, seed 3: measured 1.66e-9,
/// Clarabel AlmostSolved (1 instance) gap 2.1e-11, f32 7.4e-5; 6,626 of the 7,000 end in
/// the closed form, and no f64 or f32 result is `AlmostSolved` (the iterated one-vertex
/// round had 4 and 6 on the previous fixture).
const ROBOT: Expect = Expect {
    compared: 7000,
    core_almost_solved: 0,
    core_fallback_at: &[],
    ref_almost_solved: 1,
    rel_gap_max: 1.7e-9,
    almost_rel_gap_max: 2.2e-11,
    f32_almost_solved: 0,
    f32_fallback: 0,
    f32_rel_gap_max: 8e-5,
    closed_form: 6626,
};
/// `tests/fixtures/designs/textbook.json`, 4,000 instances, seed 4: measured 4.25e-9,
/// Clarabel AlmostSolved gap 1.15e-8, f32 1.0e-4.
const TEXTBOOK: Expect = Expect {
    compared: 4000,
    core_almost_solved: 0,
    core_fallback_at: &[],
    ref_almost_solved: 23,
    rel_gap_max: 4.3e-9,
    almost_rel_gap_max: 1.2e-8,
    f32_almost_solved: 1,
    f32_fallback: 1,
    f32_rel_gap_max: 1.1e-4,
    closed_form: 0,
};

/// A checked-in design fixture. A missing or unreadable fixture fails the test: the
/// comparison on real designs is the point of this file, so it must not pass by skipping.
fn fixture(name: &str) -> DesignArtifact {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/designs")
        .join(name);
    assert!(
        p.exists(),
        "fixture {} is missing: the comparison on real designs cannot run",
        p.display()
    );
    DesignArtifact::load(&p)
        .unwrap_or_else(|e| panic!("fixture {} does not load: {e}", p.display()))
}

fn fam(f: FamilyId) -> Family {
    match f {
        FamilyId::Dd => Family::Dd,
        FamilyId::Iod => Family::Iod,
    }
}

/// Independent evaluation: `(max_j ||L_k'(Phi_j x + G_j u)||, max_j (||.|| - c_j), ratio in U)`.
fn independent_check(
    a: &DesignArtifact,
    f: FamilyId,
    k: usize,
    scale: Option<f64>,
    x: &[f64],
    u: &[f64],
) -> (f64, f64, f64) {
    let fr = a.family(f);
    let p = &fr.sets[k];
    let xv = nalgebra::DVector::from_column_slice(x);
    let uv = nalgebra::DVector::from_column_slice(u);
    let mut smax: f64 = 0.0;
    let mut viol = f64::NEG_INFINITY;
    for (j, v) in a.model.vertices.iter().enumerate() {
        let y = &v.phi * &xv + &v.g * &uv;
        let nrm = (y.transpose() * p * &y)[(0, 0)].max(0.0).sqrt();
        smax = smax.max(nrm);
        if let Some(sc) = scale {
            viol = viol.max(nrm - (1.0 - fr.radii[k][j] * sc));
        }
    }
    (smax, viol, a.model.input.ratio(u))
}

#[derive(Default, Debug)]
struct Tally {
    drawn: usize,
    compared: usize,
    core_almost_solved: usize,
    core_fallback: usize,
    core_fallback_at: Vec<usize>,
    /// Clarabel ended `AlmostSolved` (tight tolerances): compared with its own bound, counted.
    ref_almost_solved: usize,
    /// Clarabel ended in any other non-`Solved` status: not compared, counted and bounded.
    ref_failed: usize,
    /// Of the `AlmostSolved` instances, the largest relative gap of J (informative only).
    almost_max_rel_gap: f64,
    max_rel_gap: f64,
    max_violation: f64,
    f32_max_rel_gap: f64,
    f32_fallback: usize,
    f32_almost_solved: usize,
    /// Compared instances that the closed form of the one-vertex round solved (f64,
    /// `Solved` with 0 iterations).
    closed_form: usize,
    nesting_mismatch: usize,
    skipped_in_t0: usize,
}

/// Run `count` instances of design `a` with seed `seed`; asserts per instance.
fn run_design(
    a: &DesignArtifact,
    count: usize,
    seed: u64,
    expect_nested: bool,
    e: &Expect,
) -> Tally {
    let d64: Box<DefaultDesign<f64>> = load_core(a).expect("loads into f64 core storage");
    let d32: Box<DefaultDesign<f32>> = load_core(a).expect("loads into f32 core storage");
    let mut s64 = OnlineSolver::<f64, 8, 4, 16>::default();
    let mut s32 = OnlineSolver::<f32, 8, 4, 16>::default();
    let inst: Vec<Instance> = draw_instances(a, count, 0.1, seed);
    assert!(inst.len() >= count * 9 / 10, "could not draw enough states");
    let mut t = Tally {
        drawn: inst.len(),
        ..Tally::default()
    };
    for (q, it) in inst.iter().enumerate() {
        let f = fam(it.family);
        // lookup: bisection agrees with the linear scan; the state lies in T_i \ T_{i-1}
        let mem = find_set(&*d64, f, &it.x);
        let lin = find_set_linear(&*d64, f, &it.x);
        if mem != lin {
            // bisection relies on nesting: a mismatch is a nesting violation of the design
            assert!(
                !expect_nested,
                "instance {q}: bisection {mem:?} vs scan {lin:?}"
            );
            t.nesting_mismatch += 1;
        }
        let Membership::In(i) = lin else {
            panic!("drawn state outside every set")
        };
        if i == 0 {
            t.skipped_in_t0 += 1;
            continue;
        }
        let k = i - 1;
        let (tight, scale) = match q % 5 {
            0 => (Tightening::Unconstrained, None),
            1 => {
                let sc = 0.25 * (q % 7) as f64;
                (Tightening::AgeScaled(sc), Some(sc))
            }
            _ => (Tightening::Design, Some(1.0)),
        };
        let prob = OnlineProblem::new(f, k, &it.x).with_tightening(tight);
        let sol = s64.solve(&*d64, &prob);
        let (s_ind, viol, ratio) =
            independent_check(a, it.family, k, scale, &it.x, &sol.u[..2.min(d64.m())]);
        assert!(ratio <= 1.0 + 1e-12, "u outside U (ratio {ratio})");
        if sol.status.used_fallback() {
            t.core_fallback_at.push(q);
            if t.core_fallback < 4 {
                eprintln!(
                    "f64 {:?} after {} its, {tight:?}, k {k}",
                    sol.status, sol.iterations
                );
            }
            t.core_fallback += 1;
            continue;
        }
        // an accepted result: Solved, or AlmostSolved (re-checked against (27) by the core)
        assert!(matches!(
            sol.status,
            SocpStatus::Solved | SocpStatus::AlmostSolved
        ));
        if sol.status == SocpStatus::AlmostSolved {
            t.core_almost_solved += 1;
        }
        if sol.status == SocpStatus::Solved && sol.iterations == 0 {
            t.closed_form += 1;
        }
        assert_eq!(sol.primal_residual, 0.0, "instance {q}: {sol:?}");
        assert!(
            (s_ind - sol.s).abs() <= 1e-9 * (1.0 + s_ind),
            "reported s differs from u's"
        );
        t.max_violation = t.max_violation.max(viol);
        assert!(viol <= 1e-9, "instance {q}: (27) violated by {viol}");
        let mut r = ReferenceSocp::new(a, it.family, k, scale, &it.x).expect("reference builds");
        let rs = r.solve_at(&it.x);
        let (j_core, j_ref) = (sol.s * sol.s, rs.s * rs.s);
        let rel = (j_core - j_ref).abs() / j_ref.max(1e-12);
        match rs.status {
            clarabel::solver::SolverStatus::Solved => {
                assert!(
                    rel <= e.rel_gap_max,
                    "instance {q} (family {:?}, k {k}, {tight:?}): J core {j_core:e} vs Clarabel {j_ref:e} (rel {rel:e})",
                    it.family
                );
                t.max_rel_gap = t.max_rel_gap.max(rel);
                t.compared += 1;
            }
            clarabel::solver::SolverStatus::AlmostSolved => {
                // Clarabel's reduced-accuracy stop: still compared, with its own bound.
                assert!(
                    rel <= e.almost_rel_gap_max,
                    "instance {q} (Clarabel AlmostSolved, family {:?}, k {k}, {tight:?}): J core {j_core:e} vs Clarabel {j_ref:e} (rel {rel:e})",
                    it.family
                );
                t.almost_max_rel_gap = t.almost_max_rel_gap.max(rel);
                t.ref_almost_solved += 1;
                t.compared += 1;
            }
            other => {
                if t.ref_failed < 3 {
                    eprintln!("Clarabel: {other:?} on instance {q}");
                }
                t.ref_failed += 1;
                continue;
            }
        }
        // f32 on the same instance
        let x32: Vec<f32> = it.x.iter().map(|v| *v as f32).collect();
        let tight32 = match tight {
            Tightening::Design => Tightening::Design,
            Tightening::AgeScaled(s) => Tightening::AgeScaled(s as f32),
            Tightening::Predicted(a) => Tightening::Predicted(a as f32),
            Tightening::Unconstrained => Tightening::Unconstrained,
        };
        let p32 = OnlineProblem::new(f, k, &x32).with_tightening(tight32);
        let s32sol = s32.solve(&*d32, &p32);
        let u32v: Vec<f64> = s32sol.u[..d64.m()].iter().map(|v| *v as f64).collect();
        let (s32_ind, viol32, ratio32) = independent_check(a, it.family, k, scale, &it.x, &u32v);
        assert!(ratio32 <= 1.0 + 1e-6, "f32 u outside U (ratio {ratio32})");
        if s32sol.status.is_accepted() {
            if s32sol.status == SocpStatus::AlmostSolved {
                t.f32_almost_solved += 1;
            }
            assert!(
                viol32 <= 1e-5,
                "f32 instance {q}: (27) violated by {viol32}"
            );
            let rel32 = (s32_ind * s32_ind - j_ref).abs() / j_ref.max(1e-6);
            t.f32_max_rel_gap = t.f32_max_rel_gap.max(rel32);
            assert!(
                rel32 <= e.f32_rel_gap_max,
                "f32 instance {q}: rel gap {rel32:e}"
            );
        } else {
            if t.f32_fallback < 5 {
                eprintln!(
                    "f32 {:?} after {} its, {tight:?}, J_ref {j_ref:e}, slack {:e}",
                    s32sol.status, s32sol.iterations, s32sol.min_slack
                );
            }
            t.f32_fallback += 1;
        }
    }
    eprintln!("{t:?}");
    check_tally(&t, e);
    t
}

/// Every instance is accounted for, and the design reproduces its figures exactly
/// ([`Expect`]).
fn check_tally(t: &Tally, e: &Expect) {
    assert_eq!(
        t.compared + t.ref_failed + t.core_fallback + t.skipped_in_t0,
        t.drawn,
        "every instance is accounted for: {t:?}"
    );
    assert_eq!(t.ref_failed, 0, "Clarabel failed outright: {t:?}");
    assert!(t.max_violation <= 1e-9, "{t:?}");
    assert_eq!(t.compared, e.compared, "compared: {t:?}");
    assert_eq!(
        t.core_almost_solved, e.core_almost_solved,
        "core AlmostSolved: {t:?}"
    );
    assert_eq!(
        t.core_fallback_at, e.core_fallback_at,
        "core fallbacks (instances): {t:?}"
    );
    assert_eq!(
        t.ref_almost_solved, e.ref_almost_solved,
        "Clarabel AlmostSolved: {t:?}"
    );
    assert!(t.max_rel_gap <= e.rel_gap_max, "relative gap of J: {t:?}");
    assert!(
        t.almost_max_rel_gap <= e.almost_rel_gap_max,
        "relative gap of J (Clarabel AlmostSolved): {t:?}"
    );
    assert_eq!(
        t.f32_almost_solved, e.f32_almost_solved,
        "f32 AlmostSolved: {t:?}"
    );
    assert_eq!(t.f32_fallback, e.f32_fallback, "f32 fallbacks: {t:?}");
    assert_eq!(t.closed_form, e.closed_form, "closed-form solves: {t:?}");
    assert!(t.f32_max_rel_gap <= e.f32_rel_gap_max, "f32 gap: {t:?}");
}

#[test]
fn synthetic_box_design_matches_clarabel() {
    let a = synthetic_design::synthetic_artifact(7, false);
    let t = run_design(&a, 3000, 1, true, &SYNTHETIC_BOX);
    eprintln!("synthetic box: {t:?}");
}

#[test]
fn synthetic_ball_design_matches_clarabel() {
    let a = synthetic_design::synthetic_artifact(11, true);
    assert!(matches!(a.model.input, InputSet::Ball { .. }));
    let t = run_design(&a, 1500, 2, true, &SYNTHETIC_BALL);
    eprintln!("synthetic ball: {t:?}");
}

#[test]
fn robot_fixture_matches_clarabel() {
    let a = fixture("robot.json");
    let t = run_design(&a, 7000, 3, false, &ROBOT);
    eprintln!("robot fixture: {t:?}");
}

#[test]
fn textbook_fixture_matches_clarabel() {
    let a = fixture("textbook.json");
    let t = run_design(&a, 4000, 4, false, &TEXTBOOK);
    eprintln!("textbook fixture: {t:?}");
}

#[test]
fn loader_reports_capacity_and_pd_errors() {
    let a = synthetic_design::synthetic_artifact(7, false);
    // 51 sets do not fit a capacity of 32
    let e = load_core::<f64, 8, 4, 16, 32>(&a).unwrap_err();
    assert_eq!(
        e,
        CoreLoadError::Capacity {
            dim: "sets per family N+1",
            value: 51,
            limit: 32
        }
    );
    let e = load_core::<f64, 4, 4, 16, 64>(&a).unwrap_err();
    assert!(
        matches!(
            e,
            CoreLoadError::Capacity {
                dim: "states n",
                value: 5,
                limit: 4
            }
        ),
        "{e}"
    );
    // a non-PD set is named
    let mut b = a.clone();
    b.iod.sets[3][(2, 2)] = -1.0;
    let e = load_core::<f64, 8, 4, 16, 64>(&b).unwrap_err();
    assert!(
        matches!(
            e,
            CoreLoadError::NotPositiveDefinite {
                family: "iod",
                index: 3,
                ..
            }
        ),
        "{e}"
    );
    // f32 overflow is reported, f64 accepts it
    let mut c = a.clone();
    c.dd.gains[5][(0, 0)] = 1e300;
    assert!(load_core::<f64, 8, 4, 16, 64>(&c).is_ok());
    let e = load_core::<f32, 8, 4, 16, 64>(&c).unwrap_err();
    assert!(matches!(e, CoreLoadError::Overflow { .. }), "{e}");
    assert!(e.to_string().contains("dd.gains[5]"), "{e}");
}
