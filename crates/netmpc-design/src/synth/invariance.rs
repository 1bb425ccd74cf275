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
//!
//! [`core`] is the way forward in that case (docs/theory.md §13, "Growth and saturated
//! directions", paragraph "The invariant core"): the largest ellipsoid inside `T_0` that
//! a linear gain contracts robustly, inside U. A subset of `T_0` keeps every terminal
//! claim (they hold on `{V <= 1}`, which contains `T_0`), and it gives step 1 an interior.
use super::linalg::{inv_spd, logdet_spd, max_eig};
use super::lmi::input_rows;
use super::logdet::add_logdet;
use super::scaling::Scaled;
use super::sdp::{Affine, MatExpr, Problem};
use super::sequence::{input_margin, vertex_ratio};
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

/// The squared contraction factor [`core`] asks for: `(A_j + B_j K) E(W) ⊆ sqrt(CORE_RHO)
/// c_j E(W)`. Below 1, so that step 1 has room to grow (`T_1 = E(W) / sqrt(CORE_RHO)`
/// meets the vertex conditions); close to 1, so that the core is not much smaller than
/// what invariance alone allows. The re-check accepts any factor below 1 (the solver's
/// point may miss `CORE_RHO` by its accuracy; step 1 then has less room).
pub const CORE_RHO: f64 = 0.98;

/// Relative room of the core inside `E(w0)`: `W <= (1 - CORE_ROOM) w0`, so the rigorous
/// containment claim (`F.terminal.t0`) has a margin the rounding-error bound can prove.
pub const CORE_ROOM: f64 = 1e-7;

/// The invariant core of `E(w0)` (module doc): maximise `log det W` subject to
/// `W <= (1 - CORE_ROOM) w0`, `[CORE_RHO c_j^2 W, A_j W + B_j Y; *, W] >= 0` for every
/// vertex (`c_j = 1 - r_j`), and the input rows of `K = Y W^-1`. The SDP is posed in the
/// coordinates of `w0 = L L'` (`W = L What L'`, `Y = Yhat L'`, vertices `L^-1 A_j L`,
/// `L^-1 B_j`): terminal sets are often thin (condition numbers of 1e4), and in the
/// original coordinates the solver's absolute tolerances are as large as the thin axes.
/// Returns the core with its gain and the factor re-evaluated without the solver
/// ([`vertex_ratio`]); the core is scaled down, if needed, until `W <= (1 - CORE_ROOM)
/// w0` holds for the computed eigenvalue. `None` when the SDP gives no positive definite
/// `W`, or when the gain does not contract (`rho >= 1`): then no ellipsoid inside
/// `E(w0)` is robustly controlled-invariant under a linear gain within U, up to the
/// solver's accuracy.
pub fn core(
    sc: &Scaled,
    input: &InputSet,
    w0: &Mat,
    r: &[f64],
    tol: &SolverTolerances,
) -> Option<Core> {
    let (n, m) = (sc.n(), sc.m());
    let l0 = ((w0 + w0.transpose()) * 0.5).cholesky()?.l();
    let li = l0.clone().try_inverse()?;
    let mut p = Problem::new();
    let w = p.sym_var(n);
    let y = p.full_var(m, n);
    for (j, rj) in r.iter().enumerate().take(sc.l()) {
        let c2 = CORE_RHO * (1.0 - rj) * (1.0 - rj);
        let top = w.scale(c2);
        let aj = &li * &sc.a[j] * &l0;
        let bj = &li * &sc.b[j];
        let off = w.lmul(&aj).add(&y.lmul(&bj));
        let offt = off.transpose();
        p.psd(
            &MatExpr::blocks(&[vec![Some(&top), Some(&off)], vec![Some(&offt), Some(&w)]]),
            format!("core.vertex{j}"),
        );
    }
    input_rows(&mut p, input, &y, &w, "core", 1.0 - CORE_ROOM);
    p.psd(
        &MatExpr::identity(n, 1.0 - CORE_ROOM).sub(&w),
        "core.inside",
    );
    let obj = add_logdet(&mut p, &w, "core");
    p.maximize(&obj);
    let s = p.solve(tol);
    let what = s.mat(&w);
    let what = (&what + what.transpose()) * 0.5;
    let khat = s.mat(&y) * inv_spd(&what)?;
    let k = khat * &li;
    core_of(sc, input, w0, &li, r, &(&l0 * &what * l0.transpose()), &k)
}

/// The core found by [`core`]: `W` (scaled), its gain, and the re-evaluated factor.
#[derive(Clone, Debug)]
pub struct Core {
    pub w: Mat,
    pub k: Mat,
    /// `max_j lambda_max(...) / c_j^2` of `K` on `E(W)` ([`vertex_ratio`], solver-free,
    /// `< 1`).
    pub rho: f64,
    /// `log vol E(W) - log vol E(w0)` (`<= 0`).
    pub log_volume_change: f64,
}

/// Re-checks the solver's core without it: inside `E(w0)` with [`CORE_ROOM`] (scaling
/// `W` down when the computed eigenvalue misses it), contracted (`rho < 1`) and `K E(W)`
/// inside U. `li` is `L^-1` of `w0 = L L'`.
fn core_of(
    sc: &Scaled,
    input: &InputSet,
    w0: &Mat,
    li: &Mat,
    r: &[f64],
    w: &Mat,
    k: &Mat,
) -> Option<Core> {
    let mut wv = (w + w.transpose()) * 0.5;
    if k.iter().chain(wv.iter()).any(|v| !v.is_finite()) {
        return None;
    }
    // Inside E(w0) with room: the largest eigenvalue of L0^-1 W L0^-T at most 1 - room.
    let g = max_eig(&(li * &wv * li.transpose()));
    let target = 1.0 - CORE_ROOM;
    if g.is_nan() || g <= 0.0 {
        return None;
    }
    if g > target {
        wv *= target / g;
    }
    let rho = vertex_ratio(sc, &wv, &wv, k, r)?;
    (rho < 1.0 && input_margin(input, &wv, k) >= 0.0).then(|| Core {
        log_volume_change: 0.5 * (logdet_spd(&wv) - logdet_spd(w0)),
        w: wv,
        k: k.clone(),
        rho,
    })
}
