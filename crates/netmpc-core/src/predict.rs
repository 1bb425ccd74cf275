//! Delay compensation (`docs/theory.md` §8, "Delay compensation"): the controller's record of
//! the commands it issued, the reconstruction of the inputs the plant applied, and the
//! nominal-model prediction of the state at the instant a new command takes effect.
//!
//! # What is predicted
//!
//! A command issued at `t` takes effect at `t + delta`: `delta = d` with a fixed-playback
//! actuator ([`Delivery::Playback`]), else the last C->A lag the sensor reported
//! ([`Delivery::LastSeen`]). From the newest measurement `(x, t_x)` with its applied-input
//! report `s_a` (the issue time of the command in force at `t_x - 1`), the controller rolls
//! the nominal model `x(k+1) = A_nom x(k) + B_nom u(k)` for `k = t_x .. t + delta - 1`
//! with the inputs [`CommandRing::applied_at`] reconstructs. The prediction age is
//! `a = t + delta - t_x`.
//!
//! # Which inputs were applied
//!
//! `u(k)` is the newest recorded command issued at `s <= k - delta` (and not older than
//! `s_a`); before any, the one of `s_a`; with neither, zero (what the actuator applies
//! before its first command). With fixed playback and no lost or late command this is
//! exactly what the actuator applies; with [`Delivery::LastSeen`] it is a guess, which is
//! why such predictions are never certified.
// Dense kernels index several arrays over runtime dimensions.
#![allow(clippy::needless_range_loop)]
use crate::design::CoreDesign;
use crate::linalg;
use num_traits::Float;

/// Capacity of the command record (samples). A prediction needs the commands of the
/// last `a + 1` samples, so the age is limited to `RING - 1`.
pub const RING: usize = 64;

/// How the controller treats the age of its information.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compensation {
    /// The paper's NCS-MPC-Algorithm as printed: the aged measurement is used as if it
    /// were the current state; steps 1.2.1.1 / 1.2.2 on data loss.
    #[default]
    None,
    /// Predict the state at the instant the command takes effect (this module).
    Predict,
    /// The countdown controller on the design's LK window sequence
    /// ([`crate::controller::window::WindowController`], its own state machine:
    /// [`crate::controller::Controller::new`] refuses this mode).
    Window,
}

impl Compensation {
    /// `"none"` / `"predict"` / `"window"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Compensation::None => "none",
            Compensation::Predict => "predict",
            Compensation::Window => "window",
        }
    }
}

/// The nominal model of the prediction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NominalModel {
    /// `A_nom = mean_j Phi_j`, `B_nom = mean_j G_j`: the model the design's
    /// prediction-error bound is computed for.
    #[default]
    VertexMean,
    /// One vertex `(Phi_j, G_j)` (not covered by the design's bound).
    Vertex(usize),
}

/// When a command issued at `t` takes effect.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Delivery {
    /// The actuator applies it at exactly `t + d` (fixed playback): applied inputs known
    /// while the sensor's reports show the schedule holding (lag `<= d`). When the
    /// reported lag exceeds `d` (late or lost commands; the actuator then applies late
    /// commands on arrival), the controller assumes that lag, as [`Delivery::LastSeen`],
    /// and its commands are not certified until the schedule holds again.
    Playback(u32),
    /// The actuator applies the newest command it received; the controller assumes the
    /// last C->A lag the sensor reported (initially `tau_c_max`). Never certified.
    LastSeen,
}

/// Prediction settings (builder). Defaults: vertex-mean model, fixed playback with
/// `d = 1`, no age limit beyond the record ([`RING`]` - 1`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PredictionSettings {
    pub model: NominalModel,
    pub delivery: Delivery,
    /// Largest prediction age; past it the last command is resent ([`crate::outcome::Branch::P_Hold`]).
    pub max_age: Option<u32>,
}

impl Default for PredictionSettings {
    fn default() -> Self {
        PredictionSettings {
            model: NominalModel::VertexMean,
            delivery: Delivery::Playback(1),
            max_age: None,
        }
    }
}

impl PredictionSettings {
    pub fn model(mut self, m: NominalModel) -> Self {
        self.model = m;
        self
    }
    pub fn delivery(mut self, d: Delivery) -> Self {
        self.delivery = d;
        self
    }
    pub fn max_age(mut self, a: Option<u32>) -> Self {
        self.max_age = a;
        self
    }
}

/// The nominal model `(A_nom, B_nom)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nominal<T, const NX: usize, const NU: usize> {
    a: [[T; NX]; NX],
    b: [[T; NU]; NX],
    n: usize,
    m: usize,
}

impl<T: Float, const NX: usize, const NU: usize> Nominal<T, NX, NU> {
    /// The model `model` of design `d` (`None`: a vertex index out of range).
    pub fn from_design<const NV: usize, const NS: usize>(
        d: &CoreDesign<T, NX, NU, NV, NS>,
        model: NominalModel,
    ) -> Option<Self> {
        let (n, m, l) = (d.n(), d.m(), d.l());
        let mut a = [[T::zero(); NX]; NX];
        let mut b = [[T::zero(); NU]; NX];
        let (first, count) = match model {
            NominalModel::VertexMean => (0, l),
            NominalModel::Vertex(j) if j < l => (j, 1),
            NominalModel::Vertex(_) => return None,
        };
        let w = T::one() / T::from(count)?;
        for j in first..first + count {
            for r in 0..n {
                for c in 0..n {
                    a[r][c] = a[r][c] + d.phi(j)[r][c] * w;
                }
                for c in 0..m {
                    b[r][c] = b[r][c] + d.g(j)[r][c] * w;
                }
            }
        }
        Some(Nominal { a, b, n, m })
    }

    /// `x := A_nom x + B_nom u`.
    pub fn step(&self, x: &mut [T; NX], u: &[T]) {
        let mut y = [T::zero(); NX];
        linalg::mat_vec(&self.a, self.n, self.n, &x[..], &mut y);
        let mut bu = [T::zero(); NX];
        linalg::mat_vec(&self.b, self.n, self.m, u, &mut bu);
        for r in 0..self.n {
            x[r] = y[r] + bu[r];
        }
    }
}

/// One recorded command: its issue time and input.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Issued<T, const NU: usize> {
    at: u32,
    u: [T; NU],
}

/// The controller's record of the commands it issued in the last [`RING`] samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandRing<T, const NU: usize> {
    slots: [Option<Issued<T, NU>>; RING],
}

impl<T: Float, const NU: usize> Default for CommandRing<T, NU> {
    fn default() -> Self {
        CommandRing {
            slots: [None; RING],
        }
    }
}

impl<T: Float, const NU: usize> CommandRing<T, NU> {
    /// Record the command issued at `at`.
    pub fn record(&mut self, at: u32, u: &[T; NU]) {
        self.slots[at as usize % RING] = Some(Issued { at, u: *u });
    }
    /// The command issued at exactly `at`, if recorded and not overwritten.
    pub fn issued(&self, at: u32) -> Option<&[T; NU]> {
        match &self.slots[at as usize % RING] {
            Some(c) if c.at == at => Some(&c.u),
            _ => None,
        }
    }
    /// The newest command issued at or before `at`, searching back at most `span`
    /// samples: `(issue time, input)`.
    pub fn newest_at_or_before(&self, at: u32, span: u32) -> Option<(u32, &[T; NU])> {
        (0..=span.min(RING as u32 - 1))
            .map(|k| at.wrapping_sub(k))
            .find_map(|s| self.issued(s).map(|u| (s, u)))
    }
}

/// The prediction of `x(t + delta)` from `(x, t_x)` with applied-input report
/// `applied`: rolls the nominal model over `a = t + delta - t_x` samples (module docs).
/// `a` must be below [`RING`] (checked by the caller).
pub fn predict<T: Float, const NX: usize, const NU: usize>(
    nominal: &Nominal<T, NX, NU>,
    ring: &CommandRing<T, NU>,
    x: &[T; NX],
    t_x: u32,
    applied: Option<u32>,
    delta: u32,
    age: u32,
) -> [T; NX] {
    let mut xh = *x;
    // The input in force at t_x - 1: the reported command, else the newest the
    // controller expects to have reached the actuator by then.
    let reported = applied.and_then(|s| ring.issued(s).map(|u| (s, *u)));
    let mut cur: Option<(u32, [T; NU])> = reported.or_else(|| {
        ring.newest_at_or_before(t_x.wrapping_sub(1).wrapping_sub(delta), RING as u32 - 1)
            .map(|(s, u)| (s, *u))
    });
    for k in 0..age {
        let tau = t_x.wrapping_add(k);
        // A command issued at tau - delta takes effect at tau.
        let s = tau.wrapping_sub(delta);
        if let Some(u) = ring.issued(s) {
            let newer = match cur {
                Some((c, _)) => crate::codec::stamp_newer(s, c),
                None => true,
            };
            if newer {
                cur = Some((s, *u));
            }
        }
        let u = cur.map(|(_, u)| u).unwrap_or([T::zero(); NU]);
        nominal.step(&mut xh, &u);
    }
    xh
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::{Family, InputBound};

    type D = CoreDesign<f64, 2, 1, 2, 2>;

    /// Scalar-like double integrator vertices: `Phi_1 = [1 1; 0 1]`, `Phi_2 = [1 1; 0 0.5]`,
    /// `G_1 = G_2 = [0; 1]`.
    fn design() -> D {
        let mut d = D::new(2, 1, 2, InputBound::Box { u_max: [1.0] }).unwrap();
        d.set_vertex(0, &[1.0, 1.0, 0.0, 1.0], &[0.0, 1.0]).unwrap();
        d.set_vertex(1, &[1.0, 1.0, 0.0, 0.5], &[0.0, 1.0]).unwrap();
        d.push_set(Family::Dd, &[1.0, 0.0, 0.0, 1.0], &[0.0, 0.0], &[0.0, 0.0])
            .unwrap();
        d
    }

    #[test]
    fn vertex_mean_and_vertex_models() {
        let d = design();
        let nm = Nominal::from_design(&d, NominalModel::VertexMean).unwrap();
        let mut x = [1.0, 2.0];
        nm.step(&mut x, &[0.5]);
        // A_nom = [1 1; 0 0.75]: x = [3, 1.5 + 0.5]
        assert_eq!(x, [3.0, 2.0]);
        let v = Nominal::from_design(&d, NominalModel::Vertex(1)).unwrap();
        let mut x = [1.0, 2.0];
        v.step(&mut x, &[0.0]);
        assert_eq!(x, [3.0, 1.0]);
        assert!(Nominal::from_design(&d, NominalModel::Vertex(2)).is_none());
    }

    #[test]
    fn ring_keeps_the_last_ring_samples() {
        let mut r = CommandRing::<f64, 1>::default();
        for t in 0..100u32 {
            r.record(t, &[t as f64]);
        }
        assert_eq!(r.issued(99), Some(&[99.0]));
        assert_eq!(r.issued(36), Some(&[36.0]));
        assert_eq!(r.issued(35), None, "overwritten by 99");
        assert_eq!(r.newest_at_or_before(200, 10), None);
        assert_eq!(r.newest_at_or_before(105, 10), Some((99, &[99.0])));
    }

    /// Exact playback reconstruction against a hand-rolled simulation of the actuator.
    #[test]
    fn playback_prediction_matches_the_actuator_schedule() {
        let d = design();
        let nm = Nominal::from_design(&d, NominalModel::Vertex(0)).unwrap();
        let mut ring = CommandRing::<f64, 1>::default();
        let delta = 2;
        // Commands issued at 0..=9 with u = 0.1 k (k = 4 was never issued).
        for k in 0..10u32 {
            if k != 4 {
                ring.record(k, &[0.1 * k as f64]);
            }
        }
        // Truth: the actuator applies the command of k - 2 at k, holds when missing.
        let mut applied = [0.0; 20];
        let mut last = 0.0;
        for (k, a) in applied.iter_mut().enumerate() {
            if k >= 2 && k - 2 < 10 && k - 2 != 4 {
                last = 0.1 * (k - 2) as f64;
            }
            *a = last;
        }
        // Measurement at t_x = 5 of x(5); the sensor reports the command applied at 4
        // (issued at 2). Predict x(t + delta) at t = 8: a = 8 + 2 - 5 = 5 samples.
        let x5 = [0.3, -0.2];
        let xh = predict(&nm, &ring, &x5, 5, Some(2), delta, 5);
        let mut x = x5;
        for a in applied.iter().take(10).skip(5) {
            nm.step(&mut x, &[*a]);
        }
        for (p, q) in xh.iter().zip(&x) {
            assert!((p - q).abs() < 1e-12, "{xh:?} vs {x:?}");
        }
    }
}
