//! The closed-loop engine: one plant, one scheme (three roles), two transports.
//!
//! # API (stable; helper E's MPC-NDC roles plug in unchanged)
//! ```ignore
//! use netmpc_sim::engine::{Engine, EngineConfig, Scheme, StepRecord};
//! let scheme = Scheme { name: "ncs-mpc".into(), sensor, controller, actuator };
//! let mut engine = Engine::new(cfg, scheme, plant, sc_transport, ca_transport)?;
//! let summary = engine.run(&mut |rec: &StepRecord| { /* trace row */ });
//! ```
//! - [`Scheme`]: boxed [`SensorRole`](crate::roles::SensorRole), [`ControllerRole`](crate::roles::ControllerRole), [`ActuatorRole`](crate::roles::ActuatorRole) (any scheme).
//! - plant: `Box<dyn Plant>` ([`crate::plant`]).
//! - transports: `Box<dyn SimTransport>`, i.e. a [`Transport`] that also tells the
//!   send tick of every datagram it delivered in its last `recv` (the simulated channel
//!   [`crate::channel::SimChannel`] does); the engine uses those ticks to compute the ages
//!   `tau_sc`, `tau_ca` independently of any codec.
//! - [`EngineConfig`]: number of steps, sampling time, input set (for violations), the
//!   outer sets `T_N^DD`, `T_N^IOD` (for escapes) and the data-loss age threshold.
//! - [`Engine::run`] returns the [`Summary`] and calls the observer once per step with a
//!   [`StepRecord`] (use [`crate::output::TraceWriter`] to write `trace.csv`).
//!
//! # Timing of one sample `t` (integer ticks, `time = t * T_c`)
//! 1. the plant's **true** controlled state `x(t)` is read (robot: the path-frame error);
//!    escapes and `iae`/`ise` are evaluated on it;
//! 2. the sensor encodes `(x(t), t)`; the datagram is handed to the sensor-to-controller
//!    transport with `send(t, ..)`;
//! 3. the controller receives every datagram delivered by `t` (`recv(t, ..)`: a delay of
//!    0 samples means the same tick) and steps; its step is timed with
//!    [`std::time::Instant`] (the `controller_step_ns` of the summary); a non-empty command
//!    datagram goes to the controller-to-actuator transport with `send(t, ..)`;
//! 4. the actuator receives every command delivered by `t` and returns `u(t)`;
//! 5. the observer sees the [`StepRecord`]; the plant advances `x(t+1) = f(x(t), u(t))`
//!    (after [`Plant::observe_controller`] gave it the controller's report, which the
//!    adversarial `alpha` policy uses).
//!
//! # Ages and losses (scheme-independent)
//! - `tau_sc(t) = t - t_x`, `t_x` the send tick of the newest measurement delivered to the
//!   controller so far (paper's `tau_m(t)`; -1 before the first one);
//! - `tau_ca(t) = t - t_u`, `t_u` the send tick of the newest command delivered to the
//!   actuator so far (paper's `tau_c(t)`; -1 before the first one);
//! - **data loss** at `t`: `tau_sc(t) + tau_c_max >= mati` or no measurement yet, i.e. the
//!   paper's `tau(t) >= taubar` (Definition 2, step 1.1.2), with `data_loss_age = mati -
//!   tau_c_max` in [`EngineConfig`];
//! - **feedback loss** at `t`: no command datagram delivered to the actuator at `t` (paper
//!   Definition 3: `tau_c(t) >= 1`).
use crate::disturbance::Disturbance;
use crate::output::{Summary, SummaryBuilder};
use crate::plant::Plant;
use crate::roles::{ActuatorReport, ControllerReport, Tick, Transport};
use crate::window_check::WindowClaimCheck;
use netmpc_artifact::matrix::Mat;
use netmpc_artifact::model::InputSet;
use std::time::Instant;

/// A [`Transport`] that also reports the send ticks of the datagrams its last
/// [`Transport::recv`] delivered (same order as delivered).
pub trait SimTransport: Transport {
    fn last_delivered_sent_ticks(&self) -> &[Tick];
}

/// The three roles of one scheme (defined with the role traits in `netmpc-roles`).
pub use netmpc_roles::roles::Scheme;

/// Engine settings.
#[derive(Clone, Debug)]
pub struct EngineConfig {
    /// Number of samples to simulate.
    pub steps: u64,
    /// Sampling time `T_c` (s), for the time column and the integrals.
    pub sampling_time: f64,
    /// The input set U; `|u|` beyond it counts as an input violation.
    pub input_set: InputSet,
    /// Shapes `P` of the outer sets (`T_N^DD`, `T_N^IOD`): the true state outside every
    /// `E(P)` counts as an escape. Empty disables the check.
    pub escape_sets: Vec<Mat>,
    /// Measurement age `tau_m` from which a sample counts as a data loss
    /// (`mati - tau_c_max`).
    pub data_loss_age: u32,
    /// Seed recorded in the summary.
    pub seed: u64,
}

/// Everything observed in one sample (borrowed; valid during the observer call).
pub struct StepRecord<'a> {
    pub t: Tick,
    /// `t * T_c` (s).
    pub time: f64,
    /// True controlled state `x(t)`.
    pub x: &'a [f64],
    /// Input `u(t)` applied by the actuator.
    pub u: &'a [f64],
    /// `tau_m(t)` (samples), -1 before the first measurement arrived.
    pub tau_sc: i64,
    /// `tau_c(t)` (samples), -1 before the first command arrived.
    pub tau_ca: i64,
    pub data_loss: bool,
    pub feedback_loss: bool,
    pub controller: &'a ControllerReport,
    pub actuator: &'a ActuatorReport,
    /// Wall time of `controller.step` measured by the engine (ns).
    pub controller_ns: u64,
    /// Bits sent controller -> actuator in this sample (0 when nothing was sent).
    pub tx_bits: u64,
    /// Bits sent sensor -> controller in this sample.
    pub sc_bits: u64,
    /// True state outside every outer set.
    pub escaped: bool,
    /// `|u_k|/ubar_k` (box) or `||u||/r` (ball).
    pub input_ratio: f64,
    /// PLDI validity at this sample (robot only).
    pub pldi_valid: Option<bool>,
}

/// Bad engine wiring (dimensions).
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    #[error("the input set has {set} components but the plant has m = {plant} inputs")]
    InputDim { set: usize, plant: usize },
    #[error("escape set {index} is {rows}x{cols} but the plant has n = {n} states")]
    SetDim {
        index: usize,
        rows: usize,
        cols: usize,
        n: usize,
    },
}

/// The closed loop.
pub struct Engine {
    cfg: EngineConfig,
    scheme: Scheme,
    plant: Box<dyn Plant>,
    sc: Box<dyn SimTransport>,
    ca: Box<dyn SimTransport>,
    disturbance: Option<Disturbance>,
    /// Window mode: `(h, [M_i])`; escapes are then tested on the window (see
    /// [`Engine::with_window_escape`]).
    window_escape: Option<(usize, Vec<Mat>)>,
}

/// `x'Px` for a dense `P`.
pub fn quad_form(p: &Mat, x: &[f64]) -> f64 {
    let n = x.len();
    let mut s = 0.0;
    for i in 0..n {
        let mut r = 0.0;
        for j in 0..n {
            r += p[(i, j)] * x[j];
        }
        s += x[i] * r;
    }
    s
}

impl Engine {
    pub fn new(
        cfg: EngineConfig,
        scheme: Scheme,
        plant: Box<dyn Plant>,
        sc: Box<dyn SimTransport>,
        ca: Box<dyn SimTransport>,
    ) -> Result<Self, EngineError> {
        let (n, m) = (plant.n(), plant.m());
        if let InputSet::Box { u_max } = &cfg.input_set {
            if u_max.len() != m {
                return Err(EngineError::InputDim {
                    set: u_max.len(),
                    plant: m,
                });
            }
        }
        for (index, p) in cfg.escape_sets.iter().enumerate() {
            if p.nrows() != n || p.ncols() != n {
                return Err(EngineError::SetDim {
                    index,
                    rows: p.nrows(),
                    cols: p.ncols(),
                    n,
                });
            }
        }
        Ok(Self {
            cfg,
            scheme,
            plant,
            sc,
            ca,
            disturbance: None,
            window_escape: None,
        })
    }

    /// The plant (e.g. to read the robot's recorded path after a run).
    pub fn plant(&self) -> &dyn Plant {
        self.plant.as_ref()
    }

    /// The scheme's roles (e.g. for `state_bytes`).
    pub fn scheme(&self) -> &Scheme {
        &self.scheme
    }

    /// Run `cfg.steps` samples; `observer` sees every step. Never panics on network
    /// conditions: violations are counted in the summary.
    /// Add plant disturbances (`x(t+1) = f(x, u) + w(t)`, the sensor sees `x + v(t)`).
    pub fn with_disturbance(mut self, d: Option<Disturbance>) -> Self {
        self.disturbance = d;
        self
    }

    /// The countdown controller on an LK window sequence (docs/online.md, "Window
    /// countdown controller"): an escape is then a certified command's claim
    /// ([`netmpc_roles::roles::WindowClaim`]) failing on the true window
    /// `z(t) = [x(t); ...; x(t-h)]` at its application slot: `z'M_index z > 1 + 1e-9`,
    /// checked when at every slot from the claim's anchor to `t` the applied command had
    /// the scheduled gain and a sample within the margin (the claim's condition, the
    /// theorem's; otherwise it is void and not checked). [`Summary::window_claim_checks`] counts the claims checked. The
    /// outer sets are not used.
    pub fn with_window_escape(mut self, h: usize, sets: Vec<Mat>) -> Self {
        self.window_escape = Some((h, sets));
        self
    }

    pub fn run(&mut self, observer: &mut dyn FnMut(&StepRecord)) -> Summary {
        let n = self.plant.n();
        let m = self.plant.m();
        let tc = self.cfg.sampling_time;
        let mut builder = SummaryBuilder::new(&self.scheme.name, self.cfg.seed, tc, n, m);
        let mut x = vec![0.0; n];
        let mut u = vec![0.0; m];
        let mut sc_buf: Vec<u8> = Vec::with_capacity(256);
        let mut ca_buf: Vec<u8> = Vec::with_capacity(256);
        let mut arrived_sc: Vec<Vec<u8>> = Vec::new();
        let mut arrived_ca: Vec<Vec<u8>> = Vec::new();
        let mut newest_meas: Option<Tick> = None;
        let mut newest_cmd: Option<Tick> = None;
        let mut y = vec![0.0; n];
        let mut w = vec![0.0; n];
        // Window mode: the claims checked on the true window (crate::window_check).
        let mut window = self
            .window_escape
            .as_ref()
            .map(|(h, sets)| WindowClaimCheck::new(*h, sets.clone()));
        for t in 0..self.cfg.steps {
            if crate::stop::requested() {
                break; // SIGINT/SIGTERM: run_scheme reports RunError::Interrupted
            }
            x.copy_from_slice(self.plant.state());
            // 2. sensor (measurement noise, if any, on what it sees)
            y.copy_from_slice(&x);
            if let Some(d) = self.disturbance.as_mut() {
                d.noise(&mut y);
            }
            self.scheme.sensor.measure(t, &y, &mut sc_buf);
            let sc_bits = 8 * sc_buf.len() as u64;
            self.sc.send(t, &sc_buf);
            // 3. controller
            arrived_sc.clear();
            self.sc.recv(t, &mut arrived_sc);
            for &s in self.sc.last_delivered_sent_ticks() {
                newest_meas = Some(newest_meas.map_or(s, |o| o.max(s)));
            }
            ca_buf.clear();
            let start = Instant::now();
            let c_report = self.scheme.controller.step(t, &arrived_sc, &mut ca_buf);
            let controller_ns = start.elapsed().as_nanos() as u64;
            let tx_bits = 8 * ca_buf.len() as u64;
            if !ca_buf.is_empty() {
                self.ca.send(t, &ca_buf);
            }
            // 4. actuator
            arrived_ca.clear();
            self.ca.recv(t, &mut arrived_ca);
            let feedback_loss = arrived_ca.is_empty();
            for &s in self.ca.last_delivered_sent_ticks() {
                newest_cmd = Some(newest_cmd.map_or(s, |o| o.max(s)));
            }
            u.iter_mut().for_each(|v| *v = 0.0);
            let a_report = self.scheme.actuator.step(t, &arrived_ca, &mut u);
            self.scheme.sensor.note_applied(a_report.seq);
            // 5. record
            let tau_sc = newest_meas.map_or(-1, |s| (t - s) as i64);
            let tau_ca = newest_cmd.map_or(-1, |s| (t - s) as i64);
            let data_loss = tau_sc < 0 || tau_sc >= self.cfg.data_loss_age as i64;
            let escaped = match window.as_mut() {
                Some(w) => w.step(t, &x, a_report.seq, c_report.window.as_ref()),
                None => {
                    !self.cfg.escape_sets.is_empty()
                        && self
                            .cfg
                            .escape_sets
                            .iter()
                            .all(|p| quad_form(p, &x) > 1.0 + 1e-9)
                }
            };
            let input_ratio = self.cfg.input_set.ratio(&u);
            let pldi_valid = self.plant.pldi_valid();
            let rec = StepRecord {
                t,
                time: t as f64 * tc,
                x: &x,
                u: &u,
                tau_sc,
                tau_ca,
                data_loss,
                feedback_loss,
                controller: &c_report,
                actuator: &a_report,
                controller_ns,
                tx_bits,
                sc_bits,
                escaped,
                input_ratio,
                pldi_valid,
            };
            builder.add(&rec);
            observer(&rec);
            self.plant.observe_controller(&c_report);
            self.plant.step(t, &u);
            if let Some(d) = self.disturbance.as_mut() {
                if d.process(t as f64 * tc, &mut w) {
                    self.plant.disturb(&w);
                }
            }
        }
        let mut s = builder.finish();
        if let Some(w) = &window {
            s.window_claim_checks = Some(w.checks());
        }
        s.controller_state_bytes = self.scheme.controller.state_bytes() as u64;
        s.actuator_state_bytes = self.scheme.actuator.state_bytes() as u64;
        s
    }
}
