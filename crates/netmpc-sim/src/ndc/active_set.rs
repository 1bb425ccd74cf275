//! Dual active-set solver for the dense box QP of MPC-NDC
//! `min 1/2 U'HU + g'U  s.t. -ubar <= U <= ubar` ([`crate::ndc::qp`]).
//!
//! # Algorithm
//! The formulation of DAQP (Arnström, Bemporad & Axehill, "A dual active-set solver for
//! embedded quadratic programming using recursive LDL' updates", IEEE TAC 67(8), 2022),
//! specialised to a box. With the Cholesky factor `H = R'R` and `v = R U + R^{-T} g`, the
//! QP is the least-distance problem `min 1/2 ||v||^2 s.t. M v <= d` with
//! `M = A R^{-1}`, `d = b + M R^{-T} g`; its dual is
//! `min 1/2 lambda' M M' lambda + d' lambda`, `lambda >= 0`, solved by a primal
//! active-set method on `lambda` (the paper's dual active-set algorithm).
//! For the box, the rows of `A` are `+-e_i'`, so `M_W M_W' = S_W (H^{-1})_WW S_W` with the
//! signs `S_W` of the working set `W`: the only constant data the rows need is
//! `H^{-1} = R^{-1} R^{-T}`, computed once per design.
//!
//! Working in signed multipliers `mu_i = s_i lambda_i` (`s_i = +1` for `U_i <= ubar_i`,
//! `-1` for `-U_i <= ubar_i`), one iteration is:
//! 1. solve `(H^{-1})_WW mu_W = U^u_W - s_W ubar_W` with `U^u = -H^{-1} g` (the
//!    stationarity of the equality-constrained subproblem; the primal point is
//!    `U = U^u - (H^{-1})_{:W} mu_W`, with `U_W = s_W ubar_W` exactly);
//! 2. if some `lambda*_k = s_k mu_k < -dual_tol`, step `lambda <- lambda + alpha
//!    (lambda* - lambda)` to the first multiplier that hits zero and drop that row from
//!    `W` (the algorithm's "dual infeasible" branch);
//! 3. otherwise accept `lambda = lambda*`, form the primal point and add the most violated
//!    bound (violation above `primal_tol`), or stop: primal and dual feasible is optimal.
//!
//! The factor `(H^{-1})_WW = L D L'` is kept across iterations: adding a row borders it
//! (one forward substitution, `O(|W|^2)`, as in DAQP); removing row `p` applies the
//! rank-one update `L22 D2 L22' + d_p l l'` to the trailing block (Gill, Golub, Murray &
//! Saunders 1974, method C1) and shifts the rows, also `O(|W|^2)`.
//!
//! # Warm start
//! The working set is taken from the starting point: every `U_i` at a bound (within
//! `warm_tol`) starts in `W` with `lambda = 0`, a dual-feasible start. The controller
//! passes the previous sequence shifted by one sample, so `W` starts as the previous
//! optimal working set shifted by one sample (zero padding: free). An exact guess finishes
//! in one iteration.
//!
//! Because `W` never holds both bounds of one variable (the second cannot be violated
//! while the first holds, `ubar >= 0`), `(H^{-1})_WW` is a principal submatrix of a
//! positive-definite matrix: the factor never breaks down in exact arithmetic. A pivot
//! below `pivot_tol` is reported as [`QpStatus::NumericalError`].
use crate::ndc::qp::{QpOutcome, QpStatus};
use crate::ndc::NdcError;
use nalgebra::DMatrix;

/// Settings of the dual active-set solver (documented defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveSetSettings {
    /// A free variable is primal feasible when it violates its bound by at most this
    /// (absolute, default `1e-9`). The returned point is clamped into the box.
    pub primal_tol: f64,
    /// A multiplier `lambda* >= -dual_tol` counts as dual feasible (default `1e-12`).
    pub dual_tol: f64,
    /// Smallest accepted pivot `D_k / (H^{-1})_kk` of the `LDL'` factor (default `1e-12`).
    pub pivot_tol: f64,
    /// A start value within this of a bound puts the bound in the initial working set
    /// (absolute, default `1e-12`).
    pub warm_tol: f64,
    /// Iteration limit: one iteration is one solve with the current working set
    /// (default 500).
    pub max_iter: u32,
}

impl Default for ActiveSetSettings {
    fn default() -> Self {
        Self {
            primal_tol: 1e-9,
            dual_tol: 1e-12,
            pivot_tol: 1e-12,
            warm_tol: 1e-12,
            max_iter: 500,
        }
    }
}

/// The dual active-set solver for one `H` and `ubar`, with its preallocated workspace
/// (no allocation per solve).
pub struct DualActiveSet {
    settings: ActiveSetSettings,
    d: usize,
    /// `H^{-1}`, dense row-major (symmetric: row `j` is column `j`).
    hinv: Vec<f64>,
    ubar: Vec<f64>,
    // Working set, in factor order: variable index, sign, multiplier `lambda >= 0`.
    w_idx: Vec<usize>,
    w_sign: Vec<f64>,
    lambda: Vec<f64>,
    /// `side[i]`: 0 free, +1 / -1 in `W` at the upper / lower bound.
    side: Vec<i8>,
    /// Unit lower-triangular `L` (row-major, stride `d`) and `D` of `(H^{-1})_WW`.
    l: Vec<f64>,
    dg: Vec<f64>,
    // Scratch.
    xu: Vec<f64>,
    x: Vec<f64>,
    mu: Vec<f64>,
    z: Vec<f64>,
}

impl DualActiveSet {
    /// Factorise `H = R'R` (rejected unless positive definite) and form `H^{-1}`;
    /// `ubar` must hold `dim H` bounds in `[0, inf]`.
    pub fn new(
        h: &DMatrix<f64>,
        ubar: &[f64],
        settings: ActiveSetSettings,
    ) -> Result<Self, NdcError> {
        let d = ubar.len();
        if h.shape() != (d, d) || d == 0 {
            return Err(NdcError::Dimension(format!(
                "active set: H is {:?}, ubar has {d}",
                h.shape()
            )));
        }
        if h.iter().any(|v| !v.is_finite()) {
            return Err(NdcError::NonFinite("active set: H".into()));
        }
        if ubar.iter().any(|v| v.is_nan() || *v < 0.0) {
            return Err(NdcError::Setting(
                "active set: every bound must be >= 0".into(),
            ));
        }
        let chol = h
            .clone()
            .cholesky()
            .ok_or_else(|| NdcError::Dimension("active set: H is not positive definite".into()))?;
        let hi = chol.inverse();
        let mut hinv = vec![0.0; d * d];
        for i in 0..d {
            for j in 0..d {
                // Symmetrise against round-off.
                hinv[i * d + j] = 0.5 * (hi[(i, j)] + hi[(j, i)]);
            }
        }
        if hinv.iter().any(|v| !v.is_finite()) {
            return Err(NdcError::NonFinite("active set: H^-1".into()));
        }
        Ok(Self {
            settings,
            d,
            hinv,
            ubar: ubar.to_vec(),
            w_idx: Vec::with_capacity(d),
            w_sign: Vec::with_capacity(d),
            lambda: Vec::with_capacity(d),
            side: vec![0; d],
            l: vec![0.0; d * d],
            dg: vec![0.0; d],
            xu: vec![0.0; d],
            x: vec![0.0; d],
            mu: vec![0.0; d],
            z: vec![0.0; d],
        })
    }

    pub fn settings(&self) -> &ActiveSetSettings {
        &self.settings
    }

    /// Bytes of the solver's dense data and workspace (`H^{-1}`, the factor, vectors).
    pub fn state_bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        let d = self.d;
        (2 * d * d + 8 * d) * f + d * (std::mem::size_of::<usize>() + 1)
    }

    /// Size of the working set at the end of the last solve.
    pub fn working_set_len(&self) -> usize {
        self.w_idx.len()
    }

    /// Multipliers of the last solve, signed (`+` upper bound, `-` lower, 0 free), into
    /// `out` (length `d`): `HU + g + mu = 0` at the optimum.
    pub fn multipliers(&self, out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..self.w_idx.len() {
            out[self.w_idx[k]] = self.w_sign[k] * self.lambda[k];
        }
    }

    /// Solve for `g`, warm-started from the working set of `u` (module docs); the
    /// solution is written into `u`. On `MaxIter` / `NumericalError` (after a valid `g`),
    /// `u` holds the last primal point (at first the unconstrained optimum) clamped into
    /// the box; on invalid `g` or lengths `u` is left alone.
    pub fn solve(&mut self, g: &[f64], u: &mut [f64]) -> QpOutcome {
        let d = self.d;
        if g.len() != d || u.len() != d || g.iter().any(|v| !v.is_finite()) {
            return Self::outcome(QpStatus::NumericalError, 0);
        }
        // Unconstrained optimum U^u = -H^{-1} g, as axpys over the (symmetric) columns:
        // independent lanes, so it vectorises.
        self.xu.iter_mut().for_each(|v| *v = 0.0);
        for (j, gj) in g.iter().enumerate() {
            let col = &self.hinv[j * d..(j + 1) * d];
            for (xi, hij) in self.xu.iter_mut().zip(col) {
                *xi -= hij * gj;
            }
        }
        self.x.copy_from_slice(&self.xu);
        // Initial working set from the start point.
        self.w_idx.clear();
        self.w_sign.clear();
        self.lambda.clear();
        self.side.iter_mut().for_each(|s| *s = 0);
        for i in 0..d {
            let ui = u[i];
            if !ui.is_finite() || !self.ubar[i].is_finite() {
                continue;
            }
            let s = if ui >= self.ubar[i] - self.settings.warm_tol {
                1.0
            } else if ui <= -self.ubar[i] + self.settings.warm_tol {
                -1.0
            } else {
                continue;
            };
            if self.add(i, s).is_err() {
                self.write_clamped(u);
                return Self::outcome(QpStatus::NumericalError, 0);
            }
        }
        let mut it = 0;
        while it < self.settings.max_iter {
            it += 1;
            self.solve_mu();
            let n = self.w_idx.len();
            // Dual feasibility of lambda* = s mu.
            let mut block: Option<(usize, f64, f64)> = None; // (pos, alpha, lambda*)
            for k in 0..n {
                let ls = self.w_sign[k] * self.mu[k];
                if !ls.is_finite() {
                    self.write_clamped(u);
                    return Self::outcome(QpStatus::NumericalError, it);
                }
                if ls < -self.settings.dual_tol {
                    let lk = self.lambda[k];
                    let alpha = lk / (lk - ls);
                    let better = match block {
                        None => true,
                        Some((_, a, l)) => alpha < a || (alpha == a && ls < l),
                    };
                    if better {
                        block = Some((k, alpha, ls));
                    }
                }
            }
            if let Some((p, alpha, _)) = block {
                for k in 0..n {
                    let ls = self.w_sign[k] * self.mu[k];
                    self.lambda[k] = (self.lambda[k] + alpha * (ls - self.lambda[k])).max(0.0);
                }
                self.remove(p);
                continue;
            }
            for k in 0..n {
                self.lambda[k] = (self.w_sign[k] * self.mu[k]).max(0.0);
            }
            self.primal_point();
            // Most violated free bound.
            let mut worst = self.settings.primal_tol;
            let mut add = None;
            for i in 0..d {
                if self.side[i] != 0 {
                    continue;
                }
                let v = self.x[i].abs() - self.ubar[i];
                if v > worst {
                    worst = v;
                    add = Some(i);
                }
            }
            if !self.x.iter().all(|v| v.is_finite()) {
                self.write_clamped(u);
                return Self::outcome(QpStatus::NumericalError, it);
            }
            match add {
                None => {
                    self.write_clamped(u);
                    return Self::outcome(QpStatus::Solved, it);
                }
                Some(i) => {
                    let s = if self.x[i] > 0.0 { 1.0 } else { -1.0 };
                    if self.add(i, s).is_err() {
                        self.write_clamped(u);
                        return Self::outcome(QpStatus::NumericalError, it);
                    }
                }
            }
        }
        self.primal_point();
        self.write_clamped(u);
        Self::outcome(QpStatus::MaxIter, it)
    }

    fn outcome(status: QpStatus, iterations: u32) -> QpOutcome {
        QpOutcome { status, iterations }
    }

    fn write_clamped(&self, u: &mut [f64]) {
        for i in 0..self.d {
            let x = self.x[i];
            u[i] = if x.is_finite() {
                x.clamp(-self.ubar[i], self.ubar[i])
            } else {
                0.0
            };
        }
    }

    /// `U = U^u - (H^{-1})_{:W} mu_W`, with the working-set entries set exactly.
    fn primal_point(&mut self) {
        let d = self.d;
        self.x.copy_from_slice(&self.xu);
        for k in 0..self.w_idx.len() {
            let j = self.w_idx[k];
            let mk = self.w_sign[k] * self.lambda[k];
            let row = &self.hinv[j * d..(j + 1) * d];
            for (xi, hij) in self.x.iter_mut().zip(row) {
                *xi -= hij * mk;
            }
        }
        for k in 0..self.w_idx.len() {
            let j = self.w_idx[k];
            self.x[j] = self.w_sign[k] * self.ubar[j];
        }
    }

    /// `L D L' mu = U^u_W - s_W ubar_W` into `mu[..|W|]`.
    fn solve_mu(&mut self) {
        let d = self.d;
        let n = self.w_idx.len();
        for k in 0..n {
            let j = self.w_idx[k];
            let mut s = self.xu[j] - self.w_sign[k] * self.ubar[j];
            let row = &self.l[k * d..k * d + k];
            for (a, b) in row.iter().zip(&self.mu[..k]) {
                s -= a * b;
            }
            self.mu[k] = s;
        }
        for k in 0..n {
            self.mu[k] /= self.dg[k];
        }
        for k in (0..n).rev() {
            let mut s = self.mu[k];
            for r in k + 1..n {
                s -= self.l[r * d + k] * self.mu[r];
            }
            self.mu[k] = s;
        }
    }

    /// Append variable `i` at side `s` to `W`: border the factor (module docs).
    fn add(&mut self, i: usize, s: f64) -> Result<(), ()> {
        let d = self.d;
        let n = self.w_idx.len();
        // Forward solve L z = (H^{-1})_{W,i}.
        for k in 0..n {
            let mut v = self.hinv[self.w_idx[k] * d + i];
            let row = &self.l[k * d..k * d + k];
            for (a, b) in row.iter().zip(&self.z[..k]) {
                v -= a * b;
            }
            self.z[k] = v;
        }
        let mut dn = self.hinv[i * d + i];
        for k in 0..n {
            let lk = self.z[k] / self.dg[k];
            self.l[n * d + k] = lk;
            dn -= lk * self.z[k];
        }
        if dn.is_nan() || dn <= self.settings.pivot_tol * self.hinv[i * d + i] {
            return Err(());
        }
        self.dg[n] = dn;
        self.w_idx.push(i);
        self.w_sign.push(s);
        self.lambda.push(0.0);
        self.side[i] = if s > 0.0 { 1 } else { -1 };
        Ok(())
    }

    /// Drop position `p` of `W`: rank-one update of the trailing block, then shift.
    fn remove(&mut self, p: usize) {
        let d = self.d;
        let n = self.w_idx.len();
        // w = L[p+1.., p], alpha = D_p; update L22 D2 L22' + alpha w w' (method C1).
        let t = n - p - 1;
        for r in 0..t {
            self.z[r] = self.l[(p + 1 + r) * d + p];
        }
        let mut alpha = self.dg[p];
        for j in 0..t {
            let jj = p + 1 + j;
            let pj = self.z[j];
            let dj = self.dg[jj];
            let dbar = dj + alpha * pj * pj;
            let beta = pj * alpha / dbar;
            alpha *= dj / dbar;
            self.dg[jj] = dbar;
            for r in j + 1..t {
                let rr = p + 1 + r;
                self.z[r] -= pj * self.l[rr * d + jj];
                self.l[rr * d + jj] += beta * self.z[r];
            }
        }
        // Shift rows p+1.. up by one, dropping column p.
        for k in p + 1..n {
            for j in 0..k - 1 {
                let src = if j < p { j } else { j + 1 };
                self.l[(k - 1) * d + j] = self.l[k * d + src];
            }
            self.dg[k - 1] = self.dg[k];
        }
        let i = self.w_idx.remove(p);
        self.w_sign.remove(p);
        self.lambda.remove(p);
        self.side[i] = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_spd(d: usize, seed: u64) -> DMatrix<f64> {
        crate::ndc::test_spd(d, seed, 0.1)
    }

    /// `L D L'` equals `(H^{-1})_WW` after a sequence of borderings and removals.
    fn check_factor(a: &DualActiveSet) {
        let (d, n) = (a.d, a.w_idx.len());
        for r in 0..n {
            for c in 0..=r {
                let mut s = 0.0;
                for k in 0..=c {
                    let lr = if k == r { 1.0 } else { a.l[r * d + k] };
                    let lc = if k == c { 1.0 } else { a.l[c * d + k] };
                    s += lr * a.dg[k] * lc;
                }
                let want = a.hinv[a.w_idx[r] * d + a.w_idx[c]];
                assert!((s - want).abs() < 1e-12 * (1.0 + want.abs()), "({r},{c})");
            }
        }
    }

    #[test]
    fn factor_updates_match_the_submatrix() {
        let d = 10;
        let h = random_spd(d, 3);
        let mut a = DualActiveSet::new(&h, &[1.0; 10], ActiveSetSettings::default()).unwrap();
        for (i, s) in [(3, 1.0), (7, -1.0), (1, 1.0), (5, 1.0), (9, -1.0), (0, 1.0)] {
            a.add(i, s).unwrap();
            check_factor(&a);
        }
        for p in [1, 0, 3, 2] {
            a.remove(p);
            check_factor(&a);
        }
        a.add(4, 1.0).unwrap();
        a.add(8, -1.0).unwrap();
        check_factor(&a);
        assert_eq!(a.w_idx, vec![1, 5, 4, 8]);
    }

    /// Diagonal `H`: the optimum is the clamp of `-g_i / h_ii`, from any start.
    #[test]
    fn diagonal_closed_form_cold_and_warm() {
        let h = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 2.0, 4.0, 0.5]));
        let g = [3.0, -1.0, 0.4, -0.1];
        let exact = [-1.0, 0.5, -0.1, 0.2];
        let mut a = DualActiveSet::new(&h, &[1.0; 4], ActiveSetSettings::default()).unwrap();
        for start in [[0.0; 4], [1.0, -1.0, 1.0, -1.0], exact] {
            let mut u = start;
            let o = a.solve(&g, &mut u);
            assert_eq!(o.status, QpStatus::Solved);
            for i in 0..4 {
                assert!((u[i] - exact[i]).abs() < 1e-14, "{start:?}: {u:?}");
            }
        }
        // The exact working set as warm start: one iteration.
        let mut u = exact;
        assert_eq!(a.solve(&g, &mut u).iterations, 1);
    }

    #[test]
    fn bad_input_is_rejected_or_flagged() {
        let h = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(DualActiveSet::new(&h, &[1.0, 1.0], ActiveSetSettings::default()).is_err());
        let h = DMatrix::identity(2, 2);
        assert!(DualActiveSet::new(&h, &[1.0], ActiveSetSettings::default()).is_err());
        assert!(DualActiveSet::new(&h, &[1.0, -1.0], ActiveSetSettings::default()).is_err());
        assert!(DualActiveSet::new(&h, &[1.0, f64::NAN], ActiveSetSettings::default()).is_err());
        let mut a = DualActiveSet::new(&h, &[1.0, 1.0], ActiveSetSettings::default()).unwrap();
        let mut u = [0.0; 2];
        assert_eq!(
            a.solve(&[f64::INFINITY, 0.0], &mut u).status,
            QpStatus::NumericalError
        );
        assert_eq!(a.solve(&[1.0], &mut u).status, QpStatus::NumericalError);
        let mut u = [f64::NAN, 0.0];
        assert_eq!(a.solve(&[5.0, -5.0], &mut u).status, QpStatus::Solved);
        assert_eq!(u, [-1.0, 1.0]);
        let mut a = DualActiveSet::new(
            &h,
            &[1.0, 1.0],
            ActiveSetSettings {
                max_iter: 1,
                ..Default::default()
            },
        )
        .unwrap();
        let mut u = [0.0; 2];
        let o = a.solve(&[5.0, -5.0], &mut u);
        assert_eq!(o.status, QpStatus::MaxIter);
        assert!(u.iter().all(|v| v.abs() <= 1.0));
    }

    /// Zero and infinite bounds.
    #[test]
    fn zero_and_infinite_bounds() {
        let h = random_spd(5, 9);
        let ubar = [0.0, f64::INFINITY, 0.2, 0.0, 1e300];
        let mut a = DualActiveSet::new(&h, &ubar, ActiveSetSettings::default()).unwrap();
        let g = [1.0, -2.0, 3.0, -4.0, 5.0];
        let mut u = [0.0; 5];
        assert_eq!(a.solve(&g, &mut u).status, QpStatus::Solved);
        assert_eq!((u[0], u[3]), (0.0, 0.0));
        // KKT: the gradient vanishes on the free variables, has the right sign on the bounds.
        let mut mu = [0.0; 5];
        a.multipliers(&mut mu);
        for i in 0..5 {
            let gi: f64 = (0..5).map(|j| h[(i, j)] * u[j]).sum::<f64>() + g[i];
            assert!((gi + mu[i]).abs() < 1e-12, "{i}: {gi} {}", mu[i]);
        }
    }
}
