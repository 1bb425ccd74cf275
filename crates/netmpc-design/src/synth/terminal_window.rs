//! The fixed-gain window terminal (docs/theory.md §11, "The terminal window check",
//! "Fixed-gain window terminal"): the terminal gain `K_0` is kept and a general
//! symmetric window matrix `M_0` (size `n(h+1)`) is re-solved so that the level set
//! `{z : z'M_0 z <= 1}` of the window `z = [x(t); ...; x(t-h)]` is invariant under every
//! window map `A_{j,tau}(K_0)` and satisfies the window input rows for every `tau <= h`.
//! With `K_0` fixed every constraint is linear in `M_0`:
//!
//! - decrease `(1 - delta) M_0 - A_{j,tau}' M_0 A_{j,tau} >= 0` (every vertex, every delay);
//! - window input rows `[ubar^2, K_0 E_tau; *, M_0] >= 0` (box: one per input; ball:
//!   `[r^2 I, K_0 E_tau; *, M_0] >= 0`), i.e. `K_0 E_tau E(M_0) ⊆ U`;
//! - X_op rows `[xbar_k^2, e_k' E_b; *, M_0] >= 0` for every sample `b` of the window;
//! - objective: the volume of the constant-history set `E(C)`, `C = 1' M_0 1` (the sum of
//!   all blocks), i.e. `min log det C`, which is concave: it is minimised by a few
//!   linearisations `min trace(C_k^-1 C)` (each step cannot increase `log det C`, by
//!   concavity `log det C <= log det C_k + trace(C_k^-1 (C - C_k))`).
//!
//! Solved in the scaled coordinates of [`Scaled`]; the result is to be re-checked by the
//! solver-free [`crate::certify::window::analyse`], which is what certifies it.
use super::lmi::input_rows;
use super::scaling::Scaled;
use super::sdp::{MatExpr, Problem, SolveStatus};
use crate::artifact::SolveRecord;
use crate::matrix::Mat;
use crate::model::{InputSet, SolverTolerances};

/// One fixed-gain window terminal problem (scaled coordinates).
#[derive(Clone, Debug)]
pub struct WindowTerminalSpec<'a> {
    pub sc: &'a Scaled,
    pub input: &'a InputSet,
    /// `K_hat_0` (scaled gain, m x n).
    pub k: &'a Mat,
    /// Window length / largest delay `h`.
    pub h: usize,
    /// Strictness of the decrease, `rho <= 1 - delta` (default `1e-6`).
    pub delta: f64,
    /// Input rows are imposed at `ubar^2 shrink` (default `1 - 1e-6`).
    pub shrink: f64,
    /// Window samples are kept in `xop_fraction * X_op`.
    pub xop_fraction: f64,
    /// Start of the linearisation: `C_0` (scaled), e.g. the current `P + h S`.
    pub c_start: &'a Mat,
    /// Number of linearised solves (default 3).
    pub iterations: usize,
    pub tol: &'a SolverTolerances,
}

/// The solution: `M_0` and the constant-history shape `C = 1' M_0 1` (scaled).
#[derive(Clone, Debug)]
pub struct WindowTerminal {
    pub m: Mat,
    pub c: Mat,
    pub records: Vec<SolveRecord>,
}

/// `sum_{a,b} M_ab` as an expression (the constant-history shape).
fn const_history(m: &MatExpr, n: usize, h: usize) -> MatExpr {
    let mut c = MatExpr::zeros(n, n);
    for a in 0..=h {
        for b in 0..=h {
            let blk = MatExpr::from_fn(n, n, |r, q| m.get(a * n + r, b * n + q).clone());
            c = c.add(&blk);
        }
    }
    c
}

/// Solve the fixed-gain window terminal. On a failed solve the status and its record.
pub fn solve_window_terminal(
    spec: &WindowTerminalSpec,
) -> Result<WindowTerminal, (SolveStatus, SolveRecord)> {
    let sc = spec.sc;
    let (n, h) = (sc.n(), spec.h);
    let nn = n * (h + 1);
    let mut c_ref = spec.c_start.clone();
    let mut records = Vec::new();
    let mut best = None;
    for it in 0..spec.iterations.max(1) {
        let mut p = Problem::new();
        let m = p.sym_var(nn);
        for tau in 0..=h {
            for j in 0..sc.l() {
                let a = crate::certify::window::window_map(&sc.a[j], &sc.b[j], spec.k, h, tau);
                let ama = m.rmul(&a).lmul(&a.transpose());
                p.psd(
                    &m.scale(1.0 - spec.delta).sub(&ama),
                    format!("window.decrease.v{j}.tau{tau}"),
                );
            }
            let ke = MatExpr::constant(&(spec.k * crate::certify::window::selector(n, h, tau)));
            input_rows(
                &mut p,
                spec.input,
                &ke,
                &m,
                &format!("window.tau{tau}"),
                spec.shrink,
            );
        }
        for b in 0..=h {
            for k in 0..n {
                let xb = sc.xbar[k] * spec.xop_fraction;
                let e = MatExpr::from_fn(1, nn, |_, c| {
                    super::sdp::Affine::constant(if c == b * n + k { 1.0 } else { 0.0 })
                });
                let et = e.transpose();
                let c = MatExpr::identity(1, xb * xb);
                p.psd(
                    &MatExpr::blocks(&[vec![Some(&c), Some(&e)], vec![Some(&et), Some(&m)]]),
                    format!("window.xop.b{b}.{k}"),
                );
            }
        }
        let c = const_history(&m, n, h);
        let Some(ci) = c_ref.clone().try_inverse() else {
            break;
        };
        let mut obj = super::sdp::Affine::default();
        for r in 0..n {
            for q in 0..n {
                obj = obj.axpy(ci[(q, r)], c.get(r, q));
            }
        }
        p.minimize(&obj);
        let s = p.solve(spec.tol);
        let record = s.record(format!(
            "fixed-gain window terminal h={h}, linearisation {it}"
        ));
        records.push(record.clone());
        if !s.status.is_ok() {
            if best.is_none() {
                return Err((s.status, record));
            }
            break;
        }
        let mv = s.mat(&m);
        let mv = (&mv + mv.transpose()) * 0.5;
        let cv = s.mat(&c);
        let cv = (&cv + cv.transpose()) * 0.5;
        c_ref = cv.clone();
        best = Some((mv, cv));
    }
    let (m, c) = best.ok_or((
        SolveStatus::NumericalError,
        records
            .last()
            .cloned()
            .unwrap_or_else(|| SolveRecord::not_solved("fixed-gain window terminal")),
    ))?;
    Ok(WindowTerminal { m, c, records })
}
