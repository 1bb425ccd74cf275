//! # MPC-NDC: the network-delay-compensation baseline (Pin & Parisini 2011)
//!
//! The practical linear version of docs/theory.md §9, "MPC-NDC baseline", in the same role framework as
//! NCS-MPC ([`crate::roles`]), so that `netmpc compare` can run both schemes on identical
//! channels, plant and seeds.
//!
//! ## The scheme, and every choice it makes
//! - **Nominal model** ([`NominalModel`]): the vertex mean of the design's polytope
//!   (`(1/l) sum_j (Phi_j, G_j)`); for the robot this is the linearisation at the centre
//!   of the PLDI parameter box. MPC-NDC has no robustness certificate: the truth plant
//!   (the nonlinear robot, or `alpha(t)`-varying vertices) differs from it.
//! - **Controller** ([`NdcController`]): keeps the newest measurement `(t_s, x)` by
//!   stamp (older and duplicate stamps are counted and ignored). At every sample `t` it
//!   predicts `x` forward from `t_s` to `t_start = t + delta_ca` with the nominal model
//!   and *its own record* of the inputs the actuator applied at each past time, i.e.
//!   element `r - t_start'` of the newest sequence it sent with `t_start' <= r`, or the
//!   actuator fallback (zero) past its end; this assumes every sequence is delivered by
//!   its `t_start'`. It then solves the condensed QP ([`CondensedQp`])
//!   `min sum_{k<Nc} x_k'Qx_k + u_k'Ru_k + x_Nc'Pf x_Nc  s.t. |u_k,i| <= ubar_i`,
//!   `Nc = 33`, `Q = I`, `R = I` by default, `Pf` the DARE solution of the nominal model
//!   ([`netmpc_artifact::dare::dare`]), and sends the whole sequence with the stamp `t_start` in one
//!   packet ([`codec`]).
//! - **`delta_ca`** ([`NdcSettings::delta_ca`], default **0**): a sequence computed at `t`
//!   is meant to act from `t`; the actuator then picks the element by the packet's age
//!   (`k = s - t`), which compensates any controller-to-actuator delay below `Nc` exactly,
//!   as long as the controller's record is right. The record is exact when sequences
//!   arrive within the sample (`tau_c = 0`), and approximately right otherwise, because
//!   consecutive receding-horizon sequences nearly agree.
//! - **Ball input sets** `||u|| <= r` are replaced by the inscribed box
//!   `|u_i| <= r / sqrt(m)` (a polyhedral inner approximation: conservative, admissible).
//! - **QP outcome** ([`qp::QpStatus`]): anything but `Solved` (MaxIter, Infeasible,
//!   NumericalError) falls back to the *previous sequence shifted* to the new `t_start`
//!   (zero-padded), which is what the actuator would play anyway; each such solve is
//!   counted in `infeasible_solves`.
//! - **Buffering actuator** ([`NdcActuator`]): keeps the newest sequence by stamp; at
//!   time `s` applies element `k = s - t_start` if `0 <= k < Nc`; `k >= Nc` (sequence
//!   exhausted) applies the **zero** deviation input (the fallback: admissible, and the
//!   tail of an optimal sequence is already near zero); `k < 0` (possible only with
//!   `delta_ca > 0` and an early delivery) applies element 0; before any sequence, zero.
//!   Memory: `Nc m` scalars and the stamp.
//! - The robust Kothare-type LMI terminal cost is **not** implemented (DARE only).
// Dense linear algebra reads best with explicit index loops.
#![allow(clippy::needless_range_loop)]

pub mod active_set;
pub mod actuator;
pub mod codec;
pub mod compare;
pub mod condense;
pub mod controller;
pub mod qp;
pub mod roles;
pub mod tape;
/// The DARE of the terminal cost lives in `netmpc_artifact::dare` (the design uses it too).
pub use netmpc_artifact::dare as terminal;

pub use active_set::{ActiveSetSettings, DualActiveSet};
pub use actuator::{ActuatorBranch, NdcActuator};
pub use condense::{CondensedQp, NominalModel};
pub use controller::{NdcController, NdcStats, Offer, StepOutcome};
pub use qp::{BoxQp, QpMethod, QpOutcome, QpSettings, QpStatus};
pub use roles::{NdcActuatorRole, NdcControllerRole, NdcSensorRole};

use nalgebra::DMatrix;
use netmpc_artifact::model::{InputSet, Vertex};

/// Bad input to the NDC construction (a solve outcome is a [`QpStatus`], not an error).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NdcError {
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    #[error("non-finite number in {0}")]
    NonFinite(String),
    #[error("DARE: {0}")]
    Dare(String),
    #[error("QP solver setup failed: {0}")]
    Solver(String),
    #[error("invalid setting: {0}")]
    Setting(String),
}

impl From<netmpc_artifact::dare::DareError> for NdcError {
    fn from(e: netmpc_artifact::dare::DareError) -> Self {
        use netmpc_artifact::dare::DareError;
        match e {
            DareError::Dimension(s) => NdcError::Dimension(s),
            DareError::NoSolution(s) => NdcError::Dare(s),
        }
    }
}

/// Settings of the NDC scheme (defaults: the paper's section 5 comparison).
#[derive(Clone, Debug, PartialEq)]
pub struct NdcSettings {
    /// Sequence length `Nc` (default 33, paper section 5).
    pub horizon: usize,
    /// State weight `Q = q_weight I` (default 1).
    pub q_weight: f64,
    /// Input weight `R = r_weight I` (default 1).
    pub r_weight: f64,
    /// Samples between computing a sequence and the time its element 0 is meant to act
    /// (default 0; module docs).
    pub delta_ca: u32,
    /// Length of the controller's record of applied inputs, in samples (default 256).
    /// A measurement older than `history - Nc - delta_ca` samples is not used.
    pub history: usize,
    /// QP solver (default the dual active set, chosen by measuring; see `BENCHMARKS.md`).
    pub qp: QpSettings,
}

impl Default for NdcSettings {
    fn default() -> Self {
        Self {
            horizon: 33,
            q_weight: 1.0,
            r_weight: 1.0,
            delta_ca: 0,
            history: 256,
            qp: QpSettings::default(),
        }
    }
}

impl NdcSettings {
    pub fn horizon(mut self, nc: usize) -> Self {
        self.horizon = nc;
        self
    }
    pub fn delta_ca(mut self, d: u32) -> Self {
        self.delta_ca = d;
        self
    }
    pub fn qp_method(mut self, method: QpMethod) -> Self {
        self.qp = QpSettings::for_method(method);
        self
    }
    pub fn weights(mut self, q: f64, r: f64) -> Self {
        self.q_weight = q;
        self.r_weight = r;
        self
    }
}

/// The offline data of an NDC controller: nominal model, condensed QP, DARE terminal
/// cost and element bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct NdcDesign {
    pub model: NominalModel,
    pub qp: CondensedQp,
    pub dare: terminal::Dare,
    /// Per-input bounds of the box actually used (after the ball inner approximation).
    pub u_max: Vec<f64>,
    pub settings: NdcSettings,
}

impl NdcDesign {
    /// Build from the vertices of a model or design artifact (nominal = vertex mean).
    pub fn from_vertices(
        vertices: &[Vertex],
        input: &InputSet,
        settings: NdcSettings,
    ) -> Result<Self, NdcError> {
        let model = NominalModel::vertex_mean(vertices)?;
        Self::new(model, input, settings)
    }

    /// Build from an explicit nominal model.
    pub fn new(
        model: NominalModel,
        input: &InputSet,
        settings: NdcSettings,
    ) -> Result<Self, NdcError> {
        let (n, m) = (model.n(), model.m());
        let positive = |w: f64| w.is_finite() && w > 0.0;
        if !positive(settings.q_weight) || !positive(settings.r_weight) {
            return Err(NdcError::Setting(
                "q_weight and r_weight must be positive".into(),
            ));
        }
        if settings.horizon == 0 || settings.horizon > u16::MAX as usize {
            return Err(NdcError::Setting(format!(
                "horizon {} out of range",
                settings.horizon
            )));
        }
        if settings.history < settings.horizon + settings.delta_ca as usize + 2 {
            return Err(NdcError::Setting(format!(
                "history {} must exceed horizon + delta_ca + 1",
                settings.history
            )));
        }
        let u_max = match input {
            InputSet::Box { u_max } => u_max.clone(),
            InputSet::Ball { u_radius } => vec![u_radius / (m as f64).sqrt(); m],
        };
        let q = DMatrix::identity(n, n) * settings.q_weight;
        let r = DMatrix::identity(m, m) * settings.r_weight;
        let dare = terminal::dare(&model.a, &model.b, &q, &r)?;
        let qp = CondensedQp::new(&model, settings.horizon, &q, &r, &dare.p, &u_max)?;
        Ok(Self {
            model,
            qp,
            dare,
            u_max,
            settings,
        })
    }

    pub fn n(&self) -> usize {
        self.model.n()
    }
    pub fn m(&self) -> usize {
        self.model.m()
    }
}

/// Tests: a random symmetric positive definite `M M' + shift I` (`M` uniform in
/// `[-0.5, 0.5)`, drawn by a seeded LCG), shared by the QP solvers' unit tests.
#[cfg(test)]
pub(crate) fn test_spd(d: usize, seed: u64, shift: f64) -> nalgebra::DMatrix<f64> {
    let mut s = seed;
    let mut r = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let m = nalgebra::DMatrix::from_fn(d, d, |_, _| r());
    &m * m.transpose() + nalgebra::DMatrix::identity(d, d) * shift
}
