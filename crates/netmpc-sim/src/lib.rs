//! # netmpc-sim
//!
//! Closed-loop networked simulation: plants, channels, the engine, the MPC-NDC baseline
//! and Monte-Carlo campaigns. The controller and actuator logic is reached only through
//! the role traits of [`roles`], which the UDP nodes of `netmpc-net` use too: the same
//! code runs in simulation and over the network.
//!
//! - [`engine`]: the sample-by-sample loop (timing documented there);
//! - [`plant`]: polytopic LTV plant with `alpha(t)` policies, the nonlinear robot;
//! - [`channel`]: delay/loss/duplicate models, time windows, trace replay, [`channel::SimChannel`];
//! - [`scenario`]: the scenario file (`docs/scenario-format.md`);
//! - [`output`]: `trace.csv` and `summary.json`; [`provenance`]: what ran (schema, version, hashes, seeds);
//! - [`simple_roles`]: a minimal linear state-feedback scheme (tests, example of roles);
//! - [`window_check`]: the countdown controller's claims checked on the true window (the engine and the UDP merge).
// The role traits, the NCS-MPC roles and the stop flag live in `netmpc-roles` (the UDP
// controller node uses them without the simulator); re-exported under their old paths.
pub use netmpc_roles::{ncs_roles, roles, stop};

pub mod campaign;
pub mod channel;
pub mod disturbance;
pub mod engine;
pub mod limits;
pub mod manifest;
pub mod ndc;
pub mod output;
pub mod plant;
pub mod provenance;
pub mod run;
pub mod scenario;
pub mod simple_roles;
pub mod window_check;
