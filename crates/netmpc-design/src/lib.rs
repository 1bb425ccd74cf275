//! # netmpc-design
//!
//! The offline half of NCS-MPC (paper Section 3): plant model files, validation, the SDP
//! syntheses of the terminal laws and one-step controllable sequences, solver-free
//! certificates, and the `DESIGN.json` artifact.
//!
//! The solver-free parts (model, artifact, certificates, loading) live in `netmpc-artifact`
//! and are re-exported here under their old paths (`netmpc_design::artifact`, ...).
pub use netmpc_artifact::{
    artifact, certify, dare, fsio, load, matrix, model, model_file, robot, signals, window_record,
};
pub mod budget;
pub mod synth;
pub mod to_core;
