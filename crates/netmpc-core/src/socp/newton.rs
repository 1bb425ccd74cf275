//! The Newton system of one primal-dual iteration, shared by the Mehrotra iteration
//! ([`super::mehrotra`]) and the merit-function safeguard ([`super::merit`]); see the parent
//! module's docs, "Method" (Boyd & Vandenberghe, Algorithm 11.2, on the reduced QCQP).
//!
//! For `z = (u, sigma)` and the constraints `f_i(z) <= 0` (epigraph rows
//! `q_j(u) - sigma`, radius rows `q_j(u) - c_j^2`, the input rows), the Newton matrix is
//! `H = sum_i lambda_i hess f_i + sum_i (lambda_i / -f_i) grad f_i grad f_i'`, and a step
//! solves `H dz = -(grad f_0 + sum_i rho_i grad f_i)` with `f_0 = sigma`. `sigma` is
//! eliminated (Schur complement, SPD `m x m`, Cholesky), so one factorisation serves any
//! number of right-hand sides (Mehrotra's predictor and corrector).
// Dense kernels index several arrays over runtime dimensions.
#![allow(clippy::needless_range_loop)]
use super::kernels::{InputRows, VertexSums};
use super::*;
use crate::linalg;
use num_traits::Float;

/// The factored, reduced Newton system at one primal-dual point.
pub(super) struct NewtonSystem<T, const NU: usize> {
    m: usize,
    /// The `(u, sigma)` block of `H`.
    hus: [T; NU],
    /// `1 / H_sigma,sigma`.
    ihss: T,
    /// Cholesky factor of the Schur complement `H_uu - hus hus' / hss`.
    lsch: [[T; NU]; NU],
}

/// Mehrotra's affine (predictor) direction, whose second-order term corrects the
/// right-hand side (`kappa_i = dlambda_i^aff grad f_i' dz^aff`); the per-row parts
/// (`dlam_*`, `lin`) are in the workspace.
pub(super) struct Affine<'a, T, const NU: usize> {
    pub du: &'a [T; NU],
    pub dsigma: T,
    pub dhi: &'a [T; NU],
    pub dlo: &'a [T; NU],
    pub dlb: T,
}

/// Right-hand side `grad f_0 + sum_i rho_i grad f_i` of a step, by block, and the input
/// rows' weights `rho` (the constraint rows' weights are left in `ws.rho_s`, `ws.rho_c`).
pub(super) struct Rhs<T, const NU: usize> {
    pub gu: [T; NU],
    pub gs: T,
    pub rhi: [T; NU],
    pub rlo: [T; NU],
    pub rb: T,
}

impl<T: Float, const NU: usize> NewtonSystem<T, NU> {
    /// Assemble and factor `H` at `(u, lambda)` (`sums`: the vertex part of `H`, formed with
    /// `f` and `w`; `uu = u'u`). `None` if the Schur complement is not numerically SPD.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn assemble<const MC: usize, const NC: usize>(
        sums: &VertexSums<T, NU>,
        dims: Dims<MC, NC>,
        rows: &InputRows<T, NU>,
        u: &[T; NU],
        uu: T,
        lhi: &[T; NU],
        llo: &[T; NU],
        lb: T,
    ) -> Option<Self> {
        let m = dims.m();
        let (zero, one) = (T::zero(), T::one());
        let two = one + one;
        // the vertex rows' part, formed by the pass that evaluated f
        // (`kernels::add_row_sums`)
        let VertexSums {
            mut huu, hus, hss, ..
        } = *sums;
        if rows.is_box {
            for c in 0..m {
                let (nh, nl) = (rows.ub[c] - u[c], rows.ub[c] + u[c]);
                huu[c][c] = huu[c][c] + lhi[c] / nh + llo[c] / nl;
            }
        } else {
            let db = lb / (rows.r2 - uu);
            for c in 0..m {
                for c2 in c..m {
                    huu[c][c2] = huu[c][c2] + (two * two) * db * u[c] * u[c2];
                }
                huu[c][c] = huu[c][c] + two * lb;
            }
        }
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
        linalg::cholesky(&sch, m, &mut lsch).ok()?;
        Some(NewtonSystem { m, hus, ihss, lsch })
    }

    /// The step `dz = (du, dsigma)` solving `H dz = -(gu, gs)`.
    pub(super) fn solve(&self, gu: &[T; NU], gs: T) -> ([T; NU], T) {
        let m = self.m;
        let mut rhs = [T::zero(); NU];
        for c in 0..m {
            rhs[c] = -gu[c] + self.hus[c] * gs * self.ihss;
        }
        let mut y = [T::zero(); NU];
        let mut du = [T::zero(); NU];
        linalg::solve_lower(&self.lsch, m, &rhs, &mut y);
        linalg::solve_lower_transpose(&self.lsch, m, &y, &mut du);
        let dsg = (-gs - linalg::dot(&self.hus, &du, m)) * self.ihss;
        (du, dsg)
    }
}

/// The centring right-hand side with `rho_i = (it + kappa_i) / (-f_i)`: the plain
/// primal-dual step (`affine = None`, `kappa = 0`, the merit iteration) or Mehrotra's
/// corrector (`kappa` from the affine direction). Fills `ws.rho_s`, `ws.rho_c`.
pub(super) fn centring_rhs<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    dims: Dims<MC, NC>,
    rows: &InputRows<T, NU>,
    u: &[T; NU],
    uu: T,
    it: T,
    affine: Option<&Affine<'_, T, NU>>,
) -> Rhs<T, NU> {
    let (m, l) = (dims.m(), dims.l::<NV>());
    let (zero, one) = (T::zero(), T::one());
    let two = one + one;
    let mut gu = [zero; NU];
    let mut gs = one;
    for j in 0..l {
        let ks = affine.map_or(zero, |a| ws.r[j].dlam_s * (ws.r[j].lin - a.dsigma));
        let rs = (it + ks) * ws.r[j].ifs;
        ws.r[j].rho_s = rs;
        gs = gs - rs;
        let mut rw = rs;
        if dims.capped {
            let kc = affine.map_or(zero, |_| ws.r[j].dlam_c * ws.r[j].lin);
            let rc = (it + kc) * ws.r[j].ifc;
            ws.r[j].rho_c = rc;
            rw = rw + rc;
        }
        for c in 0..m {
            gu[c] = gu[c] + rw * ws.r[j].w[c];
        }
    }
    let (mut rhi, mut rlo) = ([zero; NU], [zero; NU]);
    let mut rb = zero;
    if rows.is_box {
        for c in 0..m {
            let (nh, nl) = (rows.ub[c] - u[c], rows.ub[c] + u[c]);
            let (kh, kl) =
                affine.map_or((zero, zero), |a| (a.dhi[c] * a.du[c], -a.dlo[c] * a.du[c]));
            rhi[c] = (it + kh) / nh;
            rlo[c] = (it + kl) / nl;
            gu[c] = gu[c] + rhi[c] - rlo[c];
        }
    } else {
        let kb = affine.map_or(zero, |a| a.dlb * two * linalg::dot(u, a.du, m));
        rb = (it + kb) / (rows.r2 - uu);
        for c in 0..m {
            gu[c] = gu[c] + two * u[c] * rb;
        }
    }
    Rhs {
        gu,
        gs,
        rhi,
        rlo,
        rb,
    }
}

#[cfg(test)]
mod tests {
    use super::super::kernels::{central_start, vertex_sums, InputRows};
    use super::*;

    type Ws = SocpWorkspace<f64, 2, 2, 2>;

    /// `q_j(u) = ||a_j + M_j u||^2` for two vertices, m = 2, with radius rows.
    fn instance() -> (Ws, Dims<2, 2>) {
        let mut ws = Ws::new();
        let a = [[0.7, -0.2], [0.4, 0.5]];
        let mm = [[[1.0, 0.3], [-0.2, 0.8]], [[0.6, -0.4], [0.5, 1.1]]];
        for j in 0..2 {
            ws.r[j].alpha = a[j][0] * a[j][0] + a[j][1] * a[j][1];
            for c in 0..2 {
                ws.r[j].beta[c] = (0..2).map(|r| mm[j][r][c] * a[j][r]).sum();
                for c2 in 0..2 {
                    ws.r[j].q[c][c2] = (0..2).map(|r| mm[j][r][c] * mm[j][r][c2]).sum();
                }
            }
            ws.r[j].c2 = 4.0;
        }
        let dims = Dims {
            m: 2,
            n: 2,
            l: 2,
            capped: true,
        };
        (ws, dims)
    }

    /// Independent check: the full `(m + 1)`-square Newton matrix from the definitions
    /// (gradients and Hessians of each constraint row), solved by Gaussian elimination.
    fn full_newton_step(
        ws: &Ws,
        rows: &InputRows<f64, 2>,
        u: &[f64; 2],
        lhi: &[f64; 2],
        llo: &[f64; 2],
        gu: &[f64; 2],
        gs: f64,
    ) -> [f64; 3] {
        let mut h = [[0.0f64; 3]; 3];
        let mut add = |lam: f64, negf: f64, g: [f64; 3], hess: [[f64; 2]; 2]| {
            for r in 0..3 {
                for c in 0..3 {
                    h[r][c] += lam / negf * g[r] * g[c];
                }
            }
            for r in 0..2 {
                for c in 0..2 {
                    h[r][c] += lam * hess[r][c];
                }
            }
        };
        for j in 0..2 {
            let w = [ws.r[j].w[0], ws.r[j].w[1]];
            let q2 = [
                [2.0 * ws.r[j].q[0][0], 2.0 * ws.r[j].q[0][1]],
                [2.0 * ws.r[j].q[1][0], 2.0 * ws.r[j].q[1][1]],
            ];
            add(ws.r[j].lam_s, -ws.r[j].fs, [w[0], w[1], -1.0], q2);
            add(ws.r[j].lam_c, -ws.r[j].fc, [w[0], w[1], 0.0], q2);
        }
        for c in 0..2 {
            let mut e = [0.0; 3];
            e[c] = 1.0;
            add(lhi[c], rows.ub[c] - u[c], e, [[0.0; 2]; 2]);
            e[c] = -1.0;
            add(llo[c], rows.ub[c] + u[c], e, [[0.0; 2]; 2]);
        }
        // H dz = -g by Gaussian elimination with partial pivoting
        let mut a = [[0.0f64; 4]; 3];
        for r in 0..3 {
            a[r][..3].copy_from_slice(&h[r]);
        }
        a[0][3] = -gu[0];
        a[1][3] = -gu[1];
        a[2][3] = -gs;
        for k in 0..3 {
            let p = (k..3)
                .max_by(|x, y| a[*x][k].abs().total_cmp(&a[*y][k].abs()))
                .unwrap();
            a.swap(k, p);
            for r in k + 1..3 {
                let f = a[r][k] / a[k][k];
                for c in k..4 {
                    a[r][c] -= f * a[k][c];
                }
            }
        }
        let mut z = [0.0f64; 3];
        for k in (0..3).rev() {
            let s: f64 = (k + 1..3).map(|c| a[k][c] * z[c]).sum();
            z[k] = (a[k][3] - s) / a[k][k];
        }
        z
    }

    /// Both iterations build their step from the same Newton system: on one instance, the
    /// merit iteration's step (`kappa = 0`) and Mehrotra's corrector with a zero affine
    /// correction are the same step, and both equal the independent full Newton solve;
    /// Mehrotra's predictor (`rho = 0`) matches it too.
    #[test]
    fn mehrotra_and_merit_paths_produce_the_same_step() {
        let (mut ws, dims) = instance();
        let rows = InputRows {
            is_box: true,
            ub: [1.5, 1.0],
            r2: 0.0,
        };
        let u = [0.2, -0.3];
        let st = SocpSettings::<f64>::new();
        let (_sigma, lhi, llo, lb) = central_start(&mut ws, dims, &st, &rows, &u);
        let sums = vertex_sums(&ws, dims);
        let uu = u[0] * u[0] + u[1] * u[1];
        let sys = NewtonSystem::assemble(&sums, dims, &rows, &u, uu, &lhi, &llo, lb).unwrap();
        let it = 0.01;
        // merit path
        let r1 = centring_rhs(&mut ws, dims, &rows, &u, uu, it, None);
        let (du1, ds1) = sys.solve(&r1.gu, r1.gs);
        // Mehrotra path, zero affine direction (dlam_aff, lin from the predictor = 0)
        for j in 0..2 {
            ws.r[j].dlam_s = 0.0;
            ws.r[j].dlam_c = 0.0;
            ws.r[j].lin = 0.0;
        }
        let z = [0.0; 2];
        let aff = Affine {
            du: &z,
            dsigma: 0.0,
            dhi: &z,
            dlo: &z,
            dlb: 0.0,
        };
        let r2 = centring_rhs(&mut ws, dims, &rows, &u, uu, it, Some(&aff));
        let (du2, ds2) = sys.solve(&r2.gu, r2.gs);
        assert_eq!((du1, ds1), (du2, ds2));
        let full = full_newton_step(&ws, &rows, &u, &lhi, &llo, &r1.gu, r1.gs);
        let tol = 1e-10 * (1.0 + full.iter().map(|v| v.abs()).fold(0.0, f64::max));
        for (got, want) in [du1[0], du1[1], ds1].iter().zip(full) {
            assert!((got - want).abs() <= tol, "{du1:?} {ds1} vs {full:?}");
        }
        assert!(full.iter().any(|v| v.abs() > 1e-6), "a non-trivial step");
        // Mehrotra's predictor: rho = 0
        let (dup, dsp) = sys.solve(&[0.0; 2], 1.0);
        let full = full_newton_step(&ws, &rows, &u, &lhi, &llo, &[0.0; 2], 1.0);
        for (got, want) in [dup[0], dup[1], dsp].iter().zip(full) {
            assert!((got - want).abs() <= 1e-10 * (1.0 + want.abs()), "{full:?}");
        }
    }
}
