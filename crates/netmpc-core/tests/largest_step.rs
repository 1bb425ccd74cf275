//! `socp::largest_step`, the closed-form share of the performance gain (docs/theory.md §8,
//! paragraph "The performance gain in T_0"), against a 60-halving bisection on the same
//! conditions evaluated directly (`socp::evaluate` and the input set): on random designs
//! with box and ball inputs, the two agree to 1e-9, the closed-form command passes when
//! shrunk by 1e-9, and a step 1e-6 further fails unless the share is 1.
use netmpc_core::design::{Family, InputBound};
use netmpc_core::socp::{evaluate, largest_step, Tightening};
use proptest::prelude::*;

#[path = "support/random_design.rs"]
mod random_design;
use random_design::{vertices_and_p, D};

/// `n = 3`, `m = 2`, `l` vertices, one set `P = B'B + 0.5 I` with radii `r`.
fn design(l: usize, vals: &[f64], ball: bool, r: f64) -> D {
    let (n, m) = (3, 2);
    let input = if ball {
        InputBound::Ball { radius: 0.8 }
    } else {
        InputBound::Box { u_max: [0.5, 1.5] }
    };
    let (mut d, p) = vertices_and_p(m, l, vals, input);
    d.push_set(Family::Iod, &p, &vec![0.0; m * n], &vec![r; l])
        .unwrap();
    d
}

fn passes(d: &D, x: &[f64], u: &[f64; 2]) -> bool {
    d.input_ratio(u) <= 1.0
        && evaluate(d, Family::Iod, 0, Tightening::Design, x, u)
            .is_some_and(|(_, slack)| slack >= 0.0)
}

fn at(u0: &[f64; 2], du: &[f64; 2], t: f64) -> [f64; 2] {
    [u0[0] + t * du[0], u0[1] + t * du[1]]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, rng_seed: proptest::test_runner::RngSeed::Fixed(20261222), ..ProptestConfig::default() })]
    #[test]
    fn closed_form_share_matches_bisection(
        vals in prop::collection::vec(-1.0f64..1.0, 40),
        l in 1usize..=4,
        ball in any::<bool>(),
        r in 0.0f64..0.3,
        dir in prop::collection::vec(-1.0f64..1.0, 3),
        scale in 0.05f64..0.95,
        du in prop::collection::vec(-3.0f64..3.0, 2),
    ) {
        let d = design(l, &vals, ball, r);
        // x with max_j ||L'(Phi_j x)|| = scale (1 - r): u0 = 0 passes.
        let (s, _) = evaluate(&d, Family::Iod, 0, Tightening::Design, &dir, &[0.0, 0.0]).unwrap();
        prop_assume!(s > 1e-6);
        let x: Vec<f64> = dir.iter().map(|v| v * scale * (1.0 - r) / s).collect();
        let u0 = [0.0, 0.0];
        let du = [du[0], du[1]];
        prop_assert!(passes(&d, &x, &u0));
        let t = largest_step(&d, Family::Iod, 0, Tightening::Design, &x, &u0, &du).unwrap();
        prop_assert!((0.0..=1.0).contains(&t), "{t}");
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        if passes(&d, &x, &at(&u0, &du, 1.0)) {
            lo = 1.0;
        } else {
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if passes(&d, &x, &at(&u0, &du, mid)) { lo = mid } else { hi = mid }
            }
        }
        prop_assert!((t - lo).abs() <= 1e-9, "closed form {t} vs bisection {lo}");
        prop_assert!(passes(&d, &x, &at(&u0, &du, t * (1.0 - 1e-9))));
        if t < 1.0 {
            prop_assert!(!passes(&d, &x, &at(&u0, &du, t + 1e-6)));
        }
    }
}

/// A start that fails (27) gives the share 0; the input bound alone binds when the target
/// set is large; a zero direction gives 1; an out-of-range target is `None`.
#[test]
fn edge_cases() {
    let vals: Vec<f64> = (0..40)
        .map(|i| ((i * 7919) % 13) as f64 / 13.0 - 0.5)
        .collect();
    let d = design(2, &vals, false, 0.0);
    let far = [100.0, -50.0, 20.0];
    let t = largest_step(
        &d,
        Family::Iod,
        0,
        Tightening::Design,
        &far,
        &[0.0; 2],
        &[1.0, 0.0],
    );
    assert_eq!(t, Some(0.0));
    let x = [0.0; 3];
    let t = largest_step(
        &d,
        Family::Iod,
        0,
        Tightening::Unconstrained,
        &x,
        &[0.25, 0.0],
        &[1.0, 0.0],
    )
    .unwrap();
    assert!((t - 0.25).abs() < 1e-15, "{t}");
    let t = largest_step(
        &d,
        Family::Iod,
        0,
        Tightening::Design,
        &x,
        &[0.0; 2],
        &[0.0; 2],
    );
    assert_eq!(t, Some(1.0));
    assert_eq!(
        largest_step(
            &d,
            Family::Iod,
            1,
            Tightening::Design,
            &x,
            &[0.0; 2],
            &[1.0; 2]
        ),
        None
    );
}
