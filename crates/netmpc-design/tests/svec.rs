//! The PSD-cone packing convention (`synth::svec`), pinned by properties and by a
//! Clarabel solve with a known answer.
use nalgebra::DMatrix;
use netmpc_design::model::SolverTolerances;
use netmpc_design::synth::sdp::{Affine, MatExpr, Problem, SolveStatus};
use netmpc_design::synth::svec::{smat, svec};
use proptest::prelude::*;

fn sym(n: usize, v: &[f64]) -> DMatrix<f64> {
    let m = DMatrix::from_fn(n, n, |i, j| v[i * n + j]);
    (&m + m.transpose()) * 0.5
}

proptest! {
    #[test]
    fn round_trip(n in 1usize..7, v in prop::collection::vec(-10.0f64..10.0, 49)) {
        let x = sym(n, &v);
        let back = smat(&svec(&x)).unwrap();
        prop_assert!((back - &x).abs().max() < 1e-12);
    }

    #[test]
    fn inner_product_is_trace(n in 1usize..7, a in prop::collection::vec(-5.0f64..5.0, 49), b in prop::collection::vec(-5.0f64..5.0, 49)) {
        let (x, y) = (sym(n, &a), sym(n, &b));
        let dot: f64 = svec(&x).iter().zip(svec(&y)).map(|(p, q)| p * q).sum();
        let tr = (&x * &y).trace();
        prop_assert!((dot - tr).abs() < 1e-9 * (1.0 + tr.abs()));
    }

    /// min lambda s.t. lambda I - M >= 0 is lambda_max(M).
    #[test]
    fn clarabel_lambda_max(n in 1usize..6, v in prop::collection::vec(-3.0f64..3.0, 36)) {
        let m = sym(n, &v);
        let mut p = Problem::new();
        let lam = p.var();
        let e = MatExpr::from_fn(n, n, |i, j| {
            let c = Affine::constant(-m[(i, j)]);
            if i == j { c.add(&lam) } else { c }
        });
        p.psd(&e, "lam");
        p.minimize(&lam);
        let s = p.solve(&SolverTolerances::default());
        prop_assert_eq!(s.status, SolveStatus::Solved);
        let want = m.symmetric_eigenvalues().max();
        prop_assert!((s.value(&lam) - want).abs() < 1e-6, "{} vs {}", s.value(&lam), want);
    }
}
