//! Per-node packet counters, written to `counters.json` by each node and merged into
//! `summary.json` by `netmpc run` (docs/network.md, "Counters").
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Packet counters of one node (or one relay). Serialized flat: `sent`, `received`,
/// `late`, `stale`, `duplicate`, then one `rejected_<reason>` key per reason.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Datagrams handed to the socket.
    pub sent: u64,
    /// Datagrams read from the socket (every one, before any check).
    pub received: u64,
    /// Accepted, but older than the link's bound when they arrived (measurement:
    /// `tau_m + taubar_c >= taubar`; command: `t - t_u > taubar_c`).
    pub late: u64,
    /// Accepted, but older than the newest accepted stamp of the kind (reordered).
    pub stale: u64,
    /// Copies of an already accepted (kind, stamp): dropped.
    pub duplicate: u64,
    /// Other named counts (e.g. `outage_ticks`, `fallback_ticks`), written as is.
    pub extra: BTreeMap<String, u64>,
    /// Rejections by reason; written as `rejected_<reason>`.
    pub rejected: BTreeMap<String, u64>,
}

impl Counters {
    /// Count one rejection.
    pub fn reject(&mut self, reason: &str) {
        self.reject_n(reason, 1);
    }

    /// Count `n` rejections.
    pub fn reject_n(&mut self, reason: &str, n: u64) {
        if n > 0 {
            *self.rejected.entry(reason.to_string()).or_insert(0) += n;
        }
    }

    /// Add to a named extra count.
    pub fn add(&mut self, name: &str, n: u64) {
        *self.extra.entry(name.to_string()).or_insert(0) += n;
    }

    /// Total rejections.
    pub fn rejected_total(&self) -> u64 {
        self.rejected.values().sum()
    }

    /// Value of `rejected_<reason>` (0 when absent).
    pub fn rejected(&self, reason: &str) -> u64 {
        self.rejected.get(reason).copied().unwrap_or(0)
    }

    /// The flat map written to JSON.
    pub fn to_map(&self) -> BTreeMap<String, u64> {
        let mut m = BTreeMap::new();
        m.insert("sent".into(), self.sent);
        m.insert("received".into(), self.received);
        m.insert("late".into(), self.late);
        m.insert("stale".into(), self.stale);
        m.insert("duplicate".into(), self.duplicate);
        for (k, v) in &self.extra {
            m.insert(k.clone(), *v);
        }
        for (k, v) in &self.rejected {
            m.insert(format!("rejected_{k}"), *v);
        }
        m
    }

    /// Inverse of [`Counters::to_map`].
    pub fn from_map(m: &BTreeMap<String, u64>) -> Self {
        let mut c = Counters::default();
        for (k, &v) in m {
            match k.as_str() {
                "sent" => c.sent = v,
                "received" => c.received = v,
                "late" => c.late = v,
                "stale" => c.stale = v,
                "duplicate" => c.duplicate = v,
                _ => match k.strip_prefix("rejected_") {
                    Some(r) => {
                        c.rejected.insert(r.to_string(), v);
                    }
                    None => {
                        c.extra.insert(k.clone(), v);
                    }
                },
            }
        }
        c
    }
}

impl Serialize for Counters {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.to_map().serialize(s)
    }
}

impl<'de> Deserialize<'de> for Counters {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(Counters::from_map(&BTreeMap::deserialize(d)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_json_round_trip() {
        let mut c = Counters {
            sent: 5,
            received: 4,
            ..Default::default()
        };
        c.reject("bad_mac");
        c.reject_n("replay", 3);
        c.add("outage_ticks", 7);
        let j = serde_json::to_value(&c).unwrap();
        assert_eq!(j["sent"], 5);
        assert_eq!(j["rejected_bad_mac"], 1);
        assert_eq!(j["rejected_replay"], 3);
        assert_eq!(j["outage_ticks"], 7);
        assert_eq!(j["duplicate"], 0);
        let back: Counters = serde_json::from_value(j).unwrap();
        assert_eq!(back, c);
        assert_eq!(back.rejected_total(), 4);
    }
}
