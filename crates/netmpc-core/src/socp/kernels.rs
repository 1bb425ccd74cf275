//! Dense kernels of the online solver: evaluating the quadratic constraints, strict
//! feasibility tests, line-search trials and the final check in the original form.
// Dense kernels index several arrays over runtime dimensions, and `!(a <= b)` is used on
// purpose so that NaN counts as a failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
use super::*;
use crate::linalg;
use num_traits::Float;

/// `a.min(b)` for an `a` that is not NaN, in one comparison: a NaN `b` is ignored, as
/// [`Float::min`] does (the running minima of the ratio tests start at 1 or `+inf` and stay
/// numbers). `Float::min` also checks `a` for NaN, which costs several instructions per
/// call in the per-vertex loops.
#[inline(always)]
pub(super) fn min_nn<T: Float>(a: T, b: T) -> T {
    if b < a {
        b
    } else {
        a
    }
}

/// `a.max(b)` for an `a` that is not NaN (see [`min_nn`]).
#[inline(always)]
pub(super) fn max_nn<T: Float>(a: T, b: T) -> T {
    if b > a {
        b
    } else {
        a
    }
}

/// `q_j(u) = alpha_j + 2 beta_j'u + u'Q_j u`.
#[inline]
pub(super) fn qval<T: Float, const NX: usize, const NU: usize, const NV: usize>(
    ws: &SocpWorkspace<T, NX, NU, NV>,
    j: usize,
    m: usize,
    u: &[T; NU],
) -> T {
    let two = T::one() + T::one();
    let mut s = ws.r[j].alpha;
    for c in 0..m {
        let mut qu = T::zero();
        for c2 in 0..m {
            qu = qu + ws.r[j].q[c][c2] * u[c2];
        }
        s = s + u[c] * (two * ws.r[j].beta[c] + qu);
    }
    s
}

/// `max(0, max_{j < l} q_j(u))` over the first `l` rows (`Float::max`: a NaN `q_j` is
/// skipped).
pub(super) fn qmax<T: Float, const NX: usize, const NU: usize, const NV: usize>(
    ws: &SocpWorkspace<T, NX, NU, NV>,
    l: usize,
    m: usize,
    u: &[T; NU],
) -> T {
    let mut q = T::zero();
    for j in 0..l {
        q = q.max(qval(ws, j, m, u));
    }
    q
}

pub(super) fn strictly_in_u<T: Float, const NU: usize>(
    b: &InputBound<T, NU>,
    m: usize,
    u: &[T; NU],
) -> bool {
    match b {
        InputBound::Box { u_max } => (0..m).all(|c| u[c].abs() < u_max[c]),
        InputBound::Ball { radius } => linalg::dot(u, u, m) < *radius * *radius,
    }
}

pub(super) fn strictly_capped<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &SocpWorkspace<T, NX, NU, NV>,
    dims: Dims<MC, NC>,
    u: &[T; NU],
) -> bool {
    !dims.capped || (0..dims.l::<NV>()).all(|j| qval(ws, j, dims.m(), u) < ws.r[j].c2)
}

/// `f_soc,j = q_j(u) - sigma`, `f_cap,j = q_j(u) - c_j^2`, `w_j = grad q_j(u)` and
/// `1 / -f` of one vertex.
#[inline(always)]
fn eval_row<T: Float, const NU: usize, const MC: usize, const NC: usize>(
    r: &mut VertexRow<T, NU>,
    dims: Dims<MC, NC>,
    u: &[T; NU],
    sigma: T,
) {
    let two = T::one() + T::one();
    let m = dims.m();
    let mut q = r.alpha;
    for c in 0..m {
        let mut qu = T::zero();
        for c2 in 0..m {
            qu = qu + r.q[c][c2] * u[c2];
        }
        r.w[c] = two * (r.beta[c] + qu);
        q = q + u[c] * (two * r.beta[c] + qu);
    }
    r.fs = q - sigma;
    r.fc = if dims.capped { q - r.c2 } else { -T::one() };
    r.ifs = T::one() / -r.fs;
    r.ifc = T::one() / -r.fc;
}

/// Adds one vertex's terms to the vertex part of [`residuals`] and of the Newton matrix
/// (in vertex order, so the sums are the same whether they are formed here or in a
/// separate pass).
#[inline(always)]
fn add_row_sums<T: Float, const NU: usize, const MC: usize, const NC: usize>(
    r: &VertexRow<T, NU>,
    dims: Dims<MC, NC>,
    sums: &mut VertexSums<T, NU>,
) {
    let m = dims.m();
    let two = T::one() + T::one();
    sums.eta = sums.eta - r.lam_s * r.fs;
    sums.rds = sums.rds - r.lam_s;
    let lsum = r.lam_s + r.lam_c;
    if dims.capped {
        sums.eta = sums.eta - r.lam_c * r.fc;
    }
    for c in 0..m {
        sums.rd[c] = sums.rd[c] + lsum * r.w[c];
    }
    // the Newton matrix `H = sum_i lambda_i hess f_i + sum_i (lambda_i / -f_i) grad f_i
    // grad f_i'` of the two rows (`newton::NewtonSystem::assemble` adds the input rows)
    let ds = r.lam_s * r.ifs;
    let mut dww = ds;
    let mut lq = r.lam_s;
    sums.hss = sums.hss + ds;
    if dims.capped {
        dww = dww + r.lam_c * r.ifc;
        lq = lq + r.lam_c;
    }
    for c in 0..m {
        let wc = r.w[c];
        sums.hus[c] = sums.hus[c] - ds * wc;
        for c2 in c..m {
            sums.huu[c][c2] = sums.huu[c][c2] + dww * wc * r.w[c2] + two * lq * r.q[c][c2];
        }
    }
}

/// The vertex rows' part of the surrogate gap, of the dual residual and of the Newton
/// matrix at the current `(f, w, lambda)` ([`residuals`] and
/// `newton::NewtonSystem::assemble` add the input rows).
#[derive(Clone, Copy, Debug)]
pub(super) struct VertexSums<T, const NU: usize> {
    /// `-sum_j (lambda_soc,j f_soc,j + lambda_cap,j f_cap,j)`.
    pub eta: T,
    /// `1 - sum_j lambda_soc,j` (the `sigma` row of the dual residual).
    pub rds: T,
    /// `sum_j (lambda_soc,j + lambda_cap,j) w_j` (the `u` rows, without the input rows).
    pub rd: [T; NU],
    /// The vertex rows' part of the Newton matrix: the `u` block (upper triangle), the
    /// `(u, sigma)` column and the `sigma` diagonal entry.
    pub huu: [[T; NU]; NU],
    pub hus: [T; NU],
    pub hss: T,
}

impl<T: Float, const NU: usize> VertexSums<T, NU> {
    pub(super) fn new() -> Self {
        VertexSums {
            eta: T::zero(),
            rds: T::one(),
            rd: [T::zero(); NU],
            huu: [[T::zero(); NU]; NU],
            hus: [T::zero(); NU],
            hss: T::zero(),
        }
    }
}

/// `f_soc,j = q_j(u) - sigma`, `f_cap,j = q_j(u) - c_j^2` and `w_j = grad q_j(u)`.
pub(super) fn eval_f<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    dims: Dims<MC, NC>,
    u: &[T; NU],
    sigma: T,
) {
    for r in ws.r[..dims.l::<NV>()].iter_mut() {
        eval_row(r, dims, u, sigma);
    }
}

/// The vertex part of [`residuals`] and of the Newton matrix at the current point.
pub(super) fn vertex_sums<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &SocpWorkspace<T, NX, NU, NV>,
    dims: Dims<MC, NC>,
) -> VertexSums<T, NU> {
    let mut sums = VertexSums::new();
    for r in ws.r[..dims.l::<NV>()].iter() {
        add_row_sums(r, dims, &mut sums);
    }
    sums
}

/// One pass over the vertices after a step of length `s`: the vertex multipliers move by
/// `s dlambda`, then `f`, `w` are evaluated at the new `(u, sigma)` ([`eval_f`]) and the
/// vertex part of [`residuals`] is formed ([`vertex_sums`]). The same values as those
/// three passes in sequence (every vertex's update depends only on its own data).
pub(super) fn step_and_eval<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    dims: Dims<MC, NC>,
    s: T,
    u: &[T; NU],
    sigma: T,
) -> VertexSums<T, NU> {
    let mut sums = VertexSums::new();
    for r in ws.r[..dims.l::<NV>()].iter_mut() {
        r.lam_s = r.lam_s + s * r.dlam_s;
        if dims.capped {
            r.lam_c = r.lam_c + s * r.dlam_c;
        }
        eval_row(r, dims, u, sigma);
        add_row_sums(r, dims, &mut sums);
    }
    sums
}

/// Strict feasibility of `(u + s du, sigma + s dsigma)`, with `q_j` along the line as the
/// quadratic `q_j + s lin_j + s^2 quad_j` (current `f` in the workspace).
#[allow(clippy::too_many_arguments)]
pub(super) fn trial_ok<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &SocpWorkspace<T, NX, NU, NV>,
    dims: Dims<MC, NC>,
    ub: &[T; NU],
    r2: T,
    is_box: bool,
    u: &[T; NU],
    du: &[T; NU],
    dsigma: T,
    s: T,
    check_soc: bool,
) -> bool {
    let m = dims.m();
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
    for j in 0..dims.l::<NV>() {
        let dq = s * ws.r[j].lin + s * s * ws.r[j].quad;
        if check_soc && !(ws.r[j].fs + dq - s * dsigma < T::zero()) {
            return false;
        }
        if dims.capped && !(ws.r[j].fc + dq < T::zero()) {
            return false;
        }
    }
    true
}

/// The trial of the Mehrotra iteration at step `s`: `None` unless `u + s du` is strictly
/// in U and every radius row stays strictly feasible (as [`trial_ok`] without the
/// epigraph rows); else `max_j (f_soc,j + sigma + s lin_j + s^2 quad_j)`, the largest
/// `q_j` along the line, from which `sigma` is lifted. One pass over the vertices.
#[allow(clippy::too_many_arguments)]
pub(super) fn trial_lift<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &SocpWorkspace<T, NX, NU, NV>,
    dims: Dims<MC, NC>,
    ub: &[T; NU],
    r2: T,
    is_box: bool,
    u: &[T; NU],
    du: &[T; NU],
    s: T,
    sigma: T,
) -> Option<T> {
    let m = dims.m();
    if is_box {
        for c in 0..m {
            let v = u[c] + s * du[c];
            if !(v < ub[c] && v > -ub[c]) {
                return None;
            }
        }
    } else {
        let mut nn = T::zero();
        for c in 0..m {
            let v = u[c] + s * du[c];
            nn = nn + v * v;
        }
        if !(nn < r2) {
            return None;
        }
    }
    let mut qn = T::neg_infinity();
    for r in ws.r[..dims.l::<NV>()].iter() {
        let dq = s * r.lin + s * s * r.quad;
        if dims.capped && !(r.fc + dq < T::zero()) {
            return None;
        }
        qn = max_nn(qn, r.fs + sigma + s * r.lin + s * s * r.quad);
    }
    Some(qn)
}

/// `||r_t||` (dual and centrality residuals) at step `s` along the primal-dual direction.
#[allow(clippy::too_many_arguments)]
pub(super) fn trial_residual<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &SocpWorkspace<T, NX, NU, NV>,
    dims: Dims<MC, NC>,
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
    let m = dims.m();
    let two = T::one() + T::one();
    let mut rd = [T::zero(); NU];
    let mut rds = T::one();
    let mut rc2 = T::zero();
    // sigma moves by s * dsigma; recover it from f_s along the line
    for j in 0..dims.l::<NV>() {
        let dq = s * ws.r[j].lin + s * s * ws.r[j].quad;
        let ls = ws.r[j].lam_s + s * ws.r[j].dlam_s;
        rds = rds - ls;
        let mut lsum = ls;
        // f_s(s) = f_s + dq - s dsigma: dsigma enters via lin/f bookkeeping in trial_ok;
        // here the centrality uses the same expression
        let fs = ws.r[j].fs + dq - s * ws.dsig;
        let rc = -ls * fs - it;
        rc2 = rc2 + rc * rc;
        if dims.capped {
            let lc = ws.r[j].lam_c + s * ws.r[j].dlam_c;
            lsum = lsum + lc;
            let rc = -lc * (ws.r[j].fc + dq) - it;
            rc2 = rc2 + rc * rc;
        }
        for c in 0..m {
            rd[c] = rd[c] + lsum * (ws.r[j].w[c] + two * s * ws.r[j].v[c]);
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
pub(super) fn evaluate_ws<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &SocpWorkspace<T, NX, NU, NV>,
    dims: Dims<MC, NC>,
    u: &[T; NU],
) -> (T, T) {
    let n = dims.n();
    let mut smax = T::zero();
    let mut slack = T::infinity();
    for j in 0..dims.l::<NV>() {
        let mut nrm2 = T::zero();
        for r in 0..n {
            let mut y = ws.a[j][r];
            for c in 0..dims.m() {
                y = y + ws.mm[j][r][c] * u[c];
            }
            nrm2 = nrm2 + y * y;
        }
        let nrm = nrm2.sqrt();
        if !(nrm <= smax) {
            smax = nrm;
        }
        if dims.capped {
            let sl = ws.r[j].c2.sqrt() - nrm;
            if !(sl >= slack) {
                slack = sl;
            }
        }
    }
    (smax, slack)
}

/// The input rows of the QCQP: the box bounds `ub` (`is_box`) or the squared ball radius `r2`.
pub(super) struct InputRows<T, const NU: usize> {
    pub is_box: bool,
    pub ub: [T; NU],
    pub r2: T,
}

/// Central-path start shared by both iterations, from the strictly feasible `u`:
/// `sigma = (1 + start_margin) max_j q_j(u) + tiny`, and `lambda_i = 1 / (t0 (-f_i))` with
/// `t0 = sum_j 1/(-f_soc,j)`, so that `sum_j lambda_soc,j = 1` (the sigma row of the dual
/// residual vanishes). Fills `ws.lam_s`, `ws.lam_c` and the constraint values `ws.f*`;
/// returns `(sigma, lambda_hi, lambda_lo, lambda_ball)` of the input rows.
pub(super) fn central_start<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    dims: Dims<MC, NC>,
    st: &SocpSettings<T>,
    rows: &InputRows<T, NU>,
    u: &[T; NU],
) -> (T, [T; NU], [T; NU], T) {
    let (m, l) = (dims.m(), dims.l::<NV>());
    let (zero, one) = (T::zero(), T::one());
    let (is_box, ub, r2) = (rows.is_box, rows.ub, rows.r2);
    let qmax = qmax(ws, l, m, u);
    let tiny = T::min_positive_value().sqrt().max(st.tol_abs);
    let sigma = qmax + st.start_margin * qmax + tiny;
    let (mut lhi, mut llo) = ([zero; NU], [zero; NU]);
    let mut lb = zero;
    eval_f(ws, dims, u, sigma);
    let mut t0 = zero;
    for j in 0..l {
        t0 = t0 + one / -ws.r[j].fs;
    }
    for j in 0..l {
        ws.r[j].lam_s = one / (t0 * -ws.r[j].fs);
        ws.r[j].lam_c = if dims.capped {
            one / (t0 * -ws.r[j].fc)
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
        lb = one / (t0 * (r2 - linalg::dot(u, u, m)));
    }
    (sigma, lhi, llo, lb)
}

/// Residuals at the current primal-dual point, shared by both iterations.
pub(super) struct Residuals<T> {
    /// Surrogate duality gap `eta = -f'lambda`.
    pub eta: T,
    /// `u'u`.
    pub uu: T,
    /// Squared norm of the dual residual (`u` rows and `sigma` row).
    pub rdual2: T,
}

/// Surrogate gap and dual residual at `(u, lambda)` from the vertex sums `sums` (formed
/// with the current `f` and `w`) and the input rows.
pub(super) fn residuals<T: Float, const NU: usize, const MC: usize, const NC: usize>(
    sums: &VertexSums<T, NU>,
    dims: Dims<MC, NC>,
    rows: &InputRows<T, NU>,
    u: &[T; NU],
    lhi: &[T; NU],
    llo: &[T; NU],
    lb: T,
) -> Residuals<T> {
    let m = dims.m();
    let two = T::one() + T::one();
    let (ub, r2) = (rows.ub, rows.r2);
    // the vertex rows, formed by the pass that evaluated f ([`step_and_eval`] or
    // [`central_start`])
    let VertexSums {
        mut eta,
        rds,
        mut rd,
        ..
    } = *sums;
    let uu = linalg::dot(u, u, m);
    if rows.is_box {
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
    Residuals { eta, uu, rdual2 }
}

/// The status of an iteration that cannot continue (step below machine precision, or a
/// Newton system that cannot be factored): `AlmostSolved` when the current point meets the
/// relaxed tolerance `stall_tol_rel`, else `InsufficientProgress`.
pub(super) fn stalled(relaxed: bool) -> SocpStatus {
    if relaxed {
        SocpStatus::AlmostSolved
    } else {
        SocpStatus::InsufficientProgress
    }
}
