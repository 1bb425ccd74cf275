//! Shared LMI rows used by several syntheses (scaled coordinates).
use super::sdp::{Affine, MatExpr, Problem};
use crate::model::InputSet;

/// Input rows that put `K E(W)` inside U, with `Y = K W` and the matrix `W_expr` standing
/// for `W` (docs/theory.md §2, "Terminal laws" and "One-step controllable sequences"): box `[ubar_k^2, y_k; y_k', W] >= 0` per input, ball
/// `[r^2 I, Y; Y', W] >= 0`.
///
/// `shrink < 1` tightens the bound (`ubar^2 shrink`) so that the re-checked certificate
/// holds with a positive margin despite the solver's tolerance.
pub fn input_rows(
    p: &mut Problem,
    input: &InputSet,
    y: &MatExpr,
    w: &MatExpr,
    label: &str,
    shrink: f64,
) {
    match input {
        InputSet::Box { u_max } => {
            for (k, ub) in u_max.iter().enumerate() {
                let yk = MatExpr::from_fn(1, y.cols, |_, c| y.get(k, c).clone());
                let ykt = yk.transpose();
                let c = MatExpr::identity(1, ub * ub * shrink);
                p.psd(
                    &MatExpr::blocks(&[vec![Some(&c), Some(&yk)], vec![Some(&ykt), Some(w)]]),
                    format!("{label}.input{k}"),
                );
            }
        }
        InputSet::Ball { u_radius } => {
            let c = MatExpr::identity(y.rows, u_radius * u_radius * shrink);
            let yt = y.transpose();
            p.psd(
                &MatExpr::blocks(&[vec![Some(&c), Some(y)], vec![Some(&yt), Some(w)]]),
                format!("{label}.input"),
            );
        }
    }
}

/// X_op containment of `E(W)`: `e_k' W e_k <= xbar_k^2` (docs/theory.md §1, "Conventions").
pub fn xop_rows(p: &mut Problem, w: &MatExpr, xbar: &[f64], label: &str) {
    let sq: Vec<f64> = xbar.iter().map(|x| x * x).collect();
    xop_rows_sq(p, w, &sq, label);
}

/// `e_k' W e_k <= bound_sq[k]`.
pub fn xop_rows_sq(p: &mut Problem, w: &MatExpr, bound_sq: &[f64], label: &str) {
    for (k, b) in bound_sq.iter().enumerate() {
        p.le(
            w.get(k, k),
            &Affine::constant(*b),
            format!("{label}.xop{k}"),
        );
    }
}
