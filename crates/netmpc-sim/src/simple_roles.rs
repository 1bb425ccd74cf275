//! A minimal scheme: the sensor sends `(t, x)` as little-endian `f64`s, the controller
//! applies `u = K x` to the newest measurement it has and sends `(t_x, u)`, the actuator
//! applies the newest command by stamp and holds it otherwise. It is the reference for
//! implementing roles and is used to test the engine independently of `netmpc-core`.
use crate::roles::{
    ActuatorReport, ActuatorRole, ControllerReport, ControllerRole, SensorRole, Tick,
};

fn put(out: &mut Vec<u8>, stamp: Tick, v: &[f64]) {
    out.clear();
    out.extend_from_slice(&stamp.to_le_bytes());
    for x in v {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

fn get(d: &[u8], len: usize) -> Option<(Tick, Vec<f64>)> {
    if d.len() != 8 + 8 * len {
        return None;
    }
    let stamp = Tick::from_le_bytes(d[..8].try_into().ok()?);
    let v = d[8..]
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    Some((stamp, v))
}

/// Sensor: `(t, x)`.
pub struct SimpleSensor;

impl SensorRole for SimpleSensor {
    fn measure(&mut self, t: Tick, x: &[f64], out: &mut Vec<u8>) {
        put(out, t, x);
    }
}

/// Controller `u = K x` on the newest measurement (`k` row-major m-by-n).
pub struct SimpleController {
    pub k: Vec<f64>,
    pub n: usize,
    pub m: usize,
    newest: Option<(Tick, Vec<f64>)>,
}

impl SimpleController {
    pub fn new(k: Vec<f64>, n: usize, m: usize) -> Self {
        Self {
            k,
            n,
            m,
            newest: None,
        }
    }
}

impl ControllerRole for SimpleController {
    fn step(&mut self, _t: Tick, arrived: &[Vec<u8>], out: &mut Vec<u8>) -> ControllerReport {
        let mut rejected = 0u32;
        for d in arrived {
            match get(d, self.n) {
                Some((s, x)) if self.newest.as_ref().is_none_or(|(o, _)| s > *o) => {
                    self.newest = Some((s, x))
                }
                Some(_) => {}
                None => rejected += 1,
            }
        }
        out.clear();
        let mut report = ControllerReport {
            branch: "none",
            certified: false,
            ..Default::default()
        };
        if let Some((s, x)) = &self.newest {
            let u: Vec<f64> = (0..self.m)
                .map(|i| (0..self.n).map(|j| self.k[i * self.n + j] * x[j]).sum())
                .collect();
            put(out, *s, &u);
            report.branch = "linear";
        }
        if rejected > 0 {
            report.rejected.push(("malformed", rejected));
        }
        report
    }
    fn state_bytes(&self) -> usize {
        8 * (self.n + 1)
    }
}

/// Actuator: newest command by stamp, held otherwise (zero before the first).
pub struct SimpleActuator {
    m: usize,
    held: Option<(Tick, Vec<f64>)>,
}

impl SimpleActuator {
    pub fn new(m: usize) -> Self {
        Self { m, held: None }
    }
}

impl ActuatorRole for SimpleActuator {
    fn step(&mut self, _t: Tick, arrived: &[Vec<u8>], u: &mut [f64]) -> ActuatorReport {
        let mut fresh = false;
        for d in arrived {
            if let Some((s, v)) = get(d, self.m) {
                if self.held.as_ref().is_none_or(|(o, _)| s > *o) {
                    self.held = Some((s, v));
                    fresh = true;
                }
            }
        }
        match &self.held {
            Some((s, v)) => {
                u.copy_from_slice(v);
                ActuatorReport {
                    branch: if fresh { "1.1" } else { "1.2" },
                    stamp: Some(*s),
                    seq: None,
                    rejected: vec![],
                }
            }
            None => {
                u.iter_mut().for_each(|x| *x = 0.0);
                ActuatorReport {
                    branch: "1.2",
                    stamp: None,
                    seq: None,
                    rejected: vec![],
                }
            }
        }
    }
    fn state_bytes(&self) -> usize {
        8 * (self.m + 1)
    }
}
