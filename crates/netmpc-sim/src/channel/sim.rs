//! The simulated channel as a [`Transport`].
use super::{ChannelModel, ChannelSpec, Fate};
use crate::engine::SimTransport;
use crate::roles::{Tick, Transport};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// A packet in flight: delivery tick, then send order (so equal delivery ticks keep the
/// send order).
#[derive(Debug, PartialEq, Eq, PartialOrd, Ord)]
struct InFlight {
    deliver: Tick,
    seq: u64,
    sent: Tick,
    data: Vec<u8>,
}

/// A simulated one-directional channel: every `send` asks the [`ChannelModel`] for the
/// packet's [`Fate`]; `recv(now)` delivers every packet whose delivery tick is `<= now`,
/// in order of delivery tick then send order.
pub struct SimChannel {
    model: ChannelModel,
    queue: BinaryHeap<Reverse<InFlight>>,
    seq: u64,
    last_fate: Option<Fate>,
    delivered_sent: Vec<Tick>,
    /// Counters: sent, lost, duplicated, delivered.
    pub stats: ChannelStats,
}

/// Counters of one channel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ChannelStats {
    pub sent: u64,
    pub lost: u64,
    pub duplicated: u64,
    pub delivered: u64,
}

impl SimChannel {
    pub fn new(spec: ChannelSpec, seed: u64) -> Self {
        Self {
            model: ChannelModel::new(spec, seed),
            queue: BinaryHeap::new(),
            seq: 0,
            last_fate: None,
            delivered_sent: Vec::new(),
            stats: ChannelStats::default(),
        }
    }
    /// Fate of the last packet sent.
    pub fn last_fate(&self) -> Option<Fate> {
        self.last_fate
    }
    /// Packets still in flight.
    pub fn in_flight(&self) -> usize {
        self.queue.len()
    }
    fn push(&mut self, now: Tick, d: u32, data: &[u8]) {
        self.seq += 1;
        self.queue.push(Reverse(InFlight {
            deliver: now + d as Tick,
            seq: self.seq,
            sent: now,
            data: data.to_vec(),
        }));
    }
}

impl Transport for SimChannel {
    fn send(&mut self, now: Tick, datagram: &[u8]) {
        let fate = self.model.decide(now);
        self.stats.sent += 1;
        self.last_fate = Some(fate);
        match fate.delay {
            None => self.stats.lost += 1,
            Some(d) => self.push(now, d, datagram),
        }
        if let Some(d) = fate.duplicate {
            self.stats.duplicated += 1;
            self.push(now, d, datagram);
        }
    }

    fn recv(&mut self, now: Tick, into: &mut Vec<Vec<u8>>) {
        self.delivered_sent.clear();
        while let Some(Reverse(p)) = self.queue.peek() {
            if p.deliver > now {
                break;
            }
            let Reverse(p) = self.queue.pop().expect("peeked");
            self.delivered_sent.push(p.sent);
            self.stats.delivered += 1;
            into.push(p.data);
        }
    }
}

impl SimTransport for SimChannel {
    fn last_delivered_sent_ticks(&self) -> &[Tick] {
        &self.delivered_sent
    }
}
