//! LK window sequences (docs/theory.md §12, "LK window sequences"): one-step controllable
//! sequences of window level sets `{z : z'M_i z <= 1}`, `z = [x(t); ...; x(t-h)]`, with
//! gains `K_i` acting on a sample `x(t - tau)`, `tau <= h`. Step `i` is linear in
//! `(M_i, K_i)` once `M_{i-1} = L L'` is fixed:
//!
//! - decrease `[lambda M_i - delta I, A_{j,tau}(K_i)'L; *, I] >= 0` for every `j`, `tau`;
//! - window input rows `[ubar^2, K_i E_tau; *, M_i] >= 0`;
//! - X_op rows on every window sample; nesting `M_i <= M_{i-1}`;
//! - objective: the volume of the constant-history set `E(1'M_i 1)`, by linearisation.
//!
//! Soundness comes from `lambda < 1` (docs/theory.md §12, "LK window sequences", "Sound
//! rounding"); what certifies a step is [`crate::certify::window::lk_step_gauges`].
//! Library only: not yet reachable from `netmpc design`.
use super::lmi::input_rows;
use super::scaling::Scaled;
use super::sdp::{Affine, Kkt, MatExpr, Problem, SolveStatus};
use crate::artifact::SolveRecord;
use crate::certify::window::{selector, window_map};
use crate::matrix::Mat;
use crate::model::{InputSet, SolverTolerances};

/// Settings of an LK window sequence (scaled coordinates).
#[derive(Clone, Debug)]
pub struct LkSequenceSpec<'a> {
    pub sc: &'a Scaled,
    pub input: &'a InputSet,
    pub h: usize,
    /// Target level `lambda < 1` of the decrease: one step maps `{V_i <= 1}` into
    /// `{V_{i-1} <= lambda}`; `1 - lambda` is the strict slack that absorbs the solver's
    /// tolerance (the sound rounding, default `lambda = 1 - 1e-4`).
    pub lambda: f64,
    /// Strictness `delta` of the decrease (scaled, default `1e-7`).
    pub delta: f64,
    /// Input rows imposed at `ubar^2 shrink`.
    pub shrink: f64,
    pub xop_fraction: f64,
    /// Linearisations of the volume objective per step (default 2).
    pub iterations: usize,
    pub steps: usize,
    pub tol: &'a SolverTolerances,
    /// Impose the nesting `M_i <= (1 + nesting) M_{i-1}` when `Some` (exact nesting is
    /// `Some(0.0)`). The nesting is needed only by a smallest-index lookup, not by the
    /// countdown; it keeps the linearised volume objective from trading volume for trace,
    /// and a small relaxation keeps the problem away from the face where the solver ran
    /// into numerical errors.
    pub nesting: Option<f64>,
    /// Return the last iterate of a solve that ended without a solved status (e.g.
    /// `numerical_error`) instead of failing: it is a candidate only, which the caller
    /// must re-check without a solver (what certifies a step is the re-check, never the
    /// solver's status).
    pub accept_iterate: bool,
    /// The KKT factorisation of the step SDPs (a retry may switch it).
    pub kkt: Kkt,
}

/// One step: `M_i`, `K_i`, `C_i = 1'M_i 1` (scaled).
#[derive(Clone, Debug)]
pub struct LkStep {
    pub m: Mat,
    pub k: Mat,
    pub c: Mat,
    pub records: Vec<SolveRecord>,
    /// Status of the solve that produced `(m, k)` (not `solved` only with
    /// `accept_iterate`).
    pub status: SolveStatus,
}

/// Sum of the `n x n` blocks (constant-history shape) of an `n(h+1)` expression.
pub fn const_history_expr(m: &MatExpr, n: usize, h: usize) -> MatExpr {
    let mut c = MatExpr::zeros(n, n);
    for a in 0..=h {
        for b in 0..=h {
            c = c.add(&MatExpr::from_fn(n, n, |r, q| {
                m.get(a * n + r, b * n + q).clone()
            }));
        }
    }
    c
}

/// `1'M 1`: the sum of the `n x n` blocks of an `n(h+1)` window matrix.
pub fn const_history(m: &Mat, n: usize, h: usize) -> Mat {
    let mut c = Mat::zeros(n, n);
    for a in 0..=h {
        for b in 0..=h {
            c += m.view((a * n, b * n), (n, n));
        }
    }
    c
}

/// `trace(Ci X)` for a constant `Ci`.
fn trace_with(ci: &Mat, x: &MatExpr) -> Affine {
    let mut o = Affine::default();
    for r in 0..ci.nrows() {
        for q in 0..ci.ncols() {
            o = o.axpy(ci[(q, r)], x.get(r, q));
        }
    }
    o
}

/// One step from `m_prev`. On failure the status and its record.
pub fn lk_step(spec: &LkSequenceSpec, m_prev: &Mat) -> Result<LkStep, (SolveStatus, SolveRecord)> {
    let sc = spec.sc;
    let (n, mdim, h) = (sc.n(), sc.m(), spec.h);
    let nn = n * (h + 1);
    let lp = m_prev.clone().cholesky().map(|c| c.l()).ok_or((
        SolveStatus::NumericalError,
        SolveRecord::not_solved("lk step: M_{i-1} not PD"),
    ))?;
    let lpt = lp.transpose();
    let fail = |s| (s, SolveRecord::not_solved("lk step"));
    let mut c_ref = const_history(m_prev, n, h);
    let mut records = Vec::new();
    let mut best: Option<(Mat, Mat, Mat, SolveStatus)> = None;
    for it in 0..spec.iterations.max(1) {
        let mut p = Problem::new();
        let m = p.sym_var(nn);
        let k = p.full_var(mdim, n);
        for tau in 0..=h {
            for j in 0..sc.l() {
                let mut a = MatExpr::constant(&window_map(
                    &sc.a[j],
                    &sc.b[j],
                    &Mat::zeros(mdim, n),
                    h,
                    tau,
                ));
                let bk = k.lmul(&sc.b[j]);
                for r in 0..n {
                    for c in 0..n {
                        let e = a.get(r, tau * n + c).add(bk.get(r, c));
                        a.set(r, tau * n + c, e);
                    }
                }
                let g = a.lmul(&lpt);
                let gt = g.transpose();
                let top = m.scale(spec.lambda).sub(&MatExpr::identity(nn, spec.delta));
                let eye = MatExpr::identity(nn, 1.0);
                p.psd(
                    &MatExpr::blocks(&[vec![Some(&top), Some(&gt)], vec![Some(&g), Some(&eye)]]),
                    format!("lk.decrease.v{j}.tau{tau}"),
                );
            }
            let ke = k.rmul(&selector(n, h, tau));
            input_rows(
                &mut p,
                spec.input,
                &ke,
                &m,
                &format!("lk.tau{tau}"),
                spec.shrink,
            );
        }
        for b in 0..=h {
            for q in 0..n {
                let xb = sc.xbar[q] * spec.xop_fraction;
                let e = MatExpr::from_fn(1, nn, |_, c| {
                    Affine::constant(if c == b * n + q { 1.0 } else { 0.0 })
                });
                let et = e.transpose();
                let c = MatExpr::identity(1, xb * xb);
                p.psd(
                    &MatExpr::blocks(&[vec![Some(&c), Some(&e)], vec![Some(&et), Some(&m)]]),
                    format!("lk.xop.b{b}.{q}"),
                );
            }
        }
        // Nesting (non-strict; not needed by the countdown, only by the lookup).
        if let Some(r) = spec.nesting {
            p.psd(
                &MatExpr::constant(&(m_prev * (1.0 + r))).sub(&m),
                "lk.nesting",
            );
        }
        let c = const_history_expr(&m, n, h);
        let Some(ci) = c_ref.clone().try_inverse() else {
            break;
        };
        p.minimize(&trace_with(&ci, &c));
        let s = p.solve_with(spec.tol, spec.kkt);
        let rec = s.record(format!("lk step, h={h}, linearisation {it}"));
        records.push(rec.clone());
        let usable = spec.accept_iterate && s.x.iter().all(|v| v.is_finite());
        let take_iterate = usable && best.is_none();
        if !(s.status.is_ok() || take_iterate) {
            if best.is_none() {
                return Err((s.status, rec));
            }
            break;
        }
        let mv = s.mat(&m);
        let mv = (&mv + mv.transpose()) * 0.5;
        let cv = s.mat(&c);
        let cv = (&cv + cv.transpose()) * 0.5;
        c_ref = cv.clone();
        best = Some((mv, s.mat(&k), cv, s.status));
        if !s.status.is_ok() {
            break;
        }
    }
    let (m, k, c, status) = best.ok_or_else(|| fail(SolveStatus::NumericalError))?;
    Ok(LkStep {
        m,
        k,
        c,
        records,
        status,
    })
}

/// Run `spec.steps` steps from the terminal window matrix `m0` (scaled). Stops at the
/// first failed step and returns the steps built with the failure.
pub fn run_lk_sequence(
    spec: &LkSequenceSpec,
    m0: &Mat,
) -> (Vec<LkStep>, Option<(usize, SolveStatus)>) {
    let mut out: Vec<LkStep> = Vec::new();
    for i in 1..=spec.steps {
        let prev = out.last().map_or(m0, |s| &s.m).clone();
        match lk_step(spec, &prev) {
            Ok(s) => out.push(s),
            Err((st, _)) => return (out, Some((i, st))),
        }
    }
    (out, None)
}
