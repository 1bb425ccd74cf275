//! Loading a design artifact into the core ([`netmpc_artifact::to_core`], re-exported
//! here), and the solver-side tools around it: the Clarabel reference formulation of the
//! online SOCP ([`socp_reference`]), random states drawn from a design's sets
//! ([`sampling`]) and the timing harness of `netmpc bench-online` ([`timing`]).
pub use netmpc_artifact::to_core::*;

pub mod sampling;
pub mod socp_reference;
pub mod timing;
