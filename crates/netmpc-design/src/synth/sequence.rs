//! One-step controllable sequences (paper 3.2, Proposition 1; Angeli, Casavola, Franzè,
//! Mosca 2008; docs/theory.md §3, "One-step controllable sequences"), in scaled coordinates.
//!
//! Step `k -> k+1`: given `W_k` (target `T_k`) and the radii `r_{k,j}`, `c_j = 1 - r_{k,j}`,
//! maximise `log det W` (in the form [`SequenceSpec::volume`]) over `W, Y` subject to
//! - `[c_j^2 W_k, A_j W + B_j Y; *, W] >= 0` for every vertex (imposed with
//!   `c_j (1 - tighten)` so the certificate with the nominal `c_j` has a positive margin);
//! - input rows `K E(W)` in U; nesting `W >= W_k`; X_op containment.
//!
//! Then `K_{k+1} = Y W^-1`, `P_{k+1} = W^-1`.
//!
//! **Saturated directions and strict feasibility** (docs/theory.md §13, "Growth and saturated
//! directions"). When `E(W_k)` touches the face `x_i = xbar_i` of X_op, every nested
//! `E(W) ⊆ X_op` touches it at the same point, so row and column `i` of `W` equal those of
//! `W_k`; directions in which the last step hardly grew likewise leave the vertex LMIs with
//! no slack at `W = W_k`. Such an SDP has no interior point and the interior-point solver
//! fails although `W = W_k` is feasible. Two formulations ([`Nesting`]):
//! - **exact** (first try): the frozen coordinates are presolved, `W = W_k + E Delta E'`
//!   with `E` selecting the free ones, `Delta >= 0`, box rows only on the free ones: the
//!   same feasible set without the rows that have no interior;
//! - **relaxed** (retry): `W >= (1 - nu) W_k`
//!   ([`NEST_RELAX`]), box `W_ii <= max(b_i, (1 - nu/2) W_k,ii)`; then `s (W_k, Y_k)`,
//!   `s = 1 - 3 nu / 4`, is strictly feasible for every constraint (the tightened vertex
//!   LMIs hold strictly for `s < 1`). The solution is lifted to `W + mu W_k >= W_k`,
//!   `mu <= nu` ([`lift_to_nest`]).
//!
//! **Retries** ([`RELAXED_BOOSTS`]): relaxed at the same tightening first, then with 10x
//! the tightenings. Only the first is strictly feasible by the argument above: `(W_k, Y_k)`
//! satisfies the vertex LMIs imposed on the previous step with the factor
//! `(1 - tighten)^2`, and 10x the tightening asks `s <= (1 - 10 tighten)^2 / (1 -
//! tighten)^2 ~ 1 - 18 tighten` where the previous LMIs are tight, which the nesting
//! `s >= 1 - nu` (`nu = 1e-7`) excludes. On the robot that made the solver report the
//! DD step for `T_32` infeasible and stopped growth there; with the ladder it grows to
//! `T_47`.
//!
//! **Blend** ([`super::blend`]): when every attempt fails, the largest convex combination
//! of the previous step `(W_k, Y_k)` and an attempt's iterate that passes the re-check, if
//! it grows the set; else the step repeats `T_k`.
//!
//! **Step 1 without interior.** Step 1 has no previous gain to blend from or repeat. When
//! `T_0` contracts by a factor close to 1 in one step (a terminal law with a slow
//! guaranteed decay, small `[design.cost] qc`), its SDP has almost no interior and can fail
//! although `W_1 = W_0` is feasible. Then the gain of the contraction SDP
//! ([`super::invariance::contraction`]) stands in for the previous gain: the blend starts
//! from `(W_0, K)`, and if no blend grows the set, `T_1 = T_0` with `K` is the step (it
//! passed the re-check), recorded as repeated; the sets then stop growing there.
//!
//! Either way the step is re-checked with the nominal radii and the exact bounds
//! ([`check_step`]). When every coordinate touches X_op, `W_k` is the only nested ellipsoid
//! in the box and growth has ended there (no SDP).
use super::blend::best_blend;
use super::increment::{free_shapes, radii};
use super::linalg::{inv_spd, logdet_spd};
use super::linalg::{max_eig, min_eig};
use super::lmi::input_rows;
use super::logdet::VolumeObjective;
use super::scaling::Scaled;
use super::sdp::{Affine, MatExpr, Problem, SolveStatus};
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
    /// The form of the `log det` objective of every step (same maximiser).
    pub volume: VolumeObjective,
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
    /// Per step `k = 1..N`: how `T_k` was obtained and how much it grew.
    pub growth: Vec<StepGrowth>,
}

/// How one set of a sequence was obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepKind {
    /// The step SDP solved.
    Solved,
    /// Every coordinate of `T_{k-1}` touches X_op: `T_k = T_{k-1}` exactly (no SDP).
    BoxSaturated,
    /// The step SDP failed; `T_{k-1}` and its gain are repeated.
    Repeated(SolveStatus),
    /// The step SDP failed (this status) at an iterate that narrowly failed the re-check;
    /// `T_k` is the largest blend of `T_{k-1}` toward it that passes
    /// ([`super::blend::blend_step`]).
    Blended(SolveStatus),
}

/// Growth of one step `T_{k-1} -> T_k`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepGrowth {
    pub kind: StepKind,
    /// `log vol T_k - log vol T_{k-1}` (`>= 0`; coordinate-free).
    pub log_volume_gain: f64,
    /// Coordinates of `T_{k-1}` frozen by the X_op box (see the module doc).
    pub frozen: usize,
}

/// Smallest re-check margin ([`check_step`]) with which a step is accepted.
pub const ACCEPT_MARGIN: f64 = 1e-10;

/// A step whose log-volume gain is below this counts as "no growth".
pub const GROWTH_TOL: f64 = 1e-6;

/// Relative room `1 - W_ii / (xbar_i^2 (1 - XOP_SHRINK))` below which coordinate `i`
/// counts as frozen (the lost room is negligible against the synthesis tolerances).
pub const FREEZE_REL: f64 = 1e-6;

/// Coordinates frozen by the box for target `wk` (scaled): `W_k,ii` within
/// [`FREEZE_REL`] of the bound the step SDP imposes.
pub fn frozen_coords(sc: &Scaled, wk: &Mat, xop_shrink: f64) -> Vec<bool> {
    (0..sc.n())
        .map(|i| {
            let b = sc.xbar[i] * sc.xbar[i] * (1.0 - xop_shrink);
            wk[(i, i)] >= b * (1.0 - FREEZE_REL)
        })
        .collect()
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
) -> Result<(Mat, Mat, f64, SolveRecord), StepFail> {
    one_step_with(spec, wk, r, step, 1.0, Nesting::Exact)
}

/// A failed step SDP: its status and record, and the solver's iterate `(W, K)` (lifted to
/// exact nesting) when it was finite but failed the re-check with the nominal radii: a
/// candidate for [`super::blend::blend_step`].
#[derive(Clone, Debug)]
pub struct StepFail {
    pub status: SolveStatus,
    pub record: SolveRecord,
    pub candidate: Option<Box<(Mat, Mat)>>,
}

impl StepFail {
    fn new(status: SolveStatus, record: SolveRecord) -> Self {
        Self {
            status,
            record,
            candidate: None,
        }
    }
}

/// How the step SDP imposes nesting (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Nesting {
    /// Coordinates frozen by X_op keep `W_k`'s rows; `W = W_k + E Delta E'`, `Delta >= 0`.
    Exact,
    /// `W >= (1 - NEST_RELAX) W_k` over every coordinate, then the lift
    /// `W + mu W_k >= W_k`: strictly feasible at `s (W_k, Y_k)`.
    Relaxed,
}

/// [`one_step`] with the tightenings (`tighten`, [`XOP_SHRINK`]) multiplied by `boost`.
pub fn one_step_with(
    spec: &SequenceSpec,
    wk: &Mat,
    r: &[f64],
    step: usize,
    boost: f64,
    nesting: Nesting,
) -> Result<(Mat, Mat, f64, SolveRecord), StepFail> {
    let xop_shrink = XOP_SHRINK * boost;
    let sc = spec.sc;
    let (n, m) = (sc.n(), sc.m());
    let (free, nu): (Vec<usize>, f64) = match nesting {
        Nesting::Exact => {
            let frozen = frozen_coords(sc, wk, xop_shrink);
            ((0..n).filter(|i| !frozen[*i]).collect(), 0.0)
        }
        Nesting::Relaxed => ((0..n).collect(), NEST_RELAX),
    };
    let nf = free.len();
    // W_ff, the free block of W_k.
    let wff = Mat::from_fn(nf, nf, |a, b| wk[(free[a], free[b])]);
    let mut p = Problem::new();
    // W = W_k + E Delta E' over the free coordinates (module doc).
    let delta = p.sym_var(nf);
    let mut pos = vec![usize::MAX; n];
    for (a, &i) in free.iter().enumerate() {
        pos[i] = a;
    }
    let w = MatExpr::from_fn(n, n, |i, j| {
        let c = Affine::constant(wk[(i, j)]);
        if pos[i] != usize::MAX && pos[j] != usize::MAX {
            c.add(delta.get(pos[i], pos[j]))
        } else {
            c
        }
    });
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
    // Nesting Delta >= -nu W_ff (nu = 0: exact; module doc).
    if nf > 0 {
        p.psd(
            &delta.add(&MatExpr::constant(&(&wff * nu))),
            format!("{}.step{step}.nesting", spec.label),
        );
    }
    // X_op with a little room on the free coordinates (the frozen ones keep W_k's value;
    // relaxed: W_ii <= max(b, (1 - nu/2) W_k,ii), strictly feasible at s = 1 - 3 nu / 4;
    // the lift adds at most nu W_k,ii, and the re-check holds the exact bound).
    for &i in &free {
        let b = sc.xbar[i] * sc.xbar[i] * (1.0 - xop_shrink);
        p.le(
            w.get(i, i),
            &Affine::constant(b.max((1.0 - nu / 2.0) * wk[(i, i)])),
            format!("{}.step{step}.xop{i}", spec.label),
        );
    }
    let obj = spec
        .volume
        .add(&mut p, &w, &format!("{}.step{step}", spec.label), wk);
    p.maximize(&obj);
    let s = p.solve(spec.tol);
    let rec = s.record(format!("{} sequence step {step}", spec.label));
    // Certify, don't trust: an iterate the solver stopped at without reaching its
    // tolerances (insufficient progress, iteration limit) is still a candidate; it is kept
    // only if the solver-free re-check below holds. Infeasibility certificates are final.
    let candidate = s.status.is_ok()
        || (matches!(
            s.status,
            SolveStatus::InsufficientProgress
                | SolveStatus::MaxIter
                | SolveStatus::MaxTime
                | SolveStatus::NumericalError
        ) && s.x.iter().all(|v| v.is_finite()));
    if !candidate {
        return Err(StepFail::new(s.status, rec));
    }
    let wv = s.mat(&w);
    let ws = (&wv + wv.transpose()) * 0.5;
    let yv = s.mat(&y);
    let Some(wi) = inv_spd(&ws) else {
        return Err(StepFail::new(SolveStatus::NumericalError, rec));
    };
    // The gain of the solved W; then exact nesting by the lift W + mu W_k (module doc).
    let kv = yv * wi;
    let dv = s.mat(&delta);
    let Some(dv) = lift_to_nest(&((&dv + dv.transpose()) * 0.5), &wff) else {
        return Err(StepFail::new(SolveStatus::NumericalError, rec));
    };
    let mut wv = wk.clone();
    for (a, &i) in free.iter().enumerate() {
        for (b, &j) in free.iter().enumerate() {
            wv[(i, j)] += dv[(a, b)];
        }
    }
    // Strict nesting: `(1 + mu) (W, Y)` keeps the gain and makes `W >= (1 + mu) W_k`, so
    // the nesting claim has a margin the rigorous check can prove (the frozen rows of
    // `W - W_k` are otherwise exactly zero, docs/theory.md §5 "Rigorous certificates"). The
    // room comes from the X_op tightening: `(1 + mu)^steps - 1 <= XOP_SHRINK / 4`.
    wv *= 1.0 + nest_strict(spec.steps);
    // Certify, don't trust: re-check the step with the nominal radii; a step whose
    // re-check fails is a failed step.
    let margin = check_step(spec, wk, &wv, &kv, r);
    if margin.is_nan() || margin < ACCEPT_MARGIN {
        let mut rec = rec;
        rec.status = format!("{} (re-check margin {margin:.2e})", rec.status);
        return Err(StepFail {
            status: if s.status.is_ok() {
                SolveStatus::NumericalError
            } else {
                s.status
            },
            record: rec,
            candidate: margin.is_finite().then(|| Box::new((wv, kv))),
        });
    }
    let mut rec = rec;
    if !s.status.is_ok() {
        rec.status = format!(
            "{} (iterate kept: re-check margin {margin:.2e})",
            rec.status
        );
    }
    Ok((wv, kv, margin, rec))
}

/// The relative enlargement `mu` of each solved step ([`one_step_with`]): a quarter of the
/// X_op room [`XOP_SHRINK`] spread over the `steps` of the sequence.
pub fn nest_strict(steps: usize) -> f64 {
    0.25 * XOP_SHRINK / steps.max(1) as f64
}

/// Tightening multipliers of the relaxed retries of a failed step, in order (module doc,
/// "Retries"): `1` keeps the relaxed SDP strictly feasible at `s (W_k, Y_k)`; `10` gives
/// the re-check room against solver accuracy, but near the invariance limit (the
/// previous step's vertex LMIs nearly tight) it asks for more contraction than
/// `s >= 1 - nu` allows and is infeasible.
pub const RELAXED_BOOSTS: [f64; 2] = [1.0, 10.0];

/// Relative relaxation of the nesting in the step SDP, `W >= (1 - NEST_RELAX) W_k`
/// (module doc); the lift restores exact nesting.
pub const NEST_RELAX: f64 = 1e-7;

/// `Delta + mu W_ff` with the smallest `mu >= 0` (plus round-off room) that makes it
/// positive semidefinite: `mu = max(0, -lambda_min(L^-1 Delta L^-T))`, `W_ff = L L'`, so
/// that `W_k + E (Delta + mu W_ff) E' >= W_k` exactly. With `Delta >= -nu W_ff` from the
/// SDP, `mu <= nu`; the lifted step is re-checked with the nominal radii.
pub fn lift_to_nest(delta: &Mat, wff: &Mat) -> Option<Mat> {
    if delta.nrows() == 0 {
        return Some(delta.clone());
    }
    let l = ((wff + wff.transpose()) * 0.5).cholesky()?.l();
    let li = l.try_inverse()?;
    let g = &li * delta * li.transpose();
    let d = min_eig(&g);
    if !d.is_finite() {
        return None;
    }
    let mu = if d < 0.0 { -d + 1e-13 } else { 0.0 };
    let out = delta + wff * mu;
    Some((&out + out.transpose()) * 0.5)
}

/// Room left in X_op and in U by every step SDP, relative (so that the re-check, which
/// uses the exact bounds, has a positive margin).
pub const XOP_SHRINK: f64 = 1e-6;

/// Solver-independent re-check of one step (relative margins, `> 0` means it holds):
/// `(A_j + B_j K) E(W) ⊆ (1 - r_j) E(W_k)` for every `j`, `K E(W) ⊆ U`, `E(W) ⊆ X_op`
/// and `W >= W_k` (checked as `>= 0`; exact after the lift above). The smallest of
/// [`step_margins`].
pub fn check_step(spec: &SequenceSpec, wk: &Mat, w: &Mat, k: &Mat, r: &[f64]) -> f64 {
    step_margins(spec, wk, w, k, r).min()
}

/// The margins of [`check_step`] by kind of constraint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepMargins {
    /// `min_j 1 - lambda_max(...) / c_j^2` over the vertex conditions.
    pub vertex: f64,
    /// The input rows `K E(W) ⊆ U`.
    pub input: f64,
    /// The X_op rows `W_ii <= xbar_i^2`.
    pub xop: f64,
    /// `lambda_min(W - W_k) / ||W||` when below `-1e-12` (round-off of frozen rows is not
    /// a failure), else `+inf`.
    pub nest: f64,
}

impl StepMargins {
    pub fn min(&self) -> f64 {
        self.vertex.min(self.input).min(self.xop).min(self.nest)
    }
    const FAILED: StepMargins = StepMargins {
        vertex: f64::NEG_INFINITY,
        input: f64::NEG_INFINITY,
        xop: f64::NEG_INFINITY,
        nest: f64::NEG_INFINITY,
    };
}

/// `max_j lambda_max(L^-1 (A_j + B_j K) W (.)' L^-T) / c_j^2` with `W_k = L L'` and
/// `c_j = 1 - r_j`: the vertex conditions `(A_j + B_j K) E(W) ⊆ c_j E(W_k)` hold iff it is
/// `<= 1` (solver-free). `None` when `W_k` has no Cholesky factor; `-inf` without vertices.
pub fn vertex_ratio(sc: &Scaled, wk: &Mat, w: &Mat, k: &Mat, r: &[f64]) -> Option<f64> {
    let lk = ((wk + wk.transpose()) * 0.5).cholesky()?;
    let li = lk.l().try_inverse()?;
    let mut ratio = f64::NEG_INFINITY;
    for (j, rj) in r.iter().enumerate().take(sc.l()) {
        let g = &sc.a[j] + &sc.b[j] * k;
        let mm = &li * &g * w * g.transpose() * li.transpose();
        let c = 1.0 - rj;
        ratio = ratio.max(max_eig(&mm) / (c * c));
    }
    Some(ratio)
}

/// `K E(W) ⊆ U` holds iff this is `>= 0` (solver-free): `1 - (K W K')_ll / ubar_l^2` at
/// the worst input of a box, `1 - lambda_max(K W K') / r^2` for a ball.
pub fn input_margin(input: &InputSet, w: &Mat, k: &Mat) -> f64 {
    let kwk = k * w * k.transpose();
    match input {
        InputSet::Box { u_max } => u_max
            .iter()
            .enumerate()
            .map(|(l, ub)| 1.0 - kwk[(l, l)] / (ub * ub))
            .fold(f64::INFINITY, f64::min),
        InputSet::Ball { u_radius } => 1.0 - max_eig(&kwk) / (u_radius * u_radius),
    }
}

/// [`check_step`] by kind of constraint.
pub fn step_margins(spec: &SequenceSpec, wk: &Mat, w: &Mat, k: &Mat, r: &[f64]) -> StepMargins {
    let sc = spec.sc;
    let n = sc.n();
    let Some(ratio) = vertex_ratio(sc, wk, w, k, r) else {
        return StepMargins::FAILED;
    };
    let vertex = 1.0 - ratio;
    let input = input_margin(spec.input, w, k);
    let mut xop = f64::INFINITY;
    for i in 0..n {
        xop = xop.min(1.0 - w[(i, i)] / (sc.xbar[i] * sc.xbar[i]));
    }
    // Frozen rows of `W - W_k` are exactly zero, so round-off of order 1e-16 is not a
    // failure (verify allows 1e-9).
    let nest = min_eig(&(w - wk)) / w.norm();
    StepMargins {
        vertex,
        input,
        xop,
        nest: if nest < -1e-12 { nest } else { f64::INFINITY },
    }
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
    let mut growth = Vec::new();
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
        let frozen = frozen_coords(spec.sc, &wk, XOP_SHRINK);
        let nfrozen = frozen.iter().filter(|f| **f).count();
        // Repeating (W_k, K_k) is a valid step once a set exists beyond T_0: K_k maps T_k
        // into the tightened T_{k-1}, which lies in the tightened T_k when the radii do
        // not grow (with the global model r_{k,j} <= r_{k-1,j}). Recorded, never hidden.
        let can_repeat = step >= 2
            && all_r
                .last()
                .is_some_and(|prev: &Vec<f64>| r.iter().zip(prev).all(|(a, b)| a <= b));
        let repeat_kind = if let Some((_, st)) = stalled {
            Some(StepKind::Repeated(st))
        } else if nfrozen == frozen.len() && can_repeat {
            // W_k is the only nested ellipsoid in X_op: growth ended at the box.
            Some(StepKind::BoxSaturated)
        } else {
            None
        };
        if let Some(kind) = repeat_kind {
            let kk = k.last().unwrap().clone();
            w.push(wk);
            k.push(kk);
            margins.push(margins.last().copied().unwrap_or(0.0));
            all_r.push(r);
            growth.push(StepGrowth {
                kind,
                log_volume_gain: 0.0,
                frozen: nfrozen,
            });
            on_step(step);
            continue;
        }
        let mut res = one_step(spec, &wk, &r, step);
        // Retries (module doc, "Retries"): the strictly feasible relaxed nesting at the
        // same tightening (no interior near the limit), then with 10x the tightenings
        // (solver-accuracy failures of the re-check).
        let mut candidates = Vec::new();
        for boost in RELAXED_BOOSTS {
            let Err(f) = &res else { break };
            solves.push(f.record.clone());
            candidates.extend(f.candidate.as_deref().cloned());
            res = one_step_with(spec, &wk, &r, step, boost, Nesting::Relaxed);
        }
        // Step 1 has no previous gain: when every attempt failed, the gain that contracts
        // T_0 most (module doc, "Step 1 without interior") stands in for it.
        let base = match (&res, k.last()) {
            (Err(_), None) => step1_gain(spec, &wk, &r),
            (_, kk) => kk.cloned(),
        };
        // Blend (module doc): every attempt failed; the largest blend of the previous
        // step toward an iterate that narrowly failed the re-check, if it grows the set.
        let blend = match (&res, &base) {
            (Err(f), Some(kk)) => {
                candidates.extend(f.candidate.as_deref().cloned());
                best_blend(spec, &wk, kk, &candidates, &r).map(|b| (b, f.status))
            }
            _ => None,
        };
        match (res, blend) {
            (Ok((wn, kn, mg, rec)), _) => {
                solves.push(rec);
                growth.push(StepGrowth {
                    kind: StepKind::Solved,
                    log_volume_gain: 0.5 * (logdet_spd(&wn) - logdet_spd(&wk)),
                    frozen: nfrozen,
                });
                w.push(wn);
                k.push(kn);
                margins.push(mg);
                all_r.push(r);
            }
            (Err(f), Some((b, status))) => {
                let mut rec = f.record;
                rec.status = format!(
                    "{} (blended toward T_{}: theta = {:.3e}, re-check margin {:.2e})",
                    rec.status,
                    step - 1,
                    b.theta,
                    b.margin
                );
                solves.push(rec);
                growth.push(StepGrowth {
                    kind: StepKind::Blended(status),
                    log_volume_gain: b.log_volume_gain,
                    frozen: nfrozen,
                });
                w.push(b.w);
                k.push(b.k);
                margins.push(b.margin);
                all_r.push(r);
            }
            (Err(f), None) => {
                let status = f.status;
                solves.push(f.record);
                // At step 1 the contraction gain repeats T_0 (it passed the re-check).
                let repeat = if can_repeat { k.last().cloned() } else { base };
                if let (Some(kk), IncrementModel::Global) = (repeat, spec.model) {
                    stalled.get_or_insert((step, status));
                    let mg = margins
                        .last()
                        .copied()
                        .unwrap_or_else(|| check_step(spec, &wk, &wk, &kk, &r));
                    w.push(wk);
                    k.push(kk);
                    margins.push(mg);
                    all_r.push(r);
                    growth.push(StepGrowth {
                        kind: StepKind::Repeated(status),
                        log_volume_gain: 0.0,
                        frozen: nfrozen,
                    });
                    on_step(step);
                    continue;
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
        growth,
    })
}

/// The gain of [`super::invariance::contraction`] for a step 1 whose SDPs all failed,
/// when `(W_0, K)` passes the step's re-check ([`check_step`] `>= ACCEPT_MARGIN`): then
/// `T_1 = T_0` with `K` is a valid first step (module doc, "Step 1 without interior").
pub fn step1_gain(spec: &SequenceSpec, w0: &Mat, r: &[f64]) -> Option<Mat> {
    let (_, k) = super::invariance::contraction(spec.sc, spec.input, w0, r, spec.tol)?;
    (check_step(spec, w0, w0, &k, r) >= ACCEPT_MARGIN).then_some(k)
}

/// Why a sequence stopped growing (docs/theory.md §13, "Growth and saturated directions").
#[derive(Clone, Debug, PartialEq)]
pub enum GrowthEnd {
    /// Every coordinate touches X_op from step `step` on: `T_{step-1}` is the only
    /// nested ellipsoid in the box.
    Box { step: usize },
    /// The step SDP failed from `step` on (solver status), and the sets repeat.
    Numerics { step: usize, status: SolveStatus },
    /// The step SDPs solve, but the largest nested one-step set is `T_{step-1}` itself
    /// (gain below [`GROWTH_TOL`] from `step` on): the invariance limit under the
    /// constraints; `frozen` coordinates touch the box.
    Invariance { step: usize, frozen: usize },
}

impl GrowthEnd {
    /// Classify the end of growth from the step records: `None` when the last step grew.
    pub fn of(growth: &[StepGrowth]) -> Option<GrowthEnd> {
        let last_growing = growth
            .iter()
            .rposition(|g| g.log_volume_gain >= GROWTH_TOL)
            .map(|i| i + 1)
            .unwrap_or(0);
        let g = growth.get(last_growing)?;
        let step = last_growing + 1;
        Some(match g.kind {
            StepKind::BoxSaturated => GrowthEnd::Box { step },
            StepKind::Repeated(status) | StepKind::Blended(status) => {
                GrowthEnd::Numerics { step, status }
            }
            StepKind::Solved => GrowthEnd::Invariance {
                step,
                frozen: g.frozen,
            },
        })
    }
    /// Readable reason.
    pub fn describe(&self) -> String {
        match self {
            GrowthEnd::Box { step } => format!(
                "the box: from T_{step} on every coordinate of the set touches X_op, so T_{} is the only nested ellipsoid left (widen x_max)",
                step - 1
            ),
            GrowthEnd::Numerics { step, status } => format!(
                "numerics: the step SDP for T_{step} ended with status {status}; T_{}.. repeat T_{} with its gain",
                step,
                step - 1
            ),
            GrowthEnd::Invariance { step, frozen } => format!(
                "the invariance limit: from T_{step} on the largest one-step controllable set nested in X_op is the target itself (gain < {GROWTH_TOL:e}); {frozen} coordinate(s) touch X_op"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(kind: StepKind, gain: f64, frozen: usize) -> StepGrowth {
        StepGrowth {
            kind,
            log_volume_gain: gain,
            frozen,
        }
    }

    #[test]
    fn growth_end_names_the_first_non_growing_step_after_the_last_growth() {
        use StepKind::*;
        // Growth to the end: no end.
        assert_eq!(
            GrowthEnd::of(&[g(Solved, 0.1, 0), g(Solved, 1e-3, 1)]),
            None
        );
        // A flat step followed by growth does not end growth.
        assert_eq!(
            GrowthEnd::of(&[g(Solved, 1e-9, 0), g(Solved, 0.1, 0)]),
            None
        );
        let box_end = [
            g(Solved, 0.1, 1),
            g(BoxSaturated, 0.0, 2),
            g(BoxSaturated, 0.0, 2),
        ];
        assert_eq!(GrowthEnd::of(&box_end), Some(GrowthEnd::Box { step: 2 }));
        let num = [
            g(Solved, 0.1, 0),
            g(Repeated(SolveStatus::InsufficientProgress), 0.0, 1),
        ];
        assert_eq!(
            GrowthEnd::of(&num),
            Some(GrowthEnd::Numerics {
                step: 2,
                status: SolveStatus::InsufficientProgress
            })
        );
        let inv = [g(Solved, 1e-9, 1), g(Solved, 0.0, 1)];
        assert_eq!(
            GrowthEnd::of(&inv),
            Some(GrowthEnd::Invariance { step: 1, frozen: 1 })
        );
    }

    #[test]
    fn lift_restores_exact_nesting_with_the_smallest_multiple() {
        // Delta = diag(-1e-8, 1), W_ff = diag(2, 1): mu = 1e-8 / 2 (+ round-off room).
        let d = Mat::from_row_slice(2, 2, &[-1e-8, 0.0, 0.0, 1.0]);
        let wff = Mat::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 1.0]);
        let out = lift_to_nest(&d, &wff).unwrap();
        let mu = (out[(0, 0)] - d[(0, 0)]) / 2.0;
        assert!((mu - 0.5e-8).abs() < 1e-12, "{mu}");
        assert!(min_eig(&out) >= 0.0);
        // Already PSD: unchanged.
        let d2 = Mat::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]);
        assert_eq!(lift_to_nest(&d2, &wff).unwrap(), d2);
    }
}
