//! # netmpc-core
//!
//! The online half of NCS-MPC (Franzè, Tedesco, Famularo, "Model predictive control for
//! constrained networked systems subject to data losses", Section 4): `no_std`, no heap,
//! generic over `f32` and `f64`.
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
