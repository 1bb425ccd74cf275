//! The nonlinear robot of paper section 5 (docs/theory.md §10, "The robot example") as a simulated plant.
//!
//! - The **reference** is generated with the same truth model
//!   ([`netmpc_artifact::robot::dynamics`]): it starts at `(0, 0, v_ref, 0, omega_r(0))` and is
//!   driven by the zero-order-hold nominal torques
//!   `u_hat(t) = nominal_torques(omega_r(t), omega_r'(t))` of a smooth turn-rate profile
//!   ([`ReferenceProfile`], `|omega_r| <= omega_ref_max`).
//! - The **truth plant** is integrated with classical RK4 (`substeps` per sample, default
//!   10) under the zero-order-hold absolute torques `u_hat(t) + u~(t)`, `u~` the input the
//!   actuator applied.
//! - The controlled state is the path-frame error `e = tracking_error(s, r)` (the `x0..x4`
//!   of the trace); the PLDI box is checked at every sample with
//!   [`netmpc_artifact::robot::pldi_valid`] (tolerance 1e-9) at the reference's actual turn
//!   rate `r[4]`.
use super::Plant;
use crate::roles::Tick;
use netmpc_artifact::robot::{self, RobotParams};

/// The reference turn-rate profile `omega_r(t)` (rad/s), `t` in seconds.
#[derive(Clone, Debug, PartialEq)]
pub enum ReferenceProfile {
    /// `omega_r = omega` (a circle, or a straight line for 0).
    Constant { omega: f64 },
    /// `omega_r = amplitude sin(2 pi t / period)`: a gentle S-curve.
    Sine { amplitude: f64, period: f64 },
}

impl ReferenceProfile {
    /// `(omega_r(t), omega_r'(t))`.
    pub fn eval(&self, t: f64) -> (f64, f64) {
        match *self {
            ReferenceProfile::Constant { omega } => (omega, 0.0),
            ReferenceProfile::Sine { amplitude, period } => {
                let w = 2.0 * std::f64::consts::PI / period;
                (amplitude * (w * t).sin(), amplitude * w * (w * t).cos())
            }
        }
    }
    /// `max |omega_r|`.
    pub fn max_abs(&self) -> f64 {
        match *self {
            ReferenceProfile::Constant { omega } => omega.abs(),
            ReferenceProfile::Sine { amplitude, .. } => amplitude.abs(),
        }
    }
}

/// One sample of the absolute path: robot pose and reference pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub x_ref: f64,
    pub y_ref: f64,
    pub theta_ref: f64,
}

/// Bad robot setup.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("the robot has 5 states, initial error has {0} entries")]
    InitialDim(usize),
    #[error(
        "reference turn rate reaches {got} rad/s, beyond omega_ref_max = {max} covered by the PLDI"
    )]
    TurnRate { got: f64, max: f64 },
    #[error("substeps must be >= 1")]
    Substeps,
    #[error("the x_max of the design has {0} entries, expected 5")]
    XMax(usize),
}

/// One classical RK4 step of `s' = f(s)` over `h`.
pub fn rk4_step<F: Fn(&[f64; 5]) -> [f64; 5]>(f: &F, s: &[f64; 5], h: f64) -> [f64; 5] {
    let add = |a: &[f64; 5], b: &[f64; 5], k: f64| {
        let mut o = [0.0; 5];
        for i in 0..5 {
            o[i] = a[i] + k * b[i];
        }
        o
    };
    let k1 = f(s);
    let k2 = f(&add(s, &k1, h / 2.0));
    let k3 = f(&add(s, &k2, h / 2.0));
    let k4 = f(&add(s, &k3, h));
    let mut o = [0.0; 5];
    for i in 0..5 {
        o[i] = s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    o
}

/// The robot plant.
pub struct RobotPlant {
    params: RobotParams,
    /// The true parameters of the simulated robot (`params` unless a mismatch is set);
    /// the feedforward and the reference use `params`.
    truth: RobotParams,
    x_max: Vec<f64>,
    profile: ReferenceProfile,
    tc: f64,
    substeps: u32,
    s: [f64; 5],
    r: [f64; 5],
    e: [f64; 5],
    record: bool,
    path: Vec<PathPoint>,
}

impl RobotPlant {
    /// `e0` is the initial path-frame error; `record` keeps the absolute path.
    pub fn new(
        params: RobotParams,
        x_max: Vec<f64>,
        profile: ReferenceProfile,
        tc: f64,
        substeps: u32,
        e0: &[f64],
        record: bool,
    ) -> Result<Self, RobotError> {
        if e0.len() != 5 {
            return Err(RobotError::InitialDim(e0.len()));
        }
        if x_max.len() != 5 {
            return Err(RobotError::XMax(x_max.len()));
        }
        if substeps == 0 {
            return Err(RobotError::Substeps);
        }
        if profile.max_abs() > params.omega_ref_max * (1.0 + 1e-12) {
            return Err(RobotError::TurnRate {
                got: profile.max_abs(),
                max: params.omega_ref_max,
            });
        }
        let (w0, _) = profile.eval(0.0);
        let r = [0.0, 0.0, params.v_ref, 0.0, w0];
        let e: [f64; 5] = [e0[0], e0[1], e0[2], e0[3], e0[4]];
        let s = robot::state_from_error(&r, &e);
        let mut p = Self {
            truth: params.clone(),
            params,
            x_max,
            profile,
            tc,
            substeps,
            s,
            r,
            e,
            record,
            path: Vec::new(),
        };
        p.push_path(0.0);
        Ok(p)
    }

    fn push_path(&mut self, t: f64) {
        if self.record {
            self.path.push(PathPoint {
                t,
                x: self.s[0],
                y: self.s[1],
                theta: self.s[3],
                x_ref: self.r[0],
                y_ref: self.r[1],
                theta_ref: self.r[3],
            });
        }
    }

    /// Simulate a robot whose true mass, inertia and frictions are the design's times the
    /// factors of `m` (the controller and the feedforward keep the design's).
    pub fn with_mismatch(mut self, m: &crate::disturbance::Mismatch) -> Self {
        self.truth.mass = self.params.mass * m.mass;
        self.truth.inertia = self.params.inertia * m.inertia;
        self.truth.b_v = self.params.b_v * m.friction;
        self.truth.b_w = self.params.b_w * m.friction;
        self
    }

    /// Absolute robot state `[x, y, v, theta, omega]`.
    pub fn absolute(&self) -> &[f64; 5] {
        &self.s
    }
    /// Reference state.
    pub fn reference(&self) -> &[f64; 5] {
        &self.r
    }
}

impl Plant for RobotPlant {
    fn n(&self) -> usize {
        5
    }
    fn m(&self) -> usize {
        2
    }
    fn state(&self) -> &[f64] {
        &self.e
    }
    fn step(&mut self, t: Tick, u: &[f64]) {
        let time = t as f64 * self.tc;
        let (w, wd) = self.profile.eval(time);
        let uh = robot::nominal_torques(&self.params, w, wd);
        let ua = [uh[0] + u[0], uh[1] + u[1]];
        let h = self.tc / self.substeps as f64;
        let p = &self.params;
        let q = &self.truth;
        let fr = |x: &[f64; 5]| robot::dynamics(p, x, &uh);
        let fs = |x: &[f64; 5]| robot::dynamics(q, x, &ua);
        for _ in 0..self.substeps {
            self.r = rk4_step(&fr, &self.r, h);
            self.s = rk4_step(&fs, &self.s, h);
        }
        self.e = robot::tracking_error(&self.s, &self.r);
        self.push_path(time + self.tc);
    }
    fn disturb(&mut self, w: &[f64]) {
        self.e.iter_mut().zip(w).for_each(|(e, d)| *e += d);
        self.s = robot::state_from_error(&self.r, &self.e);
    }
    fn pldi_valid(&self) -> Option<bool> {
        Some(robot::pldi_valid(
            &self.params,
            &self.x_max,
            &self.e,
            self.r[4],
            1e-9,
        ))
    }
    fn path(&self) -> Option<&[PathPoint]> {
        if self.record {
            Some(&self.path)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn params() -> RobotParams {
        RobotParams {
            mass: 5.0,
            inertia: 0.1,
            wheel_radius: 0.05,
            half_axle: 0.15,
            b_v: 1.0,
            b_w: 0.05,
            v_ref: 0.5,
            omega_ref_max: 0.5,
        }
    }

    /// RK4 against the closed form of `v' = -b v / M` (free deceleration from v0):
    /// `v(t) = v0 exp(-b t / M)`, `x(t) = v0 M/b (1 - exp(-b t/M))` on a straight line.
    #[test]
    fn rk4_matches_closed_form_deceleration() {
        let p = params();
        let f = |s: &[f64; 5]| robot::dynamics(&p, s, &[0.0, 0.0]);
        let mut s = [0.0, 0.0, 1.0, 0.0, 0.0];
        let h = 0.001;
        for _ in 0..2000 {
            s = rk4_step(&f, &s, h);
        }
        let k = p.b_v / p.mass;
        let t: f64 = 2.0;
        let v = (-k * t).exp();
        let x = (1.0 - (-k * t).exp()) / k;
        assert!((s[2] - v).abs() < 1e-12, "{} vs {v}", s[2]);
        assert!((s[0] - x).abs() < 1e-11, "{} vs {x}", s[0]);
        assert!(s[1].abs() < 1e-15);
    }

    /// Under nominal torques and zero error, the robot stays on the reference (circle of
    /// radius v/omega: closed form).
    #[test]
    fn zero_error_follows_a_circle() {
        let p = params();
        let prof = ReferenceProfile::Constant { omega: 0.25 };
        let mut plant = RobotPlant::new(
            p.clone(),
            vec![1.0, 1.0, 0.3, 1.2, 3.0],
            prof,
            0.01,
            10,
            &[0.0; 5],
            true,
        )
        .unwrap();
        for t in 0..1000 {
            plant.step(t, &[0.0, 0.0]);
        }
        let e = plant.state();
        assert!(e.iter().all(|v| v.abs() < 1e-9), "{e:?}");
        // Circle: x = R sin(w t), y = R (1 - cos(w t)), R = v / w, at t = 10 s.
        let (rr, w, t) = (0.5 / 0.25, 0.25, 10.0_f64);
        let r = plant.reference();
        assert!((r[0] - rr * (w * t).sin()).abs() < 1e-8);
        assert!((r[1] - rr * (1.0 - (w * t).cos())).abs() < 1e-8);
        assert_eq!(plant.path().unwrap().len(), 1001);
    }

    #[test]
    fn initial_error_is_reproduced_and_pldi_checked() {
        let p = params();
        let prof = ReferenceProfile::Sine {
            amplitude: 0.3,
            period: 60.0,
        };
        let e0 = [0.5, 0.3, 0.0, std::f64::consts::FRAC_PI_3, 0.0];
        let plant = RobotPlant::new(
            p.clone(),
            vec![1.0, 1.0, 0.3, 1.2, 3.0],
            prof.clone(),
            0.01,
            10,
            &e0,
            false,
        )
        .unwrap();
        for (s, e) in plant.state().iter().zip(e0) {
            assert!((s - e).abs() < 1e-12);
        }
        assert_eq!(plant.pldi_valid(), Some(true));
        let bad = RobotPlant::new(
            p.clone(),
            vec![1.0, 1.0, 0.3, 1.2, 3.0],
            prof,
            0.01,
            10,
            &[0.0, 0.0, 0.0, 1.3, 0.0],
            false,
        )
        .unwrap();
        assert_eq!(bad.pldi_valid(), Some(false));
        let fast = ReferenceProfile::Constant { omega: 0.9 };
        assert!(RobotPlant::new(p, vec![1.0; 5], fast, 0.01, 10, &e0, false).is_err());
    }
}
