//! A small modelling layer over Clarabel for the design SDPs.
//!
//! - scalar decision variables (indices into `x`);
//! - [`Affine`] scalar expressions `c + sum a_i x_i` (sparse, sorted);
//! - [`MatExpr`] affine matrix expressions `M0 + sum x_i M_i`, built from constant
//!   matrices, symmetric/full matrix variables, products with constant matrices, sums
//!   and block matrices;
//! - constraints `M(x) >= 0` (PSD triangle cone, packed by [`super::svec`]), `a(x) >= 0`,
//!   `a(x) = 0` and `(a, b, c)` in the exponential cone
//!   `K_exp = cl{(x, y, z) : y > 0, y exp(x / y) <= z}`.
//!
//! [`Problem::solve`] assembles Clarabel's standard form `min q'x  s.t.  A x + s = b,
//! s in K` (every block stores `s = affine(x)`, hence `A = -coeffs`, `b = constant`) and
//! returns a [`Solution`] whose [`SolveStatus`] says how the solve ended: a status, not an
//! error.
use super::svec;
use crate::matrix::Mat;
use crate::model::SolverTolerances;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Scalar affine expression `c + sum_i a_i x_i`, terms sorted by variable and merged.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Affine {
    pub c: f64,
    pub terms: Vec<(usize, f64)>,
}

impl Affine {
    pub fn constant(c: f64) -> Self {
        Self {
            c,
            terms: Vec::new(),
        }
    }
    pub fn var(i: usize) -> Self {
        Self {
            c: 0.0,
            terms: vec![(i, 1.0)],
        }
    }
    /// `a * self`.
    pub fn scaled(&self, a: f64) -> Self {
        if a == 0.0 {
            return Self::default();
        }
        Self {
            c: self.c * a,
            terms: self.terms.iter().map(|&(i, v)| (i, v * a)).collect(),
        }
    }
    /// `self + a * other` (sorted merge).
    pub fn axpy(&self, a: f64, other: &Affine) -> Self {
        if a == 0.0 {
            return self.clone();
        }
        let mut terms = Vec::with_capacity(self.terms.len() + other.terms.len());
        let (mut p, mut q) = (0, 0);
        while p < self.terms.len() || q < other.terms.len() {
            let take_self = q >= other.terms.len()
                || (p < self.terms.len() && self.terms[p].0 < other.terms[q].0);
            let take_other = p >= self.terms.len()
                || (q < other.terms.len() && other.terms[q].0 < self.terms[p].0);
            if take_self {
                terms.push(self.terms[p]);
                p += 1;
            } else if take_other {
                terms.push((other.terms[q].0, a * other.terms[q].1));
                q += 1;
            } else {
                let v = self.terms[p].1 + a * other.terms[q].1;
                if v != 0.0 {
                    terms.push((self.terms[p].0, v));
                }
                p += 1;
                q += 1;
            }
        }
        Self {
            c: self.c + a * other.c,
            terms,
        }
    }
    pub fn add(&self, other: &Affine) -> Self {
        self.axpy(1.0, other)
    }
    pub fn sub(&self, other: &Affine) -> Self {
        self.axpy(-1.0, other)
    }
    pub fn plus_const(&self, c: f64) -> Self {
        let mut s = self.clone();
        s.c += c;
        s
    }
    /// Value at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.c + self.terms.iter().map(|&(i, v)| v * x[i]).sum::<f64>()
    }
}

/// Affine matrix expression, column-major storage of one [`Affine`] per entry.
#[derive(Clone, Debug, PartialEq)]
pub struct MatExpr {
    pub rows: usize,
    pub cols: usize,
    data: Vec<Affine>,
}

impl MatExpr {
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self {
            rows,
            cols,
            data: vec![Affine::default(); rows * cols],
        }
    }
    pub fn from_fn(rows: usize, cols: usize, mut f: impl FnMut(usize, usize) -> Affine) -> Self {
        let mut data = Vec::with_capacity(rows * cols);
        for j in 0..cols {
            for i in 0..rows {
                data.push(f(i, j));
            }
        }
        Self { rows, cols, data }
    }
    pub fn constant(m: &Mat) -> Self {
        Self::from_fn(m.nrows(), m.ncols(), |i, j| Affine::constant(m[(i, j)]))
    }
    /// `a I` (n x n).
    pub fn identity(n: usize, a: f64) -> Self {
        Self::from_fn(n, n, |i, j| Affine::constant(if i == j { a } else { 0.0 }))
    }
    pub fn get(&self, i: usize, j: usize) -> &Affine {
        &self.data[j * self.rows + i]
    }
    pub fn set(&mut self, i: usize, j: usize, a: Affine) {
        self.data[j * self.rows + i] = a;
    }
    pub fn transpose(&self) -> Self {
        Self::from_fn(self.cols, self.rows, |i, j| self.get(j, i).clone())
    }
    pub fn add(&self, o: &MatExpr) -> Self {
        assert_eq!(
            (self.rows, self.cols),
            (o.rows, o.cols),
            "MatExpr::add shape"
        );
        Self::from_fn(self.rows, self.cols, |i, j| self.get(i, j).add(o.get(i, j)))
    }
    pub fn sub(&self, o: &MatExpr) -> Self {
        assert_eq!(
            (self.rows, self.cols),
            (o.rows, o.cols),
            "MatExpr::sub shape"
        );
        Self::from_fn(self.rows, self.cols, |i, j| self.get(i, j).sub(o.get(i, j)))
    }
    pub fn scale(&self, a: f64) -> Self {
        Self::from_fn(self.rows, self.cols, |i, j| self.get(i, j).scaled(a))
    }
    /// `self + o'`.
    pub fn add_transpose_of(&self, o: &MatExpr) -> Self {
        self.add(&o.transpose())
    }
    /// `A * self` for a constant `A`.
    pub fn lmul(&self, a: &Mat) -> Self {
        assert_eq!(a.ncols(), self.rows, "MatExpr::lmul shape");
        Self::from_fn(a.nrows(), self.cols, |i, j| {
            let mut acc = Affine::default();
            for k in 0..self.rows {
                let v = a[(i, k)];
                if v != 0.0 {
                    acc = acc.axpy(v, self.get(k, j));
                }
            }
            acc
        })
    }
    /// `self * A` for a constant `A`.
    pub fn rmul(&self, a: &Mat) -> Self {
        assert_eq!(a.nrows(), self.cols, "MatExpr::rmul shape");
        Self::from_fn(self.rows, a.ncols(), |i, j| {
            let mut acc = Affine::default();
            for k in 0..self.cols {
                let v = a[(k, j)];
                if v != 0.0 {
                    acc = acc.axpy(v, self.get(i, k));
                }
            }
            acc
        })
    }
    /// Block matrix from rows of blocks; `None` is a zero block (its size is taken from
    /// the other blocks of its block row/column).
    pub fn blocks(grid: &[Vec<Option<&MatExpr>>]) -> Self {
        let br = grid.len();
        let bc = grid[0].len();
        let mut rh = vec![0usize; br];
        let mut cw = vec![0usize; bc];
        for (i, row) in grid.iter().enumerate() {
            assert_eq!(row.len(), bc, "ragged block grid");
            for (j, b) in row.iter().enumerate() {
                if let Some(b) = b {
                    rh[i] = rh[i].max(b.rows);
                    cw[j] = cw[j].max(b.cols);
                }
            }
        }
        let (rows, cols) = (rh.iter().sum(), cw.iter().sum());
        let mut out = Self::zeros(rows, cols);
        let mut r0 = 0;
        for (i, row) in grid.iter().enumerate() {
            let mut c0 = 0;
            for (j, b) in row.iter().enumerate() {
                if let Some(b) = b {
                    assert_eq!((b.rows, b.cols), (rh[i], cw[j]), "block ({i},{j}) size");
                    for c in 0..b.cols {
                        for r in 0..b.rows {
                            out.set(r0 + r, c0 + c, b.get(r, c).clone());
                        }
                    }
                }
                c0 += cw[j];
            }
            r0 += rh[i];
        }
        out
    }
    /// Value at `x`.
    pub fn eval(&self, x: &[f64]) -> Mat {
        Mat::from_fn(self.rows, self.cols, |i, j| self.get(i, j).eval(x))
    }
}

/// Kind of a cone block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConeKind {
    Zero,
    Nonneg,
    /// PSD cone of an `n x n` matrix.
    Psd(usize),
    Exp,
    /// Second-order cone `{(t, x) : ||x|| <= t}` of dimension `n` (`t` first).
    Soc(usize),
}

#[derive(Clone, Debug)]
struct Block {
    kind: ConeKind,
    label: String,
    /// `s = rows(x)`, one affine expression per cone coordinate.
    rows: Vec<Affine>,
    /// The symmetric matrix of a PSD block (kept for margins).
    mat: Option<MatExpr>,
}

/// How a solve ended (Clarabel's status, condensed). A status, not an error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveStatus {
    Solved,
    AlmostSolved,
    Infeasible,
    Unbounded,
    MaxIter,
    MaxTime,
    NumericalError,
    InsufficientProgress,
    Other,
}

impl SolveStatus {
    /// Solved to full or reduced accuracy.
    pub fn is_ok(self) -> bool {
        matches!(self, SolveStatus::Solved | SolveStatus::AlmostSolved)
    }
    pub fn as_str(self) -> &'static str {
        match self {
            SolveStatus::Solved => "solved",
            SolveStatus::AlmostSolved => "almost_solved",
            SolveStatus::Infeasible => "infeasible",
            SolveStatus::Unbounded => "unbounded",
            SolveStatus::MaxIter => "max_iter",
            SolveStatus::MaxTime => "max_time",
            SolveStatus::NumericalError => "numerical_error",
            SolveStatus::InsufficientProgress => "insufficient_progress",
            SolveStatus::Other => "other",
        }
    }
    fn from_clarabel(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Solved => SolveStatus::Solved,
            SolverStatus::AlmostSolved => SolveStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                SolveStatus::Infeasible
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                SolveStatus::Unbounded
            }
            SolverStatus::MaxIterations => SolveStatus::MaxIter,
            SolverStatus::MaxTime => SolveStatus::MaxTime,
            SolverStatus::NumericalError => SolveStatus::NumericalError,
            SolverStatus::InsufficientProgress => SolveStatus::InsufficientProgress,
            _ => SolveStatus::Other,
        }
    }
}

impl std::fmt::Display for SolveStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Result of [`Problem::solve`].
#[derive(Clone, Debug)]
pub struct Solution {
    pub status: SolveStatus,
    /// Primal variables.
    pub x: Vec<f64>,
    /// Primal objective `q'x`.
    pub objective: f64,
    pub iterations: u32,
    pub seconds: f64,
}

impl Solution {
    /// The artifact's record of this solve, named `step`.
    pub fn record(&self, step: impl Into<String>) -> crate::artifact::SolveRecord {
        crate::artifact::SolveRecord {
            step: step.into(),
            status: self.status.as_str().into(),
            iterations: self.iterations,
            seconds: self.seconds,
        }
    }
    pub fn value(&self, e: &Affine) -> f64 {
        e.eval(&self.x)
    }
    pub fn mat(&self, e: &MatExpr) -> Mat {
        e.eval(&self.x)
    }
}

/// An SDP under construction: variables, objective and cone constraints.
#[derive(Clone, Debug, Default)]
pub struct Problem {
    nvars: usize,
    q: Vec<(usize, f64)>,
    blocks: Vec<Block>,
}

impl Problem {
    pub fn new() -> Self {
        Self::default()
    }
    /// Number of scalar variables so far.
    pub fn nvars(&self) -> usize {
        self.nvars
    }
    /// A new scalar variable.
    pub fn var(&mut self) -> Affine {
        self.nvars += 1;
        Affine::var(self.nvars - 1)
    }
    /// A symmetric `n x n` matrix variable (`n (n+1)/2` scalars).
    pub fn sym_var(&mut self, n: usize) -> MatExpr {
        let base = self.nvars;
        self.nvars += svec::len(n);
        MatExpr::from_fn(n, n, |i, j| Affine::var(base + svec::index(i, j)))
    }
    /// A full `r x c` matrix variable.
    pub fn full_var(&mut self, r: usize, c: usize) -> MatExpr {
        let base = self.nvars;
        self.nvars += r * c;
        MatExpr::from_fn(r, c, |i, j| Affine::var(base + j * r + i))
    }
    /// A lower-triangular `n x n` matrix variable (zeros above the diagonal).
    pub fn lower_var(&mut self, n: usize) -> MatExpr {
        let base = self.nvars;
        self.nvars += svec::len(n);
        MatExpr::from_fn(n, n, |i, j| {
            if i >= j {
                Affine::var(base + svec::index(i, j))
            } else {
                Affine::default()
            }
        })
    }
    /// Objective `min e` (the constant is dropped). Replaces any previous objective.
    pub fn minimize(&mut self, e: &Affine) {
        self.q = e.terms.clone();
    }
    /// Objective `max e`.
    pub fn maximize(&mut self, e: &Affine) {
        self.q = e.scaled(-1.0).terms;
    }
    /// `M(x) >= 0` in the PSD cone; `M` is symmetrised as `(M + M')/2`.
    pub fn psd(&mut self, m: &MatExpr, label: impl Into<String>) {
        assert_eq!(m.rows, m.cols, "psd needs a square expression");
        let n = m.rows;
        let sym = MatExpr::from_fn(n, n, |i, j| {
            if i == j {
                m.get(i, i).clone()
            } else {
                m.get(i, j).add(m.get(j, i)).scaled(0.5)
            }
        });
        let mut rows = Vec::with_capacity(svec::len(n));
        for c in 0..n {
            for r in 0..=c {
                rows.push(sym.get(r, c).scaled(svec::scale(r, c)));
            }
        }
        self.blocks.push(Block {
            kind: ConeKind::Psd(n),
            label: label.into(),
            rows,
            mat: Some(sym),
        });
    }
    /// `e(x) >= 0`.
    pub fn nonneg(&mut self, e: Affine, label: impl Into<String>) {
        self.push_scalar(ConeKind::Nonneg, e, label.into());
    }
    /// `a(x) <= b(x)`.
    pub fn le(&mut self, a: &Affine, b: &Affine, label: impl Into<String>) {
        self.nonneg(b.sub(a), label);
    }
    /// `e(x) = 0`.
    pub fn eq_zero(&mut self, e: Affine, label: impl Into<String>) {
        self.push_scalar(ConeKind::Zero, e, label.into());
    }
    /// `(a, b, c)` in `K_exp = cl{(x, y, z) : y > 0, y exp(x / y) <= z}`.
    pub fn exp_cone(&mut self, a: Affine, b: Affine, c: Affine, label: impl Into<String>) {
        self.blocks.push(Block {
            kind: ConeKind::Exp,
            label: label.into(),
            rows: vec![a, b, c],
            mat: None,
        });
    }
    /// `(t, x)` in the second-order cone, `||x|| <= t`.
    pub fn soc(&mut self, t: Affine, x: Vec<Affine>, label: impl Into<String>) {
        let mut rows = Vec::with_capacity(x.len() + 1);
        rows.push(t);
        rows.extend(x);
        self.blocks.push(Block {
            kind: ConeKind::Soc(rows.len()),
            label: label.into(),
            rows,
            mat: None,
        });
    }
    /// `u <= sqrt(a b)` with `a, b >= 0` (the rotated cone as a second-order cone:
    /// `||(a - b, 2 u)|| <= a + b`).
    pub fn geo2(&mut self, u: &Affine, a: &Affine, b: &Affine, label: impl Into<String>) {
        self.soc(a.add(b), vec![a.sub(b), u.scaled(2.0)], label);
    }
    /// `t <= log(z)`, i.e. `(t, 1, z)` in `K_exp`.
    pub fn log_ge(&mut self, t: &Affine, z: &Affine, label: impl Into<String>) {
        self.exp_cone(t.clone(), Affine::constant(1.0), z.clone(), label);
    }

    fn push_scalar(&mut self, kind: ConeKind, e: Affine, label: String) {
        // Merge with the previous block of the same scalar kind.
        if let Some(last) = self.blocks.last_mut() {
            if last.kind == kind {
                last.rows.push(e);
                return;
            }
        }
        self.blocks.push(Block {
            kind,
            label,
            rows: vec![e],
            mat: None,
        });
    }

    /// Smallest eigenvalue of every PSD block at `x`, with its label: the LMI margins of a
    /// solution (independent of the solver's own slack).
    pub fn psd_margins(&self, x: &[f64]) -> Vec<(String, f64)> {
        self.blocks
            .iter()
            .filter_map(|b| {
                b.mat.as_ref().map(|m| {
                    let v = m.eval(x);
                    (b.label.clone(), min_eig(&v))
                })
            })
            .collect()
    }

    /// Assemble and solve with Clarabel (`verbose = false`), tolerances from `tol`.
    pub fn solve(&self, tol: &SolverTolerances) -> Solution {
        self.solve_with(tol, Kkt::Auto)
    }

    /// [`Problem::solve`] with a choice of the KKT factorisation.
    pub fn solve_with(&self, tol: &SolverTolerances, kkt: Kkt) -> Solution {
        let n = self.nvars;
        let mut ii = Vec::new();
        let mut jj = Vec::new();
        let mut vv = Vec::new();
        let mut b = Vec::new();
        let mut cones = Vec::with_capacity(self.blocks.len());
        let mut row = 0usize;
        for blk in &self.blocks {
            for a in &blk.rows {
                for &(j, v) in &a.terms {
                    ii.push(row);
                    jj.push(j);
                    vv.push(-v);
                }
                b.push(a.c);
                row += 1;
            }
            cones.push(match blk.kind {
                ConeKind::Zero => SupportedConeT::ZeroConeT(blk.rows.len()),
                ConeKind::Nonneg => SupportedConeT::NonnegativeConeT(blk.rows.len()),
                ConeKind::Psd(k) => SupportedConeT::PSDTriangleConeT(k),
                ConeKind::Exp => SupportedConeT::ExponentialConeT(),
                ConeKind::Soc(k) => SupportedConeT::SecondOrderConeT(k),
            });
        }
        let a = CscMatrix::new_from_triplets(row, n, ii, jj, vv);
        let p = CscMatrix::zeros((n, n));
        let mut q = vec![0.0; n];
        for &(j, v) in &self.q {
            q[j] += v;
        }
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(tol.max_iter)
            .tol_gap_abs(tol.tol_gap_abs)
            .tol_gap_rel(tol.tol_gap_rel)
            .tol_feas(tol.tol_feas)
            .direct_solve_method(kkt.method().to_string())
            .build()
            .expect("valid Clarabel settings");
        let t0 = std::time::Instant::now();
        let mut solver = match DefaultSolver::new(&p, &q, &a, &b, &cones, settings) {
            Ok(s) => s,
            Err(_) => {
                return Solution {
                    status: SolveStatus::Other,
                    x: vec![f64::NAN; n],
                    objective: f64::NAN,
                    iterations: 0,
                    seconds: t0.elapsed().as_secs_f64(),
                }
            }
        };
        solver.solve();
        let s = &solver.solution;
        Solution {
            status: SolveStatus::from_clarabel(s.status),
            x: s.x.clone(),
            objective: s.obj_val,
            iterations: s.iterations,
            seconds: t0.elapsed().as_secs_f64(),
        }
    }
}

/// The sparse LDL factorisation of Clarabel's KKT systems.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Kkt {
    /// Clarabel's choice (default): QDLDL when the factor is sparse (flops per nonzero of
    /// the factor below 40), else faer's supernodal LDL.
    #[default]
    Auto,
    /// QDLDL (simplicial).
    Qdldl,
    /// faer (supernodal).
    Faer,
}

impl Kkt {
    fn method(self) -> &'static str {
        match self {
            Kkt::Auto => "auto",
            Kkt::Qdldl => "qdldl",
            Kkt::Faer => "faer",
        }
    }
}

/// Smallest eigenvalue of the symmetric part of `m`.
pub fn min_eig(m: &Mat) -> f64 {
    let s = (m + m.transpose()) * 0.5;
    s.symmetric_eigenvalues()
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min)
}

/// Largest eigenvalue of the symmetric part of `m`.
pub fn max_eig(m: &Mat) -> f64 {
    let s = (m + m.transpose()) * 0.5;
    s.symmetric_eigenvalues()
        .iter()
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_cone_convention() {
        // max t s.t. t <= log z, z <= 2: t = ln 2.
        let mut p = Problem::new();
        let t = p.var();
        let z = p.var();
        p.log_ge(&t, &z, "log");
        p.le(&z, &Affine::constant(2.0), "z");
        p.maximize(&t);
        let s = p.solve(&SolverTolerances::default());
        assert_eq!(s.status, SolveStatus::Solved);
        assert!((s.value(&t) - 2f64.ln()).abs() < 1e-6, "{}", s.value(&t));
    }

    #[test]
    fn affine_merge() {
        let a = Affine::var(1)
            .axpy(2.0, &Affine::var(0))
            .axpy(-1.0, &Affine::var(1));
        assert_eq!(a.terms, vec![(0, 2.0)]);
    }
}
