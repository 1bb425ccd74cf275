//! The main iteration: primal-dual interior point with Mehrotra's predictor-corrector on
//! the reduced QCQP (see the parent module's docs, "Method").
// Dense kernels index several arrays over runtime dimensions, and `!(a <= b)` is used on
// purpose so that NaN counts as a failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
use super::*;
use crate::linalg;
use num_traits::Float;

use super::kernels::*;
use super::newton::{centring_rhs, Affine, NewtonSystem, Rhs};

/// Primal-dual interior-point iteration (Boyd & Vandenberghe, Algorithm 11.2) on the QCQP
/// `min sigma` s.t. `f_i(z) <= 0`, `z = (u, sigma)`, from the strictly feasible `u`.
/// Returns the last iterate with its status, iteration count and residuals.
pub(super) fn pd_solve<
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
            return exit(SocpStatus::MaxIter, u, iters);
        }
        iters += 1;
        // --- Newton system (shared with the safeguard, `newton.rs`), factored once for
        // the predictor and the corrector solve ---
        let (mut nh, mut nl) = ([one; NU], [one; NU]);
        let nb = r2 - uu;
        if is_box {
            for c in 0..m {
                nh[c] = ub[c] - u[c];
                nl[c] = ub[c] + u[c];
            }
        }
        let Some(sys) = NewtonSystem::assemble(&sums, dims, &rows, &u, uu, &lhi, &llo, lb) else {
            return exit(stalled(relaxed), u, iters);
        };
        let solve = |gu: &[T; NU], gs: T| sys.solve(gu, gs);
        // --- predictor (affine) step: rho = 0 ---
        let (du_a, ds_a) = solve(&[zero; NU], one);
        let mut s_a = one;
        for j in 0..l {
            let lin = linalg::dot(&ws.r[j].w, &du_a, m);
            ws.r[j].lin = lin;
            let ad = lin - ds_a;
            let dl = -ws.r[j].lam_s + ws.r[j].lam_s * ws.r[j].ifs * ad;
            ws.r[j].dlam_s = dl;
            if dl < zero {
                s_a = min_nn(s_a, -ws.r[j].lam_s / dl);
            }
            if ad > zero {
                s_a = min_nn(s_a, -ws.r[j].fs / ad);
            }
            if dims.capped {
                let dl = -ws.r[j].lam_c + ws.r[j].lam_c * ws.r[j].ifc * lin;
                ws.r[j].dlam_c = dl;
                if dl < zero {
                    s_a = min_nn(s_a, -ws.r[j].lam_c / dl);
                }
                if lin > zero {
                    s_a = min_nn(s_a, -ws.r[j].fc / lin);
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
                        s_a = min_nn(s_a, -lam / dl);
                    }
                }
                if du_a[c] > zero {
                    s_a = min_nn(s_a, nh[c] / du_a[c]);
                } else if du_a[c] < zero {
                    s_a = min_nn(s_a, -nl[c] / du_a[c]);
                }
            }
        } else {
            dlb_a = -lb + lb / nb * two * udu_a;
            if dlb_a < zero {
                s_a = min_nn(s_a, -lb / dlb_a);
            }
        }
        // affine gap (linearised constraints)
        let mut eta_a = zero;
        for j in 0..l {
            let ad = ws.r[j].lin - ds_a;
            eta_a = eta_a + (ws.r[j].lam_s + s_a * ws.r[j].dlam_s) * (-ws.r[j].fs - s_a * ad);
            if dims.capped {
                eta_a = eta_a
                    + (ws.r[j].lam_c + s_a * ws.r[j].dlam_c) * (-ws.r[j].fc - s_a * ws.r[j].lin);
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
        let aff = Affine {
            du: &du_a,
            dsigma: ds_a,
            dhi: &dhi_a,
            dlo: &dlo_a,
            dlb: dlb_a,
        };
        let Rhs {
            gu,
            gs,
            rhi,
            rlo,
            rb,
        } = centring_rhs(ws, dims, &rows, &u, uu, it, Some(&aff));
        let (du, ds_) = solve(&gu, gs);
        if !ds_.is_finite() || du[..m].iter().any(|v| !v.is_finite()) {
            return exit(stalled(relaxed), u, iters);
        }
        // --- dual direction and the largest step keeping lambda >= 0 (and, in the same
        // pass, the smallest epigraph slack for the lift of sigma below) ---
        let mut smax = one;
        let mut min_slack = T::infinity();
        for j in 0..l {
            min_slack = min_nn(min_slack, -ws.r[j].fs);
            let mut lin = zero;
            let mut quad = zero;
            for c in 0..m {
                let mut v = zero;
                for c2 in 0..m {
                    v = v + ws.r[j].q[c][c2] * du[c2];
                }
                lin = lin + ws.r[j].w[c] * du[c];
                quad = quad + du[c] * v;
            }
            ws.r[j].lin = lin;
            ws.r[j].quad = quad;
            let dl = -ws.r[j].lam_s + ws.r[j].rho_s + ws.r[j].lam_s * ws.r[j].ifs * (lin - ds_);
            ws.r[j].dlam_s = dl;
            if dl < zero {
                smax = min_nn(smax, -ws.r[j].lam_s / dl);
            }
            if dims.capped {
                let dl = -ws.r[j].lam_c + ws.r[j].rho_c + ws.r[j].lam_c * ws.r[j].ifc * lin;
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
                dhi[c] = -lhi[c] + rhi[c] + lhi[c] / nh[c] * du[c];
                dlo[c] = -llo[c] + rlo[c] - llo[c] / nl[c] * du[c];
                if dhi[c] < zero {
                    smax = min_nn(smax, -lhi[c] / dhi[c]);
                }
                if dlo[c] < zero {
                    smax = min_nn(smax, -llo[c] / dlo[c]);
                }
            }
        } else {
            dlb = -lb + rb + lb / nb * two * linalg::dot(&u, &du, m);
            if dlb < zero {
                smax = min_nn(smax, -lb / dlb);
            }
        }
        // --- backtracking on strict feasibility of the caps and U; sigma is then lifted
        // to keep every SOC row strictly feasible (sigma is an epigraph variable, so a
        // larger sigma is always feasible): the curvature of q_j cannot block the step ---
        let mut s = T::from(0.99).unwrap_or(one) * smax;
        let mut accepted = false;
        let mut sigma_new = sigma;
        for _ in 0..40 {
            if let Some(qn) = trial_lift(ws, dims, &ub, r2, is_box, &u, &du, s, sigma) {
                let floor =
                    qn + min_slack * T::from(0.01).unwrap_or(zero) + qn.abs() * T::epsilon();
                sigma_new = (sigma + s * ds_).max(floor);
                accepted = true;
                break;
            }
            s = s * half;
        }
        if !accepted || !(s > T::epsilon()) {
            // stalled (round-off): the current point, if it meets the relaxed tolerance
            return exit(stalled(relaxed), u, iters);
        }
        for c in 0..m {
            u[c] = u[c] + s * du[c];
        }
        sigma = sigma_new;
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
