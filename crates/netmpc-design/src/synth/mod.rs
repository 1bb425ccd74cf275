//! Offline synthesis (paper Section 3): SDP modelling over Clarabel, terminal laws,
//! sequences, conditions (21)-(24), `T_sup`.
//!
//! - [`svec`]: the PSD-cone packing convention;
//! - [`sdp`]: the modelling layer over Clarabel;
//! - [`logdet`]: `max log det` via exponential cones;
//! - [`scaling`]: the state scaling all SDPs are solved in.
pub mod conditions;
pub mod increment;
pub mod linalg;
pub mod lmi;
pub mod logdet;
pub mod pipeline;
pub mod scaling;
pub mod sdp;
pub mod sequence;
pub mod settings;
pub mod summary;
pub mod svec;
pub mod tau_max;
pub mod terminal;
pub mod terminal_dd;
pub mod terminal_iod;

pub use pipeline::{design, DesignOutcome};
pub use settings::{DesignError, DesignSettings, Progress};
pub use summary::DesignSummary;
