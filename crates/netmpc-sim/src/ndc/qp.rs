//! The box-constrained QP `min 1/2 U'HU + g'U  s.t. -ubar <= U <= ubar` of MPC-NDC
//! (docs/theory.md §9, "MPC-NDC baseline"), solved by one of two real solvers behind one interface:
//!
//! - [`QpMethod::Clarabel`]: Clarabel's interior-point QP, `P = H` (upper triangle, CSC),
//!   the box as `[I; -I] U + s = [ubar; ubar]`, `s in NonnegativeConeT(2 Nc m)`. The solver
//!   object is built once and only `q` is updated per sample (`presolve_enable = false`,
//!   `input_sparse_dropzeros = false`), or rebuilt every solve ([`QpMethod::ClarabelRebuild`]).
//! - [`QpMethod::ActiveSet`] (the default): the dual active-set method of DAQP (Arnström,
//!   Bemporad & Axehill 2022) on `H^{-1}` from the Cholesky factor, with recursive `LDL'`
//!   updates of the working-set matrix, warm-started from the working set of the shifted
//!   previous sequence ([`crate::ndc::active_set`]). Exact up to round-off once the working
//!   set is right; typically one iteration in the receding horizon.
//! - [`QpMethod::Fista`]: accelerated projected gradient (Beck & Teboulle 2009) with
//!   gradient-based adaptive restart (O'Donoghue & Candès 2015), step `1/L`,
//!   `L = lambda_max(H)`; the box projection is a clamp. Warm-started from the shifted
//!   previous sequence. Stops when the gradient-map norm `L ||U+ - Y||_inf <= tol`.
//!
//! Which one the controller uses was chosen by measuring (`docs/results.md`, section
//! "NCS-MPC vs MPC-NDC"). The outcome of a solve is a [`QpStatus`], never an error.
use crate::ndc::active_set::{ActiveSetSettings, DualActiveSet};
use crate::ndc::NdcError;
#[cfg(feature = "clarabel-qp")]
use clarabel::algebra::CscMatrix;
#[cfg(feature = "clarabel-qp")]
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::DMatrix;

/// How a QP solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpStatus {
    /// Converged to the tolerance.
    Solved,
    /// Iteration limit reached; the iterate is feasible (box) but not optimal to tolerance.
    MaxIter,
    /// The solver reported (primal or dual) infeasibility.
    Infeasible,
    /// Numerical trouble or any other failure.
    NumericalError,
}

/// Which QP solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpMethod {
    /// Clarabel, built once, `update_q` per solve.
    Clarabel,
    /// Clarabel, rebuilt every solve (for the measurement).
    ClarabelRebuild,
    /// Accelerated projected gradient with restart.
    Fista,
    /// Dual active set (DAQP formulation), warm-started (default after measuring).
    ActiveSet,
}

impl QpMethod {
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "clarabel" => Some(Self::Clarabel),
            "clarabel-rebuild" => Some(Self::ClarabelRebuild),
            "fista" => Some(Self::Fista),
            "active-set" => Some(Self::ActiveSet),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::Clarabel => "clarabel",
            Self::ClarabelRebuild => "clarabel-rebuild",
            Self::Fista => "fista",
            Self::ActiveSet => "active-set",
        }
    }
}

/// Solver settings (documented defaults, per method: [`QpSettings::for_method`]).
#[derive(Clone, Debug, PartialEq)]
pub struct QpSettings {
    pub method: QpMethod,
    /// Active set: primal feasibility tolerance on the bounds (default `1e-9`; the other
    /// tolerances are the [`ActiveSetSettings`] defaults). FISTA: gradient-map tolerance
    /// (default `1e-7`). Clarabel: gap/feasibility tolerances (default `1e-8`).
    pub tol: f64,
    /// Iteration limit (default active set 500, FISTA 20000, Clarabel 100).
    pub max_iter: u32,
}

impl QpSettings {
    /// The documented defaults of `method`.
    pub fn for_method(method: QpMethod) -> Self {
        let (tol, max_iter) = match method {
            QpMethod::ActiveSet => {
                let a = ActiveSetSettings::default();
                (a.primal_tol, a.max_iter)
            }
            QpMethod::Fista => (1e-7, 20_000),
            QpMethod::Clarabel | QpMethod::ClarabelRebuild => (1e-8, 100),
        };
        Self {
            method,
            tol,
            max_iter,
        }
    }
}

impl Default for QpSettings {
    /// The dual active-set solver with its defaults.
    fn default() -> Self {
        Self::for_method(QpMethod::ActiveSet)
    }
}

/// Result of one solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpOutcome {
    pub status: QpStatus,
    pub iterations: u32,
}

/// A box-QP solver for a fixed `H` and `ubar` (preallocated workspace; only `g` changes).
pub struct BoxQp {
    settings: QpSettings,
    /// Dense row-major `H`.
    h: Vec<f64>,
    ubar: Vec<f64>,
    d: usize,
    lipschitz: f64,
    active: Option<DualActiveSet>,
    #[cfg(feature = "clarabel-qp")]
    clarabel: ClarabelQp,
    // FISTA workspace
    y: Vec<f64>,
    x_prev: Vec<f64>,
    grad: Vec<f64>,
}

/// The Clarabel form of the QP (feature `clarabel-qp`): `P`, `A`, `b` and the solver once
/// built.
#[cfg(feature = "clarabel-qp")]
struct ClarabelQp {
    solver: Option<DefaultSolver<f64>>,
    p_csc: CscMatrix<f64>,
    a_csc: CscMatrix<f64>,
    b: Vec<f64>,
}

#[cfg(feature = "clarabel-qp")]
fn clarabel_settings(tol: f64, max_iter: u32) -> DefaultSettings<f64> {
    let mut s = DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .max_iter(max_iter)
        .build()
        .expect("static settings are valid");
    s.chordal_decomposition_enable = false;
    s
}

impl BoxQp {
    /// Set up for `H` (symmetric positive definite) and the element bounds `ubar`.
    pub fn new(h: &DMatrix<f64>, ubar: &[f64], settings: QpSettings) -> Result<Self, NdcError> {
        let d = ubar.len();
        if h.shape() != (d, d) || d == 0 {
            return Err(NdcError::Dimension(format!(
                "QP: H is {:?}, ubar has {d}",
                h.shape()
            )));
        }
        let eig = h.clone().symmetric_eigen();
        let lmin = eig.eigenvalues.min();
        let lmax = eig.eigenvalues.max();
        if lmin.is_nan() || lmin <= 0.0 || !lmax.is_finite() {
            return Err(NdcError::Dimension(format!(
                "QP: H must be positive definite (eigenvalues in [{lmin:e}, {lmax:e}])"
            )));
        }
        if matches!(
            settings.method,
            QpMethod::Clarabel | QpMethod::ClarabelRebuild
        ) && !cfg!(feature = "clarabel-qp")
        {
            return Err(NdcError::Solver(format!(
                "QP method `{}` needs netmpc-sim's cargo feature `clarabel-qp` (this build has no Clarabel)",
                settings.method.name()
            )));
        }
        let mut hrm = vec![0.0; d * d];
        for i in 0..d {
            for j in 0..d {
                hrm[i * d + j] = h[(i, j)];
            }
        }
        let mut qp = Self {
            settings,
            h: hrm,
            ubar: ubar.to_vec(),
            d,
            lipschitz: lmax,
            active: None,
            #[cfg(feature = "clarabel-qp")]
            clarabel: ClarabelQp::new(h, ubar),
            y: vec![0.0; d],
            x_prev: vec![0.0; d],
            grad: vec![0.0; d],
        };
        #[cfg(feature = "clarabel-qp")]
        if qp.settings.method == QpMethod::Clarabel {
            qp.clarabel.solver = Some(qp.build_clarabel(&vec![0.0; d])?);
        }
        if qp.settings.method == QpMethod::ActiveSet {
            let s = ActiveSetSettings {
                primal_tol: qp.settings.tol,
                max_iter: qp.settings.max_iter,
                ..Default::default()
            };
            qp.active = Some(DualActiveSet::new(h, ubar, s)?);
        }
        Ok(qp)
    }
}

#[cfg(feature = "clarabel-qp")]
impl ClarabelQp {
    fn new(h: &DMatrix<f64>, ubar: &[f64]) -> Self {
        let d = ubar.len();
        // Upper triangle of H in CSC.
        let mut colptr = vec![0usize];
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        for j in 0..d {
            for i in 0..=j {
                rowval.push(i);
                nzval.push(h[(i, j)]);
            }
            colptr.push(rowval.len());
        }
        let p_csc = CscMatrix::new(d, d, colptr, rowval, nzval);
        // A = [I; -I].
        let mut colptr = vec![0usize];
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        for j in 0..d {
            rowval.push(j);
            nzval.push(1.0);
            rowval.push(d + j);
            nzval.push(-1.0);
            colptr.push(rowval.len());
        }
        let a_csc = CscMatrix::new(2 * d, d, colptr, rowval, nzval);
        let b: Vec<f64> = ubar.iter().chain(ubar.iter()).copied().collect();
        ClarabelQp {
            solver: None,
            p_csc,
            a_csc,
            b,
        }
    }
}

impl BoxQp {
    #[cfg(feature = "clarabel-qp")]
    fn build_clarabel(&self, g: &[f64]) -> Result<DefaultSolver<f64>, NdcError> {
        let cones = [SupportedConeT::NonnegativeConeT(2 * self.d)];
        let max_iter = self.settings.max_iter.min(200);
        DefaultSolver::new(
            &self.clarabel.p_csc,
            g,
            &self.clarabel.a_csc,
            &self.clarabel.b,
            &cones,
            clarabel_settings(self.settings.tol.max(1e-10), max_iter),
        )
        .map_err(|e| NdcError::Solver(e.to_string()))
    }

    pub fn settings(&self) -> &QpSettings {
        &self.settings
    }

    /// Bytes of solver data beyond `H` and the FISTA vectors: the active set's `H^{-1}`,
    /// factor and workspace (0 for FISTA; a Clarabel solver object is not counted).
    pub fn solver_bytes(&self) -> usize {
        self.active.as_ref().map_or(0, |a| a.state_bytes())
    }

    /// Dimension `Nc m`.
    pub fn dim(&self) -> usize {
        self.d
    }

    /// `1/2 U'HU + g'U`.
    pub fn objective(&self, g: &[f64], u: &[f64]) -> f64 {
        let d = self.d;
        let mut j = 0.0;
        for i in 0..d {
            let row = &self.h[i * d..(i + 1) * d];
            let hu: f64 = row.iter().zip(u).map(|(a, b)| a * b).sum();
            j += 0.5 * u[i] * hu + g[i] * u[i];
        }
        j
    }

    /// Infinity norm of the projected-gradient optimality residual
    /// `U - clamp(U - (HU + g))`: zero exactly at the box-QP optimum.
    pub fn kkt_residual(&self, g: &[f64], u: &[f64]) -> f64 {
        let d = self.d;
        let mut r: f64 = 0.0;
        for i in 0..d {
            let row = &self.h[i * d..(i + 1) * d];
            let gi: f64 = row.iter().zip(u).map(|(a, b)| a * b).sum::<f64>() + g[i];
            let p = (u[i] - gi).clamp(-self.ubar[i], self.ubar[i]);
            r = r.max((u[i] - p).abs());
        }
        r
    }

    /// Solve for the linear term `g`, warm-started from `u` (FISTA: the start point; active
    /// set: the bounds `u` sits on; Clarabel ignores it),
    /// writing the solution into `u`. On a non-`Solved` status `u` still holds a point of
    /// the box (the last iterate, clamped), but the caller should use its fallback.
    pub fn solve(&mut self, g: &[f64], u: &mut [f64]) -> QpOutcome {
        if g.len() != self.d || u.len() != self.d || g.iter().any(|v| !v.is_finite()) {
            return QpOutcome {
                status: QpStatus::NumericalError,
                iterations: 0,
            };
        }
        match self.settings.method {
            QpMethod::Fista => self.fista(g, u),
            QpMethod::ActiveSet => match self.active.as_mut() {
                Some(a) => a.solve(g, u),
                None => QpOutcome {
                    status: QpStatus::NumericalError,
                    iterations: 0,
                },
            },
            QpMethod::Clarabel | QpMethod::ClarabelRebuild => self.clarabel_solve(g, u),
        }
    }

    /// Without the `clarabel-qp` feature a Clarabel method is refused by [`BoxQp::new`].
    #[cfg(not(feature = "clarabel-qp"))]
    fn clarabel_solve(&mut self, _g: &[f64], _u: &mut [f64]) -> QpOutcome {
        QpOutcome {
            status: QpStatus::NumericalError,
            iterations: 0,
        }
    }

    #[cfg(feature = "clarabel-qp")]
    fn clarabel_solve(&mut self, g: &[f64], u: &mut [f64]) -> QpOutcome {
        let rebuild =
            self.settings.method == QpMethod::ClarabelRebuild || self.clarabel.solver.is_none();
        if rebuild {
            match self.build_clarabel(g) {
                Ok(s) => self.clarabel.solver = Some(s),
                Err(_) => {
                    return QpOutcome {
                        status: QpStatus::NumericalError,
                        iterations: 0,
                    }
                }
            }
        }
        let solver = self.clarabel.solver.as_mut().expect("just built");
        if !rebuild && solver.update_q(&g.to_vec()).is_err() {
            return QpOutcome {
                status: QpStatus::NumericalError,
                iterations: 0,
            };
        }
        solver.solve();
        let status = match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => QpStatus::Solved,
            SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIter,
            SolverStatus::PrimalInfeasible
            | SolverStatus::DualInfeasible
            | SolverStatus::AlmostPrimalInfeasible
            | SolverStatus::AlmostDualInfeasible => QpStatus::Infeasible,
            _ => QpStatus::NumericalError,
        };
        for (i, ui) in u.iter_mut().enumerate() {
            let v = solver.solution.x[i];
            *ui = if v.is_finite() {
                v.clamp(-self.ubar[i], self.ubar[i])
            } else {
                0.0
            };
        }
        QpOutcome {
            status,
            iterations: solver.solution.iterations,
        }
    }

    fn gradient(h: &[f64], d: usize, x: &[f64], g: &[f64], out: &mut [f64]) {
        for i in 0..d {
            let row = &h[i * d..(i + 1) * d];
            let mut s = g[i];
            for (a, b) in row.iter().zip(x) {
                s += a * b;
            }
            out[i] = s;
        }
    }

    fn fista(&mut self, g: &[f64], u: &mut [f64]) -> QpOutcome {
        let d = self.d;
        let step = 1.0 / self.lipschitz;
        for i in 0..d {
            u[i] = if u[i].is_finite() {
                u[i].clamp(-self.ubar[i], self.ubar[i])
            } else {
                0.0
            };
        }
        self.y.copy_from_slice(u);
        self.x_prev.copy_from_slice(u);
        let mut t = 1.0f64;
        for it in 1..=self.settings.max_iter {
            Self::gradient(&self.h, d, &self.y, g, &mut self.grad);
            // x+ = clamp(y - grad / L)
            let mut res: f64 = 0.0;
            let mut restart_dot = 0.0;
            for i in 0..d {
                let xn = (self.y[i] - step * self.grad[i]).clamp(-self.ubar[i], self.ubar[i]);
                res = res.max((xn - self.y[i]).abs());
                // gradient restart test: (y - x+)'(x+ - x)
                restart_dot += (self.y[i] - xn) * (xn - self.x_prev[i]);
                u[i] = xn;
            }
            if res * self.lipschitz <= self.settings.tol {
                return QpOutcome {
                    status: QpStatus::Solved,
                    iterations: it,
                };
            }
            let t_next;
            if restart_dot > 0.0 {
                t = 1.0;
                t_next = 1.0;
            } else {
                t_next = 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt());
            }
            let beta = (t - 1.0) / t_next;
            for i in 0..d {
                self.y[i] = u[i] + beta * (u[i] - self.x_prev[i]);
                self.x_prev[i] = u[i];
            }
            t = t_next;
        }
        QpOutcome {
            status: QpStatus::MaxIter,
            iterations: self.settings.max_iter,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_spd(d: usize, seed: u64) -> DMatrix<f64> {
        crate::ndc::test_spd(d, seed, 0.5)
    }

    /// Closed form: diagonal H, the optimum is the clamp of -g_i / h_ii.
    #[test]
    fn diagonal_qp_matches_closed_form() {
        let h = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 2.0, 4.0, 0.5]));
        let g = [3.0, -1.0, 0.4, -0.1];
        let ubar = [1.0, 1.0, 1.0, 1.0];
        let exact = [-1.0, 0.5, -0.1, 0.2];
        for method in [
            QpMethod::ActiveSet,
            QpMethod::Fista,
            QpMethod::Clarabel,
            QpMethod::ClarabelRebuild,
        ] {
            let settings = QpSettings::for_method(method);
            let mut qp = BoxQp::new(&h, &ubar, settings).unwrap();
            let mut u = [0.0; 4];
            let o = qp.solve(&g, &mut u);
            assert_eq!(o.status, QpStatus::Solved, "{method:?}");
            for i in 0..4 {
                assert!(
                    (u[i] - exact[i]).abs() < 1e-6,
                    "{method:?} {i}: {} vs {}",
                    u[i],
                    exact[i]
                );
            }
        }
    }

    /// FISTA and Clarabel agree on the objective of random dense box QPs with active bounds.
    #[cfg(feature = "clarabel-qp")]
    #[test]
    fn fista_agrees_with_clarabel() {
        for seed in 0..5u64 {
            let d = 12;
            let h = random_spd(d, seed + 1);
            let ubar = vec![0.3; d];
            let g: Vec<f64> = (0..d)
                .map(|i| ((i as f64 + seed as f64) * 1.7).sin() * 3.0)
                .collect();
            let mut f = BoxQp::new(&h, &ubar, QpSettings::for_method(QpMethod::Fista)).unwrap();
            let mut c = BoxQp::new(
                &h,
                &ubar,
                QpSettings {
                    method: QpMethod::Clarabel,
                    tol: 1e-9,
                    max_iter: 100,
                },
            )
            .unwrap();
            let (mut uf, mut uc) = (vec![0.0; d], vec![0.0; d]);
            assert_eq!(f.solve(&g, &mut uf).status, QpStatus::Solved);
            assert_eq!(c.solve(&g, &mut uc).status, QpStatus::Solved);
            let (jf, jc) = (f.objective(&g, &uf), c.objective(&g, &uc));
            assert!(
                (jf - jc).abs() <= 1e-6 * (1.0 + jc.abs()),
                "seed {seed}: {jf} vs {jc}"
            );
            assert!(f.kkt_residual(&g, &uf) < 1e-6);
            assert!(
                uf.iter().any(|v| (v.abs() - 0.3).abs() < 1e-9),
                "no active bound: test is vacuous"
            );
        }
    }

    #[test]
    fn bad_inputs_are_rejected_or_flagged() {
        let h = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]); // indefinite
        assert!(BoxQp::new(&h, &[1.0, 1.0], QpSettings::default()).is_err());
        let h = DMatrix::identity(2, 2);
        assert!(BoxQp::new(&h, &[1.0], QpSettings::default()).is_err());
        let mut qp = BoxQp::new(&h, &[1.0, 1.0], QpSettings::default()).unwrap();
        let mut u = [0.0; 2];
        assert_eq!(
            qp.solve(&[f64::NAN, 0.0], &mut u).status,
            QpStatus::NumericalError
        );
        let mut qp = BoxQp::new(
            &h,
            &[1.0, 1.0],
            QpSettings {
                max_iter: 1,
                ..QpSettings::for_method(QpMethod::Fista)
            },
        )
        .unwrap();
        let h2 = qp.solve(&[5.0, -5.0], &mut u);
        // One projected step from 0 with L = 1 lands exactly on the optimum (-1, 1) but
        // convergence is only detected on the next iteration.
        assert_eq!(h2.status, QpStatus::MaxIter);
    }
}
