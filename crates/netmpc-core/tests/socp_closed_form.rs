//! The closed form of the online solver's one-vertex round (`SocpSettings::closed_form`,
//! module docs of `netmpc_core::socp`, "Working set") against the interior-point iteration
//! it replaces, on random box-input problems: both must return the same optimum `J = s^2`
//! (where the closed form ends the solve it is exact, so it may only be lower, by the
//! iteration's gap; where it hands over to the iteration, both agree within their gaps), both
//! commands lie in U and meet the caps of (27), and the closed form must end a share of
//! the instances without any iteration (else this file would compare the iteration with
//! itself).
use netmpc_core::design::{Family, InputBound};
use netmpc_core::socp::{OnlineProblem, OnlineSolver, SocpSettings, SocpStatus, Tightening};
use proptest::prelude::*;

#[path = "support/random_design.rs"]
mod random_design;
use random_design::{vertices_and_p, D};

/// A design with `n = 3`, `m` inputs, `l` vertices, box `u_max`, and two nested sets.
fn design(m: usize, l: usize, vals: &[f64], u_max: [f64; 2], radius: f64) -> D {
    let n = 3;
    let (mut d, p) = vertices_and_p(m, l, vals, InputBound::Box { u_max });
    let k = vec![0.0; m * n];
    let radii = vec![radius; l];
    d.push_set(Family::Dd, &p, &k, &radii).unwrap();
    let p1: Vec<f64> = p.iter().map(|v| 0.5 * v).collect();
    d.push_set(Family::Dd, &p1, &k, &radii).unwrap();
    d
}

fn in_box(u: &[f64], u_max: &[f64; 2]) -> bool {
    u.iter().zip(u_max).all(|(v, b)| v.abs() <= *b)
}

proptest! {
    // a fixed seed: the same 2,000 problems on every run (a failure is reproducible and
    // CI cannot fail by chance); PROPTEST_RNG_SEED does not override it
    #![proptest_config(ProptestConfig {
        cases: 2000,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261222),
        ..ProptestConfig::default()
    })]

    #[test]
    fn closed_form_matches_the_iteration(
        m in 1usize..=2,
        l in 1usize..=4,
        vals in prop::collection::vec(-1.0f64..1.0, 40),
        ub in (0.05f64..2.0, 0.05f64..2.0),
        x in prop::collection::vec(-1.5f64..1.5, 3),
        capped in any::<bool>(),
    ) {
        let u_max = [ub.0, ub.1];
        let d = design(m, l, &vals, u_max, 0.0);
        let tight = if capped { Tightening::Design } else { Tightening::Unconstrained };
        let p = OnlineProblem::new(Family::Dd, 0, &x).with_tightening(tight);
        let mut closed = OnlineSolver::<f64, 3, 2, 4>::new(SocpSettings::new());
        let mut iterated = OnlineSolver::<f64, 3, 2, 4>::new(SocpSettings::new().closed_form(false));
        let a = closed.solve(&d, &p);
        let b = iterated.solve(&d, &p);
        prop_assert!(in_box(&a.u[..m], &u_max), "closed form outside U: {a:?}");
        prop_assert!(in_box(&b.u[..m], &u_max), "iteration outside U: {b:?}");
        if capped {
            // (27) at the returned command: the caps hold wherever the solve was accepted
            if a.status.is_accepted() {
                prop_assert!(a.min_slack >= 0.0, "{a:?}");
            }
        }
        // optimal results only (`AlmostSolved` meets a relaxed tolerance, and its dual
        // residual can leave it further from the optimum than its gap says)
        if a.status == SocpStatus::Solved && b.status == SocpStatus::Solved {
            let (ja, jb) = (a.s * a.s, b.s * b.s);
            if a.iterations == 0 {
                // the closed form is exact: never above the iteration beyond round-off,
                // and below it by no more than the iteration's own gap
                prop_assert!(ja <= jb + 1e-12 * (1.0 + jb), "closed {ja:e} above iterated {jb:e}: {a:?} {b:?}");
                prop_assert!(jb - ja <= b.gap.max(0.0) + 1e-9 * (1.0 + jb), "closed {ja:e}, iterated {jb:e} (gap {:e})", b.gap);
            } else {
                // both iterated (the closed form found violators): within their gaps
                prop_assert!((ja - jb).abs() <= a.gap.max(0.0) + b.gap.max(0.0) + 1e-9 * (1.0 + jb), "{a:?} {b:?}");
            }
        }
        if a.iterations == 0 && a.status == SocpStatus::Solved {
            // a closed-form optimum reports its KKT residual and the round-off excess of
            // the other vertices as its gap
            prop_assert!(a.dual_residual >= 0.0 && a.dual_residual <= 1e-9, "{a:?}");
            prop_assert!(a.gap >= 0.0 && a.gap <= 1e-12 * (1.0 + a.s * a.s), "{a:?}");
        }
    }
}

/// The closed form is exercised: on one fixed random family of problems, a share of the
/// instances ends without iterations, and the rest iterate (more than one vertex active).
#[test]
fn closed_form_ends_some_solves_and_not_others() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strat = (
        prop::collection::vec(-1.0f64..1.0, 40),
        prop::collection::vec(-1.5f64..1.5, 3),
    );
    let (mut closed_n, mut iter_n) = (0, 0);
    let mut solver = OnlineSolver::<f64, 3, 2, 4>::new(SocpSettings::new());
    for _ in 0..300 {
        let (vals, x) = strat.new_tree(&mut runner).unwrap().current();
        let d = design(2, 4, &vals, [0.5, 0.5], 0.0);
        let p = OnlineProblem::new(Family::Dd, 0, &x).with_tightening(Tightening::Unconstrained);
        let s = solver.solve(&d, &p);
        assert!(s.status.is_accepted(), "{s:?}");
        if s.iterations == 0 {
            closed_n += 1;
        } else {
            iter_n += 1;
        }
    }
    eprintln!("closed {closed_n}, iterated {iter_n}");
    assert!(
        closed_n >= 30 && iter_n >= 30,
        "closed {closed_n}, iterated {iter_n}"
    );
}
