//! The countdown controller on an LK window sequence (docs/theory.md §12, "LK window
//! sequences", "Online use"; docs/online.md, "Window countdown controller").
//!
//! # The certified law
//!
//! `netmpc verify` proves for the stored `(M_i, K_i)` ([`WindowDesign`]): from a window
//! `z(t_a)` with `V_i(z(t_a)) <= 1`, if the input applied at every `t >= t_a` is
//! `K_{iota(t)} x(t - tau(t))` with `iota(t) = max(0, i - (t - t_a))` and any delays
//! `tau(t) <= h_w` (the certified window margin), then `V_{iota(t)}(z(t)) <= 1` for every
//! `t >= t_a`, every input lies in U and every sample in X_op, whatever the vertex mix.
//!
//! # The online route (decisions)
//!
//! - **Schedule.** The controller commits to a countdown `iota(s) = max(0, i_0 - (s - t_0))`
//!   over *application* times `s` before it can check it (the window of `t_0` arrives
//!   later). The command issued at `t` is for the application slot `s = t + d`, `d` the
//!   actuator's fixed playback delay ([`WindowSettings::playback`]): `u = K_{iota(s)}
//!   x(t_x)`, `t_x` the newest measurement, its age at application `s - t_x`.
//! - **Anchoring.** When the complete window `z(t_w)` (the `h + 1` samples `t_w - h..t_w`)
//!   of some `t_w >= t_0` has arrived, the controller checks `V_{iota(t_w)}(z(t_w)) <= 1`
//!   with the rounding-error bound of [`crate::window::Level`]. Passed: the schedule is
//!   *confirmed* with anchor `t_a = t_w`, and commands are certified from then on. Failed:
//!   the schedule is void and a new one starts at the next uncommitted slot, from `i_0 = N`.
//!   The first guess of a new schedule is `min(N, i* + (t_0 - t_w))`, `i*` the smallest
//!   index containing the newest complete window (`N` when none does).
//! - **The chain.** The certificate needs every application from `t_a` on to be
//!   of the certified form. The sensor reports, with `x(t_x)`, the issue time of the command
//!   the actuator applied at `t_x - 1` ([`Measurement::applied`]); the slot `s` is on the
//!   certified form iff that command has the gain index `iota(s)` and a sample at most
//!   `h_w` old at `s` (the command issued for `s` at `s - d`, or a held one with the same
//!   gain: in the terminal phase a held `K_0 x` stays certified while its sample is young
//!   enough). Anything else (a held command of another gain, one too old, zero) breaks the
//!   chain; so does a report that
//!   has not arrived when a measurement `patience` samples newer has
//!   ([`WindowSettings::report_patience`]). A command whose sample would be older than the
//!   margin at application breaks it too (its input is not of the certified form). After
//!   any break the next schedule starts at the next uncommitted slot and must be confirmed
//!   again: **re-anchoring needs a complete window of `h + 1` measurements**.
//! - **Monitor.** While confirmed, every further complete window is checked against its
//!   scheduled level too. A failure contradicts the certificate (model mismatch, a fault);
//!   it is counted ([`BreakCause::MonitorViolation`]) and breaks the chain.
//! - **Certified** means: the schedule is confirmed and not broken as far as the reports
//!   go, the sample's age at application is within `h_w`, and the design certified every
//!   `F.window.*` claim. It is conditional on the commands still in flight being applied
//!   in their slots; the first report that says otherwise breaks the chain.
//!
//! # Packets
//!
//! Sensor: `(x(t_x), t_x)` with the applied-input report (as for delay compensation).
//! Command: `u` with stamp `t_x` and the issue time as header sequence, which the
//! playback actuator turns into the application slot `seq + d`. Nothing else is needed:
//! the controller keeps the schedule and the anchor.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
use crate::auth::Authenticator;
use crate::codec::{
    decode, encode_command, stamp_age, stamp_newer, Command, DecodeError, EncodeOptions, Expect,
    Measurement, Packet, ScalarWidth,
};
use crate::outcome::Arrivals;
use crate::window::WindowDesign;
use num_traits::Float;

/// Measurements kept for windows and reports (`h + 1 + report_patience <= RING`).
pub const WINDOW_RING: usize = 16;

/// Settings of the countdown controller (builder). Defaults: playback `d = 0`, f32 on the
/// wire, report patience 4 samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WindowSettings {
    /// The actuator's fixed playback delay `d`: the command issued at `t` acts at `t + d`.
    pub playback: u32,
    /// Wire width of the commands.
    pub wire: ScalarWidth,
    /// How many samples newer than the missing report a measurement may be before the
    /// report counts as lost (reordering tolerance).
    pub report_patience: u32,
}

impl Default for WindowSettings {
    fn default() -> Self {
        WindowSettings {
            playback: 0,
            wire: ScalarWidth::F32,
            report_patience: 4,
        }
    }
}

impl WindowSettings {
    pub fn playback(mut self, d: u32) -> Self {
        self.playback = d;
        self
    }
    pub fn wire(mut self, w: ScalarWidth) -> Self {
        self.wire = w;
        self
    }
    pub fn report_patience(mut self, p: u32) -> Self {
        self.report_patience = p;
        self
    }
}

/// Why a countdown controller cannot be built (bad input).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WindowControllerError {
    /// The window sequence holds no set.
    EmptySequence,
    /// `h + 1 + report_patience` exceeds [`WINDOW_RING`].
    RingTooShort { h: usize, patience: u32 },
    /// The playback delay is at least 2^31 samples.
    Playback(u32),
}

impl core::fmt::Display for WindowControllerError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            WindowControllerError::EmptySequence => f.write_str("the window sequence is empty"),
            WindowControllerError::RingTooShort { h, patience } => write!(
                f,
                "window length h = {h} plus report patience {patience} needs more than the {WINDOW_RING} stored measurements"
            ),
            WindowControllerError::Playback(d) => write!(f, "playback delay {d} is too large"),
        }
    }
}

/// What the countdown step did.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WindowBranch {
    /// No measurement yet: nothing sent.
    Idle,
    /// A scheduled command whose schedule is not (or no longer) confirmed.
    Speculative,
    /// A scheduled command of a confirmed schedule.
    Countdown,
}

impl WindowBranch {
    pub const COUNT: usize = 3;
    pub const fn step_label(self) -> &'static str {
        match self {
            WindowBranch::Idle => "w.idle",
            WindowBranch::Speculative => "w.speculative",
            WindowBranch::Countdown => "w.countdown",
        }
    }
}

/// Why a countdown command is not certified.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum WindowReason {
    /// The schedule has not been confirmed by a complete window (or its chain broke).
    Unconfirmed = 0,
    /// The sample is older than the certified window margin `h_w` at application.
    AgeBeyondMargin = 1,
    /// The design did not certify every `F.window.*` claim.
    ClaimNotCertified = 2,
    /// Nothing was sent.
    NoCommand = 3,
    /// The window design passed to the step does not match the controller's dimensions.
    DesignMismatch = 4,
}

impl WindowReason {
    pub const COUNT: usize = 5;
    pub const ALL: [WindowReason; WindowReason::COUNT] = [
        WindowReason::Unconfirmed,
        WindowReason::AgeBeyondMargin,
        WindowReason::ClaimNotCertified,
        WindowReason::NoCommand,
        WindowReason::DesignMismatch,
    ];
    pub const fn as_str(self) -> &'static str {
        match self {
            WindowReason::Unconfirmed => "window_unconfirmed",
            WindowReason::AgeBeyondMargin => "window_age_beyond_margin",
            WindowReason::ClaimNotCertified => "claim_not_certified",
            WindowReason::NoCommand => "no_command",
            WindowReason::DesignMismatch => "design_mismatch",
        }
    }
}

/// A set of [`WindowReason`]s.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct WindowReasons(u8);

impl WindowReasons {
    pub fn insert(&mut self, r: WindowReason) {
        self.0 |= 1 << r as u8;
    }
    pub fn contains(&self, r: WindowReason) -> bool {
        self.0 & (1 << r as u8) != 0
    }
    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }
    pub fn iter(self) -> impl Iterator<Item = WindowReason> {
        WindowReason::ALL
            .into_iter()
            .filter(move |r| self.contains(*r))
    }
}

/// Why a schedule was abandoned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BreakCause {
    /// The anchoring check failed: the complete window was not inside its scheduled set.
    CheckFailed,
    /// A report shows a slot applied off schedule (late or lost command, or zero).
    OffSchedule,
    /// A report did not arrive within the patience.
    ReportMissing,
    /// The newest sample would be older than the margin at application.
    AgeBeyondMargin,
    /// A confirmed schedule's later window was outside its scheduled set.
    MonitorViolation,
}

impl BreakCause {
    pub const COUNT: usize = 5;
    pub const ALL: [BreakCause; BreakCause::COUNT] = [
        BreakCause::CheckFailed,
        BreakCause::OffSchedule,
        BreakCause::ReportMissing,
        BreakCause::AgeBeyondMargin,
        BreakCause::MonitorViolation,
    ];
    pub const fn as_str(self) -> &'static str {
        match self {
            BreakCause::CheckFailed => "check_failed",
            BreakCause::OffSchedule => "off_schedule",
            BreakCause::ReportMissing => "report_missing",
            BreakCause::AgeBeyondMargin => "age_beyond_margin",
            BreakCause::MonitorViolation => "monitor_violation",
        }
    }
}

/// What one countdown step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowOutcome<T, const NU: usize> {
    pub branch: WindowBranch,
    /// The gain index `iota(s)` of the command (`None`: nothing sent).
    pub index: Option<usize>,
    /// The application slot `s = t + d`.
    pub slot: u32,
    /// The sample's age at application, `s - t_x`.
    pub age: Option<u32>,
    pub certified: bool,
    pub reasons: WindowReasons,
    /// The anchor `t_a` of the confirmed schedule.
    pub anchor: Option<u32>,
    /// `iota(t_a)`, the index the confirmed schedule had at its anchor.
    pub anchor_index: Option<usize>,
    /// The stamp `t_x` of the sample the command applies.
    pub sample: Option<u32>,
    /// A complete window confirmed the schedule in this step.
    pub confirmed_now: bool,
    /// The chain broke in this step (at most the first cause is reported).
    pub broke: Option<BreakCause>,
    pub command: Option<Command<T, NU>>,
    /// Issue time (header sequence of the command).
    pub issued_at: u32,
    pub arrivals: Arrivals,
}

/// Cumulative counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WindowCounters {
    pub received: u64,
    pub duplicates: u64,
    pub future: u64,
    pub bad_dimension: u64,
    pub decode_rejects: [u64; DecodeError::ALL.len()],
    pub commands: u64,
    pub certified: u64,
    pub window_checks: u64,
    pub confirmations: u64,
    pub breaks: [u64; BreakCause::COUNT],
    pub branches: [u64; WindowBranch::COUNT],
    pub reasons: [u64; WindowReason::COUNT],
}

#[derive(Clone, Copy, Debug)]
struct Sample<T, const NX: usize> {
    stamp: u32,
    x: [T; NX],
    applied: Option<u32>,
}

/// A command the controller issued: its issue time, the stamp of its sample and its gain
/// index (what the chain needs to know about a slot's applied input).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Issued {
    issue: u32,
    sample: u32,
    index: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Schedule {
    t0: u32,
    i0: usize,
}

impl Schedule {
    fn index(&self, s: u32) -> usize {
        let k = s.wrapping_sub(self.t0) as usize;
        self.i0.saturating_sub(k)
    }
}

/// The countdown controller (module docs).
#[derive(Clone, Debug)]
pub struct WindowController<T, const NX: usize, const NU: usize> {
    settings: WindowSettings,
    n: usize,
    m: usize,
    h: usize,
    /// `N` of the design given to `new`.
    top: usize,
    ring: [Option<Sample<T, NX>>; WINDOW_RING],
    newest: Option<u32>,
    schedule: Option<Schedule>,
    anchor: Option<u32>,
    /// With an anchor: the first slot whose report has not confirmed it yet.
    next_slot: u32,
    /// The newest window time already checked.
    checked_to: Option<u32>,
    /// Speculate from `N` (after a failed check).
    from_top: bool,
    /// The last commands issued, by issue time modulo the ring.
    issued: [Option<Issued>; WINDOW_RING],
    /// `min(h_w, h)` of the design given to `new`.
    margin: u32,
    counters: WindowCounters,
}

impl<T: Float, const NX: usize, const NU: usize> WindowController<T, NX, NU> {
    /// A controller for `w` with `settings`.
    pub fn new<const NZ: usize, const NW: usize>(
        w: &WindowDesign<T, NX, NU, NZ, NW>,
        settings: WindowSettings,
    ) -> Result<Self, WindowControllerError> {
        if w.is_empty() {
            return Err(WindowControllerError::EmptySequence);
        }
        if w.h() + 1 + settings.report_patience as usize > WINDOW_RING {
            return Err(WindowControllerError::RingTooShort {
                h: w.h(),
                patience: settings.report_patience,
            });
        }
        if settings.playback >= 1 << 31 {
            return Err(WindowControllerError::Playback(settings.playback));
        }
        Ok(WindowController {
            settings,
            n: w.n(),
            m: w.m(),
            h: w.h(),
            top: w.top(),
            ring: [None; WINDOW_RING],
            newest: None,
            schedule: None,
            anchor: None,
            next_slot: 0,
            checked_to: None,
            from_top: false,
            issued: [None; WINDOW_RING],
            margin: w.margin.min(w.h() as u32),
            counters: WindowCounters::default(),
        })
    }

    pub fn settings(&self) -> &WindowSettings {
        &self.settings
    }
    pub fn counters(&self) -> &WindowCounters {
        &self.counters
    }
    /// The anchor of the confirmed schedule, if any.
    pub fn anchor(&self) -> Option<u32> {
        self.anchor
    }
    /// Bytes of the controller state.
    pub const fn state_bytes() -> usize {
        core::mem::size_of::<Self>()
    }

    /// One sample at time `t` with the measurements that arrived since the previous one
    /// (any order; every valid one is stored for windows and reports).
    pub fn step<const NZ: usize, const NW: usize, I>(
        &mut self,
        w: &WindowDesign<T, NX, NU, NZ, NW>,
        t: u32,
        arrivals: I,
    ) -> WindowOutcome<T, NU>
    where
        I: IntoIterator<Item = Measurement<T, NX>>,
    {
        let mut arr = Arrivals::default();
        for m in arrivals {
            self.store(t, m, &mut arr);
        }
        self.run(w, t, arr)
    }

    /// [`WindowController::step`] on raw datagrams, and the command encoded into `out`
    /// with the issue time as header sequence. Returns the outcome and the bytes written.
    pub fn step_datagrams<const NZ: usize, const NW: usize, B: AsRef<[u8]>, A>(
        &mut self,
        w: &WindowDesign<T, NX, NU, NZ, NW>,
        t: u32,
        datagrams: &[B],
        auth: &A,
        out: &mut [u8],
    ) -> (WindowOutcome<T, NU>, usize)
    where
        A: Authenticator + ?Sized,
    {
        let expect = Expect::measurement(self.n);
        let mut arr = Arrivals::default();
        for b in datagrams {
            match decode::<T, NX, NU, A>(b.as_ref(), &expect, auth) {
                Ok(Packet::Measurement(m)) => self.store(t, m, &mut arr),
                Ok(Packet::Command(_)) => {}
                Err(e) => {
                    arr.decode_rejects[e.index()] += 1;
                    arr.undecodable += 1;
                    self.counters.decode_rejects[e.index()] += 1;
                }
            }
        }
        let mut o = self.run(w, t, arr);
        let mut len = 0;
        if let Some(cmd) = o.command {
            let opts = EncodeOptions::default()
                .width(self.settings.wire)
                .seq(Some(o.issued_at));
            match encode_command(&cmd, &opts, auth, out) {
                Ok(l) => len = l,
                Err(_) => {
                    o.command = None;
                    o.certified = false;
                    o.reasons.insert(WindowReason::NoCommand);
                }
            }
        }
        (o, len)
    }

    fn store(&mut self, t: u32, m: Measurement<T, NX>, arr: &mut Arrivals) {
        arr.received += 1;
        self.counters.received += 1;
        if m.dim() != self.n {
            arr.bad_dimension += 1;
            self.counters.bad_dimension += 1;
            return;
        }
        if stamp_age(t, m.stamp).is_none() {
            arr.future += 1;
            self.counters.future += 1;
            return;
        }
        let slot = &mut self.ring[m.stamp as usize % WINDOW_RING];
        if slot.is_some_and(|s| s.stamp == m.stamp) {
            arr.duplicates += 1;
            self.counters.duplicates += 1;
            return;
        }
        if slot.is_some_and(|s| stamp_newer(s.stamp, m.stamp)) {
            arr.older_than_buffer += 1;
            return;
        }
        let mut x = [T::zero(); NX];
        x[..self.n].copy_from_slice(m.x());
        *slot = Some(Sample {
            stamp: m.stamp,
            x,
            applied: m.applied,
        });
        if self.newest.is_none_or(|n| stamp_newer(m.stamp, n)) {
            self.newest = Some(m.stamp);
        }
    }

    fn sample(&self, stamp: u32) -> Option<&Sample<T, NX>> {
        self.ring[stamp as usize % WINDOW_RING]
            .as_ref()
            .filter(|s| s.stamp == stamp)
    }

    /// The window `z(t_w)` (newest sample first) if all `h + 1` samples are stored.
    fn window<const NZ: usize>(&self, tw: u32, z: &mut [T; NZ]) -> bool {
        for b in 0..=self.h {
            let Some(s) = self.sample(tw.wrapping_sub(b as u32)) else {
                return false;
            };
            z[b * self.n..(b + 1) * self.n].copy_from_slice(&s.x[..self.n]);
        }
        true
    }

    fn run<const NZ: usize, const NW: usize>(
        &mut self,
        w: &WindowDesign<T, NX, NU, NZ, NW>,
        t: u32,
        arrivals: Arrivals,
    ) -> WindowOutcome<T, NU> {
        let slot = t.wrapping_add(self.settings.playback);
        let mut o = WindowOutcome {
            branch: WindowBranch::Idle,
            index: None,
            slot,
            age: None,
            certified: false,
            reasons: WindowReasons::default(),
            anchor: None,
            anchor_index: None,
            sample: None,
            confirmed_now: false,
            broke: None,
            command: None,
            issued_at: t,
            arrivals,
        };
        let usable = w.n() == self.n && w.m() == self.m && w.h() == self.h && !w.is_empty();
        match (usable, self.newest) {
            (false, _) => {
                o.reasons.insert(WindowReason::DesignMismatch);
                o.reasons.insert(WindowReason::NoCommand);
            }
            (true, None) => o.reasons.insert(WindowReason::NoCommand),
            (true, Some(newest)) => self.command(w, newest, &mut o),
        }
        let c = &mut self.counters;
        c.branches[o.branch as usize] += 1;
        for r in o.reasons.iter() {
            c.reasons[r as usize] += 1;
        }
        if o.command.is_some() {
            c.commands += 1;
            c.certified += o.certified as u64;
        }
        if let Some(b) = o.broke {
            c.breaks[b as usize] += 1;
        }
        o
    }

    fn command<const NZ: usize, const NW: usize>(
        &mut self,
        w: &WindowDesign<T, NX, NU, NZ, NW>,
        newest: u32,
        o: &mut WindowOutcome<T, NU>,
    ) {
        let slot = o.slot;
        if self.anchor.is_some() {
            if let Some(b) = self.follow_reports(newest) {
                self.restart(w, slot, b, o);
            }
        }
        self.check_windows(w, newest, slot, o);
        let sched = match self.schedule {
            Some(s) => s,
            None => {
                let s = Schedule {
                    t0: slot,
                    i0: self.guess(w, slot),
                };
                self.schedule = Some(s);
                s
            }
        };
        let i = sched.index(slot).min(w.top());
        let Some(sample) = self.sample(newest).copied() else {
            o.reasons.insert(WindowReason::NoCommand);
            return;
        };
        let age = stamp_age(slot, newest).unwrap_or(u32::MAX);
        let mut u = [T::zero(); NU];
        w.gain_input(i, &sample.x[..self.n], &mut u);
        o.index = Some(i);
        o.age = Some(age);
        o.anchor = self.anchor;
        o.sample = Some(newest);
        o.command = Command::new(newest, &u[..self.m]).ok();
        if o.command.is_some() {
            self.issued[o.issued_at as usize % WINDOW_RING] = Some(Issued {
                issue: o.issued_at,
                sample: newest,
                index: i,
            });
        }
        o.anchor_index = self.anchor.map(|a| sched.index(a).min(w.top()));
        o.branch = if self.anchor.is_some() {
            WindowBranch::Countdown
        } else {
            WindowBranch::Speculative
        };
        if self.anchor.is_none() {
            o.reasons.insert(WindowReason::Unconfirmed);
        }
        if age > w.margin || age > self.h as u32 {
            o.reasons.insert(WindowReason::AgeBeyondMargin);
            // This slot's input is not of the certified form: the schedule restarts at
            // the next slot.
            self.restart(w, slot.wrapping_add(1), BreakCause::AgeBeyondMargin, o);
        }
        if !w.claims_certified {
            o.reasons.insert(WindowReason::ClaimNotCertified);
        }
        if o.command.is_none() {
            o.reasons.insert(WindowReason::NoCommand);
        }
        o.certified = o.reasons.is_empty();
    }

    /// Advance the confirmed slots through the arrived reports; the cause if the chain
    /// broke. Slot `s` is on the certified form iff the command applied there (the report
    /// carried by the measurement of `s + 1`) has the scheduled gain index `iota(s)` and a
    /// sample at most `min(h_w, h)` old at `s` (docs/theory.md §12): the command issued
    /// for `s`, or a held one with the same gain (in the terminal phase, `K_0`).
    fn follow_reports(&mut self, newest: u32) -> Option<BreakCause> {
        let sched = self.schedule?;
        loop {
            let s = self.next_slot;
            let carrier = s.wrapping_add(1);
            if stamp_newer(carrier, newest) {
                return None; // its report cannot have been sent yet
            }
            match self.sample(carrier) {
                Some(m) => {
                    let ok = m.applied.is_some_and(|q| {
                        self.issued[q as usize % WINDOW_RING].is_some_and(|c| {
                            c.issue == q
                                && c.index == sched.index(s).min(self.top)
                                && stamp_age(s, c.sample).is_some_and(|a| a <= self.margin)
                        })
                    });
                    if !ok {
                        return Some(BreakCause::OffSchedule);
                    }
                    self.next_slot = s.wrapping_add(1);
                }
                None => {
                    let waited = stamp_age(newest, carrier).unwrap_or(0);
                    return (waited > self.settings.report_patience)
                        .then_some(BreakCause::ReportMissing);
                }
            }
        }
    }

    /// Check every complete window not checked yet at or after the schedule's start:
    /// anchor an unconfirmed schedule, monitor a confirmed one.
    fn check_windows<const NZ: usize, const NW: usize>(
        &mut self,
        w: &WindowDesign<T, NX, NU, NZ, NW>,
        newest: u32,
        slot: u32,
        o: &mut WindowOutcome<T, NU>,
    ) {
        let Some(sched) = self.schedule else {
            return;
        };
        let depth = (WINDOW_RING - 1 - self.h) as u32;
        let mut tw = newest.wrapping_sub(depth);
        for _ in 0..=depth {
            let this = tw;
            tw = tw.wrapping_add(1);
            let started = !stamp_newer(sched.t0, this);
            let unchecked = self.checked_to.is_none_or(|c| stamp_newer(this, c));
            if !(started && unchecked) {
                continue;
            }
            let mut z = [T::zero(); NZ];
            if !self.window(this, &mut z) {
                continue;
            }
            self.checked_to = Some(this);
            self.counters.window_checks += 1;
            let inside = w
                .level(sched.index(this).min(w.top()), &z[..w.nz()])
                .certainly_inside();
            match (self.anchor, inside) {
                (None, true) => {
                    self.anchor = Some(this);
                    self.next_slot = this;
                    self.from_top = false;
                    self.counters.confirmations += 1;
                    o.confirmed_now = true;
                    if let Some(b) = self.follow_reports(newest) {
                        self.restart(w, slot, b, o);
                        return;
                    }
                }
                (None, false) => {
                    self.from_top = true;
                    self.restart(w, slot, BreakCause::CheckFailed, o);
                    return;
                }
                (Some(_), true) => {}
                (Some(_), false) => {
                    self.restart(w, slot, BreakCause::MonitorViolation, o);
                    return;
                }
            }
        }
    }

    /// Abandon the schedule; a new one governs the slots from `from`.
    fn restart<const NZ: usize, const NW: usize>(
        &mut self,
        w: &WindowDesign<T, NX, NU, NZ, NW>,
        from: u32,
        cause: BreakCause,
        o: &mut WindowOutcome<T, NU>,
    ) {
        self.anchor = None;
        self.schedule = Some(Schedule {
            t0: from,
            i0: self.guess(w, from),
        });
        if o.broke.is_none() {
            o.broke = Some(cause);
        }
    }

    /// The first index of a schedule starting at `from` (module docs).
    fn guess<const NZ: usize, const NW: usize>(
        &self,
        w: &WindowDesign<T, NX, NU, NZ, NW>,
        from: u32,
    ) -> usize {
        if self.from_top {
            return w.top();
        }
        let Some(newest) = self.newest else {
            return w.top();
        };
        let mut z = [T::zero(); NZ];
        for back in 0..=(WINDOW_RING - 1 - self.h) as u32 {
            let tw = newest.wrapping_sub(back);
            if self.window(tw, &mut z) {
                let lead = stamp_age(from, tw).unwrap_or(0) as usize;
                return match w.smallest_containing(&z[..w.nz()]) {
                    Some(i) => (i + lead).min(w.top()),
                    None => w.top(),
                };
            }
        }
        w.top()
    }
}
