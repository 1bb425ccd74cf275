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

    #[test]
    fn timeout_is_precise_and_data_wakes() {
        let a = UdpSocket::bind("127.0.0.1:0").unwrap();
        a.set_nonblocking(true).unwrap();
        let t0 = std::time::Instant::now();
        assert!(!readable(&a, Duration::from_micros(1500)));
        let dt = t0.elapsed();
        // The point of this module: well below the 4 ms scheduler tick.
        assert!(
            dt >= Duration::from_micros(1500) && dt < Duration::from_millis(3),
            "{dt:?}"
        );
        let b = UdpSocket::bind("127.0.0.1:0").unwrap();
        b.send_to(b"x", a.local_addr().unwrap()).unwrap();
        assert!(readable(&a, Duration::from_millis(500)));
    }
}
