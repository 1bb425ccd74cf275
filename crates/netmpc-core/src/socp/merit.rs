//! The safeguard iteration: plain primal-dual interior point with a residual-norm line
//! search, run with the remaining budget when the Mehrotra iteration fails.
// Dense kernels index several arrays over runtime dimensions, and `!(a <= b)` is used on
// purpose so that NaN counts as a failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
use super::*;
use crate::linalg;
use num_traits::Float;

use super::kernels::*;
use super::newton::{centring_rhs, NewtonSystem};

/// Safeguard: the plain primal-dual interior-point iteration (Boyd & Vandenberghe,
/// Algorithm 11.2, residual-norm line search), run when the Mehrotra iteration fails.
/// Same problem on the QCQP
/// `min sigma` s.t. `f_i(z) <= 0`, `z = (u, sigma)`, from the strictly feasible `u`.
/// Returns the last iterate with its status, iteration count and residuals.
pub(super) fn pd_solve_merit<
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
    u0: [T; NU],
) -> IpmExit<T, NU> {
    let (m, l) = (dims.m(), dims.l::<NV>());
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
    let rows = InputRows { is_box, ub, r2 };
    let (mut sigma, mut lhi, mut llo, mut lb) = central_start(ws, dims, st, &rows, &u);
    let mut sums = vertex_sums(ws, dims);
    let half = T::from(0.5).unwrap_or(one);
    let ls_alpha = T::from(0.01).unwrap_or(zero);
    let mut iters = 0u32;
    loop {
        // --- residuals at the current point ---
        let Residuals { eta, uu, rdual2 } = residuals(&sums, dims, &rows, &u, &lhi, &llo, lb);
        let exit = move |status, u, iterations| IpmExit {
            status,
            u,
            iterations,
            gap: eta,
            dual_residual: rdual2.sqrt(),
        };
        // the relaxed tolerance of `AlmostSolved`
        let relaxed = eta <= st.tol_abs.max(st.stall_tol_rel * sigma)
            && rdual2 <= st.stall_tol_rel * st.stall_tol_rel;
        let gap_tol = st.tol_abs.max(st.tol_rel * sigma);
        if eta <= gap_tol && rdual2 <= st.tol_feas * st.tol_feas {
            return exit(SocpStatus::Solved, u, iters);
        }
        if iters >= st.max_iter {
            return exit(
                if relaxed {
                    SocpStatus::AlmostSolved
                } else {
                    SocpStatus::MaxIter
                },
                u,
                iters,
            );
        }
        iters += 1;
        let t = st.mu * ncon / eta;
        let it = one / t;
        // --- Newton system (shared with the Mehrotra iteration, `newton.rs`): H dz = -g ---
        let Some(sys) = NewtonSystem::assemble(&sums, dims, &rows, &u, uu, &lhi, &llo, lb) else {
            return exit(stalled(relaxed), u, iters);
        };
        let g = centring_rhs(ws, dims, &rows, &u, uu, it, None);
        let (du, ds_) = sys.solve(&g.gu, g.gs);
        if !ds_.is_finite() || du[..m].iter().any(|v| !v.is_finite()) {
            return exit(stalled(relaxed), u, iters);
        }
        // centrality residual (for the line search)
        let mut rcent2 = zero;
        for j in 0..l {
            let rc = ws.r[j].lam_s * -ws.r[j].fs - it;
            rcent2 = rcent2 + rc * rc;
            if dims.capped {
                let rc = ws.r[j].lam_c * -ws.r[j].fc - it;
                rcent2 = rcent2 + rc * rc;
            }
        }
        if is_box {
            for c in 0..m {
                let (r1, r2c) = (lhi[c] * (ub[c] - u[c]) - it, llo[c] * (ub[c] + u[c]) - it);
                rcent2 = rcent2 + r1 * r1 + r2c * r2c;
            }
        } else {
            let rc = lb * (r2 - uu) - it;
            rcent2 = rcent2 + rc * rc;
        }
        // --- dual direction and the largest step keeping lambda >= 0 ---
        let mut smax = one;
        for j in 0..l {
            let mut lin = zero;
            let mut quad = zero;
            for c in 0..m {
                let mut v = zero;
                for c2 in 0..m {
                    v = v + ws.r[j].q[c][c2] * du[c2];
                }
                ws.r[j].v[c] = v;
                lin = lin + ws.r[j].w[c] * du[c];
                quad = quad + du[c] * v;
            }
            ws.r[j].lin = lin;
            ws.r[j].quad = quad;
            let ns = -ws.r[j].fs;
            let dl = -ws.r[j].lam_s + it / ns + ws.r[j].lam_s / ns * (lin - ds_);
            ws.r[j].dlam_s = dl;
            if dl < zero {
                smax = min_nn(smax, -ws.r[j].lam_s / dl);
            }
            if dims.capped {
                let nc = -ws.r[j].fc;
                let dl = -ws.r[j].lam_c + it / nc + ws.r[j].lam_c / nc * lin;
                ws.r[j].dlam_c = dl;
                if dl < zero {
                    smax = min_nn(smax, -ws.r[j].lam_c / dl);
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
                    smax = min_nn(smax, -lhi[c] / dhi[c]);
                }
                if dlo[c] < zero {
                    smax = min_nn(smax, -llo[c] / dlo[c]);
                }
            }
        } else {
            let nb = r2 - uu;
            dlb = -lb + it / nb + lb / nb * two * linalg::dot(&u, &du, m);
            if dlb < zero {
                smax = min_nn(smax, -lb / dlb);
            }
        }
        // --- backtracking: strict feasibility, then residual decrease ---
        // (the centrality residual of a trial point moves sigma by s * ds_ too)
        ws.dsig = ds_;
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
            // stalled (round-off): the current point, if it meets the relaxed tolerance
            return exit(stalled(relaxed), u, iters);
        }
        for c in 0..m {
            u[c] = u[c] + s * du[c];
        }
        sigma = sigma + s * ds_;
        if is_box {
            for c in 0..m {
                lhi[c] = lhi[c] + s * dhi[c];
                llo[c] = llo[c] + s * dlo[c];
            }
        } else {
            lb = lb + s * dlb;
        }
        // the vertex multipliers' step, f and w at the new point, and the vertex part
        // of the next residuals, in one pass
        sums = step_and_eval(ws, dims, s, &u, sigma);
    }
}
