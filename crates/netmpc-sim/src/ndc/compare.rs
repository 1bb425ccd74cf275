//! NCS-MPC against MPC-NDC on identical seeds (the paper's section 5 comparison).
//!
//! Both schemes are built from the same design artifact and scenario and see:
//! - the **same plant**: [`crate::run::build_plant`] with the same run seed, so the same
//!   initial state and the same `alpha(t)` draws (the adversarial `alpha` policy reacts to
//!   the controller's report, so it is the same *policy*, not the same sequence);
//! - the **same channels**: one [`FateTape`] per direction, drawn once from the scenario's
//!   channel model with the sub-seeds of [`crate::run::sub_seed`] (1: sc, 2: ca, as
//!   `netmpc simulate` uses), so a packet sent at tick `t` has the same delay, loss and
//!   duplicate in both runs whichever scheme sends it.
//!
//! Metrics (per scheme, [`SchemeMetrics`]): the engine-measured controller step time, the
//! payload and whole-datagram bits per sample, the role state sizes, `iae`, `ise`, the
//! settling time (first time after which `||x(t)|| <= 0.05 ||x(0)||` for the rest of
//! the run, the engine summary's definition), input violations, escapes (true state
//! outside `T_N^DD ∪ T_N^IOD`) and the solves that ended without an admissible optimum.
use crate::engine::{Engine, EngineConfig, Scheme, StepRecord};
use crate::ncs_roles::{ncs_scheme, NcsOptions};
use crate::ndc::codec;
use crate::ndc::tape::{FateTape, TapeChannel};
use crate::ndc::{
    NdcActuatorRole, NdcControllerRole, NdcDesign, NdcError, NdcSensorRole, NdcSettings,
};
use crate::output::{Percentiles, Summary};
use crate::run::{build_plant, disturbance_for, sub_seed, RunError};
use crate::scenario::Scenario;
use netmpc_artifact::artifact::DesignArtifact;
use netmpc_core::predict::Compensation;
use serde::{Deserialize, Serialize};
use std::sync::atomic::Ordering;
use std::sync::Arc;

/// Why a comparison could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error(transparent)]
    Run(#[from] RunError),
    #[error("MPC-NDC: {0}")]
    Ndc(#[from] NdcError),
}

/// `{p50, p99}` of a timing (ns).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct P50P99 {
    pub p50: u64,
    pub p99: u64,
}

impl From<&Percentiles> for P50P99 {
    fn from(p: &Percentiles) -> Self {
        Self {
            p50: p.p50,
            p99: p.p99,
        }
    }
}

/// One scheme's column of `comparison.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SchemeMetrics {
    /// Engine-measured wall time of the controller step (decode, compute, encode), ns.
    pub cpu_step_ns: P50P99,
    /// Mean ns of the controller step.
    pub cpu_step_mean_ns: f64,
    /// Mean payload bits (stamp + scalars) sent controller -> actuator per sample.
    pub bits_per_step: f64,
    /// Mean whole-datagram bits (header included) sent controller -> actuator per sample.
    pub bits_per_step_with_header: f64,
    /// Payload bits of one command datagram.
    pub packet_payload_bits: u64,
    pub actuator_memory_bytes: u64,
    pub controller_memory_bytes: u64,
    pub iae: f64,
    pub ise: f64,
    /// First time (s) after which `||x|| <= 0.05 ||x(0)||` for the rest of the run.
    pub settling_time_s: Option<f64>,
    pub input_violations: u64,
    pub escapes: u64,
    pub infeasible_solves: u64,
    pub final_state_norm: f64,
    pub max_state_norm: f64,
    pub data_loss_steps: u64,
    pub feedback_loss_steps: u64,
    /// Samples whose command the controller did not certify (MPC-NDC certifies nothing).
    #[serde(default)]
    pub uncertified_steps: u64,
    /// Chattering: total variation of `u` per second, and the share of saturated samples.
    #[serde(default)]
    pub input_tv_per_s: f64,
    #[serde(default)]
    pub saturated_fraction: f64,
}

/// Per-sample trace kept for the overlay plots.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    pub time: Vec<f64>,
    /// `x[t]` (n values each).
    pub x: Vec<Vec<f64>>,
    pub u: Vec<Vec<f64>>,
    pub tau_sc: Vec<i64>,
    pub tau_ca: Vec<i64>,
    /// Whether a command datagram was sent at `t`.
    pub sent: Vec<bool>,
}

/// One scheme's run.
pub struct SchemeRun {
    pub summary: Summary,
    pub metrics: SchemeMetrics,
    pub trace: Trace,
}

/// The three runs of one seed: NCS-MPC as printed, NCS-MPC with delay compensation, and
/// MPC-NDC, on the same channel tapes and disturbances.
pub struct PairRun {
    pub seed: u64,
    /// NCS-MPC, the paper's algorithm (`compensation = none`).
    pub ncs: SchemeRun,
    /// NCS-MPC with delay compensation (`compensation = predict`).
    pub ncs_pred: SchemeRun,
    pub ndc: SchemeRun,
    pub sc_tape: Arc<FateTape>,
    pub ca_tape: Arc<FateTape>,
    pub initial_state: Vec<f64>,
}

/// Payload bits (stamp + values) of an NCS-MPC command datagram, by the core codec's own
/// header ([`netmpc_core::codec::Header::payload_bits`]).
fn ncs_payload(d: &[u8]) -> Option<u64> {
    netmpc_core::codec::Header::parse(d)
        .ok()
        .map(|h| h.payload_bits() as u64)
}

/// Payload bits (stamp + values) of an MPC-NDC sequence datagram ([`codec`]).
fn ndc_payload(d: &[u8]) -> Option<u64> {
    (d.len() >= codec::HEADER_BYTES + codec::STAMP_BYTES)
        .then(|| 8 * (d.len() - codec::HEADER_BYTES) as u64)
}

fn run_one(
    a: &DesignArtifact,
    sc: &Scenario,
    seed: u64,
    scheme: Scheme,
    tapes: (&Arc<FateTape>, &Arc<FateTape>),
    ndc: bool,
) -> Result<(SchemeRun, Vec<f64>), CompareError> {
    let tc = a.model.sampling_time;
    let steps = sc.steps(tc);
    let (plant, x0) = build_plant(a, sc, seed, false)?;
    let net = &a.model.network;
    let cfg = EngineConfig {
        steps,
        sampling_time: tc,
        input_set: crate::scenario::InputLimits::resolve(sc.input_limits.as_ref(), &a.model.input)
            .set,
        escape_sets: vec![
            a.dd.sets.last().expect("checked").clone(),
            a.iod.sets.last().expect("checked").clone(),
        ],
        data_loss_age: net.mati.saturating_sub(net.tau_c_max),
        seed,
    };
    let sc_ch = TapeChannel::new(tapes.0.clone());
    let (ca_ch, meter) =
        TapeChannel::with_meter(tapes.1.clone(), if ndc { ndc_payload } else { ncs_payload });
    let mut e = Engine::new(cfg, scheme, plant, Box::new(sc_ch), Box::new(ca_ch))
        .map_err(RunError::from)?
        .with_disturbance(disturbance_for(sc, seed));
    let mut trace = Trace::default();
    let summary = e.run(&mut |r: &StepRecord| {
        trace.time.push(r.time);
        trace.x.push(r.x.to_vec());
        trace.u.push(r.u.to_vec());
        trace.tau_sc.push(r.tau_sc);
        trace.tau_ca.push(r.tau_ca);
        trace.sent.push(r.tx_bits > 0);
    });
    let payload_sum = meter.payload_bits.load(Ordering::Relaxed);
    let packet_bits = meter.max_payload_bits.load(Ordering::Relaxed);
    let steps_f = summary.steps.max(1) as f64;
    let metrics = SchemeMetrics {
        cpu_step_ns: (&summary.controller_step_ns).into(),
        cpu_step_mean_ns: summary.controller_step_ns.mean,
        bits_per_step: payload_sum as f64 / steps_f,
        bits_per_step_with_header: summary.bits_per_step,
        packet_payload_bits: packet_bits,
        actuator_memory_bytes: summary.actuator_state_bytes,
        controller_memory_bytes: summary.controller_state_bytes,
        iae: summary.iae,
        ise: summary.ise,
        settling_time_s: summary.settling_time,
        input_violations: summary.input_violations,
        escapes: summary.escapes,
        infeasible_solves: summary.infeasible_steps,
        final_state_norm: summary.final_state_norm,
        max_state_norm: summary.max_state_norm,
        data_loss_steps: summary.data_loss_steps,
        feedback_loss_steps: summary.feedback_loss_steps,
        uncertified_steps: summary.uncertified_steps,
        input_tv_per_s: summary.input_tv_per_s,
        saturated_fraction: summary.saturated_fraction,
    };
    Ok((
        SchemeRun {
            summary,
            metrics,
            trace,
        },
        x0,
    ))
}

/// Run NCS-MPC (paper), NCS-MPC (predictive) and MPC-NDC on seed `seed` (module docs).
/// `ncs_opts` configures the predictive run; the paper run uses the same options with
/// `compensation = none`.
pub fn run_pair(
    a: &DesignArtifact,
    sc: &Scenario,
    seed: u64,
    ndc_settings: &NdcSettings,
    ncs_opts: NcsOptions,
) -> Result<PairRun, CompareError> {
    let tc = a.model.sampling_time;
    if let Some(s) = sc.sampling_time {
        if (s - tc).abs() > 1e-12 * tc.max(1.0) {
            return Err(RunError::SamplingTime {
                file: sc.file.clone(),
                scenario: s,
                design: tc,
            }
            .into());
        }
    }
    // Checked before the fate tapes (one entry per sample) are drawn.
    let steps = crate::run::checked_steps(sc, tc)?;
    let spec = |src: &crate::scenario::ChannelSource, dir: &'static str| {
        src.to_spec(tc).map_err(|source| RunError::Replay {
            file: sc.file.clone(),
            dir,
            source,
        })
    };
    let sc_tape = Arc::new(FateTape::draw(
        spec(&sc.sc, "sc")?,
        sub_seed(seed, 1),
        steps,
    ));
    let ca_tape = Arc::new(FateTape::draw(
        spec(&sc.ca, "ca")?,
        sub_seed(seed, 2),
        steps,
    ));
    let paper = NcsOptions {
        compensation: Compensation::None,
        ..ncs_opts
    };
    let pred = NcsOptions {
        compensation: Compensation::Predict,
        ..ncs_opts
    };
    let ncs_scheme_paper = ncs_scheme(a, paper).map_err(RunError::from)?;
    let (ncs, x0) = run_one(a, sc, seed, ncs_scheme_paper, (&sc_tape, &ca_tape), false)?;
    let ncs_scheme_pred = ncs_scheme(a, pred).map_err(RunError::from)?;
    let (ncs_pred, _) = run_one(a, sc, seed, ncs_scheme_pred, (&sc_tape, &ca_tape), false)?;
    let design = NdcDesign::from_vertices(&a.model.vertices, &a.model.input, ndc_settings.clone())?;
    let ndc_scheme = Scheme {
        name: "mpc-ndc".into(),
        sensor: Box::new(NdcSensorRole),
        actuator: Box::new(NdcActuatorRole::for_design(&design)),
        controller: Box::new(NdcControllerRole::new(design)?),
    };
    let (ndc, _) = run_one(a, sc, seed, ndc_scheme, (&sc_tape, &ca_tape), true)?;
    Ok(PairRun {
        seed,
        ncs,
        ncs_pred,
        ndc,
        sc_tape,
        ca_tape,
        initial_state: x0,
    })
}

/// `comparison.json`: one object per scheme.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// NCS-MPC as printed in the paper.
    pub ncs_mpc: SchemeMetrics,
    /// NCS-MPC with delay compensation (prediction from the newest measurement and the
    /// applied inputs).
    #[serde(default)]
    pub ncs_mpc_predictive: SchemeMetrics,
    pub mpc_ndc: SchemeMetrics,
    pub seed: u64,
    pub steps: u64,
    pub sampling_time: f64,
    /// Settings of the baseline, for the record.
    pub mpc_ndc_settings: NdcSettingsRecord,
}

/// The NDC settings as recorded in `comparison.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NdcSettingsRecord {
    pub horizon: usize,
    pub q_weight: f64,
    pub r_weight: f64,
    pub delta_ca: u32,
    pub qp_solver: String,
    pub qp_tol: f64,
    pub nominal_model: String,
    pub terminal_cost: String,
    pub actuator_fallback: String,
}

impl From<&NdcSettings> for NdcSettingsRecord {
    fn from(s: &NdcSettings) -> Self {
        Self {
            horizon: s.horizon,
            q_weight: s.q_weight,
            r_weight: s.r_weight,
            delta_ca: s.delta_ca,
            qp_solver: s.qp.method.name().into(),
            qp_tol: s.qp.tol,
            nominal_model: "vertex mean".into(),
            terminal_cost: "DARE of the nominal model (structured doubling)".into(),
            actuator_fallback: "zero deviation input once the sequence is exhausted".into(),
        }
    }
}

impl PairRun {
    pub fn comparison(&self, settings: &NdcSettings, sampling_time: f64) -> Comparison {
        Comparison {
            ncs_mpc: self.ncs.metrics.clone(),
            ncs_mpc_predictive: self.ncs_pred.metrics.clone(),
            mpc_ndc: self.ndc.metrics.clone(),
            seed: self.seed,
            steps: self.ncs.summary.steps,
            sampling_time,
            mpc_ndc_settings: settings.into(),
        }
    }
}
