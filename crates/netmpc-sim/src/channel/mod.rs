//! Simulated network channels, one per direction, each with its own seeded RNG.
//!
//! A channel is described by a [`ChannelSpec`]: a base [`Link`] and optional
//! [`Window`]s that replace it during time windows (the paper's [40, 90] s phase). A link
//! is either a statistical model ([`LinkModel`]: bounded random delay, Bernoulli or
//! Gilbert-Elliott loss, duplicates) or the replay of a recorded trace ([`ReplayTrace`]).
//!
//! [`ChannelModel::decide`] is the pure decision procedure: given the send tick of one
//! packet it returns its [`Fate`] (lost, or delivered after `d` samples, possibly with a
//! duplicate), using only its own RNG and the time. [`SimChannel`] wraps it into a
//! [`crate::roles::Transport`]; the UDP relay of `netmpc-net` can call `decide` per
//! datagram. Reordering is not a separate knob: delay jitter reorders packets naturally,
//! and duplicates are delivered with their own independently drawn delay.
//!
//! Delays are integer **samples**; a delay of 0 delivers in the same sample.
use crate::roles::Tick;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

mod replay;
mod sim;

pub use replay::{ReplayError, ReplayRow, ReplayTrace};
pub use sim::SimChannel;

/// Distribution of one delay draw (samples).
#[derive(Clone, Debug, PartialEq)]
pub enum DelayDist {
    /// Always `value`.
    Fixed(u32),
    /// Uniform on the integers `min..=max`.
    Uniform { min: u32, max: u32 },
    /// `values[k]` with probability `weights[k] / sum(weights)`.
    Discrete { values: Vec<u32>, weights: Vec<f64> },
}

impl DelayDist {
    /// Draw one delay.
    pub fn sample(&self, rng: &mut StdRng) -> u32 {
        match self {
            DelayDist::Fixed(v) => *v,
            DelayDist::Uniform { min, max } => rng.random_range(*min..=*max),
            DelayDist::Discrete { values, weights } => {
                let total: f64 = weights.iter().sum();
                let mut x = rng.random::<f64>() * total;
                for (v, w) in values.iter().zip(weights) {
                    if x < *w {
                        return *v;
                    }
                    x -= w;
                }
                *values.last().expect("validated non-empty")
            }
        }
    }
    /// Largest possible delay.
    pub fn max(&self) -> u32 {
        match self {
            DelayDist::Fixed(v) => *v,
            DelayDist::Uniform { max, .. } => *max,
            DelayDist::Discrete { values, weights } => values
                .iter()
                .zip(weights)
                .filter(|(_, w)| **w > 0.0)
                .map(|(v, _)| *v)
                .max()
                .unwrap_or(0),
        }
    }
    /// Smallest possible delay.
    pub fn min(&self) -> u32 {
        match self {
            DelayDist::Fixed(v) => *v,
            DelayDist::Uniform { min, .. } => *min,
            DelayDist::Discrete { values, weights } => values
                .iter()
                .zip(weights)
                .filter(|(_, w)| **w > 0.0)
                .map(|(v, _)| *v)
                .min()
                .unwrap_or(0),
        }
    }
}

/// A random delay process: a draw of `dist` held for `hold` samples (1 = i.i.d. per
/// packet). Holding a draw models congestion periods: with i.i.d. delays the newest
/// delivered packet is almost always recent, with held delays the age at the receiver
/// follows the drawn delay.
#[derive(Clone, Debug, PartialEq)]
pub struct DelaySpec {
    pub dist: DelayDist,
    pub hold: u32,
}

/// Packet loss process.
#[derive(Clone, Debug, PartialEq)]
pub enum LossSpec {
    None,
    /// Each packet lost independently with probability `p`.
    Bernoulli {
        p: f64,
    },
    /// Two-state Markov chain (Gilbert-Elliott), advanced once per packet: in state Good
    /// a packet is lost with `loss_good`, in Bad with `loss_bad`; transitions
    /// Good->Bad with `p_gb`, Bad->Good with `p_bg`. Mean bad-burst length `1/p_bg`
    /// packets; stationary Bad probability `p_gb/(p_gb+p_bg)`.
    GilbertElliott {
        p_gb: f64,
        p_bg: f64,
        loss_good: f64,
        loss_bad: f64,
    },
}

/// A statistical link.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkModel {
    pub delay: DelaySpec,
    pub loss: LossSpec,
    /// Probability that a delivered packet is also delivered a second time (with its own
    /// delay drawn from `delay.dist`).
    pub duplicate: f64,
}

impl LinkModel {
    /// A perfect link: delay 0, no loss.
    pub fn ideal() -> Self {
        Self {
            delay: DelaySpec {
                dist: DelayDist::Fixed(0),
                hold: 1,
            },
            loss: LossSpec::None,
            duplicate: 0.0,
        }
    }
}

/// A link: statistical model or recorded trace.
#[derive(Clone, Debug, PartialEq)]
pub enum Link {
    Model(LinkModel),
    Replay(ReplayTrace),
}

/// A link that replaces the base link for `from <= t < until` (ticks).
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    pub from: Tick,
    pub until: Tick,
    pub link: Link,
}

/// One direction of the network.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelSpec {
    pub base: Link,
    /// Checked in order; the first window containing `t` applies.
    pub windows: Vec<Window>,
}

impl ChannelSpec {
    pub fn ideal() -> Self {
        Self {
            base: Link::Model(LinkModel::ideal()),
            windows: Vec::new(),
        }
    }
    /// The links in use: index 0 is the base, `k + 1` is window `k`.
    fn link(&self, k: usize) -> &Link {
        if k == 0 {
            &self.base
        } else {
            &self.windows[k - 1].link
        }
    }
    /// Index of the link in force at `t`.
    pub fn link_index(&self, t: Tick) -> usize {
        self.windows
            .iter()
            .position(|w| w.from <= t && t < w.until)
            .map_or(0, |k| k + 1)
    }
    /// Largest delay any link can produce (replay: the largest recorded delay).
    pub fn max_delay(&self) -> u32 {
        (0..=self.windows.len())
            .map(|k| match self.link(k) {
                Link::Model(m) => m.delay.dist.max(),
                Link::Replay(r) => r.max_delay(),
            })
            .max()
            .unwrap_or(0)
    }
}

/// What happens to one packet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Fate {
    /// `None`: lost. `Some(d)`: delivered `d` samples after sending.
    pub delay: Option<u32>,
    /// A duplicate delivered `d` samples after sending.
    pub duplicate: Option<u32>,
}

/// Per-link process state (Gilbert-Elliott state, held delay).
#[derive(Clone, Debug, Default)]
struct LinkState {
    bad: bool,
    held: Option<(u32, Tick)>,
}

/// The decision procedure of one channel direction.
#[derive(Clone, Debug)]
pub struct ChannelModel {
    spec: ChannelSpec,
    rng: StdRng,
    states: Vec<LinkState>,
}

impl ChannelModel {
    pub fn new(spec: ChannelSpec, seed: u64) -> Self {
        let k = spec.windows.len() + 1;
        Self {
            spec,
            rng: StdRng::seed_from_u64(seed),
            states: vec![LinkState::default(); k],
        }
    }

    pub fn spec(&self) -> &ChannelSpec {
        &self.spec
    }

    /// Decide the fate of the packet sent at tick `t`.
    pub fn decide(&mut self, t: Tick) -> Fate {
        let k = self.spec.link_index(t);
        let link = if k == 0 {
            &self.spec.base
        } else {
            &self.spec.windows[k - 1].link
        };
        match link {
            Link::Replay(trace) => trace.fate(t),
            Link::Model(m) => {
                let st = &mut self.states[k];
                let rng = &mut self.rng;
                let lost = match m.loss {
                    LossSpec::None => false,
                    LossSpec::Bernoulli { p } => rng.random::<f64>() < p,
                    LossSpec::GilbertElliott {
                        p_gb,
                        p_bg,
                        loss_good,
                        loss_bad,
                    } => {
                        let flip = rng.random::<f64>();
                        st.bad = if st.bad { flip >= p_bg } else { flip < p_gb };
                        let pl = if st.bad { loss_bad } else { loss_good };
                        rng.random::<f64>() < pl
                    }
                };
                let delay = match st.held {
                    Some((d, until)) if t < until => d,
                    _ => {
                        let d = m.delay.dist.sample(rng);
                        st.held = Some((d, t + m.delay.hold.max(1) as Tick));
                        d
                    }
                };
                if lost {
                    return Fate::default();
                }
                let duplicate = if m.duplicate > 0.0 && rng.random::<f64>() < m.duplicate {
                    Some(m.delay.dist.sample(rng))
                } else {
                    None
                };
                Fate {
                    delay: Some(delay),
                    duplicate,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(delay: DelayDist, hold: u32, loss: LossSpec, dup: f64) -> ChannelModel {
        ChannelModel::new(
            ChannelSpec {
                base: Link::Model(LinkModel {
                    delay: DelaySpec { dist: delay, hold },
                    loss,
                    duplicate: dup,
                }),
                windows: vec![],
            },
            42,
        )
    }

    #[test]
    fn same_seed_same_decisions() {
        let mk = || {
            model(
                DelayDist::Uniform { min: 0, max: 9 },
                1,
                LossSpec::Bernoulli { p: 0.2 },
                0.1,
            )
        };
        let (mut a, mut b) = (mk(), mk());
        for t in 0..1000 {
            assert_eq!(a.decide(t), b.decide(t));
        }
    }

    #[test]
    fn windows_switch_links() {
        let spec = ChannelSpec {
            base: Link::Model(LinkModel::ideal()),
            windows: vec![Window {
                from: 10,
                until: 20,
                link: Link::Model(LinkModel {
                    delay: DelaySpec {
                        dist: DelayDist::Fixed(7),
                        hold: 1,
                    },
                    loss: LossSpec::None,
                    duplicate: 0.0,
                }),
            }],
        };
        let mut c = ChannelModel::new(spec, 1);
        for t in 0..30 {
            let d = c.decide(t).delay.unwrap();
            assert_eq!(d, if (10..20).contains(&t) { 7 } else { 0 }, "t = {t}");
        }
    }

    #[test]
    fn held_delay_changes_only_every_hold_samples() {
        let mut c = model(
            DelayDist::Uniform { min: 0, max: 1000 },
            5,
            LossSpec::None,
            0.0,
        );
        let ds: Vec<u32> = (0..50).map(|t| c.decide(t).delay.unwrap()).collect();
        for chunk in ds.chunks(5) {
            assert!(chunk.iter().all(|d| *d == chunk[0]));
        }
        let distinct: std::collections::BTreeSet<_> = ds.iter().collect();
        assert!(distinct.len() > 5);
    }
}
