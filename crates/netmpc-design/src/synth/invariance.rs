//! Is the target of the first sequence step controlled-invariant? (docs/theory.md §13,
//! "Growth and saturated directions", "Why step 1 can fail".)
//!
//! Step 1 asks for `W_1 >= W_0` and a gain `K` with `(A_j + B_j K) E(W_1) ⊆ c_j E(W_0)`
//! and `K E(W_1) ⊆ U`. Since `E(W_0) ⊆ E(W_1)`, the same `K` then maps `E(W_0)` into
//! `c_j E(W_0)` inside U: `T_0` must be one-step robustly controlled-invariant (contracted
//! to the radii `c_j`). A terminal set certified through a delay-dependent functional
//! (the descriptor LK synthesis) need not be. [`contraction`] computes the best factor
//! `rho` with `(A_j + B_j K) W_0 (.)' <= rho c_j^2 W_0` for every `j` and `K E(W_0)` in U;
//! `rho > 1` means step 1 has no solution at all, whatever the solver.
use super::linalg::inv_spd;
use super::lmi::input_rows;
use super::scaling::Scaled;
use super::sdp::{Affine, MatExpr, Problem};
use super::sequence::vertex_ratio;
use crate::matrix::Mat;
use crate::model::{InputSet, SolverTolerances};

/// The best one-step contraction of `E(w0)`: `(rho, K)` where `rho` is re-evaluated
/// without the solver from the gain it returns (so `rho` is an upper bound on the best
/// factor, exact up to the solver's accuracy). `None` when the SDP gives no finite gain.
pub fn contraction(
    sc: &Scaled,
    input: &InputSet,
    w0: &Mat,
    r: &[f64],
    tol: &SolverTolerances,
) -> Option<(f64, Mat)> {
    let (n, m) = (sc.n(), sc.m());
    let mut p = Problem::new();
    let rho = p.var();
    let y = p.full_var(m, n);
    let w = MatExpr::constant(w0);
    for (j, rj) in r.iter().enumerate().take(sc.l()) {
        let c2 = (1.0 - rj) * (1.0 - rj);
        let top = MatExpr::from_fn(n, n, |a, b| rho.scaled(c2 * w0[(a, b)]));
        let off = MatExpr::constant(&(&sc.a[j] * w0)).add(&y.lmul(&sc.b[j]));
        let offt = off.transpose();
        p.psd(
            &MatExpr::blocks(&[vec![Some(&top), Some(&off)], vec![Some(&offt), Some(&w)]]),
            format!("contraction.vertex{j}"),
        );
    }
    input_rows(&mut p, input, &y, &w, "contraction", 1.0);
    // rho <= 1e6 keeps the SDP bounded when no gain contracts at all.
    p.le(&rho, &Affine::constant(1e6), "contraction.cap");
    p.minimize(&rho);
    let s = p.solve(tol);
    let k = s.mat(&y) * inv_spd(w0)?;
    if k.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some((factor(sc, w0, &k, r), k))
}

/// `max_j lambda_max(L^-1 (A_j + B_j K) W_0 (.)' L^-T) / c_j^2`, `W_0 = L L'` (solver-free):
/// [`vertex_ratio`] with `W = W_k = W_0`; `+inf` when `W_0` has no Cholesky factor.
pub fn factor(sc: &Scaled, w0: &Mat, k: &Mat, r: &[f64]) -> f64 {
    vertex_ratio(sc, w0, w0, k, r).map_or(f64::INFINITY, |v| v.max(0.0))
}
