//! Settings, progress events and errors of the design pipeline.
use crate::artifact::{FamilyId, SolveRecord};

/// Settings of [`super::pipeline::design`] (builder with documented defaults).
#[derive(Clone, Debug, PartialEq)]
pub struct DesignSettings {
    /// Worker threads for the parallel parts (eps grid, the two families). Default:
    /// `None` = the machine's available parallelism.
    pub threads: Option<usize>,
    /// `eps` grid of the descriptor synthesis (`P3 = eps P2`). Default
    /// `[10, 3, 30, 1, 0.3]`, tried one at a time in that order, stopping at the first
    /// feasible value, whatever the thread count (at fast sampling the feasible `eps` are
    /// large).
    pub eps_grid: Vec<f64>,
    /// Strictness `delta` of every `< 0` LMI in the scaled problem, recorded as the
    /// family's `synthesis_margin`. Default `1e-6`.
    pub lmi_delta: f64,
    /// Relative tightening of the sequence radii `c_j (1 - tighten)`. Default `1e-5`.
    pub seq_tighten: f64,
    /// Run the solver-free certificate at the end to fill `claims`. Default `true`.
    pub certify: bool,
    /// The DD terminal set `E(P + h S)` is kept inside this fraction of X_op, so that
    /// its zero-input images `A_j T_0` fit in X_op and condition (22) can hold.
    /// Default `0.9`.
    pub terminal_xop_fraction: f64,
    /// When a terminal law is infeasible, re-run its test at `T_c / 2` and `2 T_c` and
    /// say in the error whether a shorter or longer sampling period would help
    /// ([`super::tc_probe`]; only on failure). Default `true`.
    pub tc_probe: bool,
    /// The form of the volume objective of the one-step sequences
    /// ([`super::logdet::VolumeObjective`]; same maximiser). Default `GeoMean`;
    /// `LogDet` reproduces the designs made before 2026-12-25.
    pub volume: super::logdet::VolumeObjective,
}

impl Default for DesignSettings {
    fn default() -> Self {
        Self {
            threads: None,
            eps_grid: vec![10.0, 3.0, 30.0, 1.0, 0.3],
            lmi_delta: 1e-6,
            seq_tighten: 1e-5,
            certify: true,
            terminal_xop_fraction: 0.9,
            tc_probe: true,
            volume: super::logdet::VolumeObjective::GeoMean,
        }
    }
}

impl DesignSettings {
    pub fn threads(mut self, t: usize) -> Self {
        self.threads = Some(t.max(1));
        self
    }
    pub fn eps_grid(mut self, g: Vec<f64>) -> Self {
        self.eps_grid = g;
        self
    }
    pub fn lmi_delta(mut self, d: f64) -> Self {
        self.lmi_delta = d;
        self
    }
    pub fn seq_tighten(mut self, t: f64) -> Self {
        self.seq_tighten = t;
        self
    }
    pub fn terminal_xop_fraction(mut self, f: f64) -> Self {
        self.terminal_xop_fraction = f;
        self
    }
    pub fn tc_probe(mut self, on: bool) -> Self {
        self.tc_probe = on;
        self
    }
    pub fn volume(mut self, v: super::logdet::VolumeObjective) -> Self {
        self.volume = v;
        self
    }
    pub fn certify(mut self, on: bool) -> Self {
        self.certify = on;
        self
    }
}

/// Progress events (sent from worker threads).
#[derive(Clone, Debug)]
pub enum Progress {
    /// A stage starts.
    Stage { name: String },
    /// Set `index` of `of` of a family's sequence was built.
    Step {
        family: FamilyId,
        index: usize,
        of: usize,
    },
    /// One SDP finished.
    Solve(SolveRecord),
    /// Free-form information (budget shortfalls, skipped constructions, ...).
    Note(String),
}

/// A design step that cannot be completed.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// `step` names where (e.g. "dd terminal synthesis at h=7", "iod sequence step 12").
    #[error("{step}: {reason}{}", largest.map(|h| format!(" (largest budget that works: {h})")).unwrap_or_default())]
    Step {
        step: String,
        reason: String,
        /// Largest budget (delay `h` or `h_d`) that works, when known.
        largest: Option<u32>,
    },
    /// The model violates a precondition of the synthesis.
    #[error("invalid model for design: {0}")]
    Model(String),
}
