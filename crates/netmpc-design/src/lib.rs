//! # netmpc-design
//!
//! The offline half of NCS-MPC (paper Section 3): plant model files, validation, the SDP
//! syntheses of the terminal laws and one-step controllable sequences, solver-free
//! certificates, and the `DESIGN.json` artifact.
pub mod artifact;
pub mod budget;
pub mod certify;
pub mod fsio;
pub mod load;
pub mod matrix;
pub mod model;
pub mod model_file;
pub mod robot;
pub mod signals;
pub mod synth;
pub mod to_core;
