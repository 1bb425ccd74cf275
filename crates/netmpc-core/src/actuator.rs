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
//!
//! # Fixed playback (delay compensation, `docs/theory.md` §8 "Delay compensation")
//!
//! With [`ActuatorSettings::playback`] `= Some(d)` the actuator applies the command
//! issued at `s` (its header sequence) at exactly `t = s + d`, so that the controller
//! knows the applied inputs unless a command is lost or late. It keeps `NB >= d + 1`
//! pending commands (the capacity of [`Actuator`]). At each `t`: the command
//! scheduled for `t` is applied and stored as `u_{-1}^R` (branch 1.1); otherwise
//! `u_{-1}^R` is held (1.2), or zero before the first command. A command that arrives
//! after its slot (a C->A delay beyond `d`) is counted as `late` and applied at once if
//! it is newer than `u_{-1}^R` (so the actuator degrades to the paper's "apply the
//! newest" rule when the network breaks the playback bound); a command without a
//! sequence cannot be scheduled and is discarded (counted as `late` too). The
//! controller learns of late commands from the applied-input report. The command applied is
//! reported with its sequence ([`ActuatorOutcome::applied_seq`]); the sensor sends that
//! back (see [`crate::codec::Measurement::applied`]).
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

/// Largest number of pending commands a fixed-playback actuator is built with here (so
/// `d <= PLAYBACK_SLOTS - 1`); the capacity `NB` of [`Actuator`] must be `>= d + 1`.
pub const PLAYBACK_SLOTS: usize = 32;

/// Actuator settings (builder). Default: [`ApplyPolicy::Newest`], no fixed playback (the
/// paper's actuator).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ActuatorSettings {
    pub apply: ApplyPolicy,
    /// Fixed playback delay `d` (samples): apply the command issued at `s` at `s + d`.
    pub playback: Option<u32>,
}

impl ActuatorSettings {
    pub fn apply(mut self, p: ApplyPolicy) -> Self {
        self.apply = p;
        self
    }
    pub fn playback(mut self, d: Option<u32>) -> Self {
        self.playback = d;
        self
    }
}

/// Bad actuator input (never a panic).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ActuatorError {
    /// `m` is zero or exceeds the capacity `NU`.
    Dimension,
    /// The playback delay `d` needs `d + 1` pending slots, more than the capacity `NB`.
    PlaybackTooLong,
}

/// One pending command of a fixed-playback actuator.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Pending<T, const NU: usize> {
    u: [T; NU],
    stamp: u32,
    seq: u32,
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

/// The NCS-MPC actuator; `NB` pending slots for fixed playback (1 suffices without it).
#[derive(Clone, Debug)]
pub struct Actuator<T, const NU: usize, const NB: usize = 1> {
    settings: ActuatorSettings,
    m: usize,
    stored: Option<Stored<T, NU>>,
    counters: ActuatorCounters,
    pending: [Option<Pending<T, NU>>; NB],
}

impl<T: Float, const NU: usize, const NB: usize> Actuator<T, NU, NB> {
    /// An actuator for `m` inputs (`1 <= m <= NU`).
    pub fn new(m: usize, settings: ActuatorSettings) -> Result<Self, ActuatorError> {
        if m == 0 || m > NU {
            return Err(ActuatorError::Dimension);
        }
        if NB == 0 || matches!(settings.playback, Some(d) if d as usize >= NB) {
            return Err(ActuatorError::PlaybackTooLong);
        }
        Ok(Actuator {
            settings,
            m,
            stored: None,
            counters: ActuatorCounters::default(),
            pending: [None; NB],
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
            applied_seq: None,
            late: 0,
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
        if let Some(d) = self.settings.playback {
            self.playback(t, d, arrivals, u_out, &mut o);
            return o;
        }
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
        let mut apply: Option<([T; NU], u32, Option<u32>)> = None;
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
                    apply = Some((u, stamp, seq));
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
                apply = Some((s.u, s.stamp, s.seq));
            } else {
                // Before any command: zero (the origin is inside U).
                o.branch = ActuatorBranch::S1_2_Zero;
            }
        }
        let (u, stamp, seq) = match apply {
            Some((u, s, q)) => (u, Some(s), q),
            None => ([T::zero(); NU], None, None),
        };
        self.write_applied(t, &u, stamp, seq, u_out, &mut o);
        o
    }

    fn write_applied(
        &self,
        t: u32,
        u: &[T; NU],
        stamp: Option<u32>,
        seq: Option<u32>,
        u_out: &mut [T],
        o: &mut ActuatorOutcome,
    ) {
        let k = u_out.len().min(self.m);
        u_out[..k].copy_from_slice(&u[..k]);
        o.applied_stamp = stamp;
        o.applied_seq = seq;
        o.applied_age = stamp.and_then(|s| stamp_age(t, s));
    }

    /// Fixed playback (module docs): apply the command issued at `t - d`, if it arrived.
    fn playback<I: IntoIterator<Item = Arrived<T, NU>>>(
        &mut self,
        t: u32,
        d: u32,
        arrivals: I,
        u_out: &mut [T],
        o: &mut ActuatorOutcome,
    ) {
        let mut late_best: Option<Pending<T, NU>> = None;
        for a in arrivals {
            o.received += 1;
            if a.cmd.dim() != self.m {
                o.bad_dimension += 1;
                continue;
            }
            let Some(seq) = a.seq else {
                o.late += 1;
                continue;
            };
            if stamp_age(t, a.cmd.stamp).is_none() || stamp_age(t, seq).is_none() {
                o.future += 1;
                continue;
            }
            // Application time s + d in the past: late; applied now if newer than what
            // is in force (and than any other late arrival of this sample).
            let due = seq.wrapping_add(d);
            if stamp_newer(t, due) {
                o.late += 1;
                let newer_than = |q: Option<u32>| q.is_none_or(|q| stamp_newer(seq, q));
                if newer_than(self.stored.and_then(|s| s.seq))
                    && newer_than(late_best.map(|p: Pending<T, NU>| p.seq))
                {
                    let mut u = [T::zero(); NU];
                    u[..self.m].copy_from_slice(a.cmd.u());
                    late_best = Some(Pending {
                        u,
                        stamp: a.cmd.stamp,
                        seq,
                    });
                }
                continue;
            }
            let slot = (due as usize) % NB;
            match &self.pending[slot] {
                Some(p) if p.seq == seq => o.duplicates += 1,
                _ => {
                    let mut u = [T::zero(); NU];
                    u[..self.m].copy_from_slice(a.cmd.u());
                    self.pending[slot] = Some(Pending {
                        u,
                        stamp: a.cmd.stamp,
                        seq,
                    });
                }
            }
        }
        let slot = (t as usize) % NB;
        let due_now = match self.pending[slot] {
            Some(p) if p.seq.wrapping_add(d) == t => {
                self.pending[slot] = None;
                Some(p)
            }
            _ => None,
        };
        // The newest of the command due now and a late arrival, if newer than u_{-1}^R.
        let newest = match (due_now, late_best) {
            (Some(a), Some(b)) => Some(if stamp_newer(b.seq, a.seq) { b } else { a }),
            (a, b) => a.or(b),
        };
        let in_force = self.stored.and_then(|s| s.seq);
        let apply = newest.filter(|p| in_force.is_none_or(|q| stamp_newer(p.seq, q)));
        if let Some(p) = apply {
            o.branch = ActuatorBranch::S1_1;
            self.stored = Some(Stored {
                u: p.u,
                stamp: p.stamp,
                seq: Some(p.seq),
            });
            o.stored = true;
        } else if self.stored.is_some() {
            o.branch = ActuatorBranch::S1_2;
        } else {
            o.branch = ActuatorBranch::S1_2_Zero;
        }
        let (u, stamp, seq) = match &self.stored {
            Some(s) => (s.u, Some(s.stamp), s.seq),
            None => ([T::zero(); NU], None, None),
        };
        self.write_applied(t, &u, stamp, seq, u_out, o);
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
        c.late += o.late as u64;
        c.future += o.future as u64;
        c.bad_dimension += o.bad_dimension as u64;
    }
}
