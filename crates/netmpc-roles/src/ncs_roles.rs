//! The NCS-MPC scheme as roles: thin wrappers around the `netmpc-core` state machines
//! ([`Sensor`], [`Controller`], [`Actuator`]) and their packet codec, used unchanged by the
//! simulator and by the UDP nodes.
//!
//! - `precision` selects the core arithmetic (`f64` or `f32`), `wire` the codec scalar
//!   width (default f32: the paper's 96-bit command payload, `32 + 2*32` for `m = 2`);
//! - the design is loaded with [`netmpc_artifact::to_core::load_core`] into the robot
//!   capacity ([`RobotDesign`]: n = 5, m = 2, l = 16, N + 1 = 51) when it fits, else the
//!   default capacity ([`DefaultDesign`]: 8, 4, 16, 64);
//! - the controller's step is timed with [`std::time::Instant`] at every sample
//!   (`solve_ns` of the report: decode, steps 1.1-1.2 and encode);
//! - the report carries the paper's branch label ([`Branch::step_label`]), the selected
//!   family and index, `certified`, and in `rejected` every packet the core did not use
//!   (`undecodable`, `future`, `bad_dimension`, `superseded`, `duplicates`,
//!   `older_than_buffer`) plus one `uncertified:<reason>` entry per reason the command is
//!   not certified (see [`netmpc_core::outcome::Reason`]), and in `T_0` with a
//!   performance gain one `performance_full` / `performance_blended` / `performance_none`
//!   (the share of `K_p`: 1, between 0 and 1, 0).
use crate::roles::Scheme;
use crate::roles::{
    ActuatorReport, ActuatorRole, ControllerReport, ControllerRole, SensorRole, Tick,
};
use netmpc_artifact::artifact::DesignArtifact;
use netmpc_artifact::to_core::{load_core, CoreLoadError};
use netmpc_core::actuator::{Actuator, ActuatorSettings};
use netmpc_core::auth::NoAuth;
use netmpc_core::codec::{EncodeOptions, ScalarWidth};
use netmpc_core::controller::{Controller, ControllerSettings};
use netmpc_core::design::{CoreDesign, DefaultDesign, Family, Float, RobotDesign};
use netmpc_core::outcome::Branch;
use netmpc_core::predict::{Compensation, Delivery, NominalModel, PredictionSettings};
use netmpc_core::sensor::Sensor;
use std::sync::Arc;
use std::time::Instant;

/// Numeric precision of the NCS-MPC core and codec.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    F64,
    F32,
}

/// Largest datagram any role writes (header + stamp + 8 f64 + max tag).
pub(crate) const MAX_DATAGRAM: usize = 160;

/// Scheme name of the countdown controller on the LK window sequence.
pub const WINDOW_SCHEME: &str = "ncs-mpc-window";

/// How the delay-compensated controller learns when its commands act
/// (`docs/theory.md` §8, "Delay compensation").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeliveryOption {
    /// Fixed playback at the actuator with delay `d` (`None`: 0).
    Playback(Option<u32>),
    /// The paper's actuator (apply the newest); the controller assumes the last C->A lag
    /// the sensor reported.
    LastSeen,
}

/// Options of the NCS-MPC roles. Default: f64 core, f32 wire, delay compensation by
/// prediction with fixed playback at `d = 0` and the vertex-mean model (the
/// paper's scheme as printed is `compensation: Compensation::None`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NcsOptions {
    pub precision: Precision,
    pub wire: ScalarWidth,
    pub compensation: Compensation,
    pub delivery: DeliveryOption,
    pub model: NominalModel,
    /// Largest prediction age (past it the last command is resent); `None`: the record.
    pub max_age: Option<u32>,
}

impl Default for NcsOptions {
    fn default() -> Self {
        Self {
            precision: Precision::F64,
            wire: ScalarWidth::F32,
            compensation: Compensation::Predict,
            delivery: DeliveryOption::Playback(None),
            model: NominalModel::VertexMean,
            max_age: None,
        }
    }
}

impl NcsOptions {
    /// The paper's NCS-MPC-Algorithm as printed (no compensation, the paper's actuator).
    pub fn paper() -> Self {
        Self {
            compensation: Compensation::None,
            ..Self::default()
        }
    }
    /// The playback delay the actuator uses (`None`: the paper's actuator). Default
    /// `d = 0`: a command acts in the sample it arrives in when the C->A delay is 0, so
    /// that on an ideal network the prediction age is 0 and the predictive controller
    /// computes exactly the paper's certified commands; later commands act on arrival and
    /// the controller tracks the reported lag.
    pub fn playback_delay(&self) -> Option<u32> {
        match (self.compensation, self.delivery) {
            (Compensation::Predict | Compensation::Window, DeliveryOption::Playback(d)) => {
                Some(d.unwrap_or(0))
            }
            _ => None,
        }
    }
    /// Label for summaries: `"none"`, `"predict"` or `"window"`.
    pub fn compensation_label(&self) -> &'static str {
        self.compensation.as_str()
    }
}

/// Why the NCS-MPC roles could not be built.
#[derive(Debug, thiserror::Error)]
pub enum NcsError {
    #[error(transparent)]
    Load(#[from] CoreLoadError),
    #[error("the core rejects the design: {0}")]
    Controller(String),
    #[error("the core rejects the dimensions: {0}")]
    Dimension(String),
    /// The countdown controller cannot run on this design or with these options.
    #[error("compensation \"window\": {0}")]
    Window(String),
}

/// NCS-MPC sensor role (SENSOR SIDE 1.1).
pub struct NcsSensor<T: Float, const NX: usize> {
    pub(crate) sensor: Sensor<T, NX>,
    pub(crate) x: [T; NX],
    pub(crate) buf: [u8; MAX_DATAGRAM],
    /// Send the applied-input report (delay compensation).
    pub(crate) report_applied: bool,
    pub(crate) applied: Option<u32>,
    /// Samples whose state could not be encoded (non-finite, beyond the wire width).
    pub encode_failures: u64,
}

impl<T: Float + Send, const NX: usize> SensorRole for NcsSensor<T, NX> {
    fn measure(&mut self, t: Tick, x: &[f64], out: &mut Vec<u8>) {
        out.clear();
        let n = self.sensor.n();
        for (d, s) in self.x.iter_mut().zip(x).take(n) {
            *d = T::from(*s).unwrap_or_else(T::nan);
        }
        let applied = self.applied.filter(|_| self.report_applied);
        match self.sensor.measure_applied_into(
            t as u32,
            &self.x[..n],
            applied,
            &NoAuth,
            &mut self.buf,
        ) {
            Ok(len) => out.extend_from_slice(&self.buf[..len]),
            Err(_) => self.encode_failures += 1,
        }
    }
    fn note_applied(&mut self, seq: Option<Tick>) {
        self.applied = seq.map(|s| s as u32);
    }
}

/// NCS-MPC controller role (CONTROLLER SIDE 1.1-1.3).
pub struct NcsController<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const NS: usize,
> {
    design: Arc<CoreDesign<T, NX, NU, NV, NS>>,
    ctl: Controller<T, NX, NU, NV>,
    buf: [u8; MAX_DATAGRAM],
}

fn family_str(f: Family) -> &'static str {
    match f {
        Family::Dd => "dd",
        Family::Iod => "iod",
    }
}

impl<
        T: Float + Send + Sync,
        const NX: usize,
        const NU: usize,
        const NV: usize,
        const NS: usize,
    > ControllerRole for NcsController<T, NX, NU, NV, NS>
{
    fn step(&mut self, t: Tick, arrived: &[Vec<u8>], out: &mut Vec<u8>) -> ControllerReport {
        out.clear();
        let start = Instant::now();
        let (o, len) =
            self.ctl
                .step_datagrams(&self.design, t as u32, arrived, &NoAuth, &mut self.buf);
        let solve_ns = start.elapsed().as_nanos() as u64;
        out.extend_from_slice(&self.buf[..len]);
        let a = &o.arrivals;
        let mut rejected: Vec<(&'static str, u32)> = [
            ("undecodable", a.undecodable),
            ("future", a.future),
            ("bad_dimension", a.bad_dimension),
            ("superseded", a.superseded),
            ("duplicates", a.duplicates),
            ("older_than_buffer", a.older_than_buffer),
        ]
        .into_iter()
        .filter(|(_, k)| *k > 0)
        .collect();
        for r in o.reasons.iter() {
            rejected.push((uncertified_key(r.as_str()), 1));
        }
        // The share of the performance gain in T_0 (docs/theory.md §8, "Delay
        // compensation", paragraph "The performance gain in T_0").
        if let Some(theta) = o.performance {
            let key = if theta >= T::one() {
                "performance_full"
            } else if theta > T::zero() {
                "performance_blended"
            } else {
                "performance_none"
            };
            rejected.push((key, 1));
        }
        ControllerReport {
            branch: o.branch.step_label(),
            family: o.selection.family().map(family_str),
            index: o.selection.index(),
            certified: o.certified,
            solve_ns,
            infeasible: o.socp.is_some_and(|s| s.status.used_fallback()),
            rejected,
            window: None,
        }
    }
    fn state_bytes(&self) -> usize {
        Controller::<T, NX, NU, NV>::state_bytes()
    }
    fn rehearse(&self, t: Tick) {
        // The same path as `step` (lookup, selection, SOCP on the newest buffered
        // measurement) on copies of the state and of the output buffer.
        let mut dry = self.ctl.clone();
        let mut buf = [0u8; MAX_DATAGRAM];
        let none: &[Vec<u8>] = &[];
        let out = dry.step_datagrams(&self.design, t as u32, none, &NoAuth, &mut buf);
        std::hint::black_box(out);
    }
}

/// `uncertified:<reason>` as a static string.
pub(crate) fn uncertified_key(r: &str) -> &'static str {
    match r {
        "age_beyond_margin" => "uncertified:age_beyond_margin",
        "dd_age_beyond_tau_max" => "uncertified:dd_age_beyond_tau_max",
        "iod_age_at_mati" => "uncertified:iod_age_at_mati",
        "outside_sets" => "uncertified:outside_sets",
        "solver_fallback" => "uncertified:solver_fallback",
        "held_uncertified" => "uncertified:held_uncertified",
        "no_command" => "uncertified:no_command",
        "no_tightening_scale" => "uncertified:no_tightening_scale",
        "no_prediction_bound" => "uncertified:no_prediction_bound",
        "applied_inputs_unknown" => "uncertified:applied_inputs_unknown",
        "prediction_model_uncertified" => "uncertified:prediction_model_uncertified",
        "prediction_tightening" => "uncertified:prediction_tightening",
        "prediction_beyond_horizon" => "uncertified:prediction_beyond_horizon",
        "claim_not_certified" => "uncertified:claim_not_certified",
        "window_unconfirmed" => "uncertified:window_unconfirmed",
        "window_age_beyond_margin" => "uncertified:window_age_beyond_margin",
        "design_mismatch" => "uncertified:design_mismatch",
        _ => "uncertified:other",
    }
}

/// NCS-MPC actuator role (ACTUATOR SIDE 1.1-1.2, paper (28)).
pub struct NcsActuator<T: Float, const NU: usize, const NB: usize> {
    act: Actuator<T, NU, NB>,
    u: [T; NU],
}

impl<T: Float + Send, const NU: usize, const NB: usize> ActuatorRole for NcsActuator<T, NU, NB> {
    fn step(&mut self, t: Tick, arrived: &[Vec<u8>], u: &mut [f64]) -> ActuatorReport {
        let m = self.act.m();
        let o = self
            .act
            .step_datagrams(t as u32, arrived, &NoAuth, &mut self.u[..m]);
        for (d, s) in u.iter_mut().zip(&self.u[..m]) {
            *d = s.to_f64().unwrap_or(f64::NAN);
        }
        let rejected = [
            ("undecodable", o.undecodable),
            ("future", o.future),
            ("bad_dimension", o.bad_dimension),
            ("superseded", o.superseded),
            ("duplicates", o.duplicates),
            ("older_than_stored", o.older_than_stored),
            ("late", o.late),
        ]
        .into_iter()
        .filter(|(_, k)| *k > 0)
        .collect();
        ActuatorReport {
            branch: o.branch.step_label(),
            stamp: o.applied_stamp.map(|s| s as Tick),
            seq: o.applied_seq.map(|s| s as Tick),
            rejected,
        }
    }
    fn state_bytes(&self) -> usize {
        Actuator::<T, NU, NB>::state_bytes()
    }
}

fn build<T, const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
    a: &DesignArtifact,
    opts: NcsOptions,
) -> Result<Scheme, NcsError>
where
    T: Float + Send + Sync + 'static,
{
    let wire = opts.wire;
    let design: Arc<CoreDesign<T, NX, NU, NV, NS>> = Arc::from(load_core::<T, NX, NU, NV, NS>(a)?);
    let (n, m) = (design.n(), design.m());
    let playback = opts.playback_delay();
    let delivery = match playback {
        Some(d) => Delivery::Playback(d),
        None => Delivery::LastSeen,
    };
    let prediction = PredictionSettings::default()
        .model(opts.model)
        .delivery(delivery)
        .max_age(opts.max_age);
    let settings = ControllerSettings::<T>::default()
        .wire(wire)
        .compensation(opts.compensation)
        .prediction(prediction);
    let ctl =
        Controller::new(&*design, settings).map_err(|e| NcsError::Controller(e.to_string()))?;
    let sensor = Sensor::<T, NX>::new(n, EncodeOptions::default().width(wire))
        .map_err(|e| NcsError::Dimension(format!("sensor: {e:?}")))?;
    let actuator = actuator_role::<T, NU>(m, playback)?;
    let name = match opts.compensation {
        Compensation::None => "ncs-mpc",
        Compensation::Predict => "ncs-mpc-predictive",
        Compensation::Window => WINDOW_SCHEME,
    };
    Ok(Scheme {
        name: name.into(),
        sensor: Box::new(NcsSensor {
            sensor,
            x: [T::zero(); NX],
            buf: [0; MAX_DATAGRAM],
            report_applied: opts.compensation != Compensation::None,
            applied: None,
            encode_failures: 0,
        }),
        controller: Box::new(NcsController {
            design,
            ctl,
            buf: [0; MAX_DATAGRAM],
        }),
        actuator,
    })
}

/// The actuator role with the smallest pending capacity `NB >= d + 1` for playback
/// delay `d` (1 without playback), so that its reported memory is what it needs.
pub(crate) fn actuator_role<T: Float + Send + 'static, const NU: usize>(
    m: usize,
    playback: Option<u32>,
) -> Result<Box<dyn ActuatorRole>, NcsError> {
    fn make<T: Float + Send + 'static, const NU: usize, const NB: usize>(
        m: usize,
        playback: Option<u32>,
    ) -> Result<Box<dyn ActuatorRole>, NcsError> {
        let act = Actuator::<T, NU, NB>::new(m, ActuatorSettings::default().playback(playback))
            .map_err(|e| NcsError::Dimension(format!("actuator: {e:?}")))?;
        Ok(Box::new(NcsActuator {
            act,
            u: [T::zero(); NU],
        }))
    }
    match playback.map_or(1, |d| d as usize + 1) {
        0..=1 => make::<T, NU, 1>(m, playback),
        2 => make::<T, NU, 2>(m, playback),
        3..=4 => make::<T, NU, 4>(m, playback),
        5..=8 => make::<T, NU, 8>(m, playback),
        9..=16 => make::<T, NU, 16>(m, playback),
        _ => make::<T, NU, { netmpc_core::actuator::PLAYBACK_SLOTS }>(m, playback),
    }
}

/// Whether the artifact fits the robot capacity (5, 2, 16, 51).
fn fits_robot(a: &DesignArtifact) -> bool {
    let v = &a.model.vertices;
    !v.is_empty()
        && v[0].phi.nrows() <= 5
        && v[0].g.ncols() <= 2
        && v.len() <= 16
        && a.dd.len() <= 51
        && a.iod.len() <= 51
}

/// Build the NCS-MPC scheme (sensor, controller, actuator) for a design.
pub fn ncs_scheme(a: &DesignArtifact, opts: NcsOptions) -> Result<Scheme, NcsError> {
    if opts.compensation == Compensation::Window {
        return crate::window_roles::window_scheme(a, opts);
    }
    match (opts.precision, fits_robot(a)) {
        (Precision::F64, true) => build::<f64, 5, 2, 16, 51>(a, opts),
        (Precision::F32, true) => build::<f32, 5, 2, 16, 51>(a, opts),
        (Precision::F64, false) => build::<f64, 8, 4, 16, 64>(a, opts),
        (Precision::F32, false) => build::<f32, 8, 4, 16, 64>(a, opts),
    }
}

// The capacities above are exactly these aliases.
const _: fn() = || {
    let _: Option<RobotDesign<f64>> = None::<CoreDesign<f64, 5, 2, 16, 51>>;
    let _: Option<DefaultDesign<f64>> = None::<CoreDesign<f64, 8, 4, 16, 64>>;
};

/// Every branch label the core can report (for documentation and plots).
pub fn branch_labels() -> Vec<&'static str> {
    Branch::ALL.iter().map(|b| b.step_label()).collect()
}
