//! Timing of `netmpc_net::wait::readable` (`ppoll(2)`), the wall-clock part that the unit
//! tests do not assert: a 1.5 ms wait on an idle socket never returns early, and its best
//! case stays below the 4 ms scheduler tick that `SO_RCVTIMEO` would round to.
//!
//! `OPENBLAS_NUM_THREADS=1 cargo bench -p netmpc-net --bench wait` prints the distribution
//! of 500 waits (BENCHMARKS.md, "Waiting for a datagram").
use netmpc_net::wait::readable;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

fn main() {
    let a = UdpSocket::bind("127.0.0.1:0").expect("bind loopback");
    a.set_nonblocking(true).expect("non-blocking");
    let timeout = Duration::from_micros(1500);
    let mut d: Vec<Duration> = (0..500)
        .map(|_| {
            let t0 = Instant::now();
            let r = readable(&a, timeout);
            let dt = t0.elapsed();
            assert!(!r, "idle socket reported readable");
            dt
        })
        .collect();
    d.sort();
    let q = |p: f64| d[((d.len() - 1) as f64 * p).round() as usize];
    let early = d.iter().filter(|v| **v < timeout).count();
    println!(
        "wait {timeout:?} on an idle socket, {} waits: min {:?}, p50 {:?}, p99 {:?}, max {:?}, returned early {early}",
        d.len(),
        q(0.0),
        q(0.5),
        q(0.99),
        q(1.0)
    );
}
