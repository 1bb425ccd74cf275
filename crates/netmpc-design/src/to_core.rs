//! Loading a design artifact into the fixed-capacity storage of `netmpc-core`.
