//! (in progress: online sets and solver)
