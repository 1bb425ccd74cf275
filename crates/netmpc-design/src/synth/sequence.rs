//! One-step controllable sequences (paper 3.2, Proposition 1; Angeli, Casavola, Franzè,
//! Mosca 2008; docs/theory.md, "One-step controllable sequences"), in scaled coordinates.
//!
//! Step `k -> k+1`: given `W_k` (target `T_k`) and the radii `r_{k,j}`, `c_j = 1 - r_{k,j}`,
//! maximise `log det W` over `W, Y` subject to
//! - `[c_j^2 W_k, A_j W + B_j Y; *, W] >= 0` for every vertex (imposed with
//!   `c_j (1 - tighten)` so the certificate with the nominal `c_j` has a positive margin);
//! - input rows `K E(W)` in U; nesting `W >= W_k`; X_op containment.
//!
//! Then `K_{k+1} = Y W^-1`, `P_{k+1} = W^-1`.
use super::increment::{free_shapes, radii};
use super::linalg::inv_spd;
use super::linalg::{max_eig, min_eig};
use super::lmi::{input_rows, xop_rows_sq};
use super::logdet::add_logdet;
use super::scaling::Scaled;
use super::sdp::{MatExpr, Problem, SolveStatus};
use crate::artifact::SolveRecord;
use crate::matrix::Mat;
use crate::model::{IncrementModel, InputSet, SolverTolerances};

/// Everything a sequence run needs.
#[derive(Clone, Debug)]
pub struct SequenceSpec<'a> {
    pub sc: &'a Scaled,
    pub input: &'a InputSet,
    /// `W_0` (scaled), the terminal set.
    pub w0: Mat,
    /// Number of steps `N`.
    pub steps: usize,
    /// Delay budget `h_d` charged in every step.
    pub h_d: u32,
    pub model: IncrementModel,
    /// `D_hat` of the global model (required when `model` is `Global`).
    pub d_global: Option<&'a Mat>,
    /// Relative tightening of the `c_j` (e.g. `1e-5`).
    pub tighten: f64,
    pub tol: &'a SolverTolerances,
    /// Label prefix for solve records, e.g. `"dd"`.
    pub label: &'a str,
}

/// A completed sequence (scaled coordinates).
#[derive(Clone, Debug)]
pub struct SequenceResult {
    /// `W_0..W_N`.
    pub w: Vec<Mat>,
    /// `K_1..K_N` (scaled; `K_0` is the terminal gain, added by the caller).
    pub k: Vec<Mat>,
    /// `radii[k][j]` for `k = 0..N`.
    pub radii: Vec<Vec<f64>>,
    /// Smallest eigenvalue over all LMIs of each step (solver-independent re-evaluation).
    pub step_margins: Vec<f64>,
    pub solves: Vec<SolveRecord>,
    /// `(step, status)` of the first step whose SDP failed and from which `T_k` is
    /// repeated (the sets stop growing), if any.
    pub stalled: Option<(usize, SolveStatus)>,
}

/// Why a sequence stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum SequenceFailure {
    /// `r_{k,j} >= 1`: the delay budget consumes the whole target set.
    Radius { step: usize, vertex: usize, r: f64 },
    /// The step SDP did not solve.
    Solver { step: usize, status: SolveStatus },
}

impl SequenceFailure {
    /// Step at which it failed (`k + 1`, the index of the set being built).
    pub fn step(&self) -> usize {
        match self {
            SequenceFailure::Radius { step, .. } | SequenceFailure::Solver { step, .. } => *step,
        }
    }
    pub fn reason(&self, h_d: u32) -> String {
        match self {
            SequenceFailure::Radius { vertex, r, step } => format!(
                "radius r = {r:.4} >= 1 at vertex {vertex}: the delay budget h_d = {h_d} consumes the whole target set T_{}",
                step - 1
            ),
            SequenceFailure::Solver { status, .. } => {
                format!("step SDP ended with status {status} (h_d = {h_d})")
            }
        }
    }
}

/// Increment shapes for target `w` (scaled).
fn shapes(spec: &SequenceSpec, w: &Mat) -> Vec<Mat> {
    match spec.model {
        IncrementModel::Free => free_shapes(spec.sc, w),
        IncrementModel::Global => {
            let d = spec.d_global.expect("global increment shape");
            vec![d.clone(); spec.sc.l()]
        }
    }
}

/// Radii of the target `W` (scaled).
pub fn target_radii(spec: &SequenceSpec, w: &Mat) -> Vec<f64> {
    match inv_spd(w) {
        Some(p) => radii(spec.sc, &p, &shapes(spec, w), spec.h_d),
        None => vec![f64::INFINITY; spec.sc.l()],
    }
}

/// One step: the SDP of the module doc. Returns `(W_{k+1}, K_{k+1}, margin, record)`.
pub fn one_step(
    spec: &SequenceSpec,
    wk: &Mat,
    r: &[f64],
    step: usize,
) -> Result<(Mat, Mat, f64, SolveRecord), (SolveStatus, SolveRecord)> {
    one_step_with(spec, wk, r, step, 1.0)
}

/// [`one_step`] with the tightenings (`tighten`, [`XOP_SHRINK`]) multiplied by `boost`.
pub fn one_step_with(
    spec: &SequenceSpec,
    wk: &Mat,
    r: &[f64],
    step: usize,
    boost: f64,
) -> Result<(Mat, Mat, f64, SolveRecord), (SolveStatus, SolveRecord)> {
    let xop_shrink = XOP_SHRINK * boost;
    let sc = spec.sc;
    let (n, m) = (sc.n(), sc.m());
    let mut p = Problem::new();
    let w = p.sym_var(n);
    let y = p.full_var(m, n);
    for (j, rj) in r.iter().enumerate().take(sc.l()) {
        let c = (1.0 - rj) * (1.0 - spec.tighten * boost);
        let top = MatExpr::constant(&(wk * (c * c)));
        let off = w.lmul(&sc.a[j]).add(&y.lmul(&sc.b[j]));
        let offt = off.transpose();
        p.psd(
            &MatExpr::blocks(&[vec![Some(&top), Some(&off)], vec![Some(&offt), Some(&w)]]),
            format!("{}.step{step}.vertex{j}", spec.label),
        );
    }
    input_rows(
        &mut p,
        spec.input,
        &y,
        &w,
        &format!("{}.step{step}", spec.label),
        1.0 - xop_shrink,
    );
    p.psd(
        &w.sub(&MatExpr::constant(wk)),
        format!("{}.step{step}.nesting", spec.label),
    );
    // X_op with a little room, but never below what W_k already uses (W = W_k must stay
    // feasible once a set touches X_op).
    let bound: Vec<f64> = (0..n)
        .map(|i| (sc.xbar[i] * sc.xbar[i] * (1.0 - xop_shrink)).max(wk[(i, i)]))
        .collect();
    xop_rows_sq(&mut p, &w, &bound, &format!("{}.step{step}", spec.label));
    let obj = add_logdet(&mut p, &w, &format!("{}.step{step}", spec.label));
    p.maximize(&obj);
    let s = p.solve(spec.tol);
    let rec = SolveRecord {
        step: format!("{} sequence step {step}", spec.label),
        status: s.status.as_str().into(),
        iterations: s.iterations,
        seconds: s.seconds,
    };
    if !s.status.is_ok() {
        return Err((s.status, rec));
    }
    let wv = s.mat(&w);
    let mut wv = (&wv + wv.transpose()) * 0.5;
    // Exact nesting: lift W by the (solver-tolerance sized) deficit, if any.
    let d = min_eig(&(&wv - wk));
    if d < 0.0 {
        let lift = -d + 1e-13 * wv.norm();
        for i in 0..n {
            wv[(i, i)] += lift;
        }
    }
    let yv = s.mat(&y);
    let Some(wi) = inv_spd(&wv) else {
        return Err((SolveStatus::NumericalError, rec));
    };
    let kv = yv * wi;
    // Certify, don't trust: re-check the step with the nominal radii; a step whose
    // re-check fails is a failed step.
    let margin = check_step(spec, wk, &wv, &kv, r);
    if margin.is_nan() || margin < 1e-10 {
        let mut rec = rec;
        rec.status = format!("{} (re-check margin {margin:.2e})", rec.status);
        return Err((SolveStatus::NumericalError, rec));
    }
    Ok((wv, kv, margin, rec))
}

/// Room left in X_op and in U by every step SDP, relative (so that the re-check, which
/// uses the exact bounds, has a positive margin).
const XOP_SHRINK: f64 = 1e-6;

/// Solver-independent re-check of one step (relative margins, `> 0` means it holds):
/// `(A_j + B_j K) E(W) ⊆ (1 - r_j) E(W_k)` for every `j`, `K E(W) ⊆ U`, `E(W) ⊆ X_op`
/// and `W >= W_k` (checked as `>= 0`; exact after the lift above).
pub fn check_step(spec: &SequenceSpec, wk: &Mat, w: &Mat, k: &Mat, r: &[f64]) -> f64 {
    let sc = spec.sc;
    let n = sc.n();
    let Some(lk) = ((wk + wk.transpose()) * 0.5).cholesky() else {
        return f64::NEG_INFINITY;
    };
    let li = match lk.l().try_inverse() {
        Some(x) => x,
        None => return f64::NEG_INFINITY,
    };
    let mut margin = f64::INFINITY;
    for (j, rj) in r.iter().enumerate().take(sc.l()) {
        let g = &sc.a[j] + &sc.b[j] * k;
        let mm = &li * &g * w * g.transpose() * li.transpose();
        let c = 1.0 - rj;
        margin = margin.min(1.0 - max_eig(&mm) / (c * c));
    }
    let kwk = k * w * k.transpose();
    match spec.input {
        crate::model::InputSet::Box { u_max } => {
            for (l, ub) in u_max.iter().enumerate() {
                margin = margin.min(1.0 - kwk[(l, l)] / (ub * ub));
            }
        }
        crate::model::InputSet::Ball { u_radius } => {
            margin = margin.min(1.0 - max_eig(&kwk) / (u_radius * u_radius));
        }
    }
    for i in 0..n {
        margin = margin.min(1.0 - w[(i, i)] / (sc.xbar[i] * sc.xbar[i]));
    }
    let nest = min_eig(&(w - wk)) / w.norm();
    if nest < 0.0 {
        margin = margin.min(nest);
    }
    margin
}

/// Run the whole sequence; `on_step(k)` is called after set `k` is built.
pub fn run_sequence(
    spec: &SequenceSpec,
    on_step: &(dyn Fn(usize) + Sync),
) -> Result<SequenceResult, (SequenceFailure, Vec<SolveRecord>)> {
    let mut w = vec![spec.w0.clone()];
    let mut k: Vec<Mat> = Vec::new();
    let mut all_r = Vec::new();
    let mut margins = Vec::new();
    let mut solves = Vec::new();
    let mut stalled = None;
    for step in 1..=spec.steps {
        let wk = w.last().unwrap().clone();
        let r = target_radii(spec, &wk);
        if let Some((j, rj)) = r
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite() || **v >= 1.0)
        {
            return Err((
                SequenceFailure::Radius {
                    step,
                    vertex: j,
                    r: *rj,
                },
                solves,
            ));
        }
        if stalled.is_some() {
            // Same data as the failed step: repeat without solving again.
            let kk = k.last().unwrap().clone();
            w.push(wk);
            k.push(kk);
            margins.push(margins.last().copied().unwrap_or(0.0));
            all_r.push(r);
            on_step(step);
            continue;
        }
        let mut res = one_step(spec, &wk, &r, step);
        if let Err((_, rec)) = &res {
            // One retry with 10x the tightenings (solver-accuracy failures of the re-check).
            solves.push(rec.clone());
            res = one_step_with(spec, &wk, &r, step, 10.0);
        }
        match res {
            Ok((wn, kn, mg, rec)) => {
                solves.push(rec);
                w.push(wn);
                k.push(kn);
                margins.push(mg);
                all_r.push(r);
            }
            Err((status, rec)) => {
                solves.push(rec);
                // Stall: once a set exists beyond T_0, repeating (W_k, K_k) is a valid
                // step (K_k maps T_k into the tightened T_{k-1}, which lies in the
                // tightened T_k; with the global model r_{k,j} <= r_{k-1,j}). The stall
                // is recorded, never hidden.
                if step >= 2 && spec.model == IncrementModel::Global {
                    let prev_r = all_r.last().cloned().unwrap_or_default();
                    if r.iter().zip(&prev_r).all(|(a, b)| a <= b) {
                        stalled.get_or_insert((step, status));
                        let kk = k.last().unwrap().clone();
                        w.push(wk);
                        k.push(kk);
                        margins.push(margins.last().copied().unwrap_or(0.0));
                        all_r.push(r);
                        on_step(step);
                        continue;
                    }
                }
                return Err((SequenceFailure::Solver { step, status }, solves));
            }
        }
        on_step(step);
    }
    let last = target_radii(spec, w.last().unwrap());
    all_r.push(last.iter().map(|v| v.min(1.0 - 1e-12)).collect());
    Ok(SequenceResult {
        w,
        k,
        radii: all_r,
        step_margins: margins,
        solves,
        stalled,
    })
}
