//! What each step of the state machines did: outcomes are values, not errors.
//!
//! - [`ControllerOutcome`]: returned by [`crate::controller::Controller::step`]: the
//!   [`Branch`] of the paper's CONTROLLER SIDE that produced the command, the set selected,
//!   whether the command is certified and, if not, every [`Reasons`] why, the SOCP status,
//!   and the per-step packet counts ([`Arrivals`]).
//! - [`ActuatorOutcome`]: returned by [`crate::actuator::Actuator::step`].
//! - [`ControllerCounters`] / [`ActuatorCounters`]: cumulative counters kept by the
//!   state machines (every violation and every rejected or superseded packet is counted).
use crate::codec::{Command, DecodeError};
use crate::design::{Family, SetRef};
use crate::socp::SocpStatus;

/// The branch of the NCS-MPC-Algorithm (CONTROLLER SIDE) that produced the command.
#[allow(non_camel_case_types)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Branch {
    /// 1.1.3.1 a-: `x in T_0^IOD`, `u = K_IOD x`.
    S1_1_3_1a,
    /// 1.1.3.1 b-: `x in T_i^IOD`, `i > 0`: SOCP (26)-(27) with target `T_{i-1}^IOD`.
    S1_1_3_1b,
    /// 1.1.3.2 a-: `x in T_0^DD` (and in no IOD set), `u = K_DD x`.
    S1_1_3_2a,
    /// 1.1.3.2 b-: `x in T_i^DD`, `i > 0`: SOCP (26)-(27) with target `T_{i-1}^DD`.
    S1_1_3_2b,
    /// 1.1.3, outside every stored set (the paper is silent): the SOCP without the hard
    /// radius constraints, targeting the largest set of the family whose largest set is
    /// nearest (smallest `x'P_N x`). Always feasible, never certified.
    S1_1_3_Outside,
    /// 1.2.1.1: data loss, `x_{-1} in T_0^DD or T_0^IOD`: SOCP with `x_{-1}`, target
    /// `T_sup`, age-aware tightening (docs/theory.md §6, "Online phase").
    S1_2_1_1,
    /// 1.2.2: data loss, resend `u_{-1}^C`.
    S1_2_2,
    /// 1.2 before any measurement was ever used: nothing to send (the paper is silent;
    /// the actuator applies zero until its first command).
    S1_2_Idle,
    /// Predictive mode (`docs/theory.md` §8, "Delay compensation"), a newer measurement
    /// arrived: `x_hat` predicted from it with the applied inputs, then the set lookup
    /// and the SOCP (26)-(27) on `x_hat`.
    P_Fresh,
    /// Predictive mode, data loss: `x_hat` predicted further from the newest measurement.
    P_Predict,
    /// Predictive mode, the prediction age exceeds the horizon the command record covers:
    /// `u_{-1}^C` is resent (uncertified).
    P_Hold,
}

impl Branch {
    /// Number of variants (size of per-branch counters).
    pub const COUNT: usize = 11;
    /// Every variant, in declaration order.
    pub const ALL: [Branch; Branch::COUNT] = [
        Branch::S1_1_3_1a,
        Branch::S1_1_3_1b,
        Branch::S1_1_3_2a,
        Branch::S1_1_3_2b,
        Branch::S1_1_3_Outside,
        Branch::S1_2_1_1,
        Branch::S1_2_2,
        Branch::S1_2_Idle,
        Branch::P_Fresh,
        Branch::P_Predict,
        Branch::P_Hold,
    ];
    /// Position in [`Branch::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }
    /// The step number as printed in the paper, e.g. `"1.1.3.1a"`, `"1.2.1.1"`;
    /// `"1.1.3.outside"` and `"1.2.idle"` for the two cases the paper leaves open.
    pub const fn step_label(&self) -> &'static str {
        match self {
            Branch::S1_1_3_1a => "1.1.3.1a",
            Branch::S1_1_3_1b => "1.1.3.1b",
            Branch::S1_1_3_2a => "1.1.3.2a",
            Branch::S1_1_3_2b => "1.1.3.2b",
            Branch::S1_1_3_Outside => "1.1.3.outside",
            Branch::S1_2_1_1 => "1.2.1.1",
            Branch::S1_2_2 => "1.2.2",
            Branch::S1_2_Idle => "1.2.idle",
            Branch::P_Fresh => "p.fresh",
            Branch::P_Predict => "p.predict",
            Branch::P_Hold => "p.hold",
        }
    }
    /// Whether the branch computed from a fresh measurement (step 1.1.3).
    pub const fn is_fresh(&self) -> bool {
        matches!(
            self,
            Branch::S1_1_3_1a
                | Branch::S1_1_3_1b
                | Branch::S1_1_3_2a
                | Branch::S1_1_3_2b
                | Branch::S1_1_3_Outside
                | Branch::P_Fresh
        )
    }
}

/// Why the controller went to step 1.2.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LossCause {
    /// No usable packet arrived in this sample (1.2).
    NoPacket,
    /// A packet arrived but `tau >= mati` (1.1.2, goto 1.2.1).
    StaleAtMati,
}

/// A set of reasons why a command is not certified (a tiny bit set, `no_std`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Reasons(u16);

/// One reason a command is not certified.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Reason {
    /// The information age exceeds the certified delay margin of the family used
    /// (`h_d` of the sequence for `i > 0`, the terminal law's delay bound for `i = 0`).
    AgeBeyondMargin = 0,
    /// A DD command with age `tau > tau_max` (docs/theory.md §6, "Online phase" selection rule).
    DdAgeBeyondTauMax = 1,
    /// An IOD command with age `tau >= mati`.
    IodAgeAtMati = 2,
    /// The state (or `x_{-1}`) lies outside every stored set.
    OutsideSets = 3,
    /// The SOCP did not return its own iterate (status neither `Solved` nor
    /// `AlmostSolved`); its fallback was sent.
    SolverFallback = 4,
    /// 1.2.2 resent a command that was itself not certified.
    HeldUncertified = 5,
    /// No command (1.2 before any measurement).
    NoCommand = 6,
    /// Age-aware tightening impossible: the family's certified margin `h_d` is 0 while
    /// the age is positive (radii cannot be rescaled).
    NoTighteningScale = 7,
    /// The design passed to the step is not usable with this controller (dimensions
    /// differ from the design given to `Controller::new`, a family is empty, or `T_sup`
    /// is not stored): nothing is computed or sent.
    DesignMismatch = 8,
    /// Predictive command with a positive prediction age, but the design carries no
    /// prediction-error bound.
    NoPredictionBound = 9,
    /// Predictive command with a positive prediction age, but the controller cannot know
    /// the applied inputs exactly (no fixed playback at the actuator).
    AppliedInputsUnknown = 10,
    /// Predictive command whose nominal model is not the one the design's
    /// prediction-error bound was computed for (the vertex mean).
    PredictionModelUncertified = 11,
    /// Predictive command that violates the one-step condition tightened for its
    /// prediction age: `||L_k'(Phi_j x_hat + G_j u)|| + a rho_{k,j} > 1` for some `j`.
    PredictionTightening = 12,
    /// The prediction age exceeds the design's bound (`a_max`) or the command record.
    PredictionBeyondHorizon = 13,
    /// The offline design did not certify the claims this command relies on: the
    /// family's increment model is `free` (heuristic), or one of its claims (or (21)-(22)
    /// for the loss branch) is only marginal or empirical (`FamilySets::claims_certified`).
    ClaimNotCertified = 14,
}

impl Reason {
    /// Number of reasons.
    pub const COUNT: usize = 15;
    /// Every reason, in declaration order.
    pub const ALL: [Reason; Reason::COUNT] = [
        Reason::AgeBeyondMargin,
        Reason::DdAgeBeyondTauMax,
        Reason::IodAgeAtMati,
        Reason::OutsideSets,
        Reason::SolverFallback,
        Reason::HeldUncertified,
        Reason::NoCommand,
        Reason::NoTighteningScale,
        Reason::DesignMismatch,
        Reason::NoPredictionBound,
        Reason::AppliedInputsUnknown,
        Reason::PredictionModelUncertified,
        Reason::PredictionTightening,
        Reason::PredictionBeyondHorizon,
        Reason::ClaimNotCertified,
    ];
    /// Position in [`Reason::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }
    /// A stable snake_case label.
    pub const fn as_str(self) -> &'static str {
        match self {
            Reason::AgeBeyondMargin => "age_beyond_margin",
            Reason::DdAgeBeyondTauMax => "dd_age_beyond_tau_max",
            Reason::IodAgeAtMati => "iod_age_at_mati",
            Reason::OutsideSets => "outside_sets",
            Reason::SolverFallback => "solver_fallback",
            Reason::HeldUncertified => "held_uncertified",
            Reason::NoCommand => "no_command",
            Reason::NoTighteningScale => "no_tightening_scale",
            Reason::DesignMismatch => "design_mismatch",
            Reason::NoPredictionBound => "no_prediction_bound",
            Reason::AppliedInputsUnknown => "applied_inputs_unknown",
            Reason::PredictionModelUncertified => "prediction_model_uncertified",
            Reason::PredictionTightening => "prediction_tightening",
            Reason::PredictionBeyondHorizon => "prediction_beyond_horizon",
            Reason::ClaimNotCertified => "claim_not_certified",
        }
    }
}

impl Reasons {
    /// No reason: certified.
    pub const NONE: Reasons = Reasons(0);
    /// Add `r`.
    pub fn insert(&mut self, r: Reason) {
        self.0 |= 1 << (r as u16);
    }
    /// Whether `r` is present.
    pub const fn contains(&self, r: Reason) -> bool {
        self.0 & (1 << (r as u16)) != 0
    }
    /// Whether there is no reason at all.
    pub const fn is_empty(&self) -> bool {
        self.0 == 0
    }
    /// Union.
    pub const fn union(self, o: Reasons) -> Reasons {
        Reasons(self.0 | o.0)
    }
    /// The reasons present, in declaration order.
    pub fn iter(&self) -> impl Iterator<Item = Reason> + '_ {
        Reason::ALL.into_iter().filter(move |r| self.contains(*r))
    }
    /// Raw bits (bit `k` = `Reason::ALL[k]`).
    pub const fn bits(&self) -> u16 {
        self.0
    }
}

impl From<Reason> for Reasons {
    fn from(r: Reason) -> Self {
        let mut s = Reasons::NONE;
        s.insert(r);
        s
    }
}

/// Which set the step selected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Selection {
    /// The state (or `x_{-1}`) lies in `T_i^F`, `i` minimal (step 1.1.3 / 1.2.1).
    In(SetRef),
    /// Outside every stored set of both families.
    Outside,
    /// No state was examined (1.2.2 resend, idle).
    None,
}

impl Selection {
    /// Family of the selected set.
    pub fn family(&self) -> Option<Family> {
        match self {
            Selection::In(r) => Some(r.family),
            _ => None,
        }
    }
    /// Index of the selected set.
    pub fn index(&self) -> Option<usize> {
        match self {
            Selection::In(r) => Some(r.index),
            _ => None,
        }
    }
}

/// What the SOCP (paper (25)-(27)) reported, when it ran.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SocpReport {
    pub status: SocpStatus,
    pub iterations: u32,
    /// Target set of the solve (`T_{i-1}`, `T_sup`, or the largest set when outside).
    pub target: SetRef,
    /// Optimal `s = max_j ||L'(Phi_j x + G_j u)||` as `f64` (its square is (25)).
    pub s: f64,
}

/// Per-step counts of the measurement packets handed to the controller.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Arrivals {
    /// Decoded measurements handed to this step.
    pub received: u32,
    /// Older than the newest of the same sample, hence not used (step 1.1: newest by
    /// stamp).
    pub superseded: u32,
    /// Same stamp as the newest of the sample or as `x_{-1}` (duplicates).
    pub duplicates: u32,
    /// The newest arrival is older than `x_{-1}` (reordered); 1.1.3 still runs on it as
    /// in the paper but 1.1.3.3 does not store it (unless the policy drops it).
    pub older_than_buffer: u32,
    /// Stamps ahead of the controller's clock (clock-sync fault), rejected.
    pub future: u32,
    /// Wrong dimension, rejected.
    pub bad_dimension: u32,
    /// Datagrams the codec rejected (only via the byte-level API).
    pub undecodable: u32,
    /// `undecodable` by reason, per [`DecodeError::ALL`].
    pub decode_rejects: [u32; DecodeError::ALL.len()],
}

impl Arrivals {
    /// Every rejected packet of this step by reason label (non-zero counts only):
    /// the codec's [`DecodeError::as_str`] labels, `"future_stamp"` and `"bad_dimension"`.
    pub fn rejections(&self) -> impl Iterator<Item = (&'static str, u32)> + '_ {
        rejections(&self.decode_rejects, self.future, self.bad_dimension)
    }
}

fn rejections<'a>(
    decode: &'a [u32; DecodeError::ALL.len()],
    future: u32,
    bad_dimension: u32,
) -> impl Iterator<Item = (&'static str, u32)> + 'a {
    DecodeError::ALL
        .iter()
        .map(move |e| (e.as_str(), decode[e.index()]))
        .chain([("future_stamp", future), ("bad_dimension", bad_dimension)])
        .filter(|(_, n)| *n > 0)
}

/// What one controller sample did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerOutcome<T, const NU: usize> {
    /// The step of the algorithm that produced the command.
    pub branch: Branch,
    /// Set if the controller went to 1.2 (no packet, or 1.1.2).
    pub loss: Option<LossCause>,
    /// Set selected for the state used (`x_p` in 1.1.3, `x_{-1}` in 1.2.1).
    pub selection: Selection,
    /// Information age `tau = (t - t_x) + tau_c_max` of the measurement the command was
    /// computed from (paper (5)); `None` when no command.
    pub age: Option<u32>,
    /// Whether the command is certified (empty `reasons`).
    pub certified: bool,
    /// Every reason the command is not certified.
    pub reasons: Reasons,
    /// The SOCP report when (26)-(27) ran in this step.
    pub socp: Option<SocpReport>,
    /// 1.1.3.3 or 1.2.1.2 updated the buffer (`x_{-1}`, `u_{-1}^C`).
    pub buffer_updated: bool,
    /// The command to send in step 1.3 (`None`: send nothing). Its stamp `t_u` is the
    /// stamp of the measurement it was computed from.
    pub command: Option<Command<T, NU>>,
    /// The sample `t` at which the command was issued; sent as header sequence so that
    /// the actuator can order two commands with the same `t_u`.
    pub issued_at: u32,
    /// Packet counts of this step.
    pub arrivals: Arrivals,
    /// In `T_0` with a performance gain (predictive mode): the share `theta` in `[0, 1]`
    /// of `K_p x` in the command `K_0 x + theta (K_p x - K_0 x)` (docs/theory.md §8, "Delay
    /// compensation", paragraph "The performance gain in T_0"); `None` otherwise.
    pub performance: Option<T>,
}

/// Cumulative controller counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ControllerCounters {
    pub steps: u64,
    /// Per [`Branch::ALL`].
    pub branches: [u64; Branch::COUNT],
    /// Samples where 1.1.2 fired (`tau >= mati`).
    pub stale_at_mati: u64,
    pub certified: u64,
    pub uncertified: u64,
    /// Per [`Reason::ALL`]: every violation counted.
    pub reasons: [u64; Reason::COUNT],
    /// SOCP solves and their total iterations.
    pub solves: u64,
    pub solver_iterations: u64,
    /// 1.1.3.3 / 1.2.1.2 buffer updates, and 1.1.3.3 refusals (older stamp).
    pub buffer_updates: u64,
    pub buffer_refusals: u64,
    /// Packet totals.
    pub received: u64,
    pub superseded: u64,
    pub duplicates: u64,
    pub older_than_buffer: u64,
    pub future: u64,
    pub bad_dimension: u64,
    /// Per [`DecodeError::ALL`] (byte-level API only).
    pub decode_rejects: [u64; DecodeError::ALL.len()],
}

impl ControllerCounters {
    /// Count of `b`.
    pub fn branch(&self, b: Branch) -> u64 {
        self.branches[b.index()]
    }
    /// Count of `r`.
    pub fn reason(&self, r: Reason) -> u64 {
        self.reasons[r.index()]
    }
    /// Count of decode rejections for `e`.
    pub fn decode_reject(&self, e: DecodeError) -> u64 {
        self.decode_rejects[e.index()]
    }
}

/// The branch of ACTUATOR SIDE that ran.
#[allow(non_camel_case_types)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ActuatorBranch {
    /// 1.1 / 1.1.1: a command arrived and is applied.
    S1_1,
    /// 1.2: no (usable) command arrived; `u_{-1}^R` is applied.
    S1_2,
    /// 1.2 before any command ever arrived: zero is applied (the origin is in U).
    S1_2_Zero,
}

impl ActuatorBranch {
    /// `"1.1"`, `"1.2"`, `"1.2.zero"`.
    pub const fn step_label(&self) -> &'static str {
        match self {
            ActuatorBranch::S1_1 => "1.1",
            ActuatorBranch::S1_2 => "1.2",
            ActuatorBranch::S1_2_Zero => "1.2.zero",
        }
    }
}

/// What one actuator sample did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ActuatorOutcome {
    pub branch: ActuatorBranch,
    /// 1.1.2 stored the applied command as `u_{-1}^R`.
    pub stored: bool,
    /// Stamp of the command applied (`None`: zero before the first command).
    pub applied_stamp: Option<u32>,
    /// Header sequence (the controller's issue time) of the command applied, if it
    /// carried one: the applied-input report the sensor sends back.
    pub applied_seq: Option<u32>,
    /// Fixed playback only: commands that arrived after their application time, or
    /// without a sequence (discarded).
    pub late: u32,
    /// `t - t_u` of the applied command (information age at the actuator).
    pub applied_age: Option<u32>,
    /// The applied arrival is older than `u_{-1}^R` (only with the paper's apply policy).
    pub applied_older: bool,
    /// Commands handed to this step.
    pub received: u32,
    /// Older than the newest of the same sample (not applied).
    pub superseded: u32,
    /// Same `(stamp, seq)` as the stored command or the newest of the sample.
    pub duplicates: u32,
    /// The newest arrival is older than `u_{-1}^R` (reordered).
    pub older_than_stored: u32,
    /// Stamps ahead of the actuator's clock, rejected.
    pub future: u32,
    /// Wrong dimension, rejected.
    pub bad_dimension: u32,
    /// Datagrams the codec rejected (byte-level API only).
    pub undecodable: u32,
    /// `undecodable` by reason, per [`DecodeError::ALL`].
    pub decode_rejects: [u32; DecodeError::ALL.len()],
}

impl ActuatorOutcome {
    /// Every rejected packet of this step by reason label (non-zero counts only), as
    /// [`Arrivals::rejections`].
    pub fn rejections(&self) -> impl Iterator<Item = (&'static str, u32)> + '_ {
        rejections(&self.decode_rejects, self.future, self.bad_dimension)
    }
}

/// Cumulative actuator counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ActuatorCounters {
    pub steps: u64,
    /// Samples in 1.1, 1.2 and 1.2-before-any-command.
    pub applied_fresh: u64,
    pub held: u64,
    pub zero: u64,
    pub stored: u64,
    pub applied_older: u64,
    pub received: u64,
    pub superseded: u64,
    pub duplicates: u64,
    pub older_than_stored: u64,
    /// Fixed playback: commands discarded because they arrived after their slot.
    pub late: u64,
    pub future: u64,
    pub bad_dimension: u64,
    /// Per [`DecodeError::ALL`] (byte-level API only).
    pub decode_rejects: [u64; DecodeError::ALL.len()],
}
