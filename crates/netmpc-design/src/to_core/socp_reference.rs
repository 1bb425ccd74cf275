//! Reference formulation of the online SOCP (paper (25)-(27), docs/theory.md §6, "Online phase")
//! for Clarabel, built directly from the artifact (nalgebra Cholesky of `P_k`, not the
//! core's), used by the tests and by `netmpc bench-online`.
//!
//! Variables `z = (u, s)`, objective `min s`; cones: per vertex the SOC
//! `(s, L_k'(Phi_j x + G_j u))`, per vertex the SOC `(c_j, L_k'(Phi_j x + G_j u))` when
//! tightened, and U as `NonnegativeConeT` rows `u_max -+ u >= 0` (box) or the SOC
//! `(r, u)` (ball). Only `b` depends on `x`, so one solver per target set is reused with
//! `update_b` (`presolve_enable = false`, which that requires).
use crate::artifact::{DesignArtifact, FamilyId};
use crate::matrix::Mat;
use crate::model::InputSet;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Outcome of a reference solve.
#[derive(Clone, Debug)]
pub struct RefSolution {
    pub status: SolverStatus,
    pub u: Vec<f64>,
    pub s: f64,
}

/// One target set's SOCP, ready for repeated solves at different `x`.
pub struct ReferenceSocp {
    n: usize,
    m: usize,
    /// `L_k' Phi_j` per vertex (for `b = a_j`).
    lphi: Vec<Mat>,
    /// Row offset of each vertex's `y_j` rows in `b`, objective cone and cap cone.
    y_rows: Vec<(usize, Option<usize>)>,
    b: Vec<f64>,
    solver: DefaultSolver<f64>,
}

/// Tight Clarabel settings used as the reference.
pub fn tight_settings() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .tol_gap_abs(1e-9)
        .tol_gap_rel(1e-9)
        .tol_feas(1e-9)
        .tol_ktratio(1e-7)
        .max_iter(200)
        .build()
        .expect("valid Clarabel settings")
}

impl ReferenceSocp {
    /// Build the SOCP with target `T_k` of `family` and radii scale `scale` (`Some(1)`:
    /// design radii, `Some(a/h_d)`: age-aware, `None`: no `c_j` rows). `x` is the
    /// initial state (may be changed by [`ReferenceSocp::solve_at`]).
    pub fn new(
        a: &DesignArtifact,
        family: FamilyId,
        k: usize,
        scale: Option<f64>,
        x: &[f64],
    ) -> Result<Self, String> {
        let fr = a.family(family);
        let p = fr.sets.get(k).ok_or("target index out of range")?;
        let chol = nalgebra::Cholesky::new(p.clone()).ok_or("P_k is not PD")?;
        let lt = chol.l().transpose();
        let verts = &a.model.vertices;
        let n = p.nrows();
        let m = verts[0].g.ncols();
        let nz = m + 1;
        let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
        let mut b = Vec::new();
        let mut cones = Vec::new();
        let mut lphi = Vec::new();
        let mut y_rows = Vec::new();
        let mut row = 0usize;
        for (j, v) in verts.iter().enumerate() {
            let lg = &lt * &v.g;
            lphi.push(&lt * &v.phi);
            let push_y =
                |row0: usize, ii: &mut Vec<usize>, jj: &mut Vec<usize>, vv: &mut Vec<f64>| {
                    for r in 0..n {
                        for c in 0..m {
                            if lg[(r, c)] != 0.0 {
                                ii.push(row0 + r);
                                jj.push(c);
                                vv.push(-lg[(r, c)]);
                            }
                        }
                    }
                };
            // objective cone (s; y_j): -s row then -M_j u rows
            ii.push(row);
            jj.push(m);
            vv.push(-1.0);
            b.push(0.0);
            push_y(row + 1, &mut ii, &mut jj, &mut vv);
            let obj_row = row + 1;
            b.extend(std::iter::repeat_n(0.0, n));
            row += n + 1;
            cones.push(SupportedConeT::SecondOrderConeT(n + 1));
            let mut cap_row = None;
            if let Some(sc) = scale {
                b.push(1.0 - fr.radii[k][j] * sc);
                push_y(row + 1, &mut ii, &mut jj, &mut vv);
                cap_row = Some(row + 1);
                b.extend(std::iter::repeat_n(0.0, n));
                row += n + 1;
                cones.push(SupportedConeT::SecondOrderConeT(n + 1));
            }
            y_rows.push((obj_row, cap_row));
        }
        match &a.model.input {
            InputSet::Box { u_max } => {
                for (c, ub) in u_max.iter().enumerate().take(m) {
                    ii.push(row + c);
                    jj.push(c);
                    vv.push(1.0);
                    b.push(*ub);
                    ii.push(row + m + c);
                    jj.push(c);
                    vv.push(-1.0);
                }
                b.extend(u_max.iter().copied());
                row += 2 * m;
                cones.push(SupportedConeT::NonnegativeConeT(2 * m));
            }
            InputSet::Ball { u_radius } => {
                b.push(*u_radius);
                for c in 0..m {
                    ii.push(row + 1 + c);
                    jj.push(c);
                    vv.push(-1.0);
                    b.push(0.0);
                }
                row += m + 1;
                cones.push(SupportedConeT::SecondOrderConeT(m + 1));
            }
        }
        let amat = CscMatrix::new_from_triplets(row, nz, ii, jj, vv);
        let pmat = CscMatrix::zeros((nz, nz));
        let mut q = vec![0.0; nz];
        q[m] = 1.0;
        fill_b(&lphi, &y_rows, n, x, &mut b);
        let solver = DefaultSolver::new(&pmat, &q, &amat, &b, &cones, tight_settings())
            .map_err(|e| format!("Clarabel setup: {e:?}"))?;
        Ok(ReferenceSocp {
            n,
            m,
            lphi,
            y_rows,
            b,
            solver,
        })
    }

    /// Solve at state `x` (reusing the factorisation structure via `update_b`).
    pub fn solve_at(&mut self, x: &[f64]) -> RefSolution {
        fill_b(&self.lphi, &self.y_rows, self.n, x, &mut self.b);
        let _ = self.solver.update_b(&self.b);
        self.solver.solve();
        let sol = &self.solver.solution;
        RefSolution {
            status: sol.status,
            u: sol.x[..self.m].to_vec(),
            s: sol.x[self.m],
        }
    }
}

/// `b` rows `a_j = L_k' Phi_j x` of the objective and cap cones.
fn fill_b(lphi: &[Mat], y_rows: &[(usize, Option<usize>)], n: usize, x: &[f64], b: &mut [f64]) {
    let xv = nalgebra::DVector::from_column_slice(&x[..n]);
    for (j, lp) in lphi.iter().enumerate() {
        let aj = lp * &xv;
        let (o, c) = y_rows[j];
        for r in 0..n {
            b[o + r] = aj[r];
            if let Some(c) = c {
                b[c + r] = aj[r];
            }
        }
    }
}

/// One-shot convenience: build and solve.
pub fn solve_once(
    a: &DesignArtifact,
    family: FamilyId,
    k: usize,
    scale: Option<f64>,
    x: &[f64],
) -> Result<RefSolution, String> {
    let mut r = ReferenceSocp::new(a, family, k, scale, x)?;
    Ok(r.solve_at(x))
}
