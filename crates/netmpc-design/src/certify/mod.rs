//! Solver-free certificates: re-check every claim of a design (`netmpc verify`).
