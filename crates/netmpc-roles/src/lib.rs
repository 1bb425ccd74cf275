//! # netmpc-roles
//!
//! The seam between control logic and transport ([`roles`]), the NCS-MPC scheme as roles
//! over the `netmpc-core` state machines ([`ncs_roles`]) and the process-wide stop request
//! ([`stop`]). Both the simulator (`netmpc-sim`, which re-exports these modules under its
//! old paths) and the UDP nodes (`netmpc-net`) use them; neither needs the other, so the
//! controller node builds without the simulator's engine or any solver.
pub mod ncs_roles;
pub mod roles;
pub mod stop;
pub mod window_roles;
