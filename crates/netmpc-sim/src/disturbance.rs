//! Plant disturbances of a scenario (`docs/scenario-format.md`, `[disturbance]`): a
//! bounded additive process disturbance `x(t+1) = f(x(t), u(t)) + w(t)`, measurement noise
//! `y(t) = x(t) + v(t)` seen by the sensor, and, for the robot, a mismatch of the true
//! physical parameters against the design's.
//!
//! Draws come from their own sub-seeds of the run seed, so enabling a disturbance does
//! not change the channel draws.
use crate::scenario::{Cx, ScenarioError};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// The process disturbance `w(t)`.
#[derive(Clone, Debug, PartialEq)]
pub enum ProcessKind {
    /// `w(t) = value`.
    Constant(Vec<f64>),
    /// `w_k(t)` uniform in `[-bound_k, bound_k]`, independent per sample.
    Uniform(Vec<f64>),
    /// `w_k(t) = amplitude_k sin(2 pi time / period)`.
    Sine { amplitude: Vec<f64>, period: f64 },
}

/// A process disturbance active on `[from, until)` (s).
#[derive(Clone, Debug, PartialEq)]
pub struct ProcessSpec {
    pub kind: ProcessKind,
    pub from: f64,
    pub until: f64,
}

/// Robot only: true parameters = design parameters times these factors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mismatch {
    pub mass: f64,
    pub inertia: f64,
    /// Both viscous frictions `b_v`, `b_w`.
    pub friction: f64,
}

impl Default for Mismatch {
    fn default() -> Self {
        Mismatch {
            mass: 1.0,
            inertia: 1.0,
            friction: 1.0,
        }
    }
}

/// Every disturbance of a scenario (all off by default).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DisturbanceSpec {
    pub process: Option<ProcessSpec>,
    /// Uniform measurement-noise bounds per state (`|v_k| <= bound_k`).
    pub noise: Option<Vec<f64>>,
    pub mismatch: Option<Mismatch>,
}

impl DisturbanceSpec {
    /// Whether anything is switched on.
    pub fn is_active(&self) -> bool {
        self.process.is_some() || self.noise.is_some() || self.mismatch.is_some()
    }
    /// Dimension of every vector (must be the state dimension), for validation.
    pub fn dims(&self) -> Vec<(&'static str, usize)> {
        let mut v = Vec::new();
        if let Some(p) = &self.process {
            let n = match &p.kind {
                ProcessKind::Constant(x) | ProcessKind::Uniform(x) => x.len(),
                ProcessKind::Sine { amplitude, .. } => amplitude.len(),
            };
            v.push(("disturbance.process", n));
        }
        if let Some(b) = &self.noise {
            v.push(("disturbance.measurement_noise", b.len()));
        }
        v
    }
}

/// The per-run generator of `w(t)` and `v(t)`.
pub struct Disturbance {
    spec: DisturbanceSpec,
    rng_w: StdRng,
    rng_v: StdRng,
}

impl Disturbance {
    pub fn new(spec: DisturbanceSpec, seed_w: u64, seed_v: u64) -> Self {
        Disturbance {
            spec,
            rng_w: StdRng::seed_from_u64(seed_w),
            rng_v: StdRng::seed_from_u64(seed_v),
        }
    }

    /// `w(t)` at `time` (s) into `w` (zeroed when inactive); returns whether it is active.
    pub fn process(&mut self, time: f64, w: &mut [f64]) -> bool {
        w.iter_mut().for_each(|v| *v = 0.0);
        let Some(p) = &self.spec.process else {
            return false;
        };
        if time < p.from || time >= p.until {
            return false;
        }
        match &p.kind {
            ProcessKind::Constant(c) => w.iter_mut().zip(c).for_each(|(d, s)| *d = *s),
            ProcessKind::Uniform(b) => {
                for (d, s) in w.iter_mut().zip(b) {
                    *d = if *s > 0.0 {
                        self.rng_w.random_range(-*s..=*s)
                    } else {
                        0.0
                    };
                }
            }
            ProcessKind::Sine { amplitude, period } => {
                let ph = (2.0 * std::f64::consts::PI * time / period).sin();
                w.iter_mut().zip(amplitude).for_each(|(d, a)| *d = a * ph);
            }
        }
        true
    }

    /// Add the measurement noise `v(t)` to `y`.
    pub fn noise(&mut self, y: &mut [f64]) {
        if let Some(b) = &self.spec.noise {
            for (d, s) in y.iter_mut().zip(b) {
                if *s > 0.0 {
                    *d += self.rng_v.random_range(-*s..=*s);
                }
            }
        }
    }
}

impl Cx<'_> {
    /// `[disturbance]` (module docs).
    pub(crate) fn disturbance(&self, t: &toml::Table) -> Result<DisturbanceSpec, ScenarioError> {
        self.known(
            t,
            "disturbance",
            &["process", "from", "until", "measurement_noise", "mismatch"],
        )?;
        let from = t
            .get("from")
            .map(|v| self.f64(v, "disturbance.from"))
            .transpose()?
            .unwrap_or(0.0);
        let until = t
            .get("until")
            .map(|v| self.f64(v, "disturbance.until"))
            .transpose()?
            .unwrap_or(f64::INFINITY);
        if until <= from {
            return Err(self.invalid(
                "disturbance.until",
                format!("{until} must be later than disturbance.from = {from}"),
            ));
        }
        let process = match t.get("process") {
            None => None,
            Some(v) => {
                let p = self.table(v, "disturbance.process")?;
                let f = "disturbance.process";
                let kind = match self.string(
                    self.req(p, f, "kind", "\"constant\", \"uniform\" or \"sine\"")?,
                    "disturbance.process.kind",
                )? {
                    "constant" => {
                        self.known(p, f, &["kind", "value"])?;
                        ProcessKind::Constant(self.vec_f64(
                            self.req(p, f, "value", "the constant w per state")?,
                            "disturbance.process.value",
                        )?)
                    }
                    "uniform" => {
                        self.known(p, f, &["kind", "bound"])?;
                        let b = self.vec_f64(
                            self.req(p, f, "bound", "|w_k| <= bound_k per state")?,
                            "disturbance.process.bound",
                        )?;
                        self.nonneg(&b, "disturbance.process.bound")?;
                        ProcessKind::Uniform(b)
                    }
                    "sine" => {
                        self.known(p, f, &["kind", "amplitude", "period"])?;
                        let amplitude = self.vec_f64(
                            self.req(p, f, "amplitude", "the amplitude per state")?,
                            "disturbance.process.amplitude",
                        )?;
                        let period = self.pos_f64(
                            self.req(p, f, "period", "the period in seconds")?,
                            "disturbance.process.period",
                        )?;
                        ProcessKind::Sine { amplitude, period }
                    }
                    o => {
                        return Err(self.invalid(
                            "disturbance.process.kind",
                            format!("`{o}`: expected \"constant\", \"uniform\" or \"sine\""),
                        ))
                    }
                };
                Some(ProcessSpec { kind, from, until })
            }
        };
        let noise = match t.get("measurement_noise") {
            None => None,
            Some(v) => {
                let b = self.vec_f64(v, "disturbance.measurement_noise")?;
                self.nonneg(&b, "disturbance.measurement_noise")?;
                Some(b)
            }
        };
        let mismatch = match t.get("mismatch") {
            None => None,
            Some(v) => {
                let m = self.table(v, "disturbance.mismatch")?;
                self.known(m, "disturbance.mismatch", &["mass", "inertia", "friction"])?;
                let get = |k: &str| -> Result<f64, ScenarioError> {
                    match m.get(k) {
                        None => Ok(1.0),
                        Some(v) => self.pos_f64(v, &format!("disturbance.mismatch.{k}")),
                    }
                };
                Some(Mismatch {
                    mass: get("mass")?,
                    inertia: get("inertia")?,
                    friction: get("friction")?,
                })
            }
        };
        Ok(DisturbanceSpec {
            process,
            noise,
            mismatch,
        })
    }

    fn nonneg(&self, b: &[f64], field: &str) -> Result<(), ScenarioError> {
        match b.iter().position(|v| *v < 0.0) {
            Some(i) => {
                Err(self.invalid(&format!("{field}[{i}]"), format!("{} must be >= 0", b[i])))
            }
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_draws_stay_in_bounds_and_respect_the_window() {
        let spec = DisturbanceSpec {
            process: Some(ProcessSpec {
                kind: ProcessKind::Uniform(vec![0.5, 0.0]),
                from: 1.0,
                until: 2.0,
            }),
            noise: Some(vec![0.1, 0.2]),
            mismatch: None,
        };
        let mut d = Disturbance::new(spec, 1, 2);
        let mut w = [9.0; 2];
        assert!(!d.process(0.5, &mut w));
        assert_eq!(w, [0.0, 0.0]);
        let mut seen = 0.0f64;
        for k in 0..1000 {
            assert!(d.process(1.0 + k as f64 * 1e-3, &mut w));
            assert!(w[0].abs() <= 0.5 && w[1] == 0.0);
            seen = seen.max(w[0].abs());
        }
        assert!(seen > 0.45, "draws cover the bound");
        assert!(!d.process(2.0, &mut w));
        let mut y = [1.0, 1.0];
        d.noise(&mut y);
        assert!((y[0] - 1.0).abs() <= 0.1 && (y[1] - 1.0).abs() <= 0.2);
    }
}
