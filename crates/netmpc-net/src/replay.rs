//! Replay protection from the packet stamps: a sliding bitmap window per packet kind
//! (the IPsec/DTLS anti-replay window, RFC 4303 §3.4.3, applied to sample stamps).
//!
//! Stamps are sample ticks against the shared epoch (paper sec. 4: `(x_p, t_x)` and
//! `(u, t_u)`), so a sender emits at most one packet of a kind per stamp. The window
//! remembers the newest accepted stamp `hi` and which of the stamps `hi-W+1 ..= hi` were
//! already accepted. The check runs **after** the MAC verified (an unauthenticated
//! datagram must never move the window).
//!
//! | stamp `s`                         | verdict                           |
//! |-----------------------------------|-----------------------------------|
//! | `s > hi`                          | [`Verdict::Fresh`], window slides |
//! | `hi-W < s < hi`, not yet seen     | [`Verdict::Reordered`] (accepted) |
//! | `hi-W < s <= hi`, already seen    | [`Verdict::Duplicate`] (dropped)  |
//! | `s <= hi-W`                       | [`Verdict::TooOld`] (`rejected_replay`) |
//!
//! A byte-identical replay *inside* the window cannot be told apart from a network
//! duplicate: both are dropped and counted as `duplicate`; neither is ever applied twice.

/// Window length in stamps.
pub const WINDOW: u64 = 128;

/// Outcome of [`ReplayWindow::check`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Newer than every stamp accepted so far.
    Fresh,
    /// Inside the window, not seen before, but older than the newest (out of order).
    Reordered,
    /// Already accepted.
    Duplicate,
    /// Older than the window: cannot be checked, so it is rejected as a replay.
    TooOld,
}

impl Verdict {
    /// Whether the datagram is passed on to the role.
    pub fn accepted(self) -> bool {
        matches!(self, Verdict::Fresh | Verdict::Reordered)
    }
}

/// Sliding anti-replay window over one packet kind.
#[derive(Clone, Debug, Default)]
pub struct ReplayWindow {
    hi: Option<u64>,
    /// Bit `k` set: stamp `hi - k` was accepted.
    seen: u128,
}

impl ReplayWindow {
    pub fn new() -> Self {
        Self::default()
    }

    /// Newest accepted stamp.
    pub fn newest(&self) -> Option<u64> {
        self.hi
    }

    /// Check `stamp` and, when it is accepted, record it.
    pub fn check(&mut self, stamp: u64) -> Verdict {
        let Some(hi) = self.hi else {
            self.hi = Some(stamp);
            self.seen = 1;
            return Verdict::Fresh;
        };
        if stamp > hi {
            let shift = stamp - hi;
            self.seen = if shift >= WINDOW {
                0
            } else {
                self.seen << shift
            };
            self.seen |= 1;
            self.hi = Some(stamp);
            return Verdict::Fresh;
        }
        let back = hi - stamp;
        if back >= WINDOW {
            return Verdict::TooOld;
        }
        let bit = 1u128 << back;
        if self.seen & bit != 0 {
            Verdict::Duplicate
        } else {
            self.seen |= bit;
            Verdict::Reordered
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn basic_sequence() {
        let mut w = ReplayWindow::new();
        assert_eq!(w.check(10), Verdict::Fresh);
        assert_eq!(w.check(10), Verdict::Duplicate);
        assert_eq!(w.check(12), Verdict::Fresh);
        assert_eq!(w.check(11), Verdict::Reordered);
        assert_eq!(w.check(11), Verdict::Duplicate);
        assert_eq!(w.check(12 + WINDOW), Verdict::Fresh);
        assert_eq!(w.check(12), Verdict::TooOld);
        assert_eq!(w.check(13), Verdict::Reordered);
        assert_eq!(w.newest(), Some(12 + WINDOW));
    }

    proptest! {
        // Against a reference model that remembers every accepted stamp.
        #[test]
        fn matches_reference(stamps in proptest::collection::vec(0u64..400, 1..300)) {
            let mut w = ReplayWindow::new();
            let mut accepted = std::collections::BTreeSet::new();
            let mut hi: Option<u64> = None;
            for s in stamps {
                let expect = match hi {
                    None => Verdict::Fresh,
                    Some(h) if s > h => Verdict::Fresh,
                    Some(h) if h - s >= WINDOW => Verdict::TooOld,
                    Some(_) if accepted.contains(&s) => Verdict::Duplicate,
                    Some(_) => Verdict::Reordered,
                };
                prop_assert_eq!(w.check(s), expect);
                if expect.accepted() {
                    accepted.insert(s);
                    hi = Some(hi.map_or(s, |h| h.max(s)));
                }
            }
        }
    }
}
