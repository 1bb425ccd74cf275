//! Simulation figures (in progress).
