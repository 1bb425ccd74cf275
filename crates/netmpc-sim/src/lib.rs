//! # netmpc-sim
//!
//! Closed-loop networked simulation: plants, channels, the engine, the MPC-NDC baseline
//! and Monte-Carlo campaigns. The controller and actuator logic is reached only through
//! the role traits of [`roles`], which the UDP nodes of `netmpc-net` use too: the same
//! code runs in simulation and over the network.
pub mod roles;
