//! Precise waiting for a datagram: `ppoll(2)` with a nanosecond timeout.
//!
//! Socket receive timeouts (`SO_RCVTIMEO`) are rounded to the kernel's scheduler tick
//! (4 ms at `HZ = 250`), far too coarse for sample periods of a few milliseconds
//! (measured: sends up to 7.5 ms late at a 2 ms tick). `ppoll` uses high-resolution
//! timers. The sockets are non-blocking; callers wait here, then read until
//! `WouldBlock`.
use std::net::UdpSocket;
use std::time::Duration;

/// Wait until `sock` is readable or `timeout` passes; `true` when readable.
#[cfg(unix)]
pub fn readable(sock: &UdpSocket, timeout: Duration) -> bool {
    use std::os::unix::io::AsRawFd;
    let mut pfd = libc::pollfd {
        fd: sock.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: `pfd` is one valid pollfd for an open socket owned by `sock`, `ts` a valid
    // timespec, and a null signal mask pointer is allowed.
    let r = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
    r > 0 && (pfd.revents & (libc::POLLIN | libc::POLLERR)) != 0
}

#[cfg(not(unix))]
pub fn readable(sock: &UdpSocket, timeout: Duration) -> bool {
    let _ = sock.set_read_timeout(Some(timeout.max(Duration::from_micros(1))));
    let mut b = [0u8; 0];
    sock.peek_from(&mut b).is_ok()
}

#[cfg(test)]
mod tests {
    //! Properties that do not depend on the clock: what `readable` returns, never how
    //! long it took. The timing (never early, finer than the scheduler tick) is measured
    //! by `cargo bench -p netmpc-net --bench wait` (BENCHMARKS.md, "Waiting for a datagram").
    use super::*;

    fn idle_socket() -> UdpSocket {
        let a = UdpSocket::bind("127.0.0.1:0").unwrap();
        a.set_nonblocking(true).unwrap();
        a
    }

    /// An idle socket is reported not readable, for a short and for a zero timeout: the
    /// timeout ends the wait with `false`.
    #[test]
    fn timeout_returns_not_readable() {
        let a = idle_socket();
        for _ in 0..5 {
            assert!(!readable(&a, Duration::from_micros(1500)));
        }
        assert!(!readable(&a, Duration::ZERO));
    }

    /// Readiness ends the wait with `true` (a timeout would return `false`): a datagram
    /// already queued, and one sent from another thread while this one waits for up to
    /// 60 s; once drained, the socket is idle again.
    #[test]
    fn data_wakes_the_wait() {
        let a = idle_socket();
        let b = UdpSocket::bind("127.0.0.1:0").unwrap();
        let to = a.local_addr().unwrap();
        let long = Duration::from_secs(60);
        b.send_to(b"x", to).unwrap();
        assert!(readable(&a, long), "queued datagram not reported");
        let mut buf = [0u8; 8];
        assert_eq!(a.recv_from(&mut buf).unwrap().0, 1);
        assert!(!readable(&a, Duration::ZERO), "drained socket");
        // sent from another thread while this one waits
        let sender = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            b.send_to(b"y", to).unwrap();
        });
        assert!(
            readable(&a, long),
            "datagram sent while waiting not reported"
        );
        sender.join().unwrap();
        assert_eq!(a.recv_from(&mut buf).unwrap().0, 1);
        assert_eq!(&buf[..1], b"y");
        assert!(!readable(&a, Duration::ZERO), "drained socket");
    }
}
