//! Identical channel realisations for a side-by-side comparison of two schemes.
//!
//! A [`crate::channel::SimChannel`] draws a packet's fate when the packet is sent, so
//! two schemes that send at different ticks (one idles before its first measurement, say)
//! would consume the random stream differently and see different delays. A [`FateTape`]
//! draws the fate of "the packet sent at tick t" once per tick, up front, from the
//! scenario's [`ChannelModel`]; every [`TapeChannel`] built on the tape then gives a
//! packet sent at `t` exactly that fate (delay, loss, duplicate), whoever sends it. Both
//! schemes send at most one datagram per tick and direction (the engine's contract).
use crate::channel::{ChannelModel, ChannelSpec, Fate};
use crate::engine::SimTransport;
use crate::roles::{Tick, Transport};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Payload bits of a datagram, as a scheme's codec defines them (`None`: not parseable).
pub type PayloadFn = fn(&[u8]) -> Option<u64>;

/// Counts the payload bits of every datagram sent through a [`TapeChannel`] (outside the
/// engine's timed controller step).
#[derive(Debug, Default)]
pub struct PayloadMeter {
    pub datagrams: AtomicU64,
    pub payload_bits: AtomicU64,
    pub max_payload_bits: AtomicU64,
    pub unparsed: AtomicU64,
}

impl PayloadMeter {
    fn add(&self, bits: Option<u64>) {
        self.datagrams.fetch_add(1, Ordering::Relaxed);
        match bits {
            Some(b) => {
                self.payload_bits.fetch_add(b, Ordering::Relaxed);
                self.max_payload_bits.fetch_max(b, Ordering::Relaxed);
            }
            None => {
                self.unparsed.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

/// Per-tick fates of one direction, `fates[t]` for the packet sent at `t`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FateTape {
    pub fates: Vec<Fate>,
}

impl FateTape {
    /// Draw `steps` fates from the channel model of `spec` seeded with `seed`.
    pub fn draw(spec: ChannelSpec, seed: u64, steps: u64) -> Self {
        let mut model = ChannelModel::new(spec, seed);
        Self {
            fates: (0..steps).map(|t| model.decide(t)).collect(),
        }
    }
    /// Fate of a packet sent at `t` (lost beyond the tape).
    pub fn fate(&self, t: Tick) -> Fate {
        self.fates.get(t as usize).copied().unwrap_or_default()
    }
}

/// A transport replaying a shared [`FateTape`].
pub struct TapeChannel {
    tape: Arc<FateTape>,
    /// (deliver, send order, sent, data)
    queue: Vec<(Tick, u64, Tick, Vec<u8>)>,
    order: u64,
    delivered_sent: Vec<Tick>,
    /// Ticks at which a datagram was sent (for the identity check).
    pub sent_ticks: Vec<Tick>,
    meter: Option<(PayloadFn, Arc<PayloadMeter>)>,
}

impl TapeChannel {
    pub fn new(tape: Arc<FateTape>) -> Self {
        Self {
            tape,
            queue: Vec::new(),
            order: 0,
            delivered_sent: Vec::new(),
            sent_ticks: Vec::new(),
            meter: None,
        }
    }

    /// Also count payload bits with `parse`; returns the shared meter.
    pub fn with_meter(tape: Arc<FateTape>, parse: PayloadFn) -> (Self, Arc<PayloadMeter>) {
        let meter = Arc::new(PayloadMeter::default());
        let mut c = Self::new(tape);
        c.meter = Some((parse, meter.clone()));
        (c, meter)
    }
}

impl Transport for TapeChannel {
    fn send(&mut self, now: Tick, datagram: &[u8]) {
        let f = self.tape.fate(now);
        self.sent_ticks.push(now);
        if let Some((parse, m)) = &self.meter {
            m.add(parse(datagram));
        }
        for d in [f.delay, f.duplicate].into_iter().flatten() {
            self.order += 1;
            self.queue
                .push((now + d as Tick, self.order, now, datagram.to_vec()));
        }
    }

    fn recv(&mut self, now: Tick, into: &mut Vec<Vec<u8>>) {
        self.delivered_sent.clear();
        let mut due: Vec<_> = Vec::new();
        let mut i = 0;
        while i < self.queue.len() {
            if self.queue[i].0 <= now {
                due.push(self.queue.swap_remove(i));
            } else {
                i += 1;
            }
        }
        due.sort_by_key(|p| (p.0, p.1));
        for (_, _, sent, data) in due {
            self.delivered_sent.push(sent);
            into.push(data);
        }
    }
}

impl SimTransport for TapeChannel {
    fn last_delivered_sent_ticks(&self) -> &[Tick] {
        &self.delivered_sent
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_fate_whoever_sends() {
        let tape = Arc::new(FateTape {
            fates: vec![
                Fate {
                    delay: Some(2),
                    duplicate: None,
                },
                Fate {
                    delay: None,
                    duplicate: None,
                },
                Fate {
                    delay: Some(0),
                    duplicate: Some(1),
                },
            ],
        });
        let mut a = TapeChannel::new(tape.clone());
        let mut b = TapeChannel::new(tape);
        // a sends at 0 and 2, b only at 2.
        a.send(0, &[1]);
        let mut got = Vec::new();
        a.recv(0, &mut got);
        assert!(got.is_empty());
        a.send(2, &[3]);
        b.send(2, &[3]);
        let (mut ga, mut gb) = (Vec::new(), Vec::new());
        a.recv(2, &mut ga);
        b.recv(2, &mut gb);
        assert_eq!(ga, vec![vec![1], vec![3]]);
        assert_eq!(a.last_delivered_sent_ticks(), &[0, 2]);
        assert_eq!(gb, vec![vec![3]]);
        let mut gb = Vec::new();
        b.recv(3, &mut gb);
        assert_eq!(gb, vec![vec![3]]); // the duplicate
                                       // Beyond the tape: lost.
        b.send(10, &[9]);
        let mut gb = Vec::new();
        b.recv(100, &mut gb);
        assert!(gb.is_empty());
    }
}
