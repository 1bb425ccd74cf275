//! The process-wide stop request (SIGINT/SIGTERM): the signal handlers of
//! `netmpc_net::shutdown` set it, the simulator's engine (`netmpc_sim::engine::Engine`)
//! polls it once per sample and ends the run early, and `netmpc_sim::run::run_scheme` then
//! reports `RunError::Interrupted` so that no partial output is committed; the controller
//! node polls it too.
use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

/// Whether a stop was requested.
pub fn requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Request a stop (async-signal-safe: one atomic store).
pub fn request() {
    STOP.store(true, Ordering::SeqCst);
}
