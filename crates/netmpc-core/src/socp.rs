//! The online problem, paper (25)-(27) in the well-posed form of THEORY-NOTES section 4.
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
//! below `tol_feas`. If it fails within half the iteration budget, the plain primal-dual
//! iteration with a residual-norm line search (monotone, slower) runs with the rest.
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

/// Solver settings (builder). Defaults, for scalar precision `eps = T::epsilon()`:
/// * `tol_rel = max(1e-10, 1000 eps)` (f64: 1e-10, f32: 1.2e-4): relative bound on the
///   surrogate duality gap `eta = -f'lambda` against `J = s^2`;
/// * `tol_abs = max(1e-14, 1e4 eps^2)` (f64: 1e-14, f32: 1.4e-10): absolute gap bound;
/// * `tol_feas = max(1e-9, 1000 eps)` (f64: 1e-9, f32: 1.2e-4): dual residual norm;
/// * `max_iter = 100`: fixed cap on primal-dual iterations over the whole solve (the
///   Mehrotra iteration gets half, the merit-function safeguard the rest);
/// * `mu = 10`: centring parameter of the safeguard iteration (`t = mu * #constraints / eta`;
///   Mehrotra chooses its own);
/// * `start_margin = 0.1`: relative slack of the initial `sigma` above `max_j q_j`;
/// * `stall_tol_rel = max(1e-8, 1e4 eps)` (f64: 1e-8, f32: 1.2e-3): if the line search
///   stalls (round-off, typically f32) at a point whose gap and dual residual are below
///   this (relative) tolerance, that point is returned as `Solved`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SocpSettings<T> {
    pub tol_rel: T,
    pub tol_abs: T,
    pub tol_feas: T,
    pub max_iter: u32,
    pub mu: T,
    pub start_margin: T,
    pub stall_tol_rel: T,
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
}

/// Which target radii `c_j` to impose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tightening<T> {
    /// `c_j = 1 - r_{k,j}` (paper (27), THEORY-NOTES section 3-4).
    Design,
    /// Age-aware, step 1.2.1.1: `c_j = 1 - r_{k,j} * scale` with `scale = a / h_d`.
    AgeScaled(T),
    /// No `c_j` rows (state outside every set): always feasible, uncertified.
    Unconstrained,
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
    /// Optimal to tolerance; constraints re-checked in the original form.
    Solved,
    /// Iteration cap reached; `u` is the fallback.
    MaxIter,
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
    /// `u` is the minimiser of (26)-(27).
    pub fn is_optimal(self) -> bool {
        self == SocpStatus::Solved
    }
    /// `u` is the fallback law, not the minimiser.
    pub fn used_fallback(self) -> bool {
        self != SocpStatus::Solved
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
}

impl<T: Float, const NU: usize> SocpSolution<T, NU> {
    /// `J = s^2` (paper (25)).
    pub fn objective(&self) -> T {
        self.s * self.s
    }
}

/// Preallocated per-solve data (no allocation per solve): for each vertex `a_j`, `M_j`,
/// the quadratic `q_j` and the bound `c_j^2`.
#[derive(Clone, Debug)]
pub struct SocpWorkspace<T, const NX: usize, const NU: usize, const NV: usize> {
    a: [[T; NX]; NV],
    mm: [[[T; NU]; NX]; NV],
    alpha: [T; NV],
    beta: [[T; NU]; NV],
    q: [[[T; NU]; NU]; NV],
    c2: [T; NV],
    // per Newton step
    w: [[T; NU]; NV],
    // primal-dual state
    fs: [T; NV],
    fc: [T; NV],
    lam_s: [T; NV],
    lam_c: [T; NV],
    dlam_s: [T; NV],
    dlam_c: [T; NV],
    lin: [T; NV],
    quad: [T; NV],
    rho_s: [T; NV],
    rho_c: [T; NV],
    ifs: [T; NV],
    ifc: [T; NV],
    v: [[T; NU]; NV],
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
            alpha: [z; NV],
            beta: [[z; NU]; NV],
            q: [[[z; NU]; NU]; NV],
            c2: [z; NV],
            w: [[z; NU]; NV],
            fs: [z; NV],
            fc: [z; NV],
            lam_s: [z; NV],
            lam_c: [z; NV],
            dlam_s: [z; NV],
            dlam_c: [z; NV],
            lin: [z; NV],
            quad: [z; NV],
            rho_s: [z; NV],
            rho_c: [z; NV],
            ifs: [z; NV],
            ifc: [z; NV],
            v: [[z; NU]; NV],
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

/// Problem dimensions of one solve.
#[derive(Clone, Copy)]
struct Dims {
    m: usize,
    l: usize,
    capped: bool,
}

impl<T: Float, const NX: usize, const NU: usize, const NV: usize> OnlineSolver<T, NX, NU, NV> {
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
        let scale = match p.tightening {
            Tightening::Design => Some(T::one()),
            Tightening::AgeScaled(s) => Some(s),
            Tightening::Unconstrained => None,
        };
        let bad_scale = matches!(scale, Some(s) if !(s >= T::zero()) || !s.is_finite());
        if !x_ok || p.target >= fam.len() || bad_scale {
            return SocpSolution {
                u: u_fb,
                s: T::nan(),
                min_slack: T::nan(),
                status: SocpStatus::InvalidInput,
                iterations: 0,
            };
        }
        let k = p.target;
        let dims = Dims {
            m,
            l,
            capped: scale.is_some(),
        };
        // --- per-call reduction: a_j = L_k' Phi_j x, M_j = L_k' G_j, q_j(u) ---
        let lt = fam.lt(k);
        let radii = fam.radii(k);
        let ws = &mut self.ws;
        let mut any_bad_cap = false;
        for j in 0..l {
            let mut v = [T::zero(); NX];
            linalg::mat_vec(d.phi(j), n, n, p.x, &mut v);
            linalg::upper_mat_vec(lt, n, &v, &mut ws.a[j]);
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
            ws.alpha[j] = linalg::dot(&ws.a[j], &ws.a[j], n);
            for c in 0..m {
                let mut b = T::zero();
                for r in 0..n {
                    b = b + ws.mm[j][r][c] * ws.a[j][r];
                }
                ws.beta[j][c] = b;
                for c2 in c..m {
                    let mut s = T::zero();
                    for r in 0..n {
                        s = s + ws.mm[j][r][c] * ws.mm[j][r][c2];
                    }
                    ws.q[j][c][c2] = s;
                    ws.q[j][c2][c] = s;
                }
            }
            if let Some(sc) = scale {
                let cj = T::one() - radii[j] * sc;
                if !(cj > T::zero()) {
                    any_bad_cap = true;
                }
                ws.c2[j] = cj * cj;
            }
        }
        let fallback = |ws: &SocpWorkspace<T, NX, NU, NV>, status, iterations| {
            let (s, slack) = evaluate_ws(ws, n, dims, &u_fb);
            SocpSolution {
                u: u_fb,
                s,
                min_slack: slack,
                status,
                iterations,
            }
        };
        if any_bad_cap {
            return fallback(ws, SocpStatus::NotStrictlyFeasible, 0);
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
            return fallback(ws, SocpStatus::NotStrictlyFeasible, 0);
        }
        let st = self.settings;
        // Mehrotra predictor-corrector with half the iteration budget; if it fails (rare),
        // the monotone merit-function variant with the rest of the budget.
        let st1 = SocpSettings {
            max_iter: st.max_iter / 2,
            ..st
        };
        let u = match pd_solve(ws, d.input(), dims, &st1, u) {
            Ok((u, iters)) => (u, iters),
            Err((_, it1)) => {
                let st2 = SocpSettings {
                    max_iter: st.max_iter.saturating_sub(it1),
                    ..st
                };
                match pd_solve_merit(ws, d.input(), dims, &st2, u) {
                    Ok((u, it2)) => (u, it1 + it2),
                    Err((status, it2)) => return fallback(ws, status, it1 + it2),
                }
            }
        };
        let (mut u, iters) = u;
        // --- final check in the original form, project into U ---
        d.project_input(&mut u);
        let (s, slack) = evaluate_ws(ws, n, dims, &u);
        if (dims.capped && !(slack >= T::zero())) || !s.is_finite() {
            return fallback(ws, SocpStatus::Fallback, iters);
        }
        SocpSolution {
            u,
            s,
            min_slack: slack,
            status: SocpStatus::Solved,
            iterations: iters,
        }
    }
}

/// `q_j(u) = alpha_j + 2 beta_j'u + u'Q_j u`.
#[inline]
fn qval<T: Float, const NX: usize, const NU: usize, const NV: usize>(
    ws: &SocpWorkspace<T, NX, NU, NV>,
    j: usize,
    m: usize,
    u: &[T; NU],
) -> T {
    let two = T::one() + T::one();
    let mut s = ws.alpha[j];
    for c in 0..m {
        let mut qu = T::zero();
        for c2 in 0..m {
            qu = qu + ws.q[j][c][c2] * u[c2];
        }
        s = s + u[c] * (two * ws.beta[j][c] + qu);
    }
    s
}

fn strictly_in_u<T: Float, const NU: usize>(b: &InputBound<T, NU>, m: usize, u: &[T; NU]) -> bool {
    match b {
        InputBound::Box { u_max } => (0..m).all(|c| u[c].abs() < u_max[c]),
        InputBound::Ball { radius } => linalg::dot(u, u, m) < *radius * *radius,
    }
}

fn strictly_capped<T: Float, const NX: usize, const NU: usize, const NV: usize>(
    ws: &SocpWorkspace<T, NX, NU, NV>,
    dims: Dims,
    u: &[T; NU],
) -> bool {
    !dims.capped || (0..dims.l).all(|j| qval(ws, j, dims.m, u) < ws.c2[j])
}

/// Primal-dual interior-point iteration (Boyd & Vandenberghe, Algorithm 11.2) on the QCQP
/// `min sigma` s.t. `f_i(z) <= 0`, `z = (u, sigma)`, from the strictly feasible `u`.
/// Returns the final `u` and the iteration count, or the failure status.
fn pd_solve<T: Float, const NX: usize, const NU: usize, const NV: usize>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    input: &InputBound<T, NU>,
    dims: Dims,
    st: &SocpSettings<T>,
    u0: [T; NU],
) -> Result<([T; NU], u32), (SocpStatus, u32)> {
    let (m, l) = (dims.m, dims.l);
    let zero = T::zero();
    let one = T::one();
    let two = one + one;
    let is_box = matches!(input, InputBound::Box { .. });
    let (ub, r2) = match input {
        InputBound::Box { u_max } => (*u_max, zero),
        InputBound::Ball { radius } => ([zero; NU], *radius * *radius),
    };
    let ncon = T::from(l + if dims.capped { l } else { 0 } + if is_box { 2 * m } else { 1 })
        .unwrap_or(one);
    let mut u = u0;
    let mut qmax = zero;
    for j in 0..l {
        qmax = qmax.max(qval(ws, j, m, &u));
    }
    let tiny = T::min_positive_value().sqrt().max(st.tol_abs);
    let mut sigma = qmax + st.start_margin * qmax + tiny;
    // central-path start lambda_i = 1 / (t0 (-f_i)), with t0 = sum_j 1/(-f_soc,j) so that
    // sum_j lambda_soc,j = 1 (the sigma row of the dual residual vanishes)
    let (mut lhi, mut llo) = ([zero; NU], [zero; NU]);
    let mut lb = zero;
    eval_f(ws, dims, &u, sigma);
    let mut t0 = zero;
    for j in 0..l {
        t0 = t0 + one / -ws.fs[j];
    }
    for j in 0..l {
        ws.lam_s[j] = one / (t0 * -ws.fs[j]);
        ws.lam_c[j] = if dims.capped {
            one / (t0 * -ws.fc[j])
        } else {
            zero
        };
    }
    if is_box {
        for c in 0..m {
            lhi[c] = one / (t0 * (ub[c] - u[c]));
            llo[c] = one / (t0 * (ub[c] + u[c]));
        }
    } else {
        lb = one / (t0 * (r2 - linalg::dot(&u, &u, m)));
    }
    let half = T::from(0.5).unwrap_or(one);
    let mut iters = 0u32;
    loop {
        // --- residuals at the current point ---
        let mut eta = zero;
        let mut rd = [zero; NU];
        let mut rds = one;
        for j in 0..l {
            eta = eta - ws.lam_s[j] * ws.fs[j];
            rds = rds - ws.lam_s[j];
            let lsum = ws.lam_s[j] + ws.lam_c[j];
            if dims.capped {
                eta = eta - ws.lam_c[j] * ws.fc[j];
            }
            for c in 0..m {
                rd[c] = rd[c] + lsum * ws.w[j][c];
            }
        }
        let uu = linalg::dot(&u, &u, m);
        if is_box {
            for c in 0..m {
                rd[c] = rd[c] + lhi[c] - llo[c];
                eta = eta + lhi[c] * (ub[c] - u[c]) + llo[c] * (ub[c] + u[c]);
            }
        } else {
            for c in 0..m {
                rd[c] = rd[c] + two * lb * u[c];
            }
            eta = eta + lb * (r2 - uu);
        }
        let rdual2 = linalg::dot(&rd, &rd, m) + rds * rds;
        let gap_tol = st.tol_abs.max(st.tol_rel * sigma);
        if eta <= gap_tol && rdual2 <= st.tol_feas * st.tol_feas {
            return Ok((u, iters));
        }
        if iters >= st.max_iter {
            return Err((SocpStatus::MaxIter, iters));
        }
        iters += 1;
        // --- Newton matrix H = sum lambda_i hess f_i + sum (lambda_i / -f_i) a_i a_i' ---
        let mut huu = [[zero; NU]; NU];
        let mut hus = [zero; NU];
        let mut hss = zero;
        for j in 0..l {
            let ds = ws.lam_s[j] * ws.ifs[j];
            let mut dww = ds;
            let mut lq = ws.lam_s[j];
            hss = hss + ds;
            if dims.capped {
                dww = dww + ws.lam_c[j] * ws.ifc[j];
                lq = lq + ws.lam_c[j];
            }
            for c in 0..m {
                let wc = ws.w[j][c];
                hus[c] = hus[c] - ds * wc;
                for c2 in c..m {
                    huu[c][c2] = huu[c][c2] + dww * wc * ws.w[j][c2] + two * lq * ws.q[j][c][c2];
                }
            }
        }
        let (mut nh, mut nl) = ([one; NU], [one; NU]);
        let nb = r2 - uu;
        if is_box {
            for c in 0..m {
                nh[c] = ub[c] - u[c];
                nl[c] = ub[c] + u[c];
                huu[c][c] = huu[c][c] + lhi[c] / nh[c] + llo[c] / nl[c];
            }
        } else {
            let db = lb / nb;
            for c in 0..m {
                for c2 in c..m {
                    huu[c][c2] = huu[c][c2] + (two * two) * db * u[c] * u[c2];
                }
                huu[c][c] = huu[c][c] + two * lb;
            }
        }
        // Schur complement on sigma, factored once for both solves
        let ihss = one / hss;
        let mut sch = [[zero; NU]; NU];
        for c in 0..m {
            for c2 in c..m {
                let v = huu[c][c2] - hus[c] * hus[c2] * ihss;
                sch[c][c2] = v;
                sch[c2][c] = v;
            }
        }
        let mut lsch = [[zero; NU]; NU];
        if linalg::cholesky(&sch, m, &mut lsch).is_err() {
            return Err((SocpStatus::MaxIter, iters));
        }
        // reduced solve for RHS weights rho_i (constraint i contributes a_i rho_i / ... ):
        // H dz = -(grad f0 + sum a_i rho_i), rho_i = (1/t + kappa_i) / (-f_i)
        let solve = |gu: &[T; NU], gs: T| -> ([T; NU], T) {
            let mut rhs = [zero; NU];
            for c in 0..m {
                rhs[c] = -gu[c] + hus[c] * gs * ihss;
            }
            let mut y = [zero; NU];
            let mut du = [zero; NU];
            linalg::solve_lower(&lsch, m, &rhs, &mut y);
            linalg::solve_lower_transpose(&lsch, m, &y, &mut du);
            let dsg = (-gs - linalg::dot(&hus, &du, m)) * ihss;
            (du, dsg)
        };
        // --- predictor (affine) step: rho = 0 ---
        let (du_a, ds_a) = solve(&[zero; NU], one);
        let mut s_a = one;
        for j in 0..l {
            let lin = linalg::dot(&ws.w[j], &du_a, m);
            ws.lin[j] = lin;
            let ad = lin - ds_a;
            let dl = -ws.lam_s[j] + ws.lam_s[j] * ws.ifs[j] * ad;
            ws.dlam_s[j] = dl;
            if dl < zero {
                s_a = s_a.min(-ws.lam_s[j] / dl);
            }
            if ad > zero {
                s_a = s_a.min(-ws.fs[j] / ad);
            }
            if dims.capped {
                let dl = -ws.lam_c[j] + ws.lam_c[j] * ws.ifc[j] * lin;
                ws.dlam_c[j] = dl;
                if dl < zero {
                    s_a = s_a.min(-ws.lam_c[j] / dl);
                }
                if lin > zero {
                    s_a = s_a.min(-ws.fc[j] / lin);
                }
            }
        }
        let (mut dhi_a, mut dlo_a) = ([zero; NU], [zero; NU]);
        let mut dlb_a = zero;
        let udu_a = linalg::dot(&u, &du_a, m);
        if is_box {
            for c in 0..m {
                dhi_a[c] = -lhi[c] + lhi[c] / nh[c] * du_a[c];
                dlo_a[c] = -llo[c] - llo[c] / nl[c] * du_a[c];
                for (lam, dl) in [(lhi[c], dhi_a[c]), (llo[c], dlo_a[c])] {
                    if dl < zero {
                        s_a = s_a.min(-lam / dl);
                    }
                }
                if du_a[c] > zero {
                    s_a = s_a.min(nh[c] / du_a[c]);
                } else if du_a[c] < zero {
                    s_a = s_a.min(-nl[c] / du_a[c]);
                }
            }
        } else {
            dlb_a = -lb + lb / nb * two * udu_a;
            if dlb_a < zero {
                s_a = s_a.min(-lb / dlb_a);
            }
        }
        // affine gap (linearised constraints)
        let mut eta_a = zero;
        for j in 0..l {
            let ad = ws.lin[j] - ds_a;
            eta_a = eta_a + (ws.lam_s[j] + s_a * ws.dlam_s[j]) * (-ws.fs[j] - s_a * ad);
            if dims.capped {
                eta_a = eta_a + (ws.lam_c[j] + s_a * ws.dlam_c[j]) * (-ws.fc[j] - s_a * ws.lin[j]);
            }
        }
        if is_box {
            for c in 0..m {
                eta_a = eta_a + (lhi[c] + s_a * dhi_a[c]) * (nh[c] - s_a * du_a[c]);
                eta_a = eta_a + (llo[c] + s_a * dlo_a[c]) * (nl[c] + s_a * du_a[c]);
            }
        } else {
            eta_a = eta_a + (lb + s_a * dlb_a) * (nb - s_a * two * udu_a);
        }
        let ratio = (eta_a / eta).max(zero).min(one);
        let centring = ratio * ratio * ratio;
        let it = centring * eta / ncon;
        // --- corrector: rho_i = (1/t + kappa_i) / (-f_i), kappa_i = dlam_aff a_i'dz_aff ---
        let mut gu = [zero; NU];
        let mut gs = one;
        for j in 0..l {
            let ks = ws.dlam_s[j] * (ws.lin[j] - ds_a);
            let rs = (it + ks) * ws.ifs[j];
            ws.rho_s[j] = rs;
            gs = gs - rs;
            let mut rw = rs;
            if dims.capped {
                let kc = ws.dlam_c[j] * ws.lin[j];
                let rc = (it + kc) * ws.ifc[j];
                ws.rho_c[j] = rc;
                rw = rw + rc;
            }
            for c in 0..m {
                gu[c] = gu[c] + rw * ws.w[j][c];
            }
        }
        let (mut rhi, mut rlo) = ([zero; NU], [zero; NU]);
        let mut rb = zero;
        if is_box {
            for c in 0..m {
                rhi[c] = (it + dhi_a[c] * du_a[c]) / nh[c];
                rlo[c] = (it - dlo_a[c] * du_a[c]) / nl[c];
                gu[c] = gu[c] + rhi[c] - rlo[c];
            }
        } else {
            rb = (it + dlb_a * two * udu_a) / nb;
            for c in 0..m {
                gu[c] = gu[c] + two * u[c] * rb;
            }
        }
        let (du, ds_) = solve(&gu, gs);
        if !ds_.is_finite() || du[..m].iter().any(|v| !v.is_finite()) {
            return Err((SocpStatus::MaxIter, iters));
        }
        // --- dual direction and the largest step keeping lambda >= 0 ---
        let mut smax = one;
        for j in 0..l {
            let mut lin = zero;
            let mut quad = zero;
            for c in 0..m {
                let mut v = zero;
                for c2 in 0..m {
                    v = v + ws.q[j][c][c2] * du[c2];
                }
                lin = lin + ws.w[j][c] * du[c];
                quad = quad + du[c] * v;
            }
            ws.lin[j] = lin;
            ws.quad[j] = quad;
            let dl = -ws.lam_s[j] + ws.rho_s[j] + ws.lam_s[j] * ws.ifs[j] * (lin - ds_);
            ws.dlam_s[j] = dl;
            if dl < zero {
                smax = smax.min(-ws.lam_s[j] / dl);
            }
            if dims.capped {
                let dl = -ws.lam_c[j] + ws.rho_c[j] + ws.lam_c[j] * ws.ifc[j] * lin;
                ws.dlam_c[j] = dl;
                if dl < zero {
                    smax = smax.min(-ws.lam_c[j] / dl);
                }
            }
        }
        let (mut dhi, mut dlo) = ([zero; NU], [zero; NU]);
        let mut dlb = zero;
        if is_box {
            for c in 0..m {
                dhi[c] = -lhi[c] + rhi[c] + lhi[c] / nh[c] * du[c];
                dlo[c] = -llo[c] + rlo[c] - llo[c] / nl[c] * du[c];
                if dhi[c] < zero {
                    smax = smax.min(-lhi[c] / dhi[c]);
                }
                if dlo[c] < zero {
                    smax = smax.min(-llo[c] / dlo[c]);
                }
            }
        } else {
            dlb = -lb + rb + lb / nb * two * linalg::dot(&u, &du, m);
            if dlb < zero {
                smax = smax.min(-lb / dlb);
            }
        }
        // --- backtracking on strict feasibility of the caps and U; sigma is then lifted
        // to keep every SOC row strictly feasible (sigma is an epigraph variable, so a
        // larger sigma is always feasible): the curvature of q_j cannot block the step ---
        let mut s = T::from(0.99).unwrap_or(one) * smax;
        let mut accepted = false;
        let mut min_slack = T::infinity();
        for j in 0..l {
            min_slack = min_slack.min(-ws.fs[j]);
        }
        let mut sigma_new = sigma;
        for _ in 0..40 {
            if trial_ok(ws, dims, &ub, r2, is_box, &u, &du, ds_, s, false) {
                let mut qn = T::neg_infinity();
                for j in 0..l {
                    qn = qn.max(ws.fs[j] + sigma + s * ws.lin[j] + s * s * ws.quad[j]);
                }
                let floor =
                    qn + min_slack * T::from(0.01).unwrap_or(zero) + qn.abs() * T::epsilon();
                sigma_new = (sigma + s * ds_).max(floor);
                accepted = true;
                break;
            }
            s = s * half;
        }
        if !accepted || !(s > T::epsilon()) {
            // stalled (round-off): accept the current point if already accurate enough
            if eta <= st.tol_abs.max(st.stall_tol_rel * sigma)
                && rdual2 <= st.stall_tol_rel * st.stall_tol_rel
            {
                return Ok((u, iters));
            }
            return Err((SocpStatus::MaxIter, iters));
        }
        for c in 0..m {
            u[c] = u[c] + s * du[c];
        }
        sigma = sigma_new;
        for j in 0..l {
            ws.lam_s[j] = ws.lam_s[j] + s * ws.dlam_s[j];
            if dims.capped {
                ws.lam_c[j] = ws.lam_c[j] + s * ws.dlam_c[j];
            }
        }
        if is_box {
            for c in 0..m {
                lhi[c] = lhi[c] + s * dhi[c];
                llo[c] = llo[c] + s * dlo[c];
            }
        } else {
            lb = lb + s * dlb;
        }
        eval_f(ws, dims, &u, sigma);
    }
}

/// Safeguard: the plain primal-dual interior-point iteration (Boyd & Vandenberghe,
/// Algorithm 11.2, residual-norm line search), run when the Mehrotra iteration fails.
/// Same problem on the QCQP
/// `min sigma` s.t. `f_i(z) <= 0`, `z = (u, sigma)`, from the strictly feasible `u`.
/// Returns the final `u` and the iteration count, or the failure status.
fn pd_solve_merit<T: Float, const NX: usize, const NU: usize, const NV: usize>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    input: &InputBound<T, NU>,
    dims: Dims,
    st: &SocpSettings<T>,
    u0: [T; NU],
) -> Result<([T; NU], u32), (SocpStatus, u32)> {
    let (m, l) = (dims.m, dims.l);
    let zero = T::zero();
    let one = T::one();
    let two = one + one;
    let is_box = matches!(input, InputBound::Box { .. });
    let (ub, r2) = match input {
        InputBound::Box { u_max } => (*u_max, zero),
        InputBound::Ball { radius } => ([zero; NU], *radius * *radius),
    };
    let ncon = T::from(l + if dims.capped { l } else { 0 } + if is_box { 2 * m } else { 1 })
        .unwrap_or(one);
    let mut u = u0;
    let mut qmax = zero;
    for j in 0..l {
        qmax = qmax.max(qval(ws, j, m, &u));
    }
    let tiny = T::min_positive_value().sqrt().max(st.tol_abs);
    let mut sigma = qmax + st.start_margin * qmax + tiny;
    // central-path start lambda_i = 1 / (t0 (-f_i)), with t0 = sum_j 1/(-f_soc,j) so that
    // sum_j lambda_soc,j = 1 (the sigma row of the dual residual vanishes)
    let (mut lhi, mut llo) = ([zero; NU], [zero; NU]);
    let mut lb = zero;
    eval_f(ws, dims, &u, sigma);
    let mut t0 = zero;
    for j in 0..l {
        t0 = t0 + one / -ws.fs[j];
    }
    for j in 0..l {
        ws.lam_s[j] = one / (t0 * -ws.fs[j]);
        ws.lam_c[j] = if dims.capped {
            one / (t0 * -ws.fc[j])
        } else {
            zero
        };
    }
    if is_box {
        for c in 0..m {
            lhi[c] = one / (t0 * (ub[c] - u[c]));
            llo[c] = one / (t0 * (ub[c] + u[c]));
        }
    } else {
        lb = one / (t0 * (r2 - linalg::dot(&u, &u, m)));
    }
    let half = T::from(0.5).unwrap_or(one);
    let ls_alpha = T::from(0.01).unwrap_or(zero);
    let mut iters = 0u32;
    loop {
        // --- residuals at the current point ---
        let mut eta = zero;
        let mut rd = [zero; NU];
        let mut rds = one;
        for j in 0..l {
            eta = eta - ws.lam_s[j] * ws.fs[j];
            rds = rds - ws.lam_s[j];
            let lsum = ws.lam_s[j] + ws.lam_c[j];
            if dims.capped {
                eta = eta - ws.lam_c[j] * ws.fc[j];
            }
            for c in 0..m {
                rd[c] = rd[c] + lsum * ws.w[j][c];
            }
        }
        let uu = linalg::dot(&u, &u, m);
        if is_box {
            for c in 0..m {
                rd[c] = rd[c] + lhi[c] - llo[c];
                eta = eta + lhi[c] * (ub[c] - u[c]) + llo[c] * (ub[c] + u[c]);
            }
        } else {
            for c in 0..m {
                rd[c] = rd[c] + two * lb * u[c];
            }
            eta = eta + lb * (r2 - uu);
        }
        let rdual2 = linalg::dot(&rd, &rd, m) + rds * rds;
        let gap_tol = st.tol_abs.max(st.tol_rel * sigma);
        if eta <= gap_tol && rdual2 <= st.tol_feas * st.tol_feas {
            return Ok((u, iters));
        }
        if iters >= st.max_iter {
            return Err((SocpStatus::MaxIter, iters));
        }
        iters += 1;
        let t = st.mu * ncon / eta;
        let it = one / t;
        // --- Newton system (reduced): H dz = -g ---
        let mut huu = [[zero; NU]; NU];
        let mut hus = [zero; NU];
        let mut hss = zero;
        let mut g = [zero; NU];
        let mut gs = one;
        let mut rcent2 = zero;
        for j in 0..l {
            let ns = -ws.fs[j];
            let ds = ws.lam_s[j] / ns;
            let rc = ws.lam_s[j] * ns - it;
            rcent2 = rcent2 + rc * rc;
            let mut dww = ds;
            let mut gw = it / ns;
            let mut lq = ws.lam_s[j];
            gs = gs - it / ns;
            hss = hss + ds;
            if dims.capped {
                let nc = -ws.fc[j];
                let dc = ws.lam_c[j] / nc;
                let rc = ws.lam_c[j] * nc - it;
                rcent2 = rcent2 + rc * rc;
                dww = dww + dc;
                gw = gw + it / nc;
                lq = lq + ws.lam_c[j];
            }
            for c in 0..m {
                let wc = ws.w[j][c];
                hus[c] = hus[c] - ds * wc;
                g[c] = g[c] + gw * wc;
                for c2 in c..m {
                    huu[c][c2] = huu[c][c2] + dww * wc * ws.w[j][c2] + two * lq * ws.q[j][c][c2];
                }
            }
        }
        if is_box {
            for c in 0..m {
                let (nh, nl) = (ub[c] - u[c], ub[c] + u[c]);
                huu[c][c] = huu[c][c] + lhi[c] / nh + llo[c] / nl;
                g[c] = g[c] + it / nh - it / nl;
                let (r1, r2c) = (lhi[c] * nh - it, llo[c] * nl - it);
                rcent2 = rcent2 + r1 * r1 + r2c * r2c;
            }
        } else {
            let nb = r2 - uu;
            let db = lb / nb;
            for c in 0..m {
                g[c] = g[c] + two * u[c] * it / nb;
                for c2 in c..m {
                    huu[c][c2] = huu[c][c2] + (two * two) * db * u[c] * u[c2];
                }
                huu[c][c] = huu[c][c] + two * lb;
            }
            let rc = lb * nb - it;
            rcent2 = rcent2 + rc * rc;
        }
        let ihss = one / hss;
        let mut sch = [[zero; NU]; NU];
        let mut du = [zero; NU];
        for c in 0..m {
            for c2 in c..m {
                let v = huu[c][c2] - hus[c] * hus[c2] * ihss;
                sch[c][c2] = v;
                sch[c2][c] = v;
            }
            du[c] = -g[c] + hus[c] * gs * ihss;
        }
        if linalg::spd_solve_in_place(&mut sch, m, &mut du).is_err() {
            return Err((SocpStatus::MaxIter, iters));
        }
        let ds_ = (-gs - linalg::dot(&hus, &du, m)) * ihss;
        if !ds_.is_finite() {
            return Err((SocpStatus::MaxIter, iters));
        }
        // --- dual direction and the largest step keeping lambda >= 0 ---
        let mut smax = one;
        for j in 0..l {
            let mut lin = zero;
            let mut quad = zero;
            for c in 0..m {
                let mut v = zero;
                for c2 in 0..m {
                    v = v + ws.q[j][c][c2] * du[c2];
                }
                ws.v[j][c] = v;
                lin = lin + ws.w[j][c] * du[c];
                quad = quad + du[c] * v;
            }
            ws.lin[j] = lin;
            ws.quad[j] = quad;
            let ns = -ws.fs[j];
            let dl = -ws.lam_s[j] + it / ns + ws.lam_s[j] / ns * (lin - ds_);
            ws.dlam_s[j] = dl;
            if dl < zero {
                smax = smax.min(-ws.lam_s[j] / dl);
            }
            if dims.capped {
                let nc = -ws.fc[j];
                let dl = -ws.lam_c[j] + it / nc + ws.lam_c[j] / nc * lin;
                ws.dlam_c[j] = dl;
                if dl < zero {
                    smax = smax.min(-ws.lam_c[j] / dl);
                }
            }
        }
        let (mut dhi, mut dlo) = ([zero; NU], [zero; NU]);
        let mut dlb = zero;
        if is_box {
            for c in 0..m {
                let (nh, nl) = (ub[c] - u[c], ub[c] + u[c]);
                dhi[c] = -lhi[c] + it / nh + lhi[c] / nh * du[c];
                dlo[c] = -llo[c] + it / nl - llo[c] / nl * du[c];
                if dhi[c] < zero {
                    smax = smax.min(-lhi[c] / dhi[c]);
                }
                if dlo[c] < zero {
                    smax = smax.min(-llo[c] / dlo[c]);
                }
            }
        } else {
            let nb = r2 - uu;
            dlb = -lb + it / nb + lb / nb * two * linalg::dot(&u, &du, m);
            if dlb < zero {
                smax = smax.min(-lb / dlb);
            }
        }
        // --- backtracking: strict feasibility, then residual decrease ---
        let r0 = (rdual2 + rcent2).sqrt();
        let mut s = T::from(0.99).unwrap_or(one) * smax;
        let mut accepted = false;
        for _ in 0..40 {
            if trial_ok(ws, dims, &ub, r2, is_box, &u, &du, ds_, s, true)
                && trial_residual(
                    ws, dims, &ub, r2, is_box, &u, &du, s, it, &lhi, &llo, lb, &dhi, &dlo, dlb,
                ) <= (one - ls_alpha * s) * r0
            {
                accepted = true;
                break;
            }
            s = s * half;
        }
        if !accepted {
            // stalled (round-off): accept the current point if already accurate enough
            if eta <= st.tol_abs.max(st.stall_tol_rel * sigma)
                && rdual2 <= st.stall_tol_rel * st.stall_tol_rel
            {
                return Ok((u, iters));
            }
            return Err((SocpStatus::MaxIter, iters));
        }
        for c in 0..m {
            u[c] = u[c] + s * du[c];
        }
        sigma = sigma + s * ds_;
        for j in 0..l {
            ws.lam_s[j] = ws.lam_s[j] + s * ws.dlam_s[j];
            if dims.capped {
                ws.lam_c[j] = ws.lam_c[j] + s * ws.dlam_c[j];
            }
        }
        if is_box {
            for c in 0..m {
                lhi[c] = lhi[c] + s * dhi[c];
                llo[c] = llo[c] + s * dlo[c];
            }
        } else {
            lb = lb + s * dlb;
        }
        eval_f(ws, dims, &u, sigma);
    }
}

/// `f_soc,j = q_j(u) - sigma`, `f_cap,j = q_j(u) - c_j^2` and `w_j = grad q_j(u)`.
fn eval_f<T: Float, const NX: usize, const NU: usize, const NV: usize>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    dims: Dims,
    u: &[T; NU],
    sigma: T,
) {
    let two = T::one() + T::one();
    for j in 0..dims.l {
        let mut q = ws.alpha[j];
        for c in 0..dims.m {
            let mut qu = T::zero();
            for c2 in 0..dims.m {
                qu = qu + ws.q[j][c][c2] * u[c2];
            }
            ws.w[j][c] = two * (ws.beta[j][c] + qu);
            q = q + u[c] * (two * ws.beta[j][c] + qu);
        }
        ws.fs[j] = q - sigma;
        ws.fc[j] = if dims.capped { q - ws.c2[j] } else { -T::one() };
        ws.ifs[j] = T::one() / -ws.fs[j];
        ws.ifc[j] = T::one() / -ws.fc[j];
    }
}

/// Strict feasibility of `(u + s du, sigma + s dsigma)`, with `q_j` along the line as the
/// quadratic `q_j + s lin_j + s^2 quad_j` (current `f` in the workspace).
#[allow(clippy::too_many_arguments)]
fn trial_ok<T: Float, const NX: usize, const NU: usize, const NV: usize>(
    ws: &SocpWorkspace<T, NX, NU, NV>,
    dims: Dims,
    ub: &[T; NU],
    r2: T,
    is_box: bool,
    u: &[T; NU],
    du: &[T; NU],
    dsigma: T,
    s: T,
    check_soc: bool,
) -> bool {
    let m = dims.m;
    if is_box {
        for c in 0..m {
            let v = u[c] + s * du[c];
            if !(v < ub[c] && v > -ub[c]) {
                return false;
            }
        }
    } else {
        let mut nn = T::zero();
        for c in 0..m {
            let v = u[c] + s * du[c];
            nn = nn + v * v;
        }
        if !(nn < r2) {
            return false;
        }
    }
    for j in 0..dims.l {
        let dq = s * ws.lin[j] + s * s * ws.quad[j];
        if check_soc && !(ws.fs[j] + dq - s * dsigma < T::zero()) {
            return false;
        }
        if dims.capped && !(ws.fc[j] + dq < T::zero()) {
            return false;
        }
    }
    true
}

/// `||r_t||` (dual and centrality residuals) at step `s` along the primal-dual direction.
#[allow(clippy::too_many_arguments)]
fn trial_residual<T: Float, const NX: usize, const NU: usize, const NV: usize>(
    ws: &SocpWorkspace<T, NX, NU, NV>,
    dims: Dims,
    ub: &[T; NU],
    r2: T,
    is_box: bool,
    u: &[T; NU],
    du: &[T; NU],
    s: T,
    it: T,
    lhi: &[T; NU],
    llo: &[T; NU],
    lb: T,
    dhi: &[T; NU],
    dlo: &[T; NU],
    dlb: T,
) -> T {
    let m = dims.m;
    let two = T::one() + T::one();
    let mut rd = [T::zero(); NU];
    let mut rds = T::one();
    let mut rc2 = T::zero();
    // sigma moves by s * dsigma; recover it from f_s along the line
    for j in 0..dims.l {
        let dq = s * ws.lin[j] + s * s * ws.quad[j];
        let ls = ws.lam_s[j] + s * ws.dlam_s[j];
        rds = rds - ls;
        let mut lsum = ls;
        // f_s(s) = f_s + dq - s dsigma: dsigma enters via lin/f bookkeeping in trial_ok;
        // here the centrality uses the same expression
        let fs = ws.fs[j] + dq - s * ws.dsig;
        let rc = -ls * fs - it;
        rc2 = rc2 + rc * rc;
        if dims.capped {
            let lc = ws.lam_c[j] + s * ws.dlam_c[j];
            lsum = lsum + lc;
            let rc = -lc * (ws.fc[j] + dq) - it;
            rc2 = rc2 + rc * rc;
        }
        for c in 0..m {
            rd[c] = rd[c] + lsum * (ws.w[j][c] + two * s * ws.v[j][c]);
        }
    }
    if is_box {
        for c in 0..m {
            let v = u[c] + s * du[c];
            let (h, lo) = (lhi[c] + s * dhi[c], llo[c] + s * dlo[c]);
            rd[c] = rd[c] + h - lo;
            let (a, b) = (h * (ub[c] - v) - it, lo * (ub[c] + v) - it);
            rc2 = rc2 + a * a + b * b;
        }
    } else {
        let mut nn = T::zero();
        let lbs = lb + s * dlb;
        for c in 0..m {
            let v = u[c] + s * du[c];
            nn = nn + v * v;
            rd[c] = rd[c] + two * lbs * v;
        }
        let rc = lbs * (r2 - nn) - it;
        rc2 = rc2 + rc * rc;
    }
    (linalg::dot(&rd, &rd, m) + rds * rds + rc2).sqrt()
}

/// `(max_j ||a_j + M_j u||, min_j (c_j - ||a_j + M_j u||))` in the original form.
fn evaluate_ws<T: Float, const NX: usize, const NU: usize, const NV: usize>(
    ws: &SocpWorkspace<T, NX, NU, NV>,
    n: usize,
    dims: Dims,
    u: &[T; NU],
) -> (T, T) {
    let mut smax = T::zero();
    let mut slack = T::infinity();
    for j in 0..dims.l {
        let mut nrm2 = T::zero();
        for r in 0..n {
            let mut y = ws.a[j][r];
            for c in 0..dims.m {
                y = y + ws.mm[j][r][c] * u[c];
            }
            nrm2 = nrm2 + y * y;
        }
        let nrm = nrm2.sqrt();
        if !(nrm <= smax) {
            smax = nrm;
        }
        if dims.capped {
            let sl = ws.c2[j].sqrt() - nrm;
            if !(sl >= slack) {
                slack = sl;
            }
        }
    }
    (smax, slack)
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
        let mut v = [T::zero(); NX];
        let mut gu = [T::zero(); NX];
        linalg::mat_vec(d.phi(j), n, n, x, &mut v);
        linalg::mat_vec(d.g(j), n, m, u, &mut gu);
        for r in 0..n {
            v[r] = v[r] + gu[r];
        }
        let mut y = [T::zero(); NX];
        linalg::upper_mat_vec(fam.lt(k), n, &v, &mut y);
        let nrm = linalg::dot(&y, &y, n).sqrt();
        smax = smax.max(nrm);
        let c = match tightening {
            Tightening::Design => Some(T::one() - fam.radii(k)[j]),
            Tightening::AgeScaled(sc) => Some(T::one() - fam.radii(k)[j] * sc),
            Tightening::Unconstrained => None,
        };
        if let Some(c) = c {
            slack = slack.min(c - nrm);
        }
    }
    Some((smax, slack))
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
