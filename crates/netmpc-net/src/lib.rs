//! NCS-MPC over real UDP (see crate docs).
