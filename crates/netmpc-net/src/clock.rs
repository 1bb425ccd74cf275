//! Time base and clock synchronisation.
//!
//! - [`NodeClock`]: a monotonic clock expressed in UNIX nanoseconds (read once from the
//!   system clock at start, then advanced by `Instant`), so deadlines never jump.
//! - [`TimeBase`]: the shared epoch and the wall length of one sample tick
//!   (`sampling_time / speed`); maps a node's clock to sample ticks (paper sec. 4: "a
//!   time-stamping protocol equipped with a clock synchronization mechanism").
//! - The NTP-like exchange (RFC 5905 on-wire: four timestamps): the controller
//!   ([`SyncClient`]) sends a few requests to the plant ([`sync_respond`]), which is the
//!   time master and answers with its receive and send times, its epoch and tick length.
//!   For each round `offset = ((t2 - t1) + (t3 - t4)) / 2` and
//!   `rtt = (t4 - t1) - (t3 - t2)`; the sample with the smallest RTT is kept (its offset
//!   error is bounded by `rtt / 2`).
//!
//! Sync packets (all integers little-endian; docs/network.md "Clock sync"):
//! `"NMCS" | version u8 = 1 | type u8 (1 request, 2 response) | 0u16 | seq u64 |
//!  t1 i64 | t2 i64 | t3 i64 | epoch i64 | tick_ns u64 | tag (16 bytes, or none)`.
//! The tag is the domain-separated BLAKE3 MAC ([`crate::mac::DOMAIN_CLOCK`]).
use crate::mac::{sign_append, verify_trailing};
use netmpc_core::auth::Authenticator;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// First bytes of every clock-sync datagram.
pub const SYNC_MAGIC: &[u8; 4] = b"NMCS";
/// Sync protocol version.
pub const SYNC_VERSION: u8 = 1;
const BODY_LEN: usize = 4 + 1 + 1 + 2 + 8 * 6;

/// Monotonic node clock in UNIX nanoseconds.
#[derive(Clone, Copy, Debug)]
pub struct NodeClock {
    start: Instant,
    start_unix_ns: i64,
}

impl Default for NodeClock {
    fn default() -> Self {
        Self::new()
    }
}

impl NodeClock {
    pub fn new() -> Self {
        let unix = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos() as i64)
            .unwrap_or(0);
        NodeClock {
            start: Instant::now(),
            start_unix_ns: unix,
        }
    }

    /// Now, in UNIX nanoseconds.
    pub fn now_ns(&self) -> i64 {
        self.start_unix_ns + self.start.elapsed().as_nanos() as i64
    }

    /// Sleep until the clock reads `t_ns` (returns at once when it is past).
    pub fn sleep_until(&self, t_ns: i64) {
        let d = t_ns - self.now_ns();
        if d > 0 {
            std::thread::sleep(std::time::Duration::from_nanos(d as u64));
        }
    }
}

/// Shared epoch and tick length, in one node's clock.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TimeBase {
    /// UNIX ns (this node's clock) of tick 0.
    pub epoch_ns: i64,
    /// Wall nanoseconds per sample tick.
    pub tick_ns: u64,
}

impl TimeBase {
    /// Tick length for a sampling time (s) and a speed-up factor.
    pub fn tick_ns_for(sampling_time: f64, speed: f64) -> u64 {
        ((sampling_time / speed) * 1e9).round().max(1.0) as u64
    }

    /// Clock time of the start of tick `t` plus `frac` of a tick.
    pub fn at(&self, t: u64, frac: f64) -> i64 {
        self.epoch_ns + (t as i64) * self.tick_ns as i64 + (frac * self.tick_ns as f64) as i64
    }

    /// The tick containing clock time `now_ns` (negative before the epoch).
    pub fn tick_at(&self, now_ns: i64) -> i64 {
        (now_ns - self.epoch_ns).div_euclid(self.tick_ns as i64)
    }

    /// Re-express a master's time base in a node whose clock is `offset_ns` behind the
    /// master (`offset = master - local`).
    pub fn shifted(&self, offset_ns: i64) -> TimeBase {
        TimeBase {
            epoch_ns: self.epoch_ns - offset_ns,
            tick_ns: self.tick_ns,
        }
    }
}

/// A decoded sync datagram.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SyncPacket {
    pub response: bool,
    pub seq: u64,
    pub t1: i64,
    pub t2: i64,
    pub t3: i64,
    pub epoch_ns: i64,
    pub tick_ns: u64,
}

/// Why a sync datagram was rejected (counted as `rejected_<reason>`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SyncReject {
    Malformed,
    BadMac,
    WrongKind,
    /// A response to no outstanding request (replayed or duplicated).
    Replay,
}

impl SyncReject {
    pub fn reason(self) -> &'static str {
        match self {
            SyncReject::Malformed => "malformed",
            SyncReject::BadMac => "bad_mac",
            SyncReject::WrongKind => "wrong_kind",
            SyncReject::Replay => "replay",
        }
    }
}

/// Whether a datagram is a sync datagram (by its magic).
pub fn is_sync(d: &[u8]) -> bool {
    d.len() >= 4 && &d[..4] == SYNC_MAGIC
}

impl SyncPacket {
    /// Encode into `out` (cleared first) and sign.
    pub fn encode(&self, auth: &dyn Authenticator, out: &mut Vec<u8>) {
        out.clear();
        out.extend_from_slice(SYNC_MAGIC);
        out.push(SYNC_VERSION);
        out.push(if self.response { 2 } else { 1 });
        out.extend_from_slice(&[0, 0]);
        out.extend_from_slice(&self.seq.to_le_bytes());
        for v in [self.t1, self.t2, self.t3, self.epoch_ns] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&self.tick_ns.to_le_bytes());
        sign_append(auth, out);
    }

    /// Decode and verify. Never panics.
    pub fn decode(auth: &dyn Authenticator, d: &[u8]) -> Result<SyncPacket, SyncReject> {
        if d.len() != BODY_LEN + auth.tag_len() || !is_sync(d) || d[4] != SYNC_VERSION {
            return Err(SyncReject::Malformed);
        }
        if !verify_trailing(auth, d) {
            return Err(SyncReject::BadMac);
        }
        let response = match d[5] {
            1 => false,
            2 => true,
            _ => return Err(SyncReject::Malformed),
        };
        let u = |i: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&d[i..i + 8]);
            u64::from_le_bytes(b)
        };
        Ok(SyncPacket {
            response,
            seq: u(8),
            t1: u(16) as i64,
            t2: u(24) as i64,
            t3: u(32) as i64,
            epoch_ns: u(40) as i64,
            tick_ns: u(48),
        })
    }
}

/// Server side (plant, time master): answer an authenticated request. `t2` is the
/// receive time; the send time `t3` is read from `clock` just before encoding.
pub fn sync_respond(
    auth: &dyn Authenticator,
    request: &[u8],
    t2: i64,
    base: &TimeBase,
    clock: &NodeClock,
    out: &mut Vec<u8>,
) -> Result<(), SyncReject> {
    let req = SyncPacket::decode(auth, request)?;
    if req.response {
        return Err(SyncReject::WrongKind);
    }
    let resp = SyncPacket {
        response: true,
        seq: req.seq,
        t1: req.t1,
        t2,
        t3: clock.now_ns(),
        epoch_ns: base.epoch_ns,
        tick_ns: base.tick_ns,
    };
    resp.encode(auth, out);
    Ok(())
}

/// The verdict on a sync datagram that reaches the controller after its exchange: it is
/// verified like any other (a forged one is `bad_mac`, as at the plant), and an authentic
/// response is a `replay` (no request is outstanding), an authentic request `wrong_kind`.
pub fn late_sync_reject(auth: &dyn Authenticator, d: &[u8]) -> SyncReject {
    match SyncPacket::decode(auth, d) {
        Err(e) => e,
        Ok(p) if p.response => SyncReject::Replay,
        Ok(_) => SyncReject::WrongKind,
    }
}

/// One round of the exchange.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SyncSample {
    /// Master minus local clock (ns).
    pub offset_ns: i64,
    /// Round-trip time without the master's processing (ns).
    pub rtt_ns: i64,
}

/// Four-timestamp offset and RTT (RFC 5905 §8).
pub fn offset_rtt(t1: i64, t2: i64, t3: i64, t4: i64) -> SyncSample {
    SyncSample {
        offset_ns: ((t2 - t1) + (t3 - t4)) / 2,
        rtt_ns: (t4 - t1) - (t3 - t2),
    }
}

/// The result of the exchange, reported in `nodes.json` / the controller's counters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SyncEstimate {
    /// Master (plant) minus controller clock, ns, from the min-RTT round.
    pub offset_ns: i64,
    /// RTT of that round, ns (the offset error is at most half of it).
    pub rtt_ns: i64,
    /// Rounds answered / sent.
    pub rounds_answered: u32,
    pub rounds_sent: u32,
}

/// Client side (controller).
#[derive(Debug, Default)]
pub struct SyncClient {
    outstanding: Vec<(u64, i64)>,
    samples: Vec<SyncSample>,
    master: Option<TimeBase>,
    sent: u32,
}

impl SyncClient {
    pub fn new() -> Self {
        Self::default()
    }

    /// A new request sent at `t1` (local clock) into `out`.
    pub fn request(&mut self, auth: &dyn Authenticator, t1: i64, out: &mut Vec<u8>) {
        let seq: u64 = rand::random();
        self.outstanding.push((seq, t1));
        self.sent += 1;
        SyncPacket {
            response: false,
            seq,
            t1,
            t2: 0,
            t3: 0,
            epoch_ns: 0,
            tick_ns: 0,
        }
        .encode(auth, out);
    }

    /// Handle a response received at `t4` (local clock).
    pub fn on_response(
        &mut self,
        auth: &dyn Authenticator,
        d: &[u8],
        t4: i64,
    ) -> Result<SyncSample, SyncReject> {
        let p = SyncPacket::decode(auth, d)?;
        if !p.response {
            return Err(SyncReject::WrongKind);
        }
        let Some(pos) = self.outstanding.iter().position(|&(s, _)| s == p.seq) else {
            return Err(SyncReject::Replay);
        };
        let (_, t1) = self.outstanding.swap_remove(pos);
        if p.t1 != t1 || p.tick_ns == 0 {
            return Err(SyncReject::Malformed);
        }
        let s = offset_rtt(t1, p.t2, p.t3, t4);
        self.samples.push(s);
        self.master = Some(TimeBase {
            epoch_ns: p.epoch_ns,
            tick_ns: p.tick_ns,
        });
        Ok(s)
    }

    /// Rounds answered so far.
    pub fn answered(&self) -> usize {
        self.samples.len()
    }

    /// The min-RTT estimate and the master's time base in the local clock.
    pub fn estimate(&self) -> Option<(SyncEstimate, TimeBase)> {
        let best = self.samples.iter().min_by_key(|s| s.rtt_ns)?;
        let master = self.master?;
        Some((
            SyncEstimate {
                offset_ns: best.offset_ns,
                rtt_ns: best.rtt_ns,
                rounds_answered: self.samples.len() as u32,
                rounds_sent: self.sent,
            },
            master.shifted(best.offset_ns),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mac::{Blake3Mac, Key, DOMAIN_CLOCK};
    use netmpc_core::auth::NoAuth;

    #[test]
    fn offset_formula_closed_form() {
        // Master is 1000 ns ahead; 300 ns out, 500 ns back, 50 ns processing.
        let (theta, d_out, d_back, proc_) = (1000i64, 300i64, 500i64, 50i64);
        let t1 = 10_000;
        let t2 = t1 + d_out + theta;
        let t3 = t2 + proc_;
        let t4 = t3 - theta + d_back;
        let s = offset_rtt(t1, t2, t3, t4);
        assert_eq!(s.rtt_ns, d_out + d_back);
        // Error is half the asymmetry.
        assert_eq!(s.offset_ns, theta + (d_out - d_back) / 2);
    }

    #[test]
    fn exchange_picks_min_rtt_and_rejects_replays() {
        let key = Key([5; 32]);
        let auth = Blake3Mac::for_domain(&key, DOMAIN_CLOCK);
        let clock = NodeClock::new();
        let base = TimeBase {
            epoch_ns: 77,
            tick_ns: 1_000_000,
        };
        let mut c = SyncClient::new();
        let theta = 5_000i64;
        let mut last = Vec::new();
        for (i, (d_out, d_back)) in [(900i64, 100i64), (40, 60), (400, 400)].iter().enumerate() {
            let t1 = 1_000_000 * i as i64;
            let mut req = Vec::new();
            c.request(&auth, t1, &mut req);
            // Server with a fixed processing stamp: build the response by hand.
            let r = SyncPacket::decode(&auth, &req).unwrap();
            let t2 = t1 + d_out + theta;
            let resp = SyncPacket {
                response: true,
                seq: r.seq,
                t1: r.t1,
                t2,
                t3: t2 + 10,
                epoch_ns: base.epoch_ns,
                tick_ns: base.tick_ns,
            };
            let mut out = Vec::new();
            resp.encode(&auth, &mut out);
            let t4 = t2 + 10 - theta + d_back;
            c.on_response(&auth, &out, t4).unwrap();
            last = out;
        }
        // Replaying a response is rejected.
        assert_eq!(c.on_response(&auth, &last, 0), Err(SyncReject::Replay));
        let (est, tb) = c.estimate().unwrap();
        assert_eq!(est.rtt_ns, 100);
        assert_eq!(est.offset_ns, theta - 10);
        assert_eq!(tb.epoch_ns, 77 - (theta - 10));
        assert_eq!(est.rounds_answered, 3);
        // The real responder answers requests only.
        let mut req = Vec::new();
        c.request(&auth, clock.now_ns(), &mut req);
        let mut out = Vec::new();
        sync_respond(&auth, &req, clock.now_ns(), &base, &clock, &mut out).unwrap();
        assert!(c.on_response(&auth, &out, clock.now_ns()).is_ok());
        assert_eq!(
            sync_respond(&auth, &out, 0, &base, &clock, &mut Vec::new()),
            Err(SyncReject::WrongKind)
        );
    }

    #[test]
    fn forged_sync_is_bad_mac_at_both_ends() {
        let good = Blake3Mac::new(&Key([7u8; 32]));
        let evil = Blake3Mac::new(&Key([8u8; 32]));
        let mut forged = Vec::new();
        let p = SyncPacket {
            response: true,
            seq: 1,
            t1: 1,
            t2: 2,
            t3: 3,
            epoch_ns: 0,
            tick_ns: 10,
        };
        p.encode(&evil, &mut forged);
        // Controller, after the exchange, and plant: the same reason.
        assert_eq!(late_sync_reject(&good, &forged), SyncReject::BadMac);
        let mut req = Vec::new();
        SyncPacket {
            response: false,
            ..p
        }
        .encode(&evil, &mut req);
        let base = TimeBase {
            epoch_ns: 0,
            tick_ns: 10,
        };
        let mut out = Vec::new();
        assert_eq!(
            sync_respond(&good, &req, 0, &base, &NodeClock::new(), &mut out),
            Err(SyncReject::BadMac)
        );
        // Authentic late datagrams: a response is a replay, a request the wrong kind.
        let mut ok = Vec::new();
        p.encode(&good, &mut ok);
        assert_eq!(late_sync_reject(&good, &ok), SyncReject::Replay);
        SyncPacket {
            response: false,
            ..p
        }
        .encode(&good, &mut ok);
        assert_eq!(late_sync_reject(&good, &ok), SyncReject::WrongKind);
    }

    #[test]
    fn decode_rejects_bad_input() {
        let auth = Blake3Mac::for_domain(&Key([1; 32]), DOMAIN_CLOCK);
        let other = Blake3Mac::for_domain(&Key([2; 32]), DOMAIN_CLOCK);
        let mut c = SyncClient::new();
        let mut req = Vec::new();
        c.request(&auth, 1, &mut req);
        assert_eq!(SyncPacket::decode(&other, &req), Err(SyncReject::BadMac));
        for n in 0..req.len() {
            assert_eq!(
                SyncPacket::decode(&auth, &req[..n]),
                Err(SyncReject::Malformed)
            );
        }
        // Unauthenticated mode: no tag at all.
        let mut plain = Vec::new();
        c.request(&NoAuth, 1, &mut plain);
        assert_eq!(plain.len(), BODY_LEN);
        assert!(SyncPacket::decode(&NoAuth, &plain).is_ok());
    }

    #[test]
    fn time_base_ticks() {
        let tb = TimeBase {
            epoch_ns: 1_000,
            tick_ns: 100,
        };
        assert_eq!(tb.tick_at(1_000), 0);
        assert_eq!(tb.tick_at(1_099), 0);
        assert_eq!(tb.tick_at(1_100), 1);
        assert_eq!(tb.tick_at(999), -1);
        assert_eq!(tb.at(3, 0.5), 1_350);
        assert_eq!(TimeBase::tick_ns_for(0.01, 10.0), 1_000_000);
    }
}
