//! The node's packet filter, run on every received codec datagram **before** the role
//! sees it (docs/network.md, "Receive path"):
//!
//! 1. header ([`netmpc_core::codec::Header::parse`]) and exact length, else
//!    `rejected_malformed`;
//! 2. kind: a plant accepts commands, a controller measurements, else
//!    `rejected_wrong_kind`;
//! 3. tag: a tag length other than the authenticator's, or a tag that does not verify,
//!    is `rejected_bad_mac` (checked before any stamp is trusted);
//! 4. stamp in the future of the local tick by more than `max_lead` samples:
//!    `rejected_future` (a clock-synchronisation fault);
//! 5. replay window ([`crate::replay`]) on the packet's *replay key*: the stamp of a
//!    measurement, the header sequence (the controller's issue tick) of a command, or
//!    its stamp when no sequence is sent. Older than the window: `rejected_replay`;
//!    already seen: `duplicate` (dropped); reordered: `stale` (passed on);
//! 6. late (passed on, counted): measurement `tau_m + taubar_c >= taubar` (paper 1.1.2,
//!    the data-loss branch will run), command `t - issue > taubar_c`.
//!
//! Stamps are the codec's 32-bit sample indices; the filter compares them as u64 ticks
//! (runs shorter than 2^31 samples, 248 days at 100 Hz).
use crate::counters::Counters;
use crate::mac::verify_trailing;
use crate::replay::{ReplayWindow, Verdict};
use netmpc_core::auth::Authenticator;
use netmpc_core::codec::{Header, Kind, STAMP_LEN};

/// Filter settings.
#[derive(Clone, Copy, Debug)]
pub struct FilterConfig {
    /// The kind this node accepts.
    pub accept: Kind,
    /// MATI `taubar` (samples).
    pub mati: u64,
    /// `taubar_c` (samples).
    pub tau_c_max: u64,
    /// Largest tolerated lead of a stamp over the local tick (samples).
    pub max_lead: u64,
}

/// What the filter extracted from an accepted datagram.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Accepted {
    pub stamp: u64,
    pub seq: Option<u32>,
    pub verdict: Verdict,
    pub late: bool,
}

/// Stateful receive filter of one node.
pub struct PacketFilter {
    cfg: FilterConfig,
    window: ReplayWindow,
}

fn read_u32(d: &[u8], at: usize) -> Option<u32> {
    let b = d.get(at..at + 4)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

impl PacketFilter {
    pub fn new(cfg: FilterConfig) -> Self {
        PacketFilter {
            cfg,
            window: ReplayWindow::new(),
        }
    }

    pub fn config(&self) -> &FilterConfig {
        &self.cfg
    }

    /// Check one datagram received at local tick `now`; counts every outcome in `c`
    /// (except `received`, counted by the socket reader). `Some` = pass to the role.
    pub fn check(
        &mut self,
        auth: &dyn Authenticator,
        now: i64,
        d: &[u8],
        c: &mut Counters,
    ) -> Option<Accepted> {
        let Ok(h) = Header::parse(d) else {
            c.reject("malformed");
            return None;
        };
        if d.len() != h.packet_bytes() {
            c.reject("malformed");
            return None;
        }
        if h.kind != self.cfg.accept {
            c.reject("wrong_kind");
            return None;
        }
        if h.tag_bytes() != auth.tag_len() || !verify_trailing(auth, d) {
            c.reject("bad_mac");
            return None;
        }
        let Some(stamp) = read_u32(d, h.header_bytes()) else {
            c.reject("malformed");
            return None;
        };
        debug_assert!(h.payload_bytes() >= STAMP_LEN);
        let stamp = stamp as u64;
        let issue = match h.kind {
            Kind::Command => h.seq.map(u64::from).unwrap_or(stamp),
            Kind::Measurement => stamp,
        };
        if now >= 0 && issue > now as u64 + self.cfg.max_lead {
            c.reject("future");
            return None;
        }
        let verdict = self.window.check(issue);
        match verdict {
            Verdict::TooOld => {
                c.reject("replay");
                return None;
            }
            Verdict::Duplicate => {
                c.duplicate += 1;
                return None;
            }
            Verdict::Reordered => c.stale += 1,
            Verdict::Fresh => {}
        }
        let age = now - issue as i64;
        let late = match h.kind {
            Kind::Measurement => age + self.cfg.tau_c_max as i64 >= self.cfg.mati as i64,
            Kind::Command => age > self.cfg.tau_c_max as i64,
        };
        c.late += late as u64;
        Some(Accepted {
            stamp,
            seq: h.seq,
            verdict,
            late,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mac::{Blake3Mac, Key, DOMAIN_CONTROL};
    use netmpc_core::codec::{
        encode_command, encode_measurement, Command, EncodeOptions, Measurement,
    };

    fn cfg(accept: Kind) -> FilterConfig {
        FilterConfig {
            accept,
            mati: 20,
            tau_c_max: 1,
            max_lead: 2,
        }
    }

    fn meas(auth: &Blake3Mac, stamp: u32) -> Vec<u8> {
        let m = Measurement::<f64, 5>::new(stamp, &[0.1, 0.2, 0.3, 0.4, 0.5]).unwrap();
        let mut buf = vec![0u8; 128];
        let n = encode_measurement(&m, &EncodeOptions::default(), auth, &mut buf).unwrap();
        buf.truncate(n);
        buf
    }

    #[test]
    fn accepts_counts_and_rejects() {
        let auth = Blake3Mac::for_domain(&Key([1; 32]), DOMAIN_CONTROL);
        let wrong = Blake3Mac::for_domain(&Key([2; 32]), DOMAIN_CONTROL);
        let mut f = PacketFilter::new(cfg(Kind::Measurement));
        let mut c = Counters::default();
        let a = f.check(&auth, 10, &meas(&auth, 10), &mut c).unwrap();
        assert_eq!((a.stamp, a.verdict, a.late), (10, Verdict::Fresh, false));
        assert!(f.check(&auth, 10, &meas(&auth, 10), &mut c).is_none());
        assert_eq!(c.duplicate, 1);
        assert!(f.check(&auth, 11, &meas(&wrong, 11), &mut c).is_none());
        assert_eq!(c.rejected("bad_mac"), 1);
        let good = meas(&auth, 11);
        for k in 0..good.len() {
            assert!(f.check(&auth, 11, &good[..k], &mut c).is_none());
        }
        assert_eq!(c.rejected("malformed"), good.len() as u64);
        assert!(f.check(&auth, 11, &meas(&auth, 30), &mut c).is_none());
        assert_eq!(c.rejected("future"), 1);
        // Late but accepted: 30 - 9 + 1 >= 20.
        let a = f.check(&auth, 30, &meas(&auth, 9), &mut c).unwrap();
        assert!(a.late && a.verdict == Verdict::Reordered);
        assert_eq!((c.late, c.stale), (1, 1));
        // Far ahead, then the old one is a replay.
        f.check(&auth, 300, &meas(&auth, 300), &mut c).unwrap();
        assert!(f.check(&auth, 300, &meas(&auth, 11), &mut c).is_none());
        assert_eq!(c.rejected("replay"), 1);
        // A command at a measurement filter.
        let cmd = Command::<f64, 2>::new(300, &[0.1, 0.2]).unwrap();
        let mut buf = vec![0u8; 64];
        let n = encode_command(
            &cmd,
            &EncodeOptions::default().seq(Some(301)),
            &auth,
            &mut buf,
        )
        .unwrap();
        assert!(f.check(&auth, 301, &buf[..n], &mut c).is_none());
        assert_eq!(c.rejected("wrong_kind"), 1);
        // Commands are keyed by their issue tick (sequence): same stamp, new issue passes.
        let mut g = PacketFilter::new(cfg(Kind::Command));
        assert!(g.check(&auth, 301, &buf[..n], &mut c).is_some());
        let n2 = encode_command(
            &cmd,
            &EncodeOptions::default().seq(Some(302)),
            &auth,
            &mut buf,
        )
        .unwrap();
        assert!(g.check(&auth, 302, &buf[..n2], &mut c).is_some());
    }
}
