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
    use super::*;
    use std::time::Instant;

    fn idle_socket() -> UdpSocket {
        let a = UdpSocket::bind("127.0.0.1:0").unwrap();
        a.set_nonblocking(true).unwrap();
        a
    }

    /// The logic, with bounds that hold on a loaded machine: an idle socket is reported
    /// not readable, never before the timeout and well within a generous bound (no hang);
    /// a zero timeout returns at once.
    #[test]
    fn timeout_returns_false_never_early() {
        let a = idle_socket();
        for _ in 0..5 {
            let t0 = Instant::now();
            assert!(!readable(&a, Duration::from_micros(1500)));
            let dt = t0.elapsed();
            assert!(dt >= Duration::from_micros(1500), "returned early: {dt:?}");
            assert!(dt < Duration::from_secs(2), "timeout not honoured: {dt:?}");
        }
        let t0 = Instant::now();
        assert!(!readable(&a, Duration::ZERO));
        assert!(t0.elapsed() < Duration::from_secs(2));
    }

    /// The point of this module: a wait well below the 4 ms scheduler tick that
    /// `SO_RCVTIMEO` rounds to. Load delays single wake-ups, so the bound is on the best
    /// of many waits: a tick-rounded wait would never come in under 4 ms.
    #[test]
    fn timeout_is_finer_than_the_scheduler_tick() {
        let a = idle_socket();
        let best = (0..50)
            .map(|_| {
                let t0 = Instant::now();
                assert!(!readable(&a, Duration::from_micros(1500)));
                t0.elapsed()
            })
            .min()
            .unwrap();
        assert!(
            best >= Duration::from_micros(1500) && best < Duration::from_millis(4),
            "best of 50 waits of 1.5 ms: {best:?}"
        );
    }

    /// Readiness ends the wait, not the timeout: a datagram already queued, and one sent
    /// while waiting, return `true` long before a 20 s timeout; once drained, the socket
    /// is idle again.
    #[test]
    fn data_wakes_the_wait() {
        let a = idle_socket();
        let b = UdpSocket::bind("127.0.0.1:0").unwrap();
        let to = a.local_addr().unwrap();
        let long = Duration::from_secs(20);
        b.send_to(b"x", to).unwrap();
        let t0 = Instant::now();
        assert!(readable(&a, long));
        assert!(t0.elapsed() < Duration::from_secs(10), "{:?}", t0.elapsed());
        let mut buf = [0u8; 8];
        assert_eq!(a.recv_from(&mut buf).unwrap().0, 1);
        assert!(!readable(&a, Duration::from_millis(1)), "drained socket");
        // sent from another thread while this one waits
        let sender = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            b.send_to(b"y", to).unwrap();
        });
        let t0 = Instant::now();
        assert!(readable(&a, long));
        let dt = t0.elapsed();
        sender.join().unwrap();
        assert!(dt < Duration::from_secs(10), "woke by timeout? {dt:?}");
        assert_eq!(a.recv_from(&mut buf).unwrap().0, 1);
        assert_eq!(&buf[..1], b"y");
    }
}
