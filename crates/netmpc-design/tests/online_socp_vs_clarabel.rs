//! The online SOCP of `netmpc-core` (paper (25)-(27)) against Clarabel's conic solve of the
//! same problem (`to_core::socp_reference`), on random states drawn from designs: states
//! in `T_i \ T_{i-1}` of random sets of both families, 10 % of them within 1e-9 of the
//! boundary of `T_i`, targets `T_{i-1}`, and all three tightening variants.
//!
//! Checks: the objective `J = s^2` agrees within [`REL_GAP_MAX`] relative (objectives, not
//! `u`: the optimum is flat, DEPENDENCY-NOTES); the core's `u` satisfies (27) and `u in U`
//! within 1e-9 (f64), evaluated independently with nalgebra; every returned `u` is in U;
//! the fallback is used only where the core says so, and at most [`FALLBACK_PER_MILLE`]
//! per thousand instances. f32 is checked on the same instances with looser bounds
//! (objective within [`F32_REL_GAP_MAX`], constraints within 1e-5). Instances that Clarabel
//! ends as `AlmostSolved` at these tight tolerances are counted, bounded
//! ([`ALMOST_SOLVED_PERCENT`]) and still compared, with [`ALMOST_REL_GAP_MAX`]; any other
//! Clarabel status fails. Every drawn instance is accounted for (compared, `AlmostSolved`,
//! core fallback, or in `T_0`). On real designs the lookup by bisection must agree with the
//! linear scan unless the design violates nesting (counted). A missing fixture fails.
//!
//! The bounds are about 10x the figures measured with
//! `cargo test --release -p netmpc-design --test online_socp_vs_clarabel -- --nocapture`
//! (2026-12-15; the instances are seeded, so the run is deterministic): 15,459 compared
//! (robot 6,998 of 7,000, textbook 3,979 of 4,000, synthetic box 2,992 of 3,000, ball
//! 1,490 of 1,500); max relative gap of J 2.6e-9 (textbook; robot 1.6e-9, box 2.1e-9,
//! ball 2.4e-9); `AlmostSolved` 40 (robot 1, textbook 21 = 0.53 %, box 8, ball 10 =
//! 0.67 %), their gap at most 3.6e-9; core fallbacks 1 (robot, `MaxIter`); max violation of
//! (27) 0; f32 max relative gap 1.0e-4, f32 fallbacks 10 (at most 0.2 % per design).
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

/// A checked-in design fixture. A missing or unreadable fixture fails the test: the
/// comparison on real designs is the point of this file, so it must not pass by skipping.
/// Largest relative gap of `J` against Clarabel (`Solved`): measured 2.6e-9.
const REL_GAP_MAX: f64 = 3e-8;
/// Largest relative gap of `J` against Clarabel's `AlmostSolved` result: measured 3.6e-9.
const ALMOST_REL_GAP_MAX: f64 = 4e-8;
/// Largest relative gap of the f32 `J`: measured 1.0e-4.
const F32_REL_GAP_MAX: f64 = 1e-3;
/// Clarabel `AlmostSolved`, in percent of the drawn instances: measured at most 0.67 %.
const ALMOST_SOLVED_PERCENT: usize = 1;
/// Core fallbacks (f64), per thousand drawn instances: measured 1 in 7,000 (0.14 per mille).
const FALLBACK_PER_MILLE: usize = 1;
/// f32 fallbacks, per thousand drawn instances: measured at most 2 per mille.
const F32_FALLBACK_PER_MILLE: usize = 5;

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
    core_fallback: usize,
    /// Clarabel ended `AlmostSolved` (tight tolerances): not compared, counted and bounded.
    ref_almost_solved: usize,
    /// Clarabel ended in any other non-`Solved` status: not compared, counted and bounded.
    ref_failed: usize,
    /// Of the `AlmostSolved` instances, the largest relative gap of J (informative only).
    almost_max_rel_gap: f64,
    max_rel_gap: f64,
    max_violation: f64,
    f32_max_rel_gap: f64,
    f32_fallback: usize,
    nesting_mismatch: usize,
    skipped_in_t0: usize,
}

/// Run `count` instances of design `a` with seed `seed`; asserts per instance.
fn run_design(a: &DesignArtifact, count: usize, seed: u64, expect_nested: bool) -> Tally {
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
        if sol.status != SocpStatus::Solved {
            if t.core_fallback < 4 {
                eprintln!(
                    "f64 {:?} after {} its, {tight:?}, k {k}",
                    sol.status, sol.iterations
                );
            }
            t.core_fallback += 1;
            continue;
        }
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
                    rel <= REL_GAP_MAX,
                    "instance {q} (family {:?}, k {k}, {tight:?}): J core {j_core:e} vs Clarabel {j_ref:e} (rel {rel:e})",
                    it.family
                );
                t.max_rel_gap = t.max_rel_gap.max(rel);
                t.compared += 1;
            }
            clarabel::solver::SolverStatus::AlmostSolved => {
                // Clarabel's reduced-accuracy stop: still compared, with its own bound.
                assert!(
                    rel <= ALMOST_REL_GAP_MAX,
                    "instance {q} (Clarabel AlmostSolved, family {:?}, k {k}, {tight:?}): J core {j_core:e} vs Clarabel {j_ref:e} (rel {rel:e})",
                    it.family
                );
                t.almost_max_rel_gap = t.almost_max_rel_gap.max(rel);
                t.ref_almost_solved += 1;
                continue;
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
        if s32sol.status == SocpStatus::Solved {
            assert!(
                viol32 <= 1e-5,
                "f32 instance {q}: (27) violated by {viol32}"
            );
            let rel32 = (s32_ind * s32_ind - j_ref).abs() / j_ref.max(1e-6);
            t.f32_max_rel_gap = t.f32_max_rel_gap.max(rel32);
            assert!(
                rel32 <= F32_REL_GAP_MAX,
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
    check_tally(&t);
    t
}

/// The bounds that hold for every design (see the module documentation for the measured
/// figures they are derived from).
fn check_tally(t: &Tally) {
    assert_eq!(
        t.compared + t.ref_almost_solved + t.ref_failed + t.core_fallback + t.skipped_in_t0,
        t.drawn,
        "every instance is accounted for: {t:?}"
    );
    assert_eq!(t.ref_failed, 0, "Clarabel failed outright: {t:?}");
    assert!(
        t.ref_almost_solved * 100 <= t.drawn * ALMOST_SOLVED_PERCENT,
        "too many Clarabel AlmostSolved: {t:?}"
    );
    assert!(
        t.core_fallback * 1000 <= t.drawn * FALLBACK_PER_MILLE,
        "too many core fallbacks: {t:?}"
    );
    assert!(
        t.f32_fallback * 1000 <= t.drawn * F32_FALLBACK_PER_MILLE,
        "too many f32 fallbacks: {t:?}"
    );
    assert!(t.compared > 0 && t.max_violation <= 1e-9, "{t:?}");
}

#[test]
fn synthetic_box_design_matches_clarabel() {
    let a = synthetic_design::synthetic_artifact(7, false);
    let t = run_design(&a, 3000, 1, true);
    eprintln!("synthetic box: {t:?}");
    assert!(t.compared >= 2950, "{t:?}");
}

#[test]
fn synthetic_ball_design_matches_clarabel() {
    let a = synthetic_design::synthetic_artifact(11, true);
    assert!(matches!(a.model.input, InputSet::Ball { .. }));
    let t = run_design(&a, 1500, 2, true);
    eprintln!("synthetic ball: {t:?}");
    assert!(t.compared >= 1470, "{t:?}");
}

#[test]
fn robot_fixture_matches_clarabel() {
    let a = fixture("robot.json");
    let t = run_design(&a, 7000, 3, false);
    eprintln!("robot fixture: {t:?}");
    assert!(t.compared >= 6900, "{t:?}");
}

#[test]
fn textbook_fixture_matches_clarabel() {
    let a = fixture("textbook.json");
    let t = run_design(&a, 4000, 4, false);
    eprintln!("textbook fixture: {t:?}");
    assert!(t.compared >= 3940, "{t:?}");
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
