//! The online problem, paper (25)-(27) in the well-posed form of docs/theory.md §6, "Online phase".
//!
//! For a target set `T_k` (`k = i(t) - 1`, or `T_sup` in step 1.2.1.1):
//!
//! ```text
//! min s  s.t.  ||L_k'(Phi_j x + G_j u)|| <= s,   ||L_k'(Phi_j x + G_j u)|| <= c_j  (j = 1..l),
//!              u in U (box or ball)
//! ```
//!
//! with `c_j = 1 - r_{k,j}` ([`Tightening::Design`]), `c_j = 1 - r_{k,j} a/h_d`
//! ([`Tightening::AgeScaled`], step 1.2.1.1), or no `c_j` rows
//! ([`Tightening::Unconstrained`]: always feasible, the result is uncertified). The optimal
//! `s^2` is the paper's `J` of (25).
//!
//! # Method
//!
//! With `a_j = L_k' Phi_j x`, `M_j = L_k' G_j` (formed per call, `O(l n^2 m)`), each
//! constraint is the convex quadratic `q_j(u) = ||a_j + M_j u||^2 = alpha_j + 2 beta_j'u +
//! u'Q_j u`, so the problem is the QCQP `min sigma` s.t. `q_j(u) <= sigma`, `q_j(u) <= c_j^2`,
//! `u in U` in `m + 1` variables with `sigma = s^2 = J`. After the `O(l n m^2)` reduction,
//! every Newton step costs `O(l m^2)`, independent of `n`.
//!
//! It is solved by a dense primal-dual interior-point method (Boyd & Vandenberghe,
//! Algorithm 11.2) with Mehrotra's predictor-corrector: each iteration forms the
//! `(m+1)`-square Newton matrix, reduces it by eliminating `sigma` (Schur complement, SPD
//! `m x m`, Cholesky, factored once for the predictor and the corrector solve), takes 0.99
//! of the largest step keeping the multipliers positive, backtracks on the radius rows and
//! U, and then lifts `sigma` so that every epigraph row `q_j <= sigma` stays strictly
//! feasible (curvature of `q_j` therefore cannot stall the step). It stops when the
//! surrogate gap `eta = -f'lambda <= max(tol_abs, tol_rel sigma)` and the dual residual is
//! below `tol_feas`. It runs on a working set of vertices first (below); if that fails, it
//! runs again on every vertex with what the rounds left of half the iteration budget, and
//! if that fails too, the plain primal-dual iteration with a residual-norm line search
//! (monotone, slower) runs with the rest.
//!
//! # Working set
//!
//! The Mehrotra iteration runs on a working set of vertices (`working_set.rs`): first the
//! one vertex of largest `q_j` at the start point, then, round by round, every vertex whose
//! `q_j` exceeds the restricted optimum `sigma_W` (beyond round-off) or reaches `c_j^2` at
//! the restricted minimiser. The restricted problem is a relaxation, so once no vertex
//! violates, its optimum is that of the full problem (the other rows' multipliers are 0);
//! the reported gap adds the tolerated excess. On the robot design this halves the work of
//! a step: 21k instead of 58k instructions, 8.0 instead of 9.9 Newton iterations in all
//! rounds together (BENCHMARKS.md, "Online step: the working set").
//!
//! **The first round in closed form** ([`SocpSettings::closed_form`], default on, box
//! inputs). Restricted to the one vertex `j`, the problem is `min q_j(u)` over the box: a
//! convex QP in `m` unknowns with bounds only. When `Q_j` is numerically positive definite
//! and `m <= 4`, it is solved exactly by trying the `3^m` faces of the box (`box_qp.rs`:
//! on each face the free coordinates solve a Cholesky system, and the first point meeting
//! the KKT conditions is the minimiser). If no other vertex exceeds `q_j` there (and no
//! cap is reached), that point is the optimum of the full problem with gap 0 up to
//! round-off: no interior-point iteration runs, and the solution reports 0 iterations,
//! the KKT residual as its dual residual and the round-off excess of the other vertices as
//! its gap. Else the uncovered vertices join `j` and the interior-point rounds start from
//! there. A closed-form point that fails the final check in the original form (round-off
//! at a cap: the closed form keeps no barrier margin) is solved again with the round
//! iterated. On the robot fixture the closed form ends 94.7 % of the SOCPs, and the step
//! takes 1.14-1.19 us instead of 3.09-3.19 us (f64 p50; BENCHMARKS.md, "Online step: the
//! one-vertex problem in closed form"). A ball input set always iterates.
//!
//! # Implementation
//!
//! The data of each vertex (its quadratic, `c_j^2` and the interior-point state of its two
//! rows) is one contiguous `VertexRow` (vertex-major), and each iteration walks the rows in
//! a few fused passes (after a step, one pass updates the multipliers, evaluates `q_j`, its
//! gradient and forms the vertex part of the residuals and of the Newton matrix). When the
//! design fills the capacity (`m == NU`, `n == NX`) the sizes are compile-time constants
//! (`Dims<MC, NC>`), else the same code runs with run-time sizes. Sums over the vertices
//! keep their order and no fused multiply-add is used, so the results are the same to the
//! bit on every target (docs/deploy.md, "Firmware under qemu"; BENCHMARKS.md, "Online step
//! near the arithmetic floor").
//!
//! # Statuses (Clarabel-like)
//!
//! [`SocpStatus::Solved`]: the tolerances above hold. [`SocpStatus::AlmostSolved`]: the
//! line search stalled or the budget ran out at a point that meets only the relaxed
//! tolerance `stall_tol_rel` (gap and dual residual); the iterate is returned.
//! [`SocpStatus::InsufficientProgress`]: the step length fell below machine precision (or
//! the Newton system could not be factored) before even the relaxed tolerance held;
//! [`SocpStatus::MaxIter`]: the budget ran out. Both `Solved` and `AlmostSolved` results
//! pass the same re-check of (27) in the original form before they are returned (else
//! [`SocpStatus::Fallback`]), so the command satisfies (27) either way and the controller
//! counts both as its own solution ([`SocpStatus::is_accepted`]); only `Solved` is
//! [`SocpStatus::is_optimal`]. Every solution reports its primal residual, dual residual,
//! gap and iteration count ([`SocpSolution`]).
//!
//! # Always admissible
//!
//! The warm start is the design's fallback `K_{k+1} x` ([`FallbackLaw::NextGain`]), which is
//! feasible by construction when `x in T_{k+1}` (Proposition 1). If that start is not
//! strictly feasible, if the iteration cap is reached, or if the final check of the optimum
//! in the original form `||L_k'(Phi_j x + G_j u)|| <= c_j` fails (f32 round-off), the
//! solver returns the fallback projected into U, and the status says which.
// Dense kernels index several arrays over runtime dimensions, and `!(a <= b)` is used on
// purpose so that NaN counts as a failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
use crate::design::{CoreDesign, Family, InputBound, SetRef};
use crate::linalg;
use num_traits::Float;

mod box_qp;
mod kernels;
mod mehrotra;
mod merit;
mod newton;
mod segment;
mod working_set;
use kernels::{evaluate_ws, strictly_capped, strictly_in_u};
use mehrotra::pd_solve;
use merit::pd_solve_merit;
pub use segment::largest_step;
use working_set::pd_solve_working_set;

/// Solver settings (builder). Defaults, for scalar precision `eps = T::epsilon()`:
/// * `tol_rel = max(1e-10, 1000 eps)` (f64: 1e-10, f32: 1.2e-4): relative bound on the
///   surrogate duality gap `eta = -f'lambda` against `J = s^2`;
/// * `tol_abs = max(1e-14, 1e4 eps^2)` (f64: 1e-14, f32: 1.4e-10): absolute gap bound;
/// * `tol_feas = max(1e-9, 1000 eps)` (f64: 1e-9, f32: 1.2e-4): dual residual norm;
/// * `max_iter = 100`: fixed cap on primal-dual iterations over the whole solve: the
///   Mehrotra iteration gets half (the working set's rounds first, then, if they fail, the
///   iteration on every vertex with what they left), the merit-function safeguard the rest;
/// * `mu = 10`: centring parameter of the safeguard iteration (`t = mu * #constraints / eta`;
///   Mehrotra chooses its own);
/// * `start_margin = 0.1`: relative slack of the initial `sigma` above `max_j q_j`;
/// * `stall_tol_rel = max(1e-8, 1e4 eps)` (f64: 1e-8, f32: 1.2e-3): if the line search
///   stalls (round-off, typically f32) at a point whose gap and dual residual are below
///   this (relative) tolerance, that point is returned as `Solved`.
/// * `closed_form = true`: with box inputs, the working set's first round (one vertex) is
///   solved exactly by enumerating the faces of the box (module docs, "Working set"),
///   without interior-point iterations.
///
/// Ranges are checked at construction ([`SocpSettings::validate`],
/// [`OnlineSolver::try_new`]; `Controller::new` refuses out-of-range settings with
/// `ControllerError::SocpSettings`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SocpSettings<T> {
    pub tol_rel: T,
    pub tol_abs: T,
    pub tol_feas: T,
    pub max_iter: u32,
    pub mu: T,
    pub start_margin: T,
    pub stall_tol_rel: T,
    /// Solve the one-vertex problem of the working set's first round in closed form
    /// (box inputs; module docs, "Working set"). Default `true`; `false` runs the
    /// interior-point iteration on it instead, as before 2026-12-22.
    pub closed_form: bool,
}

impl<T: Float> Default for SocpSettings<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Float> SocpSettings<T> {
    /// The documented defaults.
    pub fn new() -> Self {
        let eps = T::epsilon();
        let c = |v: f64| T::from(v).unwrap_or_else(T::zero);
        SocpSettings {
            tol_rel: c(1e-10).max(c(1000.0) * eps),
            tol_abs: c(1e-14).max(c(1e4) * eps * eps),
            tol_feas: c(1e-9).max(c(1000.0) * eps),
            max_iter: 100,
            mu: c(10.0),
            start_margin: c(0.1),
            stall_tol_rel: c(1e-8).max(c(1e4) * eps),
            closed_form: true,
        }
    }
    pub fn tol_rel(mut self, v: T) -> Self {
        self.tol_rel = v;
        self
    }
    pub fn tol_abs(mut self, v: T) -> Self {
        self.tol_abs = v;
        self
    }
    pub fn max_iter(mut self, v: u32) -> Self {
        self.max_iter = v;
        self
    }
    pub fn mu(mut self, v: T) -> Self {
        self.mu = v;
        self
    }
    pub fn tol_feas(mut self, v: T) -> Self {
        self.tol_feas = v;
        self
    }
    pub fn start_margin(mut self, v: T) -> Self {
        self.start_margin = v;
        self
    }
    pub fn stall_tol_rel(mut self, v: T) -> Self {
        self.stall_tol_rel = v;
        self
    }
    pub fn closed_form(mut self, v: bool) -> Self {
        self.closed_form = v;
        self
    }
}

/// Which target radii `c_j` to impose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tightening<T> {
    /// `c_j = 1 - r_{k,j}` (paper (27), docs/theory.md §3, "One-step controllable sequences" and "Online phase").
    Design,
    /// Age-aware, step 1.2.1.1: `c_j = 1 - r_{k,j} * scale` with `scale = a / h_d`.
    AgeScaled(T),
    /// No `c_j` rows (state outside every set): always feasible, uncertified.
    Unconstrained,
    /// Delay compensation (`docs/theory.md` §8, "Delay compensation"): the state is a
    /// prediction of age `a`, `c_j = 1 - a rho_{k,j}` with the design's prediction-error
    /// radii ([`crate::design::FamilySets::pred_radii`]).
    Predicted(T),
}

impl<T: Float> Tightening<T> {
    /// `c_j` of row `j` for target `T_k` of `fam` (`None`: no row).
    pub fn cap<const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
        &self,
        fam: &crate::design::FamilySets<T, NX, NU, NV, NS>,
        k: usize,
        j: usize,
    ) -> Option<T> {
        match *self {
            Tightening::Design => Some(T::one() - fam.radii(k)[j]),
            Tightening::AgeScaled(sc) => Some(T::one() - fam.radii(k)[j] * sc),
            Tightening::Predicted(a) => Some(T::one() - fam.pred_radii(k)[j] * a),
            Tightening::Unconstrained => None,
        }
    }
    /// The scale parameter (1 for `Design`; `None` without rows).
    fn parameter(&self) -> Option<T> {
        match *self {
            Tightening::Design => Some(T::one()),
            Tightening::AgeScaled(s) | Tightening::Predicted(s) => Some(s),
            Tightening::Unconstrained => None,
        }
    }
}

/// The input returned when the optimum is not available (and used as warm start).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FallbackLaw<T, const NU: usize> {
    /// `K_{k+1} x` of the target's family (`K_k x` if `k` is the last set).
    NextGain,
    /// `K_i x` of the given set.
    Gain(SetRef),
    /// A given input (e.g. zero).
    Input([T; NU]),
}

/// One instance of the online problem.
#[derive(Clone, Copy, Debug)]
pub struct OnlineProblem<'a, T, const NU: usize> {
    /// Family of the target set.
    pub family: Family,
    /// Target index `k` (`i(t) - 1`).
    pub target: usize,
    /// The (measured) state, at least `n` entries.
    pub x: &'a [T],
    pub tightening: Tightening<T>,
    pub fallback: FallbackLaw<T, NU>,
}

impl<'a, T: Float, const NU: usize> OnlineProblem<'a, T, NU> {
    /// Target `T_k^family`, design radii, fallback `K_{k+1} x`.
    pub fn new(family: Family, target: usize, x: &'a [T]) -> Self {
        OnlineProblem {
            family,
            target,
            x,
            tightening: Tightening::Design,
            fallback: FallbackLaw::NextGain,
        }
    }
    pub fn with_tightening(mut self, t: Tightening<T>) -> Self {
        self.tightening = t;
        self
    }
    pub fn with_fallback(mut self, f: FallbackLaw<T, NU>) -> Self {
        self.fallback = f;
        self
    }
}

/// How a solve ended. Every status comes with an admissible `u`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SocpStatus {
    /// Optimal to tolerance (`tol_rel`, `tol_abs`, `tol_feas`); constraints re-checked in
    /// the original form.
    Solved,
    /// Converged only to the relaxed tolerance `stall_tol_rel` (the line search stalled,
    /// typically on f32 round-off, or the budget ran out there); `u` is the solver's
    /// iterate and passed the same original-form re-check of (27) as `Solved`, so (27)
    /// holds at `u`; its objective is within the reported gap of the optimum.
    AlmostSolved,
    /// Iteration cap reached; `u` is the fallback.
    MaxIter,
    /// The step length fell below machine precision (line search or merit stall), or the
    /// Newton system could not be factored, before the relaxed tolerance held; `u` is the
    /// fallback.
    InsufficientProgress,
    /// Converged, but the optimum failed the final constraint check (round-off); `u` is
    /// the fallback.
    Fallback,
    /// No strictly feasible start (the fallback violates a `c_j` row, or `c_j <= 0`); `u`
    /// is the fallback (projected into U).
    NotStrictlyFeasible,
    /// Target index out of range, `x` too short or not finite, bad scale: `u` is the
    /// fallback if it can be formed, else zero.
    InvalidInput,
}

impl SocpStatus {
    /// `u` is the minimiser of (26)-(27) to the strict tolerances.
    pub fn is_optimal(self) -> bool {
        self == SocpStatus::Solved
    }
    /// `u` is the solver's own iterate and satisfies (27) in the original form: `Solved`
    /// or `AlmostSolved`. The controller certifies only such commands (docs/online.md,
    /// "The selection rule and certification").
    pub fn is_accepted(self) -> bool {
        matches!(self, SocpStatus::Solved | SocpStatus::AlmostSolved)
    }
    /// `u` is the fallback law, not the solver's iterate.
    pub fn used_fallback(self) -> bool {
        !self.is_accepted()
    }
}

/// Result of one solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SocpSolution<T, const NU: usize> {
    /// The command (first `m` entries), always in U.
    pub u: [T; NU],
    /// `max_j ||L_k'(Phi_j x + G_j u)||` at the returned `u`; `s^2` is `J` of (25).
    pub s: T,
    /// `min_j (c_j - ||L_k'(Phi_j x + G_j u)||)` at the returned `u` (>= 0: (27) holds);
    /// `+inf` for [`Tightening::Unconstrained`].
    pub min_slack: T,
    pub status: SocpStatus,
    /// Newton steps taken.
    pub iterations: u32,
    /// Largest violation of (27) and of U at the returned `u`, in the original form
    /// (`max(0, -min_slack)`; 0 whenever the status [`SocpStatus::is_accepted`]); NaN for
    /// [`SocpStatus::InvalidInput`].
    pub primal_residual: T,
    /// Norm of the dual residual (`u` and `sigma` rows of the QCQP's Lagrangian gradient)
    /// at the last interior-point iterate; NaN when no iteration ran (no start).
    pub dual_residual: T,
    /// Surrogate duality gap `eta = -f'lambda` at the last iterate: for an accepted `u`,
    /// an upper bound on `J(u) - J*` up to the dual residual; NaN when no iteration ran.
    pub gap: T,
}

impl<T: Float, const NU: usize> SocpSolution<T, NU> {
    /// `J = s^2` (paper (25)).
    pub fn objective(&self) -> T {
        self.s * self.s
    }
}

/// The data of one vertex `j` of the online problem, stored contiguously (vertex-major):
/// the quadratic `q_j(u) = alpha_j + 2 beta_j'u + u'Q_j u`, the bound `c_j^2`, and the
/// interior-point state of its two rows (epigraph `q_j <= sigma`, radius `q_j <= c_j^2`).
/// Every pass of an iteration walks the vertices once, reading and writing one of these.
#[derive(Clone, Copy, Debug)]
pub(super) struct VertexRow<T, const NU: usize> {
    pub alpha: T,
    pub beta: [T; NU],
    pub q: [[T; NU]; NU],
    pub c2: T,
    /// `grad q_j(u)` at the current `u`.
    pub w: [T; NU],
    /// `f_soc,j = q_j(u) - sigma` and `f_cap,j = q_j(u) - c_j^2`, with `1 / -f`.
    pub fs: T,
    pub fc: T,
    pub ifs: T,
    pub ifc: T,
    /// Multipliers of the two rows and their steps.
    pub lam_s: T,
    pub lam_c: T,
    pub dlam_s: T,
    pub dlam_c: T,
    /// `w_j'du` and `du'Q_j du` of the current direction (`q_j` along the line).
    pub lin: T,
    pub quad: T,
    /// Centring weights `rho` of the two rows.
    pub rho_s: T,
    pub rho_c: T,
    /// `Q_j du` (merit line search).
    pub v: [T; NU],
}

impl<T: Float, const NU: usize> VertexRow<T, NU> {
    fn new() -> Self {
        let z = T::zero();
        VertexRow {
            alpha: z,
            beta: [z; NU],
            q: [[z; NU]; NU],
            c2: z,
            w: [z; NU],
            fs: z,
            fc: z,
            ifs: z,
            ifc: z,
            lam_s: z,
            lam_c: z,
            dlam_s: z,
            dlam_c: z,
            lin: z,
            quad: z,
            rho_s: z,
            rho_c: z,
            v: [z; NU],
        }
    }
}

/// Preallocated per-solve data (no allocation per solve): for each vertex `a_j`, `M_j`
/// (the per-call reduction) and its [`VertexRow`].
#[derive(Clone, Debug)]
pub struct SocpWorkspace<T, const NX: usize, const NU: usize, const NV: usize> {
    a: [[T; NX]; NV],
    mm: [[[T; NU]; NX]; NV],
    r: [VertexRow<T, NU>; NV],
    dsig: T,
}

impl<T: Float, const NX: usize, const NU: usize, const NV: usize> Default
    for SocpWorkspace<T, NX, NU, NV>
{
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Float, const NX: usize, const NU: usize, const NV: usize> SocpWorkspace<T, NX, NU, NV> {
    pub fn new() -> Self {
        let z = T::zero();
        SocpWorkspace {
            a: [[z; NX]; NV],
            mm: [[[z; NU]; NX]; NV],
            r: [VertexRow::new(); NV],
            dsig: z,
        }
    }
}

/// Settings + workspace: the dedicated dense solver of the online problem.
#[derive(Clone, Debug)]
pub struct OnlineSolver<T, const NX: usize, const NU: usize, const NV: usize> {
    pub settings: SocpSettings<T>,
    ws: SocpWorkspace<T, NX, NU, NV>,
}

impl<T: Float, const NX: usize, const NU: usize, const NV: usize> Default
    for OnlineSolver<T, NX, NU, NV>
{
    fn default() -> Self {
        Self::new(SocpSettings::new())
    }
}

/// Problem dimensions of one solve. `MC` and `NC` are the input and state dimensions
/// fixed at compile time (the capacity `NU`, `NX` when the design fills it, so that the
/// per-vertex loops are unrolled and free of bounds checks), or 0 when they are only known
/// at run time; [`Dims::m`] and [`Dims::n`] return the same value either way.
#[derive(Clone, Copy)]
struct Dims<const MC: usize, const NC: usize> {
    m: usize,
    n: usize,
    l: usize,
    capped: bool,
}

impl<const MC: usize, const NC: usize> Dims<MC, NC> {
    /// The input dimension `m` (`MC` when fixed).
    #[inline(always)]
    fn m(self) -> usize {
        if MC > 0 {
            MC
        } else {
            self.m
        }
    }
    /// The state dimension `n` (`NC` when fixed).
    #[inline(always)]
    fn n(self) -> usize {
        if NC > 0 {
            NC
        } else {
            self.n
        }
    }
    /// The number of vertices `l`, bounded by the capacity `NV` (it never exceeds it; the
    /// bound lets the compiler drop the per-vertex bounds checks).
    #[inline(always)]
    fn l<const NV: usize>(self) -> usize {
        self.l.min(NV)
    }
}

/// A setting of [`SocpSettings`] outside its valid range (named by field).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SocpSettingsError {
    /// `tol_rel`, `tol_abs`, `tol_feas`, `stall_tol_rel` must be finite and `> 0`.
    Tolerance(&'static str),
    /// `max_iter` must be at least 2 (half for Mehrotra, half for the safeguard).
    MaxIter,
    /// `mu` must be finite and `> 1`.
    Mu,
    /// `start_margin` must be finite and `> 0`.
    StartMargin,
}

impl core::fmt::Display for SocpSettingsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SocpSettingsError::Tolerance(name) => {
                write!(f, "SOCP setting {name} must be finite and positive")
            }
            SocpSettingsError::MaxIter => f.write_str("SOCP setting max_iter must be at least 2"),
            SocpSettingsError::Mu => f.write_str("SOCP setting mu must be finite and > 1"),
            SocpSettingsError::StartMargin => {
                f.write_str("SOCP setting start_margin must be finite and positive")
            }
        }
    }
}

impl<T: Float> SocpSettings<T> {
    /// Check every field's range (the documented defaults pass).
    pub fn validate(&self) -> Result<(), SocpSettingsError> {
        let pos = |v: T| v.is_finite() && v > T::zero();
        for (name, v) in [
            ("tol_rel", self.tol_rel),
            ("tol_abs", self.tol_abs),
            ("tol_feas", self.tol_feas),
            ("stall_tol_rel", self.stall_tol_rel),
        ] {
            if !pos(v) {
                return Err(SocpSettingsError::Tolerance(name));
            }
        }
        if self.max_iter < 2 {
            return Err(SocpSettingsError::MaxIter);
        }
        if !(self.mu.is_finite() && self.mu > T::one()) {
            return Err(SocpSettingsError::Mu);
        }
        if !pos(self.start_margin) {
            return Err(SocpSettingsError::StartMargin);
        }
        Ok(())
    }
}

impl<T: Float, const NX: usize, const NU: usize, const NV: usize> OnlineSolver<T, NX, NU, NV> {
    /// A solver with validated settings.
    pub fn try_new(settings: SocpSettings<T>) -> Result<Self, SocpSettingsError> {
        settings.validate()?;
        Ok(Self::new(settings))
    }

    /// A solver with the given settings, unchecked (see [`OnlineSolver::try_new`]).
    pub fn new(settings: SocpSettings<T>) -> Self {
        OnlineSolver {
            settings,
            ws: SocpWorkspace::new(),
        }
    }

    /// Solve one instance of (25)-(27) for `design`. Never panics on bad input; the
    /// returned `u` is always in U (see the module docs).
    pub fn solve<const NS: usize>(
        &mut self,
        d: &CoreDesign<T, NX, NU, NV, NS>,
        p: &OnlineProblem<'_, T, NU>,
    ) -> SocpSolution<T, NU> {
        let (n, m, l) = (d.n(), d.m(), d.l());
        let fam = d.family(p.family);
        let x_ok = p.x.len() >= n && p.x[..n].iter().all(|v| v.is_finite());
        // Fallback input (projected into U).
        let mut u_fb = [T::zero(); NU];
        if x_ok {
            u_fb = match p.fallback {
                FallbackLaw::NextGain => {
                    let i = if p.target + 1 < fam.len() {
                        p.target + 1
                    } else {
                        p.target
                    };
                    d.gain_input(p.family, i, p.x)
                }
                FallbackLaw::Gain(r) => d.gain_input(r.family, r.index, p.x),
                FallbackLaw::Input(u) => u,
            };
        }
        d.project_input(&mut u_fb);
        let scale = p.tightening.parameter();
        let bad_scale = matches!(scale, Some(s) if !(s >= T::zero()) || !s.is_finite());
        if !x_ok || p.target >= fam.len() || bad_scale {
            return SocpSolution {
                u: u_fb,
                s: T::nan(),
                min_slack: T::nan(),
                status: SocpStatus::InvalidInput,
                iterations: 0,
                primal_residual: T::nan(),
                dual_residual: T::nan(),
                gap: T::nan(),
            };
        }
        let capped = scale.is_some();
        // compile-time sizes when the design fills the capacity (the same arithmetic in
        // the same order either way)
        if m == NU && n == NX {
            let dims = Dims::<NU, NX> { m, n, l, capped };
            solve_reduced(&mut self.ws, &self.settings, d, p, dims, u_fb)
        } else {
            let dims = Dims::<0, 0> { m, n, l, capped };
            solve_reduced(&mut self.ws, &self.settings, d, p, dims, u_fb)
        }
    }
}

/// The solve after the input checks: the per-call reduction, the interior-point
/// iterations and the final check in the original form (see [`OnlineSolver::solve`]).
fn solve_reduced<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const NS: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    settings: &SocpSettings<T>,
    d: &CoreDesign<T, NX, NU, NV, NS>,
    p: &OnlineProblem<'_, T, NU>,
    dims: Dims<MC, NC>,
    u_fb: [T; NU],
) -> SocpSolution<T, NU> {
    let k = p.target;
    let (n, m, l) = (dims.n(), dims.m(), dims.l::<NV>());
    let fam = d.family(p.family);
    // --- per-call reduction: a_j = L_k' Phi_j x, M_j = L_k' G_j, q_j(u) ---
    let lt = fam.lt(k);
    let mut any_bad_cap = false;
    // `p.x` has at least `n` entries (checked in `solve`)
    let x = &p.x[..n];
    for j in 0..l {
        // v = Phi_j x, a_j = L_k' v (as `linalg::mat_vec`, `linalg::upper_mat_vec`, with
        // the sizes known here)
        let phi = d.phi(j);
        let mut v = [T::zero(); NX];
        for i in 0..n {
            let mut s = T::zero();
            for t in 0..n {
                s = s + phi[i][t] * x[t];
            }
            v[i] = s;
        }
        for i in 0..n {
            let mut s = T::zero();
            for t in i..n {
                s = s + lt[i][t] * v[t];
            }
            ws.a[j][i] = s;
        }
        let g = d.g(j);
        for r in 0..n {
            for c in 0..m {
                let mut s = T::zero();
                for t in r..n {
                    s = s + lt[r][t] * g[t][c];
                }
                ws.mm[j][r][c] = s;
            }
        }
        ws.r[j].alpha = linalg::dot(&ws.a[j], &ws.a[j], n);
        for c in 0..m {
            let mut b = T::zero();
            for r in 0..n {
                b = b + ws.mm[j][r][c] * ws.a[j][r];
            }
            ws.r[j].beta[c] = b;
            for c2 in c..m {
                let mut s = T::zero();
                for r in 0..n {
                    s = s + ws.mm[j][r][c] * ws.mm[j][r][c2];
                }
                ws.r[j].q[c][c2] = s;
                ws.r[j].q[c2][c] = s;
            }
        }
        if let Some(cj) = p.tightening.cap(fam, k, j) {
            if !(cj > T::zero()) {
                any_bad_cap = true;
            }
            ws.r[j].c2 = cj * cj;
        }
    }
    let fallback = |ws: &SocpWorkspace<T, NX, NU, NV>, e: IpmExit<T, NU>| {
        let (s, slack) = evaluate_ws(ws, dims, &u_fb);
        SocpSolution {
            u: u_fb,
            s,
            min_slack: slack,
            status: e.status,
            iterations: e.iterations,
            primal_residual: primal_residual(dims, slack),
            dual_residual: e.dual_residual,
            gap: e.gap,
        }
    };
    if any_bad_cap {
        return fallback(ws, IpmExit::no_start());
    }
    // --- strictly feasible start: the fallback, slightly shrunk towards 0 if needed ---
    let mut u = [T::zero(); NU];
    let mut found = false;
    let shrink = [
        T::one(),
        T::from(0.999).unwrap(),
        T::from(0.9).unwrap(),
        T::zero(),
    ];
    for th in shrink {
        for c in 0..m {
            u[c] = u_fb[c] * th;
        }
        if strictly_in_u(d.input(), m, &u) && strictly_capped(ws, dims, &u) {
            found = true;
            break;
        }
    }
    if !found {
        return fallback(ws, IpmExit::no_start());
    }
    let st = *settings;
    let u_start = u;
    let mut e = match solve_chain(ws, d.input(), dims, &st, u_start) {
        Ok(e) => e,
        Err(e) => return fallback(ws, e),
    };
    // --- final check in the original form (Solved and AlmostSolved alike), project
    // into U ---
    let check = |ws: &SocpWorkspace<T, NX, NU, NV>, e: &IpmExit<T, NU>| {
        let mut u = e.u;
        d.project_input(&mut u);
        let (s, slack) = evaluate_ws(ws, dims, &u);
        let ok = (!dims.capped || slack >= T::zero()) && s.is_finite();
        (u, s, slack, ok)
    };
    let (mut u, mut s, mut slack, mut ok) = check(ws, &e);
    if !ok && st.closed_form && e.iterations == 0 {
        // a closed-form point at a cap that fails the check in the original form by
        // round-off (the closed form keeps no margin): iterate instead
        let st_it = SocpSettings {
            closed_form: false,
            ..st
        };
        match solve_chain(ws, d.input(), dims, &st_it, u_start) {
            Ok(e2) => {
                e = e2;
                (u, s, slack, ok) = check(ws, &e);
            }
            Err(e2) => return fallback(ws, e2),
        }
    }
    if !ok {
        return fallback(
            ws,
            IpmExit {
                status: SocpStatus::Fallback,
                ..e
            },
        );
    }
    SocpSolution {
        u,
        s,
        min_slack: slack,
        status: e.status,
        iterations: e.iterations,
        primal_residual: primal_residual(dims, slack),
        dual_residual: e.dual_residual,
        gap: e.gap,
    }
}

/// The iteration chain of [`solve_reduced`] from the strictly feasible start `u`:
/// Mehrotra predictor-corrector on the working set with half the iteration budget; if it
/// fails (rare), Mehrotra on every vertex with what the rounds left of that half, then the
/// monotone merit-function variant with the rest of `max_iter`. `Err` when none is
/// accepted (the caller falls back).
fn solve_chain<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    input: &InputBound<T, NU>,
    dims: Dims<MC, NC>,
    st: &SocpSettings<T>,
    u: [T; NU],
) -> Result<IpmExit<T, NU>, IpmExit<T, NU>> {
    let st1 = SocpSettings {
        max_iter: st.max_iter / 2,
        ..*st
    };
    let e = pd_solve_working_set(ws, input, dims, &st1, u);
    if e.status.is_accepted() {
        return Ok(e);
    }
    let it0 = e.iterations;
    let st_full = SocpSettings {
        max_iter: st1.max_iter.saturating_sub(it0),
        ..*st
    };
    let mut e = pd_solve(ws, input, dims, &st_full, u);
    let it1 = e.iterations;
    e.iterations += it0;
    if e.status.is_accepted() {
        return Ok(e);
    }
    // what the two Mehrotra runs left of the cap (together at most half)
    let st2 = SocpSettings {
        max_iter: st.max_iter.saturating_sub(it0 + it1),
        ..*st
    };
    let mut e = pd_solve_merit(ws, input, dims, &st2, u);
    e.iterations += it0 + it1;
    if e.status.is_accepted() {
        Ok(e)
    } else {
        Err(e)
    }
}

/// How one interior-point iteration ended: [`SocpStatus::Solved`],
/// [`SocpStatus::AlmostSolved`], [`SocpStatus::MaxIter`] or
/// [`SocpStatus::InsufficientProgress`], with its last iterate and residuals.
#[derive(Clone, Copy, Debug)]
pub(super) struct IpmExit<T, const NU: usize> {
    pub status: SocpStatus,
    pub u: [T; NU],
    pub iterations: u32,
    pub gap: T,
    pub dual_residual: T,
}

impl<T: Float, const NU: usize> IpmExit<T, NU> {
    /// No strictly feasible start: no iteration ran.
    fn no_start() -> Self {
        IpmExit {
            status: SocpStatus::NotStrictlyFeasible,
            u: [T::zero(); NU],
            iterations: 0,
            gap: T::nan(),
            dual_residual: T::nan(),
        }
    }
}

/// Violation of (27) at a `u` in U from its smallest slack (0 without radius rows).
fn primal_residual<T: Float, const MC: usize, const NC: usize>(
    dims: Dims<MC, NC>,
    min_slack: T,
) -> T {
    if !dims.capped || min_slack >= T::zero() {
        T::zero()
    } else if min_slack.is_nan() {
        T::nan()
    } else {
        -min_slack
    }
}

/// `(s, min_slack)` of a given `u` for target `T_k^family` with tightening `tightening`,
/// evaluated directly as `||L_k'(Phi_j x + G_j u)||` (for tests and bookkeeping). `None`
/// for out-of-range `k` or short `x`.
pub fn evaluate<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
    d: &CoreDesign<T, NX, NU, NV, NS>,
    family: Family,
    k: usize,
    tightening: Tightening<T>,
    x: &[T],
    u: &[T],
) -> Option<(T, T)> {
    let (n, m, l) = (d.n(), d.m(), d.l());
    let fam = d.family(family);
    if k >= fam.len() || x.len() < n || u.len() < m {
        return None;
    }
    let mut smax = T::zero();
    let mut slack = T::infinity();
    for j in 0..l {
        let y = one_step_image(d, fam.lt(k), j, x, u);
        let nrm = linalg::dot(&y, &y, n).sqrt();
        smax = smax.max(nrm);
        if let Some(c) = tightening.cap(fam, k, j) {
            slack = slack.min(c - nrm);
        }
    }
    Some((smax, slack))
}

/// `L_k'(Phi_j x + G_j u)` for vertex `j` (`lt` = `L_k'` of the target set): the vector
/// whose norm the one-step condition (27) bounds by `c_j`. Shared by [`evaluate`] and
/// [`largest_step`].
fn one_step_image<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
    d: &CoreDesign<T, NX, NU, NV, NS>,
    lt: &[[T; NX]; NX],
    j: usize,
    x: &[T],
    u: &[T],
) -> [T; NX] {
    let (n, m) = (d.n(), d.m());
    let mut v = [T::zero(); NX];
    let mut gu = [T::zero(); NX];
    linalg::mat_vec(d.phi(j), n, n, x, &mut v);
    linalg::mat_vec(d.g(j), n, m, u, &mut gu);
    for r in 0..n {
        v[r] = v[r] + gu[r];
    }
    let mut y = [T::zero(); NX];
    linalg::upper_mat_vec(lt, n, &v, &mut y);
    y
}

#[cfg(test)]
mod settings_tests {
    use super::*;

    #[test]
    fn settings_are_validated_at_construction() {
        assert_eq!(SocpSettings::<f64>::new().validate(), Ok(()));
        assert_eq!(SocpSettings::<f32>::new().validate(), Ok(()));
        let bad = |f: &dyn Fn(&mut SocpSettings<f64>)| {
            let mut s = SocpSettings::<f64>::new();
            f(&mut s);
            OnlineSolver::<f64, 2, 1, 2>::try_new(s).err()
        };
        assert_eq!(
            bad(&|s| s.tol_rel = 0.0),
            Some(SocpSettingsError::Tolerance("tol_rel"))
        );
        assert_eq!(
            bad(&|s| s.tol_feas = f64::NAN),
            Some(SocpSettingsError::Tolerance("tol_feas"))
        );
        assert_eq!(bad(&|s| s.max_iter = 1), Some(SocpSettingsError::MaxIter));
        assert_eq!(bad(&|s| s.mu = 1.0), Some(SocpSettingsError::Mu));
        assert_eq!(
            bad(&|s| s.start_margin = -0.1),
            Some(SocpSettingsError::StartMargin)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::{CoreDesign, InputBound};

    type D<T> = CoreDesign<T, 4, 2, 4, 4>;

    fn c<T: Float>(v: f64) -> T {
        T::from(v).unwrap()
    }

    /// n = m = 1: vertices `y_j = phi_j x + g_j u`, `P_k = p`, radii zero.
    fn scalar_design<T: Float>(vs: &[(f64, f64)], p: f64, ub: f64) -> D<T> {
        let mut u_max = [T::zero(); 2];
        u_max[0] = c(ub);
        let mut d = D::<T>::new(1, 1, vs.len(), InputBound::Box { u_max }).unwrap();
        for (j, (phi, g)) in vs.iter().enumerate() {
            d.set_vertex(j, &[c(*phi)], &[c(*g)]).unwrap();
        }
        let r = [T::zero(); 4];
        d.push_set(Family::Dd, &[c(p)], &[T::zero()], &r[..vs.len()])
            .unwrap();
        d.push_set(Family::Dd, &[c(p * 0.5)], &[T::zero()], &r[..vs.len()])
            .unwrap();
        d
    }

    fn check_scalar_cases<T: Float + core::fmt::Debug>(tol: f64) {
        // s* = 0 is degenerate (the cone apex): linear convergence, more iterations
        let mut solver = OnlineSolver::<T, 4, 2, 4>::new(SocpSettings::new().max_iter(200));
        // one vertex, G invertible, unconstrained minimiser in U: s = 0
        let d = scalar_design::<T>(&[(0.9, 0.5)], 1.0, 10.0);
        let x = [c::<T>(0.8)];
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Dd, 0, &x));
        assert_eq!(sol.status, SocpStatus::Solved, "{sol:?}");
        assert!(sol.s.to_f64().unwrap() < tol, "{:?}", sol);
        assert!((sol.u[0].to_f64().unwrap() + 0.9 * 0.8 / 0.5).abs() < tol.sqrt());
        // box active: s = |phi x| - g ub
        let d = scalar_design::<T>(&[(0.9, 0.5)], 1.0, 0.4);
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Dd, 0, &x));
        assert_eq!(sol.status, SocpStatus::Solved);
        let s_star = 0.9 * 0.8 - 0.5 * 0.4;
        assert!((sol.s.to_f64().unwrap() - s_star).abs() < tol, "{:?}", sol);
        // two vertices: min max(|x+u|, |2x+u|) = x/2 at u = -1.5x (P = 4 scales by 2)
        let d = scalar_design::<T>(&[(1.0, 1.0), (2.0, 1.0)], 4.0, 10.0);
        let x = [c::<T>(0.2)];
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Dd, 0, &x));
        assert_eq!(sol.status, SocpStatus::Solved);
        assert!(
            (sol.s.to_f64().unwrap() - 2.0 * 0.1).abs() < tol,
            "{:?}",
            sol
        );
        assert!((sol.u[0].to_f64().unwrap() + 0.3).abs() < tol.sqrt());
        assert!(sol.min_slack.to_f64().unwrap() >= 0.0);
    }

    #[test]
    fn closed_form_scalar_cases_f64() {
        check_scalar_cases::<f64>(1e-7);
    }

    #[test]
    fn closed_form_scalar_cases_f32() {
        check_scalar_cases::<f32>(2e-3);
    }

    /// n = m = 2, G = I, P = I, ball of radius r: `min ||Phi x + u||` over `||u|| <= r` is
    /// `max(0, ||Phi x|| - r)`.
    fn check_ball<T: Float + core::fmt::Debug>(tol: f64) {
        let mut d = D::<T>::new(2, 2, 1, InputBound::Ball { radius: c(0.5) }).unwrap();
        d.set_vertex(
            0,
            &[c(1.0), c(0.2), c(0.0), c(0.9)],
            &[c(1.0), c(0.0), c(0.0), c(1.0)],
        )
        .unwrap();
        let eye = [c(1.0), c(0.0), c(0.0), c(1.0)];
        d.push_set(Family::Iod, &eye, &[T::zero(); 4], &[T::zero()])
            .unwrap();
        let x = [c::<T>(0.6), c::<T>(-0.5)];
        let px = [0.6 + 0.2 * -0.5, 0.9 * -0.5];
        let s_star = (px[0] * px[0] + px[1] * px[1]).sqrt() - 0.5;
        let mut solver = OnlineSolver::<T, 4, 2, 4>::default();
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Iod, 0, &x));
        assert_eq!(sol.status, SocpStatus::Solved);
        assert!(
            (sol.s.to_f64().unwrap() - s_star).abs() < tol,
            "{:?} vs {s_star}",
            sol
        );
        assert!(d.input_ratio(&sol.u).to_f64().unwrap() <= 1.0);
    }

    #[test]
    fn ball_input_closed_form_f64() {
        check_ball::<f64>(1e-8);
    }

    #[test]
    fn ball_input_closed_form_f32() {
        check_ball::<f32>(1e-4);
    }

    #[test]
    fn infeasible_caps_fall_back_to_gain() {
        // target radius 1 - 0.9 = 0.1 is unreachable from x: fallback K_1 x, projected
        let mut u_max = [0.0f64; 2];
        u_max[0] = 0.1;
        let mut d = D::<f64>::new(1, 1, 1, InputBound::Box { u_max }).unwrap();
        d.set_vertex(0, &[1.0], &[1.0]).unwrap();
        d.push_set(Family::Dd, &[1.0], &[0.0], &[0.9]).unwrap();
        d.push_set(Family::Dd, &[0.25], &[-5.0], &[0.0]).unwrap();
        let x = [1.5];
        let mut solver = OnlineSolver::<f64, 4, 2, 4>::default();
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Dd, 0, &x));
        assert_eq!(sol.status, SocpStatus::NotStrictlyFeasible);
        assert_eq!(sol.u[0], -0.1); // K_1 x = -7.5 clipped into U
        assert!(sol.min_slack < 0.0);
        // the unconstrained variant is always solvable: s = 1.5 - 0.1
        let p = OnlineProblem::new(Family::Dd, 0, &x).with_tightening(Tightening::Unconstrained);
        let sol = solver.solve(&d, &p);
        assert_eq!(sol.status, SocpStatus::Solved);
        assert!((sol.s - 1.4).abs() < 1e-8);
        // age-aware radii: at x = 0.25 the design radius (c = 0.1) is unreachable
        // (s >= 0.15), scale 0 removes the tightening (c = 1)
        let x = [0.25];
        let p = OnlineProblem::new(Family::Dd, 0, &x);
        assert_eq!(solver.solve(&d, &p).status, SocpStatus::NotStrictlyFeasible);
        let p = p.with_tightening(Tightening::AgeScaled(0.0));
        let sol = solver.solve(&d, &p);
        assert_eq!(sol.status, SocpStatus::Solved);
        assert!((sol.s - 0.15).abs() < 1e-8, "{sol:?}");
        // the same state with full radius: c = 0.1, reachable (s = 0.05 <= 0.1)
        let p = OnlineProblem::new(Family::Dd, 0, &[0.15]);
        let sol = solver.solve(&d, &p);
        assert_eq!(sol.status, SocpStatus::Solved, "{sol:?}");
        assert!((sol.s - 0.05).abs() < 1e-8, "{sol:?}");
    }

    #[test]
    fn max_iter_cap_returns_fallback() {
        let d = scalar_design::<f64>(&[(1.0, 1.0), (2.0, 1.0)], 4.0, 10.0);
        let x = [0.2];
        let mut solver = OnlineSolver::<f64, 4, 2, 4>::new(SocpSettings::new().max_iter(2));
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Dd, 0, &x));
        assert_eq!(sol.status, SocpStatus::MaxIter);
        assert_eq!(sol.u[0], 0.0); // K_1 = 0
        assert!(sol.iterations <= 2);
    }

    /// Clarabel-like statuses: strict tolerances that floating point cannot meet end as
    /// `AlmostSolved` when the relaxed tolerance holds (the iterate is returned and meets
    /// (27)), and as `InsufficientProgress` or `MaxIter` (the fallback) when even the
    /// relaxed tolerance is unreachable. Closed form as in `check_scalar_cases`: two
    /// vertices, `s* = x/2 * 2 = 0.2` at `u = -0.3`.
    #[test]
    fn unreachable_tolerances_give_almost_solved_or_insufficient_progress() {
        let d = scalar_design::<f64>(&[(1.0, 1.0), (2.0, 1.0)], 4.0, 10.0);
        let x = [0.2];
        let strict = SocpSettings::<f64>::new()
            .tol_rel(1e-300)
            .tol_abs(1e-300)
            .tol_feas(1e-300)
            .max_iter(400);
        let mut solver = OnlineSolver::<f64, 4, 2, 4>::try_new(strict).unwrap();
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Dd, 0, &x));
        assert_eq!(sol.status, SocpStatus::AlmostSolved, "{sol:?}");
        assert!(sol.status.is_accepted() && !sol.status.is_optimal());
        assert!(!sol.status.used_fallback());
        assert!((sol.s - 0.2).abs() < 1e-7, "{sol:?}");
        assert!((sol.u[0] + 0.3).abs() < 1e-3, "{sol:?}");
        assert_eq!(sol.primal_residual, 0.0);
        assert!(sol.min_slack >= 0.0);
        // the relaxed tolerance held at the returned iterate
        assert!(
            sol.gap <= 1e-8 * 0.04 + 1e-14 && sol.dual_residual <= 1e-8,
            "{sol:?}"
        );
        // the relaxed tolerance unreachable too: no iterate is accepted
        let mut solver =
            OnlineSolver::<f64, 4, 2, 4>::try_new(strict.stall_tol_rel(1e-300)).unwrap();
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Dd, 0, &x));
        assert!(
            matches!(
                sol.status,
                SocpStatus::InsufficientProgress | SocpStatus::MaxIter
            ),
            "{sol:?}"
        );
        assert!(sol.status.used_fallback());
        assert_eq!(sol.u[0], 0.0); // K_1 = 0
        assert!(sol.iterations > 0 && sol.iterations <= 400);
        // with a cap far above the stall point, the stall is what ends it
        let mut solver =
            OnlineSolver::<f64, 4, 2, 4>::try_new(strict.stall_tol_rel(1e-300).max_iter(100_000))
                .unwrap();
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Dd, 0, &x));
        assert_eq!(sol.status, SocpStatus::InsufficientProgress, "{sol:?}");
        assert!(sol.iterations < 100_000);
    }

    /// The solution reports its own residuals: at a `Solved` result the gap and the dual
    /// residual meet the tolerances, the primal residual is 0, and the gap bounds the
    /// objective error against the closed form (`J(u) - J* <= gap`, weak duality, up to
    /// the dual residual). A fallback reports the violation of (27) at the fallback.
    #[test]
    fn solution_reports_residuals_and_gap() {
        let d = scalar_design::<f64>(&[(1.0, 1.0), (2.0, 1.0)], 4.0, 10.0);
        let x = [0.2];
        let st = SocpSettings::<f64>::new();
        let mut solver = OnlineSolver::<f64, 4, 2, 4>::try_new(st).unwrap();
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Dd, 0, &x));
        assert_eq!(sol.status, SocpStatus::Solved, "{sol:?}");
        let j_star = 0.2f64 * 0.2;
        assert!(
            sol.gap >= 0.0 && sol.gap <= st.tol_abs.max(st.tol_rel * 0.05),
            "{sol:?}"
        );
        assert!(sol.dual_residual <= st.tol_feas, "{sol:?}");
        assert_eq!(sol.primal_residual, 0.0);
        assert!(sol.objective() - j_star <= sol.gap + 1e-15, "{sol:?}");
        assert!(sol.iterations > 0);
        // no start: the fallback's violation of (27), no iterate
        let mut u_max = [0.0f64; 2];
        u_max[0] = 0.1;
        let mut d = D::<f64>::new(1, 1, 1, InputBound::Box { u_max }).unwrap();
        d.set_vertex(0, &[1.0], &[1.0]).unwrap();
        d.push_set(Family::Dd, &[1.0], &[0.0], &[0.9]).unwrap();
        d.push_set(Family::Dd, &[0.25], &[-5.0], &[0.0]).unwrap();
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Dd, 0, &[1.5]));
        assert_eq!(sol.status, SocpStatus::NotStrictlyFeasible);
        // u = -0.1: ||1.5 - 0.1|| = 1.4 against c = 0.1
        assert!((sol.primal_residual - 1.3).abs() < 1e-12, "{sol:?}");
        assert!(sol.gap.is_nan() && sol.dual_residual.is_nan() && sol.iterations == 0);
    }

    #[test]
    fn bad_input_is_reported_not_panicking() {
        let d = scalar_design::<f64>(&[(1.0, 1.0)], 1.0, 1.0);
        let mut solver = OnlineSolver::<f64, 4, 2, 4>::default();
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Dd, 7, &[0.1]));
        assert_eq!(sol.status, SocpStatus::InvalidInput);
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Dd, 0, &[f64::NAN]));
        assert_eq!(sol.status, SocpStatus::InvalidInput);
        assert_eq!(sol.u[0], 0.0);
        let sol = solver.solve(&d, &OnlineProblem::new(Family::Iod, 0, &[0.1]));
        assert_eq!(sol.status, SocpStatus::InvalidInput);
        let p = OnlineProblem::new(Family::Dd, 0, &[0.1])
            .with_tightening(Tightening::AgeScaled(f64::NAN));
        assert_eq!(solver.solve(&d, &p).status, SocpStatus::InvalidInput);
    }
}
