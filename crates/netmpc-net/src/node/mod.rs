//! The real-time nodes: [`plant::PlantNode`] (simulated plant + sensor + actuator) and
//! [`controller::ControllerNode`], and the merge of their logs into the simulator's
//! outputs ([`merge`]).
//!
//! # Timing of one sample `t` (tick length `T_c / speed`, shared epoch)
//! - plant, at `t + 0`: read `x(t)`, the sensor sends `(x(t), t)`;
//! - controller, at `t + 0.25`: steps on every measurement accepted since its previous
//!   step (the simulator's "delivered by `t`"), sends the command;
//! - plant, at `t + 0.75`: the actuator steps on every command accepted so far, `u(t)` is
//!   applied and the plant advances to `x(t+1)`.
//!
//! With zero network delay this reproduces the simulator's same-sample delivery
//! (`netmpc_sim::engine`); a relay delay of `d` samples delivers in sample `t + d`.
pub mod controller;
pub mod log;
#[cfg(feature = "plant")]
pub mod merge;
#[cfg(feature = "plant")]
pub mod plant;

/// Phase of the controller's step inside a tick.
pub const CONTROLLER_PHASE: f64 = 0.25;
/// Phase of the actuator's step inside a tick.
pub const ACTUATOR_PHASE: f64 = 0.75;
