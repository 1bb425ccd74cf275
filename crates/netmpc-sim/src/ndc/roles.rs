//! The MPC-NDC scheme as [`crate::roles`] implementations: the same code runs in the
//! simulator and behind UDP nodes.
use crate::ndc::actuator::NdcActuator;
use crate::ndc::codec::{self, Kind};
use crate::ndc::controller::{NdcController, Offer};
use crate::ndc::qp::QpStatus;
use crate::ndc::{NdcDesign, NdcError};
use crate::roles::{
    ActuatorReport, ActuatorRole, ControllerReport, ControllerRole, SensorRole, Tick,
};
use std::time::Instant;

/// Add one rejection of `reason` to a report's counters.
fn bump(list: &mut Vec<(&'static str, u32)>, reason: &'static str) {
    match list.iter_mut().find(|(r, _)| *r == reason) {
        Some((_, c)) => *c += 1,
        None => list.push((reason, 1)),
    }
}

/// Sensor: encodes `(t, x)` as an NDC measurement packet.
#[derive(Clone, Debug, Default)]
pub struct NdcSensorRole;

impl SensorRole for NdcSensorRole {
    fn measure(&mut self, t: Tick, x: &[f64], out: &mut Vec<u8>) {
        codec::encode_measurement(t as u32, x, out);
    }
}

/// Controller: decodes measurements, runs [`NdcController`], encodes the sequence.
pub struct NdcControllerRole {
    ctrl: NdcController,
    x: Vec<f64>,
}

impl NdcControllerRole {
    pub fn new(design: NdcDesign) -> Result<Self, NdcError> {
        let n = design.n();
        Ok(Self {
            ctrl: NdcController::new(design)?,
            x: vec![0.0; n],
        })
    }
    pub fn controller(&self) -> &NdcController {
        &self.ctrl
    }
}

impl ControllerRole for NdcControllerRole {
    fn step(&mut self, t: Tick, arrived: &[Vec<u8>], out: &mut Vec<u8>) -> ControllerReport {
        let start = Instant::now();
        out.clear();
        let mut rep = ControllerReport {
            branch: "ndc.wait",
            ..Default::default()
        };
        let n = self.x.len();
        for d in arrived {
            match codec::decode(d, Kind::Measurement, n, 1, &mut self.x) {
                Ok(s) => {
                    let stamp = codec::unwrap_stamp(t, s);
                    match self.ctrl.offer(t, stamp, &self.x) {
                        Offer::Newer => {}
                        Offer::Duplicate => bump(&mut rep.rejected, "duplicate"),
                        Offer::Stale => bump(&mut rep.rejected, "stale"),
                        Offer::Future => bump(&mut rep.rejected, "future"),
                        Offer::Malformed => bump(&mut rep.rejected, "malformed"),
                    }
                }
                Err(e) => bump(&mut rep.rejected, e.reason()),
            }
        }
        if let Some(o) = self.ctrl.compute(t) {
            let (seq, _) = self.ctrl.sequence();
            codec::encode_sequence(o.t_start as u32, self.ctrl.design().m(), seq, out);
            rep.infeasible = o.status != QpStatus::Solved;
            rep.branch = if rep.infeasible {
                "ndc.shift"
            } else {
                "ndc.solve"
            };
        }
        // MPC-NDC carries no certificate (nominal model, no invariant set).
        rep.certified = false;
        rep.solve_ns = start.elapsed().as_nanos() as u64;
        rep
    }

    fn state_bytes(&self) -> usize {
        self.ctrl.state_bytes() + self.x.len() * std::mem::size_of::<f64>()
    }
}

/// Actuator: decodes sequences into the buffer and applies the element by age.
pub struct NdcActuatorRole {
    act: NdcActuator,
    buf: Vec<f64>,
    m: usize,
    nc: usize,
}

impl NdcActuatorRole {
    pub fn new(m: usize, nc: usize) -> Self {
        Self {
            act: NdcActuator::new(m, nc),
            buf: vec![0.0; m * nc],
            m,
            nc,
        }
    }
    /// For a design.
    pub fn for_design(design: &NdcDesign) -> Self {
        Self::new(design.m(), design.settings.horizon)
    }
}

impl ActuatorRole for NdcActuatorRole {
    fn step(&mut self, t: Tick, arrived: &[Vec<u8>], u: &mut [f64]) -> ActuatorReport {
        let mut rep = ActuatorReport::default();
        for d in arrived {
            match codec::decode(d, Kind::Sequence, self.m, self.nc, &mut self.buf) {
                Ok(s) => {
                    let stamp = codec::unwrap_stamp(t, s);
                    if !self.act.offer(stamp, &self.buf) {
                        bump(&mut rep.rejected, "stale");
                    }
                }
                Err(e) => bump(&mut rep.rejected, e.reason()),
            }
        }
        rep.branch = self.act.input(t, u).label();
        rep.stamp = self.act.stamp();
        rep
    }

    fn state_bytes(&self) -> usize {
        self.act.state_bytes()
    }
}
