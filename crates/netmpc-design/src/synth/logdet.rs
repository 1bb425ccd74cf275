//! `log det` through exponential cones (the standard lower-triangular construction):
//! `[W, Z; Z', diag(Z)] >= 0` with `Z` lower-triangular implies
//! `log det W >= sum_i log Z_ii`, and `t_i <= log Z_ii` is `(t_i, 1, Z_ii)` in `K_exp`.
//! Maximising `sum t_i` therefore maximises `log det W` (docs/theory.md §3, "One-step controllable sequences"; the objective
//! needs `W` bounded, e.g. by the X_op containment `e_k' W e_k <= xbar_k^2`).
use super::sdp::{Affine, MatExpr, Problem};

/// Add the variables and cones of the hypograph of `log det W`; returns the affine
/// expression `sum t_i <= log det W` to maximise.
pub fn add_logdet(p: &mut Problem, w: &MatExpr, label: &str) -> Affine {
    let n = w.rows;
    let z = p.lower_var(n);
    let mut dz = MatExpr::zeros(n, n);
    for i in 0..n {
        dz.set(i, i, z.get(i, i).clone());
    }
    let zt = z.transpose();
    p.psd(
        &MatExpr::blocks(&[vec![Some(w), Some(&z)], vec![Some(&zt), Some(&dz)]]),
        format!("{label}.logdet"),
    );
    let mut sum = Affine::default();
    for i in 0..n {
        let t = p.var();
        p.log_ge(&t, z.get(i, i), format!("{label}.log{i}"));
        sum = sum.add(&t);
    }
    sum
}
