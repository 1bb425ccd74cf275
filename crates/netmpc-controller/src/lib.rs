//! # netmpc-controller
//!
//! The deployable side of NCS-MPC: the UDP controller node (docs/network.md, "Nodes") as
//! its own small binary, `netmpc-controller`. Its dependency tree is `netmpc-core`,
//! `netmpc-artifact` (loading and verifying `DESIGN.json`), `netmpc-roles` (the NCS-MPC
//! controller role) and `netmpc-net` without its `plant` feature: no simulator, no SDP
//! synthesis, no Clarabel, no BLAS (docs/deploy.md).
//!
//! `netmpc node controller` runs the very same code ([`cli::run`]).
pub mod cli;
pub mod compensation;
