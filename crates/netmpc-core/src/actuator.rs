//! ACTUATOR SIDE of the NCS-MPC-Algorithm (paper Section 4, steps 1.1-1.2, and (28)).
//!
//! The actuator stores **one** command `u_{-1}^R` with its stamp: this is the paper's
//! memory point against MPC-NDC, which stores a whole sequence.
//!
//! # Use
//!
//! ```ignore
//! let mut act = Actuator::<f64, 2>::new(2, ActuatorSettings::default())?;
//! let mut u = [0.0; 2];
//! let out = act.step(t, arrived.iter().map(|c| Arrived::from(*c)), &mut u);
//! // or from raw datagrams:
//! let out = act.step_datagrams(t, &datagrams, &auth, &mut u);
//! ```
//!
//! # The algorithm
//!
//! - **1.1** a packet `(u, t_u)` arrived: **1.1.1** apply `u`; **1.1.2** if
//!   `t_u > t_{u_{-1}^R}` then `u_{-1}^R := u`, `t_{u_{-1}^R} := t_u`.
//! - **1.2** else apply `u_{-1}^R`.
//! - Before any command arrived: apply zero ([`ActuatorBranch::S1_2_Zero`]); the origin is
//!   an interior point of U (paper (4)).
//!
//! # Decisions (the paper is silent or ambiguous)
//!
//! - **Ordering.** Commands are ordered by `(t_u, seq)`: the stamp `t_u` (the stamp of
//!   the measurement the command was computed from, see [`crate::controller`]) and, for
//!   equal stamps, the header sequence (the controller's issue time). When no sequence is
//!   sent the rule is exactly the paper's `t_u > t_{u_{-1}^R}`. Stamps use serial
//!   arithmetic ([`crate::codec::stamp_newer`]).
//! - **Several arrivals in one sample:** the newest by `(t_u, seq)` is the one that
//!   arrived for 1.1; the others are counted as `superseded`.
//! - **A reordered older packet** (older than `u_{-1}^R`): the paper applies it in 1.1.1
//!   and keeps `u_{-1}^R` ([`ApplyPolicy::Paper`], counted as `applied_older`). The
//!   default [`ApplyPolicy::Newest`] applies `u_{-1}^R` instead (branch 1.2): a command
//!   computed from older information never overrides a newer one. Both are counted.
//! - **Duplicates** (same `(t_u, seq)` as `u_{-1}^R`): applied (same `u`), not re-stored,
//!   counted.
//! - **Stamps in the future** of the actuator's clock (a clock-synchronisation fault) and
//!   wrong dimensions are rejected and counted.
use crate::auth::Authenticator;
use crate::codec::{decode_full, stamp_age, stamp_newer, Command, DecodeError, Expect, Packet};
use crate::outcome::{ActuatorBranch, ActuatorCounters, ActuatorOutcome};
use num_traits::Float;

/// What to apply when the newest arrival is older than `u_{-1}^R`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ApplyPolicy {
    /// Apply `u_{-1}^R` (branch 1.2): never let older information override newer.
    #[default]
    Newest,
    /// The paper's 1.1.1: apply whatever arrived (newest of the sample), keep `u_{-1}^R`.
    Paper,
}

/// Actuator settings (builder). Default: [`ApplyPolicy::Newest`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ActuatorSettings {
    pub apply: ApplyPolicy,
}

impl ActuatorSettings {
    pub fn apply(mut self, p: ApplyPolicy) -> Self {
        self.apply = p;
        self
    }
}

/// Bad actuator input (never a panic).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ActuatorError {
    /// `m` is zero or exceeds the capacity `NU`.
    Dimension,
}

/// A command as received: the packet and its header sequence (if any).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arrived<T, const NU: usize> {
    pub cmd: Command<T, NU>,
    pub seq: Option<u32>,
}

impl<T, const NU: usize> From<Command<T, NU>> for Arrived<T, NU> {
    fn from(cmd: Command<T, NU>) -> Self {
        Arrived { cmd, seq: None }
    }
}

/// The stored command `u_{-1}^R` with its stamp (and sequence).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stored<T, const NU: usize> {
    /// `u_{-1}^R` (first `m` entries).
    pub u: [T; NU],
    /// `t_{u_{-1}^R}`.
    pub stamp: u32,
    pub seq: Option<u32>,
}

/// Whether `(sa, qa)` is strictly newer than `(sb, qb)`.
fn key_newer(sa: u32, qa: Option<u32>, sb: u32, qb: Option<u32>) -> bool {
    if sa != sb {
        return stamp_newer(sa, sb);
    }
    match (qa, qb) {
        (Some(a), Some(b)) => stamp_newer(a, b),
        (Some(_), None) => true,
        _ => false,
    }
}

/// The NCS-MPC actuator.
#[derive(Clone, Debug)]
pub struct Actuator<T, const NU: usize> {
    settings: ActuatorSettings,
    m: usize,
    stored: Option<Stored<T, NU>>,
    counters: ActuatorCounters,
}

impl<T: Float, const NU: usize> Actuator<T, NU> {
    /// An actuator for `m` inputs (`1 <= m <= NU`).
    pub fn new(m: usize, settings: ActuatorSettings) -> Result<Self, ActuatorError> {
        if m == 0 || m > NU {
            return Err(ActuatorError::Dimension);
        }
        Ok(Actuator {
            settings,
            m,
            stored: None,
            counters: ActuatorCounters::default(),
        })
    }

    /// Bytes of the actuator state: `size_of::<Self>()` (stored command, stamp,
    /// settings, counters).
    pub const fn state_bytes() -> usize {
        core::mem::size_of::<Self>()
    }

    /// Bytes of the paper's actuator buffer alone (`u_{-1}^R` and its stamp).
    pub const fn buffer_bytes() -> usize {
        core::mem::size_of::<Option<Stored<T, NU>>>()
    }

    /// `u_{-1}^R` (`None` before the first command).
    pub fn stored(&self) -> Option<&Stored<T, NU>> {
        self.stored.as_ref()
    }

    /// Cumulative counters.
    pub fn counters(&self) -> &ActuatorCounters {
        &self.counters
    }

    /// Number of inputs `m`.
    pub fn m(&self) -> usize {
        self.m
    }

    /// One actuator sample at time `t` with the commands that arrived since the previous
    /// sample; writes the input to apply into `u_out[..m]` (a shorter `u_out` receives
    /// its prefix).
    pub fn step<I: IntoIterator<Item = Arrived<T, NU>>>(
        &mut self,
        t: u32,
        arrivals: I,
        u_out: &mut [T],
    ) -> ActuatorOutcome {
        let o = self.run(t, arrivals, u_out);
        self.count(&o);
        o
    }

    fn run<I: IntoIterator<Item = Arrived<T, NU>>>(
        &mut self,
        t: u32,
        arrivals: I,
        u_out: &mut [T],
    ) -> ActuatorOutcome {
        let mut o = ActuatorOutcome {
            branch: ActuatorBranch::S1_2_Zero,
            stored: false,
            applied_stamp: None,
            applied_age: None,
            applied_older: false,
            received: 0,
            superseded: 0,
            duplicates: 0,
            older_than_stored: 0,
            future: 0,
            bad_dimension: 0,
            undecodable: 0,
            decode_rejects: [0; DecodeError::ALL.len()],
        };
        // Newest valid arrival of this sample by (t_u, seq).
        let mut best: Option<Arrived<T, NU>> = None;
        for a in arrivals {
            o.received += 1;
            if a.cmd.dim() != self.m {
                o.bad_dimension += 1;
                continue;
            }
            if stamp_age(t, a.cmd.stamp).is_none() {
                o.future += 1;
                continue;
            }
            match &best {
                None => best = Some(a),
                Some(b) if key_newer(a.cmd.stamp, a.seq, b.cmd.stamp, b.seq) => {
                    o.superseded += 1;
                    best = Some(a);
                }
                Some(b) if a.cmd.stamp == b.cmd.stamp && a.seq == b.seq => o.duplicates += 1,
                Some(_) => o.superseded += 1,
            }
        }
        let mut apply: Option<([T; NU], u32)> = None;
        match best {
            // Step 1.1: a packet (u, t_u) arrived.
            Some(a) => {
                let (stamp, seq) = (a.cmd.stamp, a.seq);
                let mut u = [T::zero(); NU];
                u[..self.m].copy_from_slice(a.cmd.u());
                let newer = match &self.stored {
                    None => true,
                    Some(s) => key_newer(stamp, seq, s.stamp, s.seq),
                };
                let older = match &self.stored {
                    Some(s) => !(newer || (s.stamp == stamp && s.seq == seq)),
                    None => false,
                };
                if !newer && !older {
                    o.duplicates += 1;
                }
                if older {
                    o.older_than_stored += 1;
                }
                if older && self.settings.apply == ApplyPolicy::Newest {
                    // Step 1.2 (decision): older information never overrides u_{-1}^R.
                    o.branch = ActuatorBranch::S1_2;
                } else {
                    // Step 1.1.1: apply u.
                    o.branch = ActuatorBranch::S1_1;
                    o.applied_older = older;
                    apply = Some((u, stamp));
                }
                // Step 1.1.2: if t_u > t_{u_{-1}^R} then u_{-1}^R := u, t_{u_{-1}^R} := t_u.
                if newer {
                    self.stored = Some(Stored { u, stamp, seq });
                    o.stored = true;
                }
            }
            // Step 1.2: no packet: apply u_{-1}^R.
            None => o.branch = ActuatorBranch::S1_2,
        }
        if apply.is_none() {
            if let Some(s) = &self.stored {
                apply = Some((s.u, s.stamp));
            } else {
                // Before any command: zero (the origin is inside U).
                o.branch = ActuatorBranch::S1_2_Zero;
            }
        }
        let (u, stamp) = match apply {
            Some((u, s)) => (u, Some(s)),
            None => ([T::zero(); NU], None),
        };
        let k = u_out.len().min(self.m);
        u_out[..k].copy_from_slice(&u[..k]);
        o.applied_stamp = stamp;
        o.applied_age = stamp.and_then(|s| stamp_age(t, s));
        o
    }

    /// [`Actuator::step`] on raw datagrams (decoded with `auth`; rejections counted by
    /// reason).
    pub fn step_datagrams<B: AsRef<[u8]>, A: Authenticator + ?Sized>(
        &mut self,
        t: u32,
        datagrams: &[B],
        auth: &A,
        u_out: &mut [T],
    ) -> ActuatorOutcome {
        let expect = Expect::command(self.m);
        let mut rejects = [0u32; DecodeError::ALL.len()];
        let decoded = datagrams.iter().filter_map(|b| {
            match decode_full::<T, 1, NU, A>(b.as_ref(), &expect, auth) {
                Ok((h, Packet::Command(cmd))) => Some(Arrived { cmd, seq: h.seq }),
                Ok(_) => None, // excluded by `expect`
                Err(e) => {
                    rejects[e.index()] += 1;
                    None
                }
            }
        });
        // The iterator is consumed lazily: no packet buffer is needed.
        let mut o = self.run(t, decoded, u_out);
        for (c, r) in self.counters.decode_rejects.iter_mut().zip(rejects) {
            *c += r as u64;
            o.undecodable += r;
        }
        o.decode_rejects = rejects;
        self.count(&o);
        o
    }

    fn count(&mut self, o: &ActuatorOutcome) {
        let c = &mut self.counters;
        c.steps += 1;
        match o.branch {
            ActuatorBranch::S1_1 => c.applied_fresh += 1,
            ActuatorBranch::S1_2 => c.held += 1,
            ActuatorBranch::S1_2_Zero => c.zero += 1,
        }
        c.stored += o.stored as u64;
        c.applied_older += o.applied_older as u64;
        c.received += o.received as u64;
        c.superseded += o.superseded as u64;
        c.duplicates += o.duplicates as u64;
        c.older_than_stored += o.older_than_stored as u64;
        c.future += o.future as u64;
        c.bad_dimension += o.bad_dimension as u64;
    }
}
