//! # netmpc-artifact
//!
//! The design artifact and everything needed to trust and use it online, without an SDP
//! solver or BLAS: plant model files and their validation ([`model_file`], [`model`]), the
//! `DESIGN.json` artifact ([`artifact`]), the solver-free certificate checks ([`certify`]),
//! verification at load ([`load`]) and loading into the fixed-capacity storage of
//! `netmpc-core` ([`to_core`]). `netmpc-design` (the synthesis, with Clarabel) depends on
//! this crate and re-exports its modules under their old paths; the simulator and the UDP
//! nodes depend on it directly.
pub mod artifact;
pub mod certify;
pub mod dare;
pub mod export;
pub mod export_c;
pub mod fsio;
pub mod load;
pub mod matrix;
pub mod model;
pub mod model_file;
pub mod robot;
pub mod signals;
pub mod to_core;
pub mod window_core;
pub mod window_record;
