//! Closed-loop networked simulation (see crate docs).
