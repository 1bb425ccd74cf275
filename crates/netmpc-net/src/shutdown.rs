//! Graceful stop on SIGINT / SIGTERM: the handler only sets an atomic flag, which the
//! node and relay loops poll at least every few milliseconds before writing their
//! counters and outputs. The flag is `netmpc_roles::stop`'s, so the same handlers also
//! stop a simulation or a campaign cleanly (`netmpc simulate`, `netmpc campaign`).

#[cfg(unix)]
extern "C" fn on_signal(_sig: libc::c_int) {
    netmpc_roles::stop::request();
}

/// Install the SIGINT/SIGTERM handlers (idempotent).
pub fn install() {
    #[cfg(unix)]
    // SAFETY: the handler is async-signal-safe (a single atomic store), and `signal` is
    // called with valid signal numbers and a valid `extern "C"` function pointer.
    unsafe {
        let h = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::signal(libc::SIGINT, h);
        libc::signal(libc::SIGTERM, h);
    }
}

/// Whether a stop was requested (by a signal or [`request`]).
pub fn requested() -> bool {
    netmpc_roles::stop::requested()
}

/// Request a stop from inside the process.
pub fn request() {
    netmpc_roles::stop::request();
}

/// Send SIGTERM to a child process (used by `netmpc run` to stop its nodes gracefully).
#[cfg(unix)]
pub fn terminate(pid: u32) -> bool {
    // SAFETY: `kill` has no memory-safety preconditions; `pid` is a child we spawned.
    unsafe { libc::kill(pid as libc::pid_t, libc::SIGTERM) == 0 }
}

#[cfg(not(unix))]
pub fn terminate(_pid: u32) -> bool {
    false
}
