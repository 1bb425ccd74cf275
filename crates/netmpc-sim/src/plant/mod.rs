//! Plants simulated by the engine: the polytopic LTV model of paper (1)-(3)
//! ([`polytopic::PolytopicPlant`]) and the nonlinear robot of paper section 5
//! ([`robot::RobotPlant`]).
use crate::roles::{ControllerReport, Tick};

pub mod polytopic;
pub mod robot;

pub use polytopic::{AlphaPolicy, PolytopicPlant};
pub use robot::{ReferenceProfile, RobotPlant};

/// A discrete-time plant seen through its controlled state.
pub trait Plant: Send {
    /// State dimension n.
    fn n(&self) -> usize;
    /// Input dimension m.
    fn m(&self) -> usize;
    /// The true controlled state `x(t)` (robot: the path-frame tracking error).
    fn state(&self) -> &[f64];
    /// Advance one sample under the input `u(t)` held over the sample.
    fn step(&mut self, t: Tick, u: &[f64]);
    /// Add the process disturbance `w` to the controlled state just reached (robot: to
    /// the path-frame error, the absolute pose follows).
    fn disturb(&mut self, w: &[f64]);
    /// The controller's report of this sample, before [`Plant::step`]. The adversarial
    /// `alpha` policy uses the selected set; other plants ignore it.
    fn observe_controller(&mut self, _report: &ControllerReport) {}
    /// Whether the model the design relies on is valid at the current state (robot: the
    /// PLDI box, [`netmpc_artifact::robot::pldi_valid`]); `None` when not applicable.
    fn pldi_valid(&self) -> Option<bool> {
        None
    }
    /// The robot's recorded absolute path (when recording was enabled).
    fn path(&self) -> Option<&[robot::PathPoint]> {
        None
    }
}
