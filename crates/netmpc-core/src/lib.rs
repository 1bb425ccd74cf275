//! # netmpc-core
//!
//! The online half of NCS-MPC (Franzè, Tedesco, Famularo, "Model predictive control for
//! constrained networked systems subject to data losses", Section 4): `no_std`, no heap,
//! generic over `f32` and `f64`.
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]

// Sets, storage and the online optimisation (paper (25)-(27)).
pub mod design;
pub mod ellipsoid;
pub mod linalg;
pub mod lookup;
pub mod socp;
pub mod window;

// The three state machines of the NCS-MPC-Algorithm and their packets.
pub mod actuator;
pub mod auth;
pub mod codec;
pub mod controller;
pub mod outcome;
pub mod predict;
pub mod sensor;
