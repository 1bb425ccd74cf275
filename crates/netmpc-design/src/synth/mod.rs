//! Offline synthesis (paper Section 3): SDP modelling over Clarabel, terminal laws,
//! sequences, conditions (21)-(24), `T_sup`.
//!
//! - [`svec`]: the PSD-cone packing convention (single owner);
//! - [`sdp`]: the modelling layer over Clarabel (variables, affine matrix expressions,
//!   PSD / linear / exponential cones, status enum);
//! - [`logdet`]: `max log det` via exponential cones;
//! - [`scaling`]: the state scaling every SDP is solved in (docs/theory.md §3, "One-step controllable sequences");
//! - [`terminal_dd`], [`terminal_iod`], [`terminal`]: the terminal laws (docs/theory.md §2, "Terminal laws");
//! - [`terminal_window`]: the fixed-gain window terminal (docs/theory.md §11, "The terminal window check");
//! - [`tau_max`]: the `tau_max` search;
//! - [`increment`], [`sequence`]: increment models and one-step controllable sequences
//!   (docs/theory.md §3, "One-step controllable sequences");
//! - [`sequence_lk`], [`window_design`]: LK window sequences, `[design] sequence = "lk"` (docs/theory.md §12, "LK window sequences");
//! - [`conditions`]: (21), (22) and `T_sup` (docs/theory.md §6, "Online phase");
//! - [`coverage`]: the largest `t` with `t x` in `T_N` (docs/theory.md §14, "Coverage");
//! - [`stabilisable`]: the PBH precondition of every design (docs/tuning.md, "Read the error first");
//! - [`prediction`]: the prediction-error bound of the delay-compensated mode and the
//!   certified predictive margins (`docs/theory.md` §8, "Delay compensation");
//! - [`tc_probe`]: on a failed terminal law, the same test at `T_c / 2` and `2 T_c`
//!   (docs/tuning.md, "Delays and T_c");
//! - [`pipeline`], [`settings`], [`summary`]: `design(model, settings, progress)`.
pub mod blend;
pub mod conditions;
pub mod coverage;
pub mod increment;
pub mod invariance;
pub mod linalg;
pub mod lmi;
pub mod logdet;
pub mod pipeline;
pub mod prediction;
pub mod scaling;
pub mod sdp;
pub mod sequence;
pub mod sequence_lk;
pub mod settings;
pub mod stabilisable;
pub mod summary;
pub mod svec;
pub mod tau_max;
pub mod tc_probe;
pub mod terminal;
pub mod terminal_dd;
pub mod terminal_iod;
pub mod terminal_window;
pub mod window_design;

pub use pipeline::{design, fill_claims, DesignOutcome};
pub use settings::{DesignError, DesignSettings, Progress};
pub use summary::DesignSummary;
