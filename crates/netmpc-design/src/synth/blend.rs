//! Blending a failed step toward the previous set (docs/theory.md §13, "Growth and
//! saturated directions", "Blend").
//!
//! When every step SDP of [`super::sequence::run_sequence`] ends at an iterate `(W*, Y*)`
//! that narrowly fails the solver-free re-check [`check_step`], the previous set and gain
//! `(W_k, Y_k = K_k W_k)` may still be strictly feasible for the same step (that is why a
//! stalled sequence may repeat it). Every constraint of the step is convex in `(W, Y)`:
//! the vertex conditions `(A_j + B_j Y W^-1) W (.)' <= c_j^2 W_k` and the input rows are
//! Schur complements of LMIs affine in `(W, Y)`, the X_op rows and the nesting are affine.
//! So the blends `W(theta) = W_k + theta (W* - W_k)`, `Y(theta) = Y_k + theta (Y* - Y_k)`
//! that pass the re-check with margin `>= target` form an interval `[0, theta_max]`, which
//! bisection finds. With `W* >= W_k` (the lift) every blend is nested, and it grows the set
//! in every direction `W*` grew, by the fraction `theta`.
//!
//! The result passes the same re-check as a solved step (it is what the verifier re-proves);
//! it is recorded as a blended step, never as a solved one.
use super::linalg::{inv_spd, logdet_spd};
use super::sequence::{check_step, step_margins, SequenceSpec, ACCEPT_MARGIN, GROWTH_TOL};
use crate::matrix::Mat;

/// Bisection steps on `theta` (the interval is known to `2^-BISECTIONS`).
pub const BISECTIONS: usize = 30;

/// Margin each kind of row of a blend must keep ([`super::sequence::StepMargins`]), as a
/// multiple of the step SDP's tightening `tighten`: a solved step binds its vertex rows at
/// `(1 - tighten)^2 ~ 1 - 2 tighten`, so a blend with this margin leaves the next step SDP
/// as strictly feasible at `(W_k, Y_k)` as a solved step does (with less, the next SDP has
/// almost no interior and fails too). Where `(W_k, K_k)` itself has less (the X_op rows of
/// frozen coordinates), half its margin.
pub const BLEND_MARGIN: f64 = 2.0;

/// A blended step.
#[derive(Clone, Debug)]
pub struct Blend {
    pub w: Mat,
    pub k: Mat,
    /// The re-check margin of `(W(theta), K(theta))`.
    pub margin: f64,
    pub theta: f64,
    /// `log vol T_{k+1} - log vol T_k`.
    pub log_volume_gain: f64,
}

/// The largest `theta` in `[0, 1]` with `ok(theta)`, for a set `{theta : ok(theta)}` that is
/// an interval containing 0 (a convex feasible set cut by a segment from a feasible point):
/// `1` when `ok(1)`, else bisection to `2^-BISECTIONS`; `0` when no `theta > 0` was found.
pub fn largest_theta(ok: impl Fn(f64) -> bool) -> f64 {
    if ok(1.0) {
        return 1.0;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if ok(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// `(W(theta), K(theta))` of the module doc, `None` when `W(theta)` is not positive definite.
fn at(wk: &Mat, yk: &Mat, ws: &Mat, ys: &Mat, theta: f64) -> Option<(Mat, Mat)> {
    let w = wk + (ws - wk) * theta;
    let w = (&w + w.transpose()) * 0.5;
    let y = yk + (ys - yk) * theta;
    let k = y * inv_spd(&w)?;
    Some((w, k))
}

/// The largest blend of the previous step `(wk, kk)` toward the candidate `(ws, ks)` that
/// passes the re-check with the radii `r` (module doc); `None` when `(wk, kk)` itself does
/// not pass with a positive margin or no blend grows the set by [`GROWTH_TOL`].
pub fn blend_step(
    spec: &SequenceSpec,
    wk: &Mat,
    kk: &Mat,
    (ws, ks): (&Mat, &Mat),
    r: &[f64],
) -> Option<Blend> {
    let yk = kk * wk;
    let ys = ks * ws;
    let margins =
        |theta: f64| at(wk, &yk, ws, &ys, theta).map(|(w, k)| step_margins(spec, wk, &w, &k, r));
    let m0 = margins(0.0)?;
    if m0.min().is_nan() || m0.min() <= 0.0 {
        return None;
    }
    // Each kind of row keeps `BLEND_MARGIN * tighten`, or half of what `(W_k, K_k)` has.
    let goal = |m0: f64| (BLEND_MARGIN * spec.tighten).min(0.5 * m0);
    let (gv, gi, gx) = (goal(m0.vertex), goal(m0.input), goal(m0.xop));
    let ok = |theta: f64| {
        margins(theta).is_some_and(|m| {
            m.vertex >= gv && m.input >= gi && m.xop >= gx && m.nest >= ACCEPT_MARGIN
        })
    };
    let lo = largest_theta(ok);
    if lo == 0.0 {
        return None;
    }
    let (w, k) = at(wk, &yk, ws, &ys, lo)?;
    let gain = 0.5 * (logdet_spd(&w) - logdet_spd(wk));
    let margin = check_step(spec, wk, &w, &k, r);
    (gain >= GROWTH_TOL && margin >= ACCEPT_MARGIN).then_some(Blend {
        margin,
        w,
        k,
        theta: lo,
        log_volume_gain: gain,
    })
}

/// The blend with the largest growth over several candidates (one per failed attempt).
pub fn best_blend(
    spec: &SequenceSpec,
    wk: &Mat,
    kk: &Mat,
    candidates: &[(Mat, Mat)],
    r: &[f64],
) -> Option<Blend> {
    candidates
        .iter()
        .filter_map(|(w, k)| blend_step(spec, wk, kk, (w, k), r))
        .max_by(|a, b| a.log_volume_gain.total_cmp(&b.log_volume_gain))
}
