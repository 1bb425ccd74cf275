//! The plant node: the simulated plant in real time with the scheme's sensor and
//! actuator roles, the time master of the clock-sync exchange.
//!
//! # Fallback (documented decision)
//! The actuator holds `u_{-1}^R` (paper (28), step 1.2). Paper (23) only justifies a held
//! command for `tau_max` samples of feedback loss; the node therefore bounds the hold:
//! after `hold_limit` consecutive samples without an accepted command datagram (default
//! the MATI `taubar`, which exceeds `tau_max` by (24), so the normal phase never reaches
//! it) it applies `u = 0`, an interior point of U (paper (4)), and counts the sample in
//! `fallback_ticks` (branch `fallback.zero`). The first accepted command ends the
//! fallback.
use super::log::{PlantRow, RowWriter};
use super::ACTUATOR_PHASE;
use crate::clock::{sync_respond, NodeClock, TimeBase};
use crate::udp::{SharedAuth, UdpTransport};
use crate::Counters;
use netmpc_artifact::matrix::Mat;
use netmpc_artifact::model::InputSet;
use netmpc_roles::roles::{ActuatorRole, SensorRole, Transport};
use netmpc_sim::engine::quad_form;
use netmpc_sim::plant::Plant;
use std::path::PathBuf;

/// Plant node settings.
#[derive(Clone, Debug)]
pub struct PlantNodeConfig {
    /// Samples to run.
    pub steps: u64,
    /// Wall ns per sample.
    pub tick_ns: u64,
    /// UNIX ns of tick 0; `None`: now + `preroll_ns`.
    pub epoch_ns: Option<i64>,
    /// Wait before tick 0 when no epoch is given (lets the controller sync).
    pub preroll_ns: i64,
    /// Samples without an accepted command before the zero fallback.
    pub hold_limit: u64,
    /// U, for `input_ratio`.
    pub input_set: InputSet,
    /// `T_N^DD`, `T_N^IOD` shapes for escapes (empty: disabled).
    pub escape_sets: Vec<Mat>,
    /// Where to append the per-sample log (JSON Lines).
    pub log: Option<PathBuf>,
}

/// What a plant run returns.
#[derive(Debug)]
pub struct PlantRun {
    pub rows: Vec<PlantRow>,
    pub counters: Counters,
    pub time_base: TimeBase,
}

/// The plant node.
pub struct PlantNode {
    pub io: UdpTransport,
    pub plant: Box<dyn Plant>,
    pub sensor: Box<dyn SensorRole>,
    pub actuator: Box<dyn ActuatorRole>,
    pub cfg: PlantNodeConfig,
    /// Authenticator of the clock-sync exchange.
    pub sync_auth: SharedAuth,
    clock: NodeClock,
    /// Scenario disturbances (process `w`, measurement noise), as in the simulator, and
    /// the sampling time that turns ticks into their time argument.
    disturbance: Option<(netmpc_sim::disturbance::Disturbance, f64)>,
}

impl PlantNode {
    pub fn new(
        io: UdpTransport,
        plant: Box<dyn Plant>,
        sensor: Box<dyn SensorRole>,
        actuator: Box<dyn ActuatorRole>,
        cfg: PlantNodeConfig,
        sync_auth: SharedAuth,
    ) -> Self {
        PlantNode {
            io,
            plant,
            sensor,
            actuator,
            cfg,
            sync_auth,
            clock: NodeClock::new(),
            disturbance: None,
        }
    }

    /// Add the scenario's disturbances (`tc`: the sampling time in plant seconds).
    pub fn with_disturbance(
        mut self,
        d: Option<netmpc_sim::disturbance::Disturbance>,
        tc: f64,
    ) -> Self {
        self.disturbance = d.map(|d| (d, tc));
        self
    }

    /// The epoch this run will use (fixes it if not given).
    pub fn time_base(&mut self) -> TimeBase {
        let epoch = *self
            .cfg
            .epoch_ns
            .get_or_insert_with(|| self.clock.now_ns() + self.cfg.preroll_ns);
        TimeBase {
            epoch_ns: epoch,
            tick_ns: self.cfg.tick_ns,
        }
    }

    /// Run until `steps` samples are done or `stop()`; never panics on network input.
    pub fn run(&mut self, stop: &dyn Fn() -> bool) -> std::io::Result<PlantRun> {
        let base = self.time_base();
        let clock = self.clock;
        let sync_auth = self.sync_auth.clone();
        let mut on_sync = move |d: &[u8], t2: i64, io: &mut UdpTransport| {
            let mut out = Vec::with_capacity(80);
            match sync_respond(sync_auth.as_ref(), d, t2, &base, &clock, &mut out) {
                Ok(()) => {
                    io.send_raw(&out);
                    io.counters.add("sync_answered", 1);
                }
                Err(e) => io.counters.reject(e.reason()),
            }
        };
        let mut log = match &self.cfg.log {
            Some(p) => Some(RowWriter::append(p, super::log::PLANT_FLUSH_EVERY)?),
            None => None,
        };
        let (n, m) = (self.plant.n(), self.plant.m());
        let mut rows = Vec::with_capacity(self.cfg.steps.min(1 << 20) as usize);
        let mut x = vec![0.0; n];
        let mut u = vec![0.0; m];
        let mut meas = Vec::with_capacity(128);
        let mut arrived: Vec<Vec<u8>> = Vec::new();
        let mut newest_cmd: Option<u64> = None;
        let mut last_cmd_tick: Option<u64> = None;
        let mut counters_extra = Counters::default();
        for t in 0..self.cfg.steps {
            // Phase 0: measure and send.
            let due = base.at(t, 0.0);
            self.io.poll_until(&clock, &base, due, &mut on_sync, stop);
            if stop() {
                break;
            }
            let jitter_ns = clock.now_ns() - due;
            x.copy_from_slice(self.plant.state());
            let mut y = x.clone();
            if let Some((d, _)) = self.disturbance.as_mut() {
                d.noise(&mut y);
            }
            self.sensor.measure(t, &y, &mut meas);
            let sc_bits = 8 * meas.len() as u64;
            if !meas.is_empty() {
                self.io.send(t, &meas);
            }
            // Phase 0.75: actuate.
            self.io.poll_until(
                &clock,
                &base,
                base.at(t, ACTUATOR_PHASE),
                &mut on_sync,
                stop,
            );
            arrived.clear();
            self.io.recv(t, &mut arrived);
            for a in &self.io.accepted {
                // The send tick of a command is its issue tick (header sequence).
                let issue = a.seq.map(u64::from).unwrap_or(a.stamp);
                newest_cmd = Some(newest_cmd.map_or(issue, |o| o.max(issue)));
            }
            let feedback_loss = arrived.is_empty();
            if !feedback_loss {
                last_cmd_tick = Some(t);
            }
            self.io.clear_accepted();
            u.iter_mut().for_each(|v| *v = 0.0);
            let rep = self.actuator.step(t, &arrived, &mut u);
            self.sensor.note_applied(rep.seq);
            let mut applied = rep.seq;
            let mut branch = rep.branch.to_string();
            let silent = match last_cmd_tick {
                Some(l) => t - l,
                None => 0,
            };
            if last_cmd_tick.is_some() && silent > self.cfg.hold_limit {
                self.sensor.note_applied(None);
                applied = None;
                u.iter_mut().for_each(|v| *v = 0.0);
                branch = "fallback.zero".into();
                counters_extra.add("fallback_ticks", 1);
            } else if feedback_loss {
                counters_extra.add("hold_ticks", 1);
            }
            let input_ratio = self.cfg.input_set.ratio(&u);
            let escaped = !self.cfg.escape_sets.is_empty()
                && self
                    .cfg
                    .escape_sets
                    .iter()
                    .all(|p| quad_form(p, &x) > 1.0 + 1e-9);
            let row = PlantRow {
                t,
                x: x.clone(),
                u: u.clone(),
                tau_ca: newest_cmd.map_or(-1, |s| t as i64 - s as i64),
                feedback_loss,
                branch,
                rejected: rep
                    .rejected
                    .iter()
                    .map(|(r, k)| (r.to_string(), *k))
                    .collect(),
                input_ratio,
                escaped,
                pldi_valid: self.plant.pldi_valid(),
                sc_bits,
                jitter_ns,
                applied,
            };
            if let Some(l) = log.as_mut() {
                l.write(&row)?;
            }
            rows.push(row);
            self.plant.step(t, &u);
            if let Some((d, tc)) = self.disturbance.as_mut() {
                let mut w = vec![0.0; x.len()];
                if d.process(t as f64 * *tc, &mut w) {
                    self.plant.disturb(&w);
                }
            }
        }
        if let Some(l) = log.as_mut() {
            l.flush()?;
        }
        let mut counters = self.io.counters.clone();
        for (k, v) in counters_extra.extra {
            counters.add(&k, v);
        }
        counters.add("steps", rows.len() as u64);
        Ok(PlantRun {
            rows,
            counters,
            time_base: base,
        })
    }
}
