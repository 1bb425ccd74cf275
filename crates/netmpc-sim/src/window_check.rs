//! The countdown controller's claims checked on the true window (docs/online.md, "Window
//! countdown controller"; docs/theory.md §12, "LK window sequences"). One owner for the
//! simulator ([`crate::engine::Engine::with_window_escape`]) and the merge of a UDP run
//! (`netmpc_net::node::merge`), so both count the same escapes.
//!
//! A certified command claims `V_index(z(slot)) <= 1` for the true window
//! `z(slot) = [x(slot); ...; x(slot - h)]`, under the theorem's condition: at every slot `s`
//! from the claim's anchor to its slot, the applied command had the scheduled gain index
//! `iota(s)` and a sample at most `margin` old at `s`. A claim whose condition held is
//! checked (`z'M_index z > 1 + 1e-9` is an escape); otherwise it is void.
use crate::engine::quad_form;
use crate::roles::Tick;
use netmpc_artifact::matrix::Mat;
use netmpc_roles::roles::WindowClaim;
use std::collections::{BTreeMap, HashMap};

/// `(anchor, last slot verified)` of the last claim checked.
type ChainCache = Option<(Tick, Tick)>;

/// Per-run state of the check; feed it every sample in order with [`Self::step`].
#[derive(Clone, Debug)]
pub struct WindowClaimCheck {
    h: usize,
    sets: Vec<Mat>,
    /// The last `h + 1` true states, newest first.
    z: Vec<f64>,
    /// Issue time of the command applied at every sample so far (`None`: none or zero).
    applied: Vec<Option<Tick>>,
    /// Certified claims not yet due, by slot.
    claims: BTreeMap<Tick, WindowClaim>,
    /// Issue time -> (gain index, sample stamp) of every countdown command.
    issued: HashMap<Tick, (usize, Tick)>,
    chain: ChainCache,
    checks: u64,
    failures: u64,
}

impl WindowClaimCheck {
    /// The check for the window sequence `sets` (`M_0..M_N`) of window length `h + 1`.
    pub fn new(h: usize, sets: Vec<Mat>) -> Self {
        Self {
            h,
            sets,
            z: Vec::new(),
            applied: Vec::new(),
            claims: BTreeMap::new(),
            issued: HashMap::new(),
            chain: None,
            checks: 0,
            failures: 0,
        }
    }

    /// Sample `t` (consecutive from 0): the true state `x(t)`, the issue time of the
    /// command applied at `t`, and the controller's countdown report of `t` (certified or
    /// not). Returns whether a claim due at `t` whose condition held failed (an escape).
    pub fn step(
        &mut self,
        t: Tick,
        x: &[f64],
        applied: Option<Tick>,
        claim: Option<&WindowClaim>,
    ) -> bool {
        let n = x.len();
        self.z.splice(0..0, x.iter().copied());
        self.z.truncate(n * (self.h + 1));
        self.applied.push(applied);
        if let Some(c) = claim {
            self.issued.insert(c.issued, (c.index, c.sample));
            if c.certified {
                self.claims.insert(c.slot, *c);
            }
        }
        match self.claims.remove(&t) {
            Some(c) if self.condition_held(&c) => {
                self.checks += 1;
                let failed = self
                    .sets
                    .get(c.index)
                    .is_none_or(|p| quad_form(p, &self.z) > 1.0 + 1e-9);
                self.failures += u64::from(failed);
                failed
            }
            _ => false,
        }
    }

    /// Claims whose condition held and that were checked.
    pub fn checks(&self) -> u64 {
        self.checks
    }

    /// Checked claims that failed.
    pub fn failures(&self) -> u64 {
        self.failures
    }

    /// Whether the claim's condition held (module doc). The cache skips the slots a
    /// previous claim of the same anchor already verified.
    fn condition_held(&mut self, c: &WindowClaim) -> bool {
        let Some((anchor, i_a)) = c.anchor else {
            return false;
        };
        let from = match self.chain {
            Some((a, upto)) if a == anchor && upto < c.slot => upto + 1,
            _ => anchor,
        };
        let ok = (from..=c.slot).all(|s| {
            let iota = i_a.saturating_sub((s - anchor) as usize);
            self.applied
                .get(s as usize)
                .copied()
                .flatten()
                .and_then(|q| self.issued.get(&q))
                .is_some_and(|&(j, tx)| j == iota && tx <= s && s - tx <= c.margin)
        });
        self.chain = ok.then_some((anchor, c.slot));
        ok
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn claim(slot: Tick, index: usize, certified: bool) -> WindowClaim {
        WindowClaim {
            slot,
            issued: slot,
            index,
            sample: slot,
            anchor: Some((0, 2)),
            margin: 0,
            certified,
        }
    }

    /// h = 0, M_i = I / 4 (|x| <= 2): a claim inside holds, one outside fails, a claim
    /// whose chain broke (another command applied) is void.
    #[test]
    fn checks_claims_whose_condition_held() {
        let sets = vec![Mat::identity(1, 1) * 0.25; 3];
        let mut c = WindowClaimCheck::new(0, sets.clone());
        assert!(!c.step(0, &[1.0], Some(0), Some(&claim(0, 2, true))));
        assert!(c.step(1, &[3.0], Some(1), Some(&claim(1, 1, true))));
        assert_eq!((c.checks(), c.failures()), (2, 1));
        // the command applied at 1 is not the scheduled one: the claim at 1 is void
        let mut c = WindowClaimCheck::new(0, sets);
        assert!(!c.step(0, &[1.0], Some(0), Some(&claim(0, 2, true))));
        assert!(!c.step(1, &[3.0], None, Some(&claim(1, 1, true))));
        assert_eq!((c.checks(), c.failures()), (1, 0));
    }
}
