//! The UDP impairment relay (`netmpc relay`): receives datagrams on one socket and
//! forwards them to a fixed destination after the impairments of [`impair`] (the
//! kernel's netem is not available). Pending datagrams wait in a bounded
//! [`queue::PendingQueue`]; every drop is counted by reason.
//!
//! The relay never parses or modifies payloads. It counts (`counters.json`):
//! `received`, `sent` (forwarded copies), `lost`, `outage`, `duplicated`, `reordered`,
//! `rejected_overflow` (queue bound), `rejected_oversize` (datagram larger than the
//! buffer).
pub mod impair;
pub mod queue;
pub mod spec;

use crate::clock::NodeClock;
use crate::counters::Counters;
use impair::{Fate, Impairer, Impairments};
use netmpc_sim::channel::{ChannelModel, ChannelSpec};
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

/// Largest datagram forwarded (bytes).
pub const MAX_DATAGRAM: usize = 65_507;

/// Relay settings.
#[derive(Clone, Debug)]
pub struct RelayOptions {
    /// Address to receive on (port 0 = ephemeral).
    pub from: SocketAddr,
    /// Destination of every forwarded datagram.
    pub to: SocketAddr,
    pub impairments: Impairments,
    pub seed: u64,
    /// Plant time runs `speed` times faster than wall time.
    pub speed: f64,
    /// UNIX ns of plant time 0 (outages and windows are relative to it; before it the
    /// relay forwards unimpaired). `None`: the relay's start.
    pub epoch_ns: Option<i64>,
    /// Bound on queued datagrams (default 10 000).
    pub max_pending: usize,
    /// Bound on queued bytes (default 16 MiB).
    pub max_pending_bytes: usize,
    /// Stop after this many wall seconds.
    pub duration: Option<f64>,
    /// The simulator's channel model of one direction (`netmpc_sim::channel`): when
    /// given, it decides every fate from the datagram's send tick (delays in samples of
    /// `impairments.period`), exactly as in `netmpc simulate`; the spec-based delay,
    /// loss, duplication, reordering and windows are then ignored, the outages still
    /// apply.
    pub channel: Option<(ChannelSpec, u64)>,
    /// Destination read from this file (an address, written later by `netmpc run`);
    /// datagrams received before it exists are dropped and counted `no_destination`.
    pub to_file: Option<std::path::PathBuf>,
    /// `epoch_ns` read from this file (UNIX ns, written by `netmpc run` once every node
    /// is up); until it exists the relay forwards unimpaired, as before an epoch.
    pub epoch_file: Option<std::path::PathBuf>,
}

impl RelayOptions {
    pub fn new(from: SocketAddr, to: SocketAddr) -> Self {
        RelayOptions {
            from,
            to,
            impairments: Impairments::default(),
            seed: 0,
            speed: 1.0,
            epoch_ns: None,
            max_pending: 10_000,
            max_pending_bytes: 16 << 20,
            duration: None,
            channel: None,
            to_file: None,
            epoch_file: None,
        }
    }
}

/// A bound relay, ready to run.
pub struct Relay {
    sock: UdpSocket,
    opts: RelayOptions,
    clock: NodeClock,
}

impl Relay {
    /// Bind the receiving socket.
    pub fn bind(opts: RelayOptions) -> std::io::Result<Relay> {
        if opts.channel.is_some() && opts.impairments.period.is_none() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "a channel model needs the sampling period (--period or --design)",
            ));
        }
        if !(opts.speed.is_finite() && opts.speed > 0.0) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "speed must be a positive number",
            ));
        }
        opts.impairments
            .validate()
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e.to_string()))?;
        let sock = UdpSocket::bind(opts.from)?;
        sock.set_nonblocking(true)?;
        Ok(Relay {
            sock,
            opts,
            clock: NodeClock::new(),
        })
    }

    /// The address actually bound.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.sock.local_addr()
    }

    /// Forward until `stop()` returns true or the duration elapses; returns the counters.
    pub fn run(self, stop: &dyn Fn() -> bool) -> std::io::Result<Counters> {
        let Relay { sock, opts, clock } = self;
        let start = clock.now_ns();
        let mut epoch = match opts.epoch_file {
            Some(_) => None,
            None => Some(opts.epoch_ns.unwrap_or(start)),
        };
        let end = opts
            .duration
            .map(|d| start + (d * 1e9) as i64)
            .unwrap_or(i64::MAX);
        let mut imp = Impairer::new(opts.impairments.clone(), opts.seed);
        let mut chan = opts
            .channel
            .clone()
            .map(|(spec, seed)| ChannelModel::new(spec, seed));
        let period = opts.impairments.period.unwrap_or(1.0);
        let outages = opts.impairments.outages.clone();
        let mut to = if opts.to_file.is_some() {
            None
        } else {
            Some(opts.to)
        };
        let mut next_to_check = start;
        let mut q = PendingQueue::new(opts.max_pending, opts.max_pending_bytes);
        let mut c = Counters::default();
        let mut buf = vec![0u8; MAX_DATAGRAM + 1];
        let speed = opts.speed;
        loop {
            let now = clock.now_ns();
            if stop() || now >= end {
                break;
            }
            if (to.is_none() || epoch.is_none()) && now >= next_to_check {
                next_to_check = now + 10_000_000;
                if let (None, Some(p)) = (to, &opts.to_file) {
                    to = crate::ready::read_value(p);
                }
                if let (None, Some(p)) = (epoch, &opts.epoch_file) {
                    epoch = crate::ready::read_value(p);
                }
            }
            while let Some(d) = q.pop_due(now) {
                match to {
                    Some(dest) => match sock.send_to(&d, dest) {
                        Ok(_) => c.sent += 1,
                        Err(_) => c.add("send_errors", 1),
                    },
                    None => c.add("no_destination", 1),
                }
            }
            let wait_ns = q
                .next_due()
                .map(|t| t - now)
                .unwrap_or(20_000_000)
                .clamp(0, 20_000_000);
            if !crate::wait::readable(&sock, Duration::from_nanos(wait_ns as u64)) {
                continue;
            }
            let n = match sock.recv_from(&mut buf) {
                Ok((n, _)) => n,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => continue,
                // e.g. ECONNREFUSED reported by a previous send on Linux: keep going.
                Err(_) => {
                    c.add("recv_errors", 1);
                    continue;
                }
            };
            c.received += 1;
            if n > MAX_DATAGRAM {
                c.reject("oversize");
                continue;
            }
            let now = clock.now_ns();
            // Before the epoch is known, plant time is negative: forward unimpaired.
            let t_plant = epoch.map_or(-1.0, |e| (now - e) as f64 * 1e-9 * speed);
            let fate = match chan.as_mut() {
                None => imp.decide(t_plant),
                Some(_) if t_plant < 0.0 => Fate::Forward {
                    delays: vec![0.0],
                    reordered: false,
                },
                Some(_) if outages.iter().any(|o| o.contains(t_plant)) => Fate::Outage,
                Some(model) => {
                    let tick = (t_plant / period).floor() as u64;
                    let f = model.decide(tick);
                    match f.delay {
                        None => Fate::Lost,
                        Some(d) => Fate::Forward {
                            delays: std::iter::once(d)
                                .chain(f.duplicate)
                                .map(|k| k as f64 * period)
                                .collect(),
                            reordered: false,
                        },
                    }
                }
            };
            match fate {
                Fate::Lost => c.add("lost", 1),
                Fate::Outage => c.add("outage", 1),
                Fate::Forward { delays, reordered } => {
                    if reordered {
                        c.add("reordered", 1);
                    }
                    if delays.len() > 1 {
                        c.add("duplicated", (delays.len() - 1) as u64);
                    }
                    for d in delays {
                        let due = now + (d / speed * 1e9) as i64;
                        if !q.push(due, buf[..n].to_vec()) {
                            c.reject("overflow");
                        }
                    }
                }
            }
        }
        c.add("pending_at_exit", q.len() as u64);
        Ok(c)
    }
}

use queue::PendingQueue;

#[cfg(test)]
mod tests {
    use super::spec::{DelaySpec, Outage};
    use super::*;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;

    fn lo() -> SocketAddr {
        "127.0.0.1:0".parse().unwrap()
    }

    /// Bind a relay and run it on a thread until the returned flag is set.
    fn spawn(
        o: RelayOptions,
    ) -> (
        SocketAddr,
        Arc<AtomicBool>,
        std::thread::JoinHandle<Counters>,
    ) {
        let relay = Relay::bind(o).unwrap();
        let addr = relay.local_addr().unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let s2 = stop.clone();
        let h = std::thread::spawn(move || relay.run(&|| s2.load(Ordering::SeqCst)).unwrap());
        (addr, stop, h)
    }

    #[test]
    fn forwards_with_delay_and_drops_in_outage() {
        let sink = UdpSocket::bind(lo()).unwrap();
        sink.set_read_timeout(Some(Duration::from_millis(500)))
            .unwrap();
        let mut o = RelayOptions::new(lo(), sink.local_addr().unwrap());
        o.impairments.delay = DelaySpec::parse("fixed:30ms").unwrap();
        o.impairments.outages = vec![Outage {
            start: 0.3,
            end: 1e9,
        }];
        let (addr, stop, h) = spawn(o);
        let src = UdpSocket::bind(lo()).unwrap();
        let t0 = std::time::Instant::now();
        src.send_to(b"one", addr).unwrap();
        let mut b = [0u8; 16];
        let (n, _) = sink.recv_from(&mut b).unwrap();
        let dt = t0.elapsed();
        assert_eq!(&b[..n], b"one");
        assert!(dt >= Duration::from_millis(29), "{dt:?}");
        std::thread::sleep(Duration::from_millis(350));
        src.send_to(b"two", addr).unwrap();
        sink.set_read_timeout(Some(Duration::from_millis(150)))
            .unwrap();
        assert!(sink.recv_from(&mut b).is_err(), "dropped by the outage");
        stop.store(true, Ordering::SeqCst);
        let c = h.join().unwrap();
        assert_eq!(c.received, 2);
        assert_eq!(c.sent, 1);
        assert_eq!(c.extra.get("outage"), Some(&1));
    }

    /// With an epoch file, plant time starts only when the file appears: before it the
    /// relay forwards unimpaired (an outage from plant time 0 does not apply yet), after
    /// it the outage drops.
    #[test]
    fn epoch_file_starts_plant_time() {
        let dir = std::env::temp_dir().join(format!("netmpc-relay-epoch-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let epoch_file = dir.join("epoch");
        let _ = std::fs::remove_file(&epoch_file);
        let sink = UdpSocket::bind(lo()).unwrap();
        sink.set_read_timeout(Some(Duration::from_millis(500)))
            .unwrap();
        let mut o = RelayOptions::new(lo(), sink.local_addr().unwrap());
        o.impairments.outages = vec![Outage {
            start: 0.0,
            end: 1e9,
        }];
        o.epoch_file = Some(epoch_file.clone());
        let (addr, stop, h) = spawn(o);
        let src = UdpSocket::bind(lo()).unwrap();
        std::thread::sleep(Duration::from_millis(50));
        src.send_to(b"before", addr).unwrap();
        let mut b = [0u8; 16];
        let (n, _) = sink.recv_from(&mut b).unwrap();
        assert_eq!(&b[..n], b"before");
        let now = crate::clock::NodeClock::new().now_ns();
        crate::ready::write_atomic(&epoch_file, now.to_string().as_bytes()).unwrap();
        // The relay reads the file at most every 10 ms.
        std::thread::sleep(Duration::from_millis(60));
        src.send_to(b"after", addr).unwrap();
        sink.set_read_timeout(Some(Duration::from_millis(150)))
            .unwrap();
        assert!(sink.recv_from(&mut b).is_err(), "dropped by the outage");
        stop.store(true, Ordering::SeqCst);
        let c = h.join().unwrap();
        assert_eq!((c.received, c.sent), (2, 1));
        assert_eq!(c.extra.get("outage"), Some(&1));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
