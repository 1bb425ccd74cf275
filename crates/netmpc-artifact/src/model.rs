//! The validated plant model: the contract between the model-file parser and every other
//! part of the toolkit (synthesis, simulation, nodes).
//!
//! Conventions (docs/theory.md §1, "Conventions"):
//! - plant `x(t+1) = Phi(a) x(t) + G(a) u(t)`, `(Phi, G)` in the convex hull of the
//!   vertices (paper (1)-(3));
//! - time is integer samples; stamps are sample indices;
//! - `mati` is the paper's `taubar`, `tau_c_max` its `taubar_c`, `tau_max` the DD bound;
//!   all three are in samples.
//!
//! A [`Model`] is only ever built by the parser/validator (`model_file` module) or by
//! code that upholds the same invariants: every vertex has `phi` n-by-n and `g` n-by-m,
//! every number is finite, bounds are positive, and (23)-(24) hold when `tau_max` is given.
use crate::matrix::Mat;
use crate::robot::RobotParams;
use serde::{Deserialize, Serialize};

/// One vertex `(Phi_j, G_j)` of the polytope, in discrete time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vertex {
    #[serde(with = "crate::matrix::rows")]
    pub phi: Mat,
    #[serde(with = "crate::matrix::rows")]
    pub g: Mat,
}

/// The input set U (paper (4)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum InputSet {
    /// Box `|u_k| <= u_max[k]`.
    Box { u_max: Vec<f64> },
    /// Ball `||u||_2 <= u_radius`. The paper's `u'u <= ubar` is `u_radius = sqrt(ubar)`.
    Ball { u_radius: f64 },
}

impl InputSet {
    /// `max_k |u_k| / u_max[k]` for a box, `||u|| / r` for a ball: <= 1 means admissible.
    pub fn ratio(&self, u: &[f64]) -> f64 {
        match self {
            InputSet::Box { u_max } => u
                .iter()
                .zip(u_max)
                .map(|(ui, bi)| ui.abs() / bi)
                .fold(0.0, f64::max),
            InputSet::Ball { u_radius } => u.iter().map(|v| v * v).sum::<f64>().sqrt() / u_radius,
        }
    }
}

/// Network bounds, in samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Network {
    /// MATI `taubar`: a measurement whose conservative age `tau = tau_m + tau_c_max`
    /// reaches `mati` counts as lost (paper step 1.1.2).
    pub mati: u32,
    /// `taubar_c`: bound on the controller-to-actuator delay.
    pub tau_c_max: u32,
    /// The DD bound `tau_max`, when the user fixes it; `None` means "compute it".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tau_max: Option<u32>,
}

/// How the per-step increment set `D` of docs/theory.md §3, "One-step controllable sequences" is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IncrementModel {
    /// `D = (A_j - I) W_{i-1} (A_j - I)'`: the paper's reading. Heuristic (assumes the
    /// states in the delay window lie in the target set); its margin is *empirical*.
    Free,
    /// Smallest-trace ellipsoid containing `(A_j - I) X_op + B_j U` for every j. Sound
    /// while the state stays in X_op; its margin is *certified*.
    Global,
}

/// Options for one of the two sequences (DD or IOD).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SequenceOptions {
    pub increment_model: IncrementModel,
    /// Requested delay budget `h_d` (samples) charged in every step of the sequence.
    /// `None`: the family's delay bound (`tau_max` for DD, `mati - 1` for IOD).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_budget: Option<u32>,
}

/// Guaranteed-cost weights of the terminal syntheses, `dV <= -(x'Qc x + u'Rc u)`
/// (docs/theory.md §2, "Terminal laws"). Diagonal entries.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CostWeights {
    pub qc: Vec<f64>,
    pub rc: Vec<f64>,
}

/// Interior-point tolerances handed to Clarabel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverTolerances {
    pub tol_gap_abs: f64,
    pub tol_gap_rel: f64,
    pub tol_feas: f64,
    pub max_iter: u32,
}

impl Default for SolverTolerances {
    fn default() -> Self {
        Self {
            tol_gap_abs: 1e-8,
            tol_gap_rel: 1e-8,
            tol_feas: 1e-8,
            max_iter: 200,
        }
    }
}

/// Design options (all have documented defaults in `docs/model-format.md`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DesignOptions {
    /// Number `N` of one-step controllable sets per family (default 50).
    pub horizon: usize,
    pub dd: SequenceOptions,
    pub iod: SequenceOptions,
    pub cost: CostWeights,
    /// Diagonal state scaling used to normalise the SDPs (default: `x_max`).
    pub state_scaling: Vec<f64>,
    pub solver: SolverTolerances,
    /// Points whose coverage (the largest `t` with `t x` in `T_N`, per family) the design
    /// reports (docs/theory.md §14, "Coverage"). Default: none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cover: Vec<Vec<f64>>,
    /// `[design] sequence = "lk"`: also build the LK window sequence of the DD family
    /// (docs/theory.md §12, "LK window sequences"). `None` (default, `sequence = "delay-free"`):
    /// only the one-step controllable sequences.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window: Option<WindowOptions>,
    /// `[design.performance]`: weights of the performance gain inside `T_0`, the LQ gain of
    /// the vertex-mean model with `T_c Qp` and `T_c Rp` (docs/theory.md §8, "Delay
    /// compensation", paragraph "The performance gain in T_0"). `None` (default): the
    /// controller applies `K_0` in `T_0`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub performance: Option<CostWeights>,
}

/// Options of the LK window sequence (`[design] sequence = "lk"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowOptions {
    /// `[design] lk_delay`: the window length / largest delay `h` (samples) certified by
    /// the window sequence. `None`: the DD family's `tau_max`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay: Option<u32>,
    /// `[design] lk_steps`: number `N` of LK steps after the window terminal (default
    /// [`DEFAULT_LK_STEPS`]).
    pub steps: usize,
}

/// Default number of LK window steps (`[design] lk_steps`).
pub const DEFAULT_LK_STEPS: usize = 10;

/// Smallest accepted sampling time `T_c` in seconds (1 ns). Below it no real loop runs, and
/// a run's step count `duration / T_c` becomes absurd (or overflows).
pub const SAMPLING_TIME_MIN: f64 = 1e-9;
/// Largest accepted sampling time `T_c` in seconds (1e6 s, about 11.6 days).
pub const SAMPLING_TIME_MAX: f64 = 1e6;

/// `T_c` is finite and within `[SAMPLING_TIME_MIN, SAMPLING_TIME_MAX]` seconds; `Err` is the
/// reason (without the field name). Checked when a model file is read and in a design's
/// structural check (`certify::structure`).
pub fn check_sampling_time(ts: f64) -> Result<(), String> {
    if !ts.is_finite() || ts <= 0.0 {
        return Err(format!("{ts} must be a finite number of seconds > 0"));
    }
    if !(SAMPLING_TIME_MIN..=SAMPLING_TIME_MAX).contains(&ts) {
        return Err(format!(
            "{ts:e} s is outside the accepted range [{SAMPLING_TIME_MIN:e}, {SAMPLING_TIME_MAX:e}] s"
        ));
    }
    Ok(())
}

/// A validated plant: polytopic vertices, input set, operating region, network bounds
/// and design options.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model {
    /// Human-readable name (the file stem when not given).
    pub name: String,
    /// Sampling time `T_c` in seconds.
    pub sampling_time: f64,
    pub vertices: Vec<Vertex>,
    pub input: InputSet,
    /// Operating region X_op: `|x_k| <= x_max[k]` (docs/theory.md §1, "Conventions").
    pub x_max: Vec<f64>,
    pub network: Network,
    pub options: DesignOptions,
    /// Present when the vertices were generated from the robot of paper section 5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<RobotParams>,
    /// Names and units of the states and inputs (`[[state]]`, `[[input]]`); labels only.
    #[serde(default, skip_serializing_if = "crate::signals::Signals::is_empty")]
    pub signals: crate::signals::Signals,
    /// The continuous-time vertices `(A_j, B_j)` and the method that produced `vertices`,
    /// when the file gave the continuous form; `None` for discrete vertices and for the
    /// `[robot]` generator (whose source is `robot`). Lets a failed design re-discretise
    /// at another `T_c` (docs/tuning.md, "Delays and T_c").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continuous: Option<ContinuousSource>,
}

/// One continuous-time vertex `x' = A_j x + B_j u`, as read from the model file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContinuousVertex {
    #[serde(with = "crate::matrix::rows")]
    pub a: Mat,
    #[serde(with = "crate::matrix::rows")]
    pub b: Mat,
}

/// The continuous source of a model's discrete vertices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContinuousSource {
    pub vertices: Vec<ContinuousVertex>,
    pub discretization: crate::model_file::Discretization,
}

impl ContinuousSource {
    /// The discrete vertices at the sampling period `tc` by [`Self::discretization`]
    /// (docs/model-format.md, the continuous form of `[[vertex]]`): the model file's
    /// vertices at `T_c`, and the sampling-period probe's at another period. `Err((j,
    /// why))` names the first vertex whose discretisation fails or is not finite.
    pub fn discretize(&self, tc: f64) -> Result<Vec<Vertex>, (usize, String)> {
        self.vertices
            .iter()
            .enumerate()
            .map(|(j, v)| {
                let (phi, g) = self
                    .discretization
                    .apply(&v.a, &v.b, tc)
                    .map_err(|e| (j, e))?;
                if phi.iter().chain(g.iter()).any(|x| !x.is_finite()) {
                    return Err((
                        j,
                        "the discretised vertex is not finite (A * sampling_time too large)"
                            .to_string(),
                    ));
                }
                Ok(Vertex { phi, g })
            })
            .collect()
    }
}

impl Model {
    /// State dimension n.
    pub fn n(&self) -> usize {
        self.vertices[0].phi.nrows()
    }
    /// Input dimension m.
    pub fn m(&self) -> usize {
        self.vertices[0].g.ncols()
    }
    /// Number of vertices l.
    pub fn l(&self) -> usize {
        self.vertices.len()
    }
}
