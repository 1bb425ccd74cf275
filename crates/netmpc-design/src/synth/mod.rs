//! Offline synthesis (paper Section 3): SDP modelling over Clarabel, terminal laws,
//! sequences, conditions (21)-(24), `T_sup`.
//!
//! - [`svec`]: the PSD-cone packing convention;
//! - [`sdp`]: the modelling layer over Clarabel;
//! - [`logdet`]: `max log det` via exponential cones;
//! - [`scaling`]: the state scaling all SDPs are solved in.
pub mod logdet;
pub mod scaling;
pub mod sdp;
pub mod svec;
