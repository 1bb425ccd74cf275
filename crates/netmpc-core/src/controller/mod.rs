//! CONTROLLER SIDE of the NCS-MPC-Algorithm (paper Section 4, steps 1.1-1.3), with the
//! explicit age checks of docs/theory.md §6, "Online phase".
//!
//! # Use
//!
//! ```ignore
//! let mut ctl = Controller::<f64, 5, 2, 16>::new(&design, ControllerSettings::default())?;
//! // every sample t: the measurements that arrived since the previous sample
//! let out = ctl.step(&design, t, arrived.iter().copied());
//! if let Some(cmd) = out.command { /* step 1.3: send (cmd, seq = out.issued_at) */ }
//! // or, at the byte level (decode, step, encode in one call):
//! let (out, len) = ctl.step_datagrams(&design, t, &datagrams, &auth, &mut buf);
//! ```
//!
//! The design is passed to every step (it is not owned, so that the controller state and
//! the stored design can be measured and placed separately); it must be the design given
//! to [`Controller::new`].
//!
//! # The algorithm, step by step
//!
//! - **1.1** a packet arrived: if several arrived in one sample the newest by stamp is
//!   used; the others are counted as `superseded`/`duplicates` ([`Arrivals`]). Stamps in
//!   the future of `t` and wrong dimensions are rejected and counted.
//!   - **1.1.1** `tau = tau_m + tau_c_max`, `tau_m = t - t_x` (paper (5)).
//!   - **1.1.2** `tau >= mati` -> 1.2.1 ([`LossCause::StaleAtMati`]).
//!   - **1.1.3.1** `i = min{i : x in T_i^IOD}` exists: a- `i = 0` -> `u = K_IOD x`;
//!     b- SOCP (26)-(27) with target `T_{i-1}^IOD`.
//!   - **1.1.3.2** else the DD family: a- `u = K_DD x`; b- SOCP with target `T_{i-1}^DD`.
//!   - outside every set (the paper is silent): SOCP without the hard radius rows, target
//!     the largest set of the family whose largest set is nearest (smallest `x'P_N x`);
//!     always feasible, never certified ([`Branch::S1_1_3_Outside`]).
//!   - **1.1.3.3** if `t_x > t_{u_{-1}^C}`: `x_{-1} := x`, `u_{-1}^C := u`, and the stamp
//!     of `x_{-1}` is kept as `t_{u_{-1}^C}`.
//! - **1.2** data loss (no packet, or 1.1.2):
//!   - **1.2.1** if `x_{-1} in T_0^DD or T_0^IOD`: **1.2.1.1** SOCP with `x_{-1}` and target
//!     `T_sup` itself (`||L_sup'(Phi_j x + G_j u)|| <= 1 - r_{sup,j} a/h_d`, the age-aware
//!     tightening with the actual age `a = t - t_{x_{-1}} + tau_c_max` relative to the
//!     `T_sup` family's certified margin `h_d`); its fallback is `u = 0`, which condition
//!     (22) makes admissible for the untightened target. **1.2.1.2** `u_{-1}^C := u`.
//!   - **1.2.2** else resend `u_{-1}^C`.
//!   - before any measurement was used there is nothing to resend: no command is sent
//!     ([`Branch::S1_2_Idle`]); the actuator applies zero until its first command.
//! - **1.3** send `(u, t_u)`: [`ControllerOutcome::command`].
//!
//! # Stamps (decision)
//!
//! `t_u` is the stamp of the measurement the command was computed from (`t_x` in 1.1.3,
//! `t_{x_{-1}}` in 1.2.1.1 and 1.2.2). This is what makes the paper's comparison
//! `t_{x_p} > t_{u_{-1}^C}` of 1.1.3.3 meaningful, and it lets the actuator compute the
//! information age `t - t_u` of what it applies. Two commands computed from the same
//! measurement (1.1.3 then 1.2.1.1) share `t_u`; the controller therefore also reports
//! its issue time [`ControllerOutcome::issued_at`] (= `t`), which the byte-level API puts
//! in the header's sequence field; the actuator breaks stamp ties with it (see
//! [`crate::actuator`]). Without a sequence the actuator's rule is exactly the paper's
//! `t_u > t_{u_{-1}^R}`.
//!
//! # Selection rule and certification
//!
//! The paper's rule (IOD first, then DD), plus the explicit age checks of docs/theory.md
//! section 4. A command is **certified** only if every check passes; every failure is a
//! [`Reason`] in the outcome and is counted in [`ControllerCounters`]:
//! - the state was inside a stored set ([`Reason::OutsideSets`]);
//! - the SOCP returned its own iterate, re-checked against (27) in the original form
//!   (`Solved` or `AlmostSolved`, [`crate::socp::SocpStatus::is_accepted`];
//!   [`Reason::SolverFallback`] otherwise);
//! - the age is within the certified delay margin of the family used: `h_d`
//!   (`certified_delay_margin`) for `i > 0`, the terminal law's `delay_bound` for `i = 0`
//!   ([`Reason::AgeBeyondMargin`]);
//! - a DD command only while `tau <= tau_max` ([`Reason::DdAgeBeyondTauMax`]); an IOD
//!   command only while `tau < mati` ([`Reason::IodAgeAtMati`]);
//! - the design certified what the command relies on (`FamilySets::claims_certified`:
//!   `global` increment model, no marginal or empirical deterministic claim); a family
//!   with the `free` increment model never gives a certified command
//!   ([`Reason::ClaimNotCertified`]);
//! - 1.2.1.1 is certified by its age-aware tightening (only with the `global` increment
//!   model, see above): uncertified if the solver falls back or if `h_d = 0` while `a > 0`
//!   ([`Reason::NoTighteningScale`]);
//! - a 1.2.2 resend is certified only if the stored command was and the current age is
//!   still within the age the stored command was certified for
//!   ([`Reason::HeldUncertified`], [`Reason::AgeBeyondMargin`], and the DD/IOD checks).
use crate::auth::Authenticator;
use crate::codec::{
    decode, encode_command, stamp_age, stamp_newer, Command, DecodeError, EncodeOptions, Expect,
    Measurement, Packet, ScalarWidth,
};
use crate::design::{CoreDesign, Family, SetRef};
use crate::lookup::{locate, Membership};
use crate::outcome::{
    Arrivals, Branch, ControllerCounters, ControllerOutcome, LossCause, Reason, Reasons, Selection,
    SocpReport,
};
use crate::predict::{CommandRing, Compensation, Delivery, Nominal, PredictionSettings};
use crate::socp::{FallbackLaw, OnlineProblem, OnlineSolver, SocpSettings, Tightening};
use num_traits::Float;

mod predictive;
pub mod window;

/// What to do with a measurement that is not newer than `x_{-1}` (a reordered or
/// duplicated packet).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OlderArrivalPolicy {
    /// The paper: step 1.1 runs on it (a command is computed and sent with its older
    /// stamp) but 1.1.3.3 does not store it.
    #[default]
    Paper,
    /// Ignore it: the sample is treated as a data loss (step 1.2).
    Ignore,
}

/// Controller settings (builder). Defaults: the solver's defaults, the paper's handling of
/// older arrivals, f32 on the wire, the issue time sent as header sequence, and the
/// paper's scheme without delay compensation ([`Compensation::None`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerSettings<T> {
    pub socp: SocpSettings<T>,
    pub older_arrivals: OlderArrivalPolicy,
    /// Wire width of the commands ([`Controller::step_datagrams`] only).
    pub wire: ScalarWidth,
    /// Put [`ControllerOutcome::issued_at`] in the header sequence field (byte API only).
    pub send_seq: bool,
    /// The paper's scheme, or delay compensation by prediction ([`crate::predict`]).
    pub compensation: Compensation,
    /// Prediction settings (used with [`Compensation::Predict`]).
    pub prediction: PredictionSettings,
}

impl<T: Float> Default for ControllerSettings<T> {
    fn default() -> Self {
        ControllerSettings {
            socp: SocpSettings::new(),
            older_arrivals: OlderArrivalPolicy::Paper,
            wire: ScalarWidth::F32,
            send_seq: true,
            compensation: Compensation::None,
            prediction: PredictionSettings::default(),
        }
    }
}

impl<T: Float> ControllerSettings<T> {
    pub fn compensation(mut self, c: Compensation) -> Self {
        self.compensation = c;
        self
    }
    pub fn prediction(mut self, p: PredictionSettings) -> Self {
        self.prediction = p;
        self
    }
    pub fn socp(mut self, s: SocpSettings<T>) -> Self {
        self.socp = s;
        self
    }
    pub fn older_arrivals(mut self, p: OlderArrivalPolicy) -> Self {
        self.older_arrivals = p;
        self
    }
    pub fn wire(mut self, w: ScalarWidth) -> Self {
        self.wire = w;
        self
    }
    pub fn send_seq(mut self, on: bool) -> Self {
        self.send_seq = on;
        self
    }
}

/// Why a design cannot drive the controller (bad input, never a panic).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerError {
    /// A family holds no set.
    EmptyFamily(Family),
    /// `T_sup` names no stored set.
    BadTSup,
    /// The MATI is zero.
    ZeroMati,
    /// The prediction's nominal model names a vertex the design does not have.
    BadNominalModel,
    /// A solver setting is out of range.
    SocpSettings(crate::socp::SocpSettingsError),
    /// [`Compensation::Window`] is the countdown controller ([`window::WindowController`]).
    WindowMode,
}

impl core::fmt::Display for ControllerError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ControllerError::EmptyFamily(fam) => write!(f, "family {} has no set", fam.as_str()),
            ControllerError::BadTSup => f.write_str("t_sup names no stored set"),
            ControllerError::ZeroMati => f.write_str("the MATI is zero"),
            ControllerError::BadNominalModel => {
                f.write_str("the prediction model names a vertex the design does not have")
            }
            ControllerError::SocpSettings(e) => write!(f, "{e}"),
            ControllerError::WindowMode => f.write_str(
                "compensation \"window\" runs the countdown controller (controller::window), not this one",
            ),
        }
    }
}

/// The controller buffer of the paper (Section 2, "Actuator and Controller buffers"):
/// `x_{-1}`, its stamp (= `t_{u_{-1}^C}`) and `u_{-1}^C`, plus what certifies `u_{-1}^C`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Buffer<T, const NX: usize, const NU: usize> {
    /// `x_{-1}` (first `n` entries).
    pub x: [T; NX],
    /// `t_{x_{-1}}`, also `t_{u_{-1}^C}`.
    pub stamp: u32,
    /// `u_{-1}^C` (first `m` entries).
    pub u: [T; NU],
    /// Family the stored command was computed for (`None`: outside every set).
    pub family: Option<Family>,
    /// Largest information age for which `u_{-1}^C` is certified (`None`: uncertified).
    pub certified_to_age: Option<u32>,
    /// Predictive mode: the applied-input report that came with `x_{-1}`.
    pub applied: Option<u32>,
}

/// The NCS-MPC controller: buffer, online solver (settings + workspace) and counters.
#[derive(Clone, Debug)]
pub struct Controller<T, const NX: usize, const NU: usize, const NV: usize> {
    settings: ControllerSettings<T>,
    solver: OnlineSolver<T, NX, NU, NV>,
    buffer: Option<Buffer<T, NX, NU>>,
    counters: ControllerCounters,
    n: usize,
    m: usize,
    /// Predictive mode: the commands issued in the last [`crate::predict::RING`] samples.
    ring: CommandRing<T, NU>,
    /// Predictive mode: the nominal model.
    nominal: Nominal<T, NX, NU>,
    /// Predictive mode, [`crate::predict::Delivery::LastSeen`]: the last C->A lag seen.
    lag: u32,
}

/// The result of computing one command.
struct Computed<T, const NU: usize> {
    u: [T; NU],
    reasons: Reasons,
    socp: Option<SocpReport>,
    family: Option<Family>,
    certified_to_age: Option<u32>,
}

impl<T: Float, const NX: usize, const NU: usize, const NV: usize> Controller<T, NX, NU, NV> {
    /// A controller for `design` (checked: both families non-empty, `T_sup` stored,
    /// `mati > 0`).
    pub fn new<const NS: usize>(
        design: &CoreDesign<T, NX, NU, NV, NS>,
        settings: ControllerSettings<T>,
    ) -> Result<Self, ControllerError> {
        for f in [Family::Dd, Family::Iod] {
            if design.family(f).is_empty() {
                return Err(ControllerError::EmptyFamily(f));
            }
        }
        if !design.has_set(design.t_sup) {
            return Err(ControllerError::BadTSup);
        }
        if design.mati == 0 {
            return Err(ControllerError::ZeroMati);
        }
        if settings.compensation == Compensation::Window {
            return Err(ControllerError::WindowMode);
        }
        let nominal = Nominal::from_design(design, settings.prediction.model)
            .ok_or(ControllerError::BadNominalModel)?;
        Ok(Controller {
            settings,
            solver: OnlineSolver::try_new(settings.socp).map_err(ControllerError::SocpSettings)?,
            buffer: None,
            counters: ControllerCounters::default(),
            n: design.n(),
            m: design.m(),
            ring: CommandRing::default(),
            nominal,
            lag: match settings.prediction.delivery {
                Delivery::Playback(d) => d,
                Delivery::LastSeen => design.tau_c_max,
            },
        })
    }

    /// Bytes of the controller state (buffer, solver workspace, settings, counters):
    /// `size_of::<Self>()`. The stored design is separate
    /// ([`CoreDesign::storage_bytes`]).
    pub const fn state_bytes() -> usize {
        core::mem::size_of::<Self>()
    }

    /// Bytes of the paper's controller buffer alone (`x_{-1}`, `u_{-1}^C`, stamp, and the
    /// certification record).
    pub const fn buffer_bytes() -> usize {
        core::mem::size_of::<Option<Buffer<T, NX, NU>>>()
    }

    /// The buffer (`None` until the first measurement is used).
    pub fn buffer(&self) -> Option<&Buffer<T, NX, NU>> {
        self.buffer.as_ref()
    }

    /// Cumulative counters.
    pub fn counters(&self) -> &ControllerCounters {
        &self.counters
    }

    /// Settings.
    pub fn settings(&self) -> &ControllerSettings<T> {
        &self.settings
    }

    /// One controller sample at time `t` with the measurements that arrived since the
    /// previous sample (any order, possibly duplicated or stale).
    pub fn step<const NS: usize, I>(
        &mut self,
        d: &CoreDesign<T, NX, NU, NV, NS>,
        t: u32,
        arrivals: I,
    ) -> ControllerOutcome<T, NU>
    where
        I: IntoIterator<Item = Measurement<T, NX>>,
    {
        let mut arr = Arrivals::default();
        let newest = self.newest(t, arrivals, &mut arr);
        self.run(d, t, newest, arr)
    }

    /// [`Controller::step`] on raw datagrams: decodes each (counting rejections by
    /// reason), steps, and encodes the command into `out` (step 1.3). Returns the outcome
    /// and the number of bytes written (0: nothing to send, or `out` too small, which is
    /// counted as [`Reason::NoCommand`]).
    pub fn step_datagrams<const NS: usize, B: AsRef<[u8]>, A: Authenticator + ?Sized>(
        &mut self,
        d: &CoreDesign<T, NX, NU, NV, NS>,
        t: u32,
        datagrams: &[B],
        auth: &A,
        out: &mut [u8],
    ) -> (ControllerOutcome<T, NU>, usize) {
        let expect = Expect::measurement(self.n);
        let mut rejects = [0u32; DecodeError::ALL.len()];
        let iter = datagrams.iter().filter_map(|b| {
            match decode::<T, NX, NU, A>(b.as_ref(), &expect, auth) {
                Ok(Packet::Measurement(m)) => Some(m),
                Ok(Packet::Command(_)) => None, // excluded by `expect`
                Err(e) => {
                    rejects[e.index()] += 1;
                    None
                }
            }
        });
        // Select the newest while decoding (no buffer of packets is needed).
        let mut arr = Arrivals::default();
        let stored = self.buffer.as_ref().map(|b| b.stamp);
        let newest = newest_of(t, self.n, stored, iter, &mut arr);
        for (c, r) in self.counters.decode_rejects.iter_mut().zip(rejects) {
            *c += r as u64;
            arr.undecodable += r;
        }
        arr.decode_rejects = rejects;
        self.count_arrivals(&arr);
        let mut o = self.run(d, t, newest, arr);
        let mut len = 0;
        if let Some(cmd) = o.command {
            let opts = EncodeOptions::default()
                .width(self.settings.wire)
                .seq(self.settings.send_seq.then_some(o.issued_at));
            match encode_command(&cmd, &opts, auth, out) {
                Ok(l) => len = l,
                Err(_) => {
                    // Nothing is sent (e.g. `out` too small): say so in the outcome.
                    o.command = None;
                    o.reasons.insert(Reason::NoCommand);
                    o.certified = false;
                }
            }
        }
        (o, len)
    }

    fn newest<I: IntoIterator<Item = Measurement<T, NX>>>(
        &mut self,
        t: u32,
        arrivals: I,
        arr: &mut Arrivals,
    ) -> Option<Measurement<T, NX>> {
        let stored = self.buffer.as_ref().map(|b| b.stamp);
        let newest = newest_of(t, self.n, stored, arrivals, arr);
        self.count_arrivals(arr);
        newest
    }

    fn count_arrivals(&mut self, a: &Arrivals) {
        let c = &mut self.counters;
        c.received += a.received as u64;
        c.superseded += a.superseded as u64;
        c.duplicates += a.duplicates as u64;
        c.older_than_buffer += a.older_than_buffer as u64;
        c.future += a.future as u64;
        c.bad_dimension += a.bad_dimension as u64;
    }

    fn run<const NS: usize>(
        &mut self,
        d: &CoreDesign<T, NX, NU, NV, NS>,
        t: u32,
        newest: Option<Measurement<T, NX>>,
        arr: Arrivals,
    ) -> ControllerOutcome<T, NU> {
        let mut o = ControllerOutcome {
            branch: Branch::S1_2_Idle,
            loss: None,
            selection: Selection::None,
            age: None,
            certified: false,
            reasons: Reasons::NONE,
            socp: None,
            buffer_updated: false,
            command: None,
            issued_at: t,
            arrivals: arr,
            performance: None,
        };
        if !self.usable(d) {
            // Not the design of `new` (or a broken one): never index into it.
            o.reasons.insert(Reason::DesignMismatch);
            o.reasons.insert(Reason::NoCommand);
            self.count_outcome(&o);
            return o;
        }
        if self.settings.compensation == Compensation::Predict {
            self.predictive(d, t, newest, &mut o);
            return self.finish(o);
        }
        let mut fresh = newest;
        if let (Some(meas), Some(b)) = (fresh, self.buffer.as_ref()) {
            if !stamp_newer(meas.stamp, b.stamp)
                && self.settings.older_arrivals == OlderArrivalPolicy::Ignore
            {
                fresh = None;
            }
        }
        match fresh {
            // Step 1.1: a packet (x_p, t_x) arrived.
            Some(meas) => {
                // Step 1.1.1: tau = tau_m + tau_c_max, tau_m = t - t_x (paper (5)).
                let tau_m = stamp_age(t, meas.stamp).unwrap_or(0);
                let tau = tau_m.saturating_add(d.tau_c_max);
                if tau >= d.mati {
                    // Step 1.1.2: tau >= mati, the measurement counts as lost: goto 1.2.1.
                    o.loss = Some(LossCause::StaleAtMati);
                    self.counters.stale_at_mati += 1;
                    self.data_loss(d, t, &mut o);
                } else {
                    // Step 1.1.3: compute from the fresh measurement.
                    self.fresh(d, &meas, tau, &mut o);
                }
            }
            // Step 1.2: data loss, no packet arrived.
            None => {
                o.loss = Some(LossCause::NoPacket);
                self.data_loss(d, t, &mut o);
            }
        }
        self.finish(o)
    }

    /// Certification flag, `NoCommand`, counters.
    fn finish(&mut self, mut o: ControllerOutcome<T, NU>) -> ControllerOutcome<T, NU> {
        o.certified = o.command.is_some() && o.reasons.is_empty();
        if o.command.is_none() {
            o.reasons.insert(Reason::NoCommand);
        }
        self.count_outcome(&o);
        o
    }

    /// Whether `d` can drive this controller (same `n`, `m`; both families non-empty;
    /// `T_sup` stored; `mati > 0`).
    fn usable<const NS: usize>(&self, d: &CoreDesign<T, NX, NU, NV, NS>) -> bool {
        d.n() == self.n
            && d.m() == self.m
            && !d.family(Family::Dd).is_empty()
            && !d.family(Family::Iod).is_empty()
            && d.has_set(d.t_sup)
            && d.mati > 0
    }

    /// Step 1.1.3 on a measurement with age `tau < mati`.
    fn fresh<const NS: usize>(
        &mut self,
        d: &CoreDesign<T, NX, NU, NV, NS>,
        meas: &Measurement<T, NX>,
        tau: u32,
        o: &mut ControllerOutcome<T, NU>,
    ) {
        let x = meas.x();
        let loc = locate(d, x);
        let c = match (loc.iod, loc.dd) {
            // Step 1.1.3.1: i(t) = min{i : x_p in T_i^IOD} exists.
            (Membership::In(i), _) => {
                o.branch = if i == 0 {
                    Branch::S1_1_3_1a
                } else {
                    Branch::S1_1_3_1b
                };
                o.selection = Selection::In(SetRef {
                    family: Family::Iod,
                    index: i,
                });
                self.in_family(d, Family::Iod, i, x, tau)
            }
            // Step 1.1.3.2: else i(t) = min{i : x_p in T_i^DD}.
            (Membership::Outside, Membership::In(i)) => {
                o.branch = if i == 0 {
                    Branch::S1_1_3_2a
                } else {
                    Branch::S1_1_3_2b
                };
                o.selection = Selection::In(SetRef {
                    family: Family::Dd,
                    index: i,
                });
                self.in_family(d, Family::Dd, i, x, tau)
            }
            // Outside every stored set (the paper is silent).
            (Membership::Outside, Membership::Outside) => {
                o.branch = Branch::S1_1_3_Outside;
                o.selection = Selection::Outside;
                self.outside(d, x)
            }
        };
        o.age = Some(tau);
        o.reasons = c.reasons;
        o.socp = c.socp;
        o.command = Command::new(meas.stamp, &c.u[..self.m]).ok();
        // Step 1.1.3.3: if t_x > t_{u_{-1}^C} then x_{-1} := x_p, u_{-1}^C := u(t); the
        // stamp of x_{-1} is kept as t_{u_{-1}^C}.
        let newer = match &self.buffer {
            None => true,
            Some(b) => stamp_newer(meas.stamp, b.stamp),
        };
        if newer {
            let mut xs = [T::zero(); NX];
            xs[..self.n].copy_from_slice(x);
            self.buffer = Some(Buffer {
                x: xs,
                stamp: meas.stamp,
                u: c.u,
                family: c.family,
                certified_to_age: if c.reasons.is_empty() {
                    c.certified_to_age
                } else {
                    None
                },
                applied: meas.applied,
            });
            o.buffer_updated = true;
            self.counters.buffer_updates += 1;
        } else {
            self.counters.buffer_refusals += 1;
        }
    }

    /// Steps 1.1.3.1 / 1.1.3.2 a- and b- in `family`, state in `T_i`, age `tau`.
    fn in_family<const NS: usize>(
        &mut self,
        d: &CoreDesign<T, NX, NU, NV, NS>,
        family: Family,
        i: usize,
        x: &[T],
        tau: u32,
    ) -> Computed<T, NU> {
        let fam = d.family(family);
        let (u, socp, mut reasons) = self.solve_in(d, family, i, x);
        // Age checks (docs/theory.md §6, "Online phase").
        let margin = if i == 0 {
            fam.delay_bound
        } else {
            fam.certified_delay_margin
        };
        let limit = family_age_limit(d, family);
        reasons = reasons.union(age_reasons(family, tau, margin, d.tau_max, d.mati));
        Computed {
            u,
            reasons,
            socp,
            family: Some(family),
            certified_to_age: Some(margin.min(limit)),
        }
    }

    /// a- `u = K_0 x` (`i = 0`) or b- the SOCP (26)-(27) with target `T_{i-1}` of the same
    /// family; reasons: only [`Reason::SolverFallback`].
    fn solve_in<const NS: usize>(
        &mut self,
        d: &CoreDesign<T, NX, NU, NV, NS>,
        family: Family,
        i: usize,
        x: &[T],
    ) -> ([T; NU], Option<SocpReport>, Reasons) {
        let mut reasons = Reasons::NONE;
        // Certified only by a claim the design certified (docs/online.md, "The selection rule and certification").
        if !d.family(family).claims_certified {
            reasons.insert(Reason::ClaimNotCertified);
        }
        if i == 0 {
            // a-: u = K_0 x (K_0 T_0 ⊂ U by design; projection guards round-off).
            let mut u = d.gain_input(family, 0, x);
            d.project_input(&mut u);
            return (u, None, reasons);
        }
        // b-: solve (26)-(27) with target T_{i-1} of the same family.
        let p = OnlineProblem::new(family, i - 1, x);
        let sol = self.solver.solve(d, &p);
        if sol.status.used_fallback() {
            reasons.insert(Reason::SolverFallback);
        }
        let socp = Some(SocpReport {
            status: sol.status,
            iterations: sol.iterations,
            target: SetRef {
                family,
                index: i - 1,
            },
            s: sol.s.to_f64().unwrap_or(f64::NAN),
        });
        (sol.u, socp, reasons)
    }

    /// Outside every set: the SOCP without hard radius rows, target the largest set of
    /// the family whose largest set is nearest. Always feasible, uncertified.
    fn outside<const NS: usize>(
        &mut self,
        d: &CoreDesign<T, NX, NU, NV, NS>,
        x: &[T],
    ) -> Computed<T, NU> {
        let last = |f: Family| d.family(f).len() - 1;
        let (ld, li) = (
            d.level(Family::Dd, last(Family::Dd), x),
            d.level(Family::Iod, last(Family::Iod), x),
        );
        let family = if li <= ld { Family::Iod } else { Family::Dd };
        let target = last(family);
        let p = OnlineProblem::new(family, target, x)
            .with_tightening(Tightening::Unconstrained)
            .with_fallback(FallbackLaw::Gain(SetRef {
                family,
                index: target,
            }));
        let sol = self.solver.solve(d, &p);
        let mut reasons = Reasons::from(Reason::OutsideSets);
        if sol.status.used_fallback() {
            reasons.insert(Reason::SolverFallback);
        }
        Computed {
            u: sol.u,
            reasons,
            socp: Some(SocpReport {
                status: sol.status,
                iterations: sol.iterations,
                target: SetRef {
                    family,
                    index: target,
                },
                s: sol.s.to_f64().unwrap_or(f64::NAN),
            }),
            family: None,
            certified_to_age: None,
        }
    }

    /// Step 1.2 (data loss): 1.2.1 / 1.2.2, or idle before any measurement.
    fn data_loss<const NS: usize>(
        &mut self,
        d: &CoreDesign<T, NX, NU, NV, NS>,
        t: u32,
        o: &mut ControllerOutcome<T, NU>,
    ) {
        let Some(b) = self.buffer else {
            // No measurement was ever used: nothing to resend (the paper is silent).
            o.branch = Branch::S1_2_Idle;
            return;
        };
        let a = stamp_age(t, b.stamp)
            .unwrap_or(0)
            .saturating_add(d.tau_c_max);
        o.age = Some(a);
        let x = &b.x[..self.n];
        let in0 = [Family::Iod, Family::Dd]
            .into_iter()
            .find(|f| d.contains(*f, 0, x));
        if let Some(f0) = in0 {
            // Step 1.2.1: x_{-1} in T_0^DD or T_0^IOD.
            // Step 1.2.1.1: solve (26)-(27) with x_{-1} and target T_sup, age-aware
            // tightening c_j = 1 - r_{sup,j} a / h_d (docs/theory.md §6, "Online phase").
            o.branch = Branch::S1_2_1_1;
            o.selection = Selection::In(SetRef {
                family: f0,
                index: 0,
            });
            let sup = d.t_sup;
            let h_d = d.family(sup.family).certified_delay_margin;
            let mut reasons = Reasons::NONE;
            if !d.family(sup.family).claims_certified {
                reasons.insert(Reason::ClaimNotCertified);
            }
            let tightening = if h_d > 0 {
                let scale =
                    T::from(a).unwrap_or_else(T::infinity) / T::from(h_d).unwrap_or_else(T::one);
                Tightening::AgeScaled(scale)
            } else {
                if a > 0 {
                    reasons.insert(Reason::NoTighteningScale);
                }
                Tightening::Design
            };
            let p = OnlineProblem::new(sup.family, sup.index, x)
                .with_tightening(tightening)
                .with_fallback(FallbackLaw::Input([T::zero(); NU]));
            let sol = self.solver.solve(d, &p);
            if sol.status.used_fallback() {
                reasons.insert(Reason::SolverFallback);
            }
            o.socp = Some(SocpReport {
                status: sol.status,
                iterations: sol.iterations,
                target: sup,
                s: sol.s.to_f64().unwrap_or(f64::NAN),
            });
            o.reasons = reasons;
            o.command = Command::new(b.stamp, &sol.u[..self.m]).ok();
            // Step 1.2.1.2: u_{-1}^C := u(t) (x_{-1} and its stamp are kept).
            self.buffer = Some(Buffer {
                u: sol.u,
                family: Some(sup.family),
                certified_to_age: if reasons.is_empty() { Some(a) } else { None },
                ..b
            });
            o.buffer_updated = true;
            self.counters.buffer_updates += 1;
        } else {
            // Step 1.2.2: else u(t) = u_{-1}^C (resend).
            o.branch = Branch::S1_2_2;
            let mut reasons = Reasons::NONE;
            match (b.certified_to_age, b.family) {
                (Some(lim), Some(f)) => {
                    reasons = age_reasons(f, a, lim, d.tau_max, d.mati);
                }
                _ => reasons.insert(Reason::HeldUncertified),
            }
            o.reasons = reasons;
            o.command = Command::new(b.stamp, &b.u[..self.m]).ok();
        }
    }

    fn count_outcome(&mut self, o: &ControllerOutcome<T, NU>) {
        let c = &mut self.counters;
        c.steps += 1;
        c.branches[o.branch.index()] += 1;
        if o.command.is_some() {
            if o.certified {
                c.certified += 1;
            } else {
                c.uncertified += 1;
            }
        }
        for r in o.reasons.iter() {
            c.reasons[r.index()] += 1;
        }
        if let Some(s) = &o.socp {
            c.solves += 1;
            c.solver_iterations += s.iterations as u64;
        }
    }
}

/// Largest age a command of `family` may have (docs/theory.md §6, "Online phase"): DD `tau_max`,
/// IOD `mati - 1`.
fn family_age_limit<T, const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
    d: &CoreDesign<T, NX, NU, NV, NS>,
    family: Family,
) -> u32 {
    match family {
        Family::Dd => d.tau_max,
        Family::Iod => d.mati.saturating_sub(1),
    }
}

/// The age checks of a command of `family` with age `a`, certified up to age `margin`.
fn age_reasons(family: Family, a: u32, margin: u32, tau_max: u32, mati: u32) -> Reasons {
    let mut r = Reasons::NONE;
    if a > margin {
        r.insert(Reason::AgeBeyondMargin);
    }
    match family {
        Family::Dd if a > tau_max => r.insert(Reason::DdAgeBeyondTauMax),
        Family::Iod if a >= mati => r.insert(Reason::IodAgeAtMati),
        _ => {}
    }
    r
}

/// Step 1.1 selection: the newest valid arrival by stamp; counts the rest.
fn newest_of<T: Float, const NX: usize, I: IntoIterator<Item = Measurement<T, NX>>>(
    t: u32,
    n: usize,
    stored: Option<u32>,
    arrivals: I,
    arr: &mut Arrivals,
) -> Option<Measurement<T, NX>> {
    let mut best: Option<Measurement<T, NX>> = None;
    for m in arrivals {
        arr.received += 1;
        if m.dim() != n {
            arr.bad_dimension += 1;
            continue;
        }
        if stamp_age(t, m.stamp).is_none() {
            arr.future += 1;
            continue;
        }
        match &best {
            None => best = Some(m),
            Some(b) if stamp_newer(m.stamp, b.stamp) => {
                arr.superseded += 1;
                best = Some(m);
            }
            Some(b) if m.stamp == b.stamp => arr.duplicates += 1,
            Some(_) => arr.superseded += 1,
        }
    }
    if let (Some(b), Some(s)) = (&best, stored) {
        if b.stamp == s {
            arr.duplicates += 1;
        } else if !stamp_newer(b.stamp, s) {
            arr.older_than_buffer += 1;
        }
    }
    best
}
