//! The mobile robot of paper section 5 (docs/theory.md §10, "The robot example"): a differential drive
//! tracking a reference path, and the PLDI of its path-frame (Kanayama-type) tracking error.
//!
//! ## Truth model (continuous time)
//! State `[x, y, v, theta, omega]`, input wheel torques `[T_L, T_R]`:
//! ```text
//! x'     = v cos(theta)
//! y'     = v sin(theta)
//! v'     = (T_R + T_L)/(r M) - b_v v / M
//! theta' = omega
//! omega' = L (T_R - T_L)/(r J) - b_w omega / J
//! ```
//!
//! ## Tracking error
//! With a reference `(x_r, y_r, v_r, theta_r, omega_r)` that itself obeys the model under
//! the nominal torques `u_hat` ([`nominal_torques`]), the error
//! `e = [e_x, e_y, e_v, e_theta, e_omega]`, where `[e_x, e_y] = R(-theta_r) (p - p_r)`,
//! `e_v = v - v_r`, `e_theta = theta - theta_r`, `e_omega = omega - omega_r`, obeys exactly
//! ```text
//! e_x'     = v cos(e_theta) - v_r + omega_r e_y
//! e_y'     = v sin(e_theta)       - omega_r e_x
//! e_v'     = (u~_R + u~_L)/(r M) - b_v e_v / M
//! e_theta' = e_omega
//! e_omega' = L (u~_R - u~_L)/(r J) - b_w e_omega / J
//! ```
//! with `u~ = u - u_hat`. The reference speed `v_r` is constant.
//!
//! ## PLDI (mean-value / quasi-LPV embedding, exact inside the box)
//! `v cos(e_th) - v_r = p1 e_v + p2 e_th` and `v sin(e_th) = p3 e_th`, with
//! - `p1 = cos(e_th)` in `[cos(th_bar), 1]`,
//! - `p2 = v_r (cos(e_th) - 1)/e_th` in `v_r [-(1 - cos th_bar)/th_bar, +(1 - cos th_bar)/th_bar]`,
//! - `p3 = v sinc(e_th)` in `[v_min sinc(th_bar), v_max]`,
//! - `p4 = omega_r` in `[-omega_ref_max, omega_ref_max]`,
//!
//! where `th_bar = x_max[3]`, `v_min = v_r - x_max[2] > 0`, `v_max = v_r + x_max[2]`.
//! The error dynamics are `e' = A(p) e + B u~` with `A` affine in `p`, so the 2^4 = 16
//! corner values of `p` give 16 vertices. Euler discretisation `Phi = I + T_c A`,
//! `G = T_c B` keeps the polytope exact (the per-vertex zero-order hold would only be
//! exact to `O(T_c^2)`). The box is valid while `|e_th| <= th_bar`, `|e_v| <= x_max[2]`
//! and `|omega_r| <= omega_ref_max`; [`pldi_valid`] checks that along a simulation.
use crate::matrix::Mat;
use crate::model::Vertex;
use serde::{Deserialize, Serialize};

/// Physical and reference parameters of the robot. Declared in `examples/robot/robot.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotParams {
    /// Mass `M` (kg).
    pub mass: f64,
    /// Yaw inertia `J` (kg m^2).
    pub inertia: f64,
    /// Wheel radius `r` (m).
    pub wheel_radius: f64,
    /// Half axle length `L` (m): wheel-to-centre distance.
    pub half_axle: f64,
    /// Linear viscous friction `b_v` (N s/m).
    pub b_v: f64,
    /// Rotational viscous friction `b_w` (N m s/rad).
    pub b_w: f64,
    /// Constant reference speed `v_r` (m/s), > 0.
    pub v_ref: f64,
    /// Bound on the reference turn rate `|omega_r|` (rad/s) covered by the PLDI.
    pub omega_ref_max: f64,
}

/// Index names of the robot state, in the paper's order.
pub const STATE_NAMES: [&str; 5] = ["x", "y", "v", "theta", "omega"];
/// Index names of the robot input.
pub const INPUT_NAMES: [&str; 2] = ["T_L", "T_R"];
/// The entries of `x_max` that set the PLDI's parameter box ([`RobotParams::parameter_box`]):
/// `x_max[2]` bounds `e_v` (the speed range `v_ref -+ x_max[2]`), `x_max[3]` bounds
/// `e_theta` (`th_bar`). The other entries only bound the sets.
pub const PLDI_BOUNDS: [usize; 2] = [2, 3];

impl RobotParams {
    /// Check positivity and the box conditions against the operating region `x_max`.
    pub fn validate(&self, x_max: &[f64]) -> Result<(), String> {
        let named = [
            ("mass", self.mass),
            ("inertia", self.inertia),
            ("wheel_radius", self.wheel_radius),
            ("half_axle", self.half_axle),
            ("v_ref", self.v_ref),
        ];
        for (name, v) in named {
            if !v.is_finite() || v <= 0.0 {
                return Err(format!(
                    "robot.{name} must be a finite positive number, got {v}"
                ));
            }
        }
        for (name, v) in [
            ("b_v", self.b_v),
            ("b_w", self.b_w),
            ("omega_ref_max", self.omega_ref_max),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(format!("robot.{name} must be finite and >= 0, got {v}"));
            }
        }
        if x_max.len() != 5 {
            return Err(format!(
                "the robot has 5 states but x_max has {} entries",
                x_max.len()
            ));
        }
        if self.v_ref - x_max[2] <= 0.0 {
            return Err(format!(
                "v_min = v_ref - x_max[2] = {} must be positive for the PLDI (sinc bound)",
                self.v_ref - x_max[2]
            ));
        }
        if x_max[3] >= std::f64::consts::PI {
            return Err(format!(
                "x_max[3] (heading error bound) must be < pi, got {}",
                x_max[3]
            ));
        }
        Ok(())
    }

    /// Continuous-time input matrix `B` (5x2) of the error dynamics.
    pub fn b_matrix(&self) -> Mat {
        let a = 1.0 / (self.wheel_radius * self.mass);
        let w = self.half_axle / (self.wheel_radius * self.inertia);
        Mat::from_row_slice(5, 2, &[0.0, 0.0, 0.0, 0.0, a, a, 0.0, 0.0, -w, w])
    }

    /// Continuous-time `A(p)` of the error dynamics for a parameter vector `p = [p1..p4]`.
    pub fn a_matrix(&self, p: [f64; 4]) -> Mat {
        let [p1, p2, p3, p4] = p;
        let mut a = Mat::zeros(5, 5);
        a[(0, 1)] = p4;
        a[(0, 2)] = p1;
        a[(0, 3)] = p2;
        a[(1, 0)] = -p4;
        a[(1, 3)] = p3;
        a[(2, 2)] = -self.b_v / self.mass;
        a[(3, 4)] = 1.0;
        a[(4, 4)] = -self.b_w / self.inertia;
        a
    }

    /// The box `[lo, hi]` of each PLDI parameter for the operating region `x_max`.
    pub fn parameter_box(&self, x_max: &[f64]) -> [(f64, f64); 4] {
        let th = x_max[3];
        let g = (1.0 - th.cos()) / th;
        let v_min = self.v_ref - x_max[2];
        let v_max = self.v_ref + x_max[2];
        [
            (th.cos(), 1.0),
            (-self.v_ref * g, self.v_ref * g),
            (v_min * sinc(th), v_max),
            (-self.omega_ref_max, self.omega_ref_max),
        ]
    }
}

/// `sin(x)/x`, with the limit 1 at 0.
pub fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// `(cos(x) - 1)/x`, with the limit 0 at 0.
fn cosm1_over_x(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        -x / 2.0
    } else {
        (x.cos() - 1.0) / x
    }
}

/// The 16 Euler-discretised vertices `(Phi_j, G_j)` of the robot PLDI, in the order of
/// the binary counter over `(p1, p2, p3, p4)` with bit k set meaning "upper bound of p_k".
pub fn pldi_vertices(p: &RobotParams, x_max: &[f64], tc: f64) -> Result<Vec<Vertex>, String> {
    p.validate(x_max)?;
    let bx = p.parameter_box(x_max);
    let b = p.b_matrix();
    let eye = Mat::identity(5, 5);
    Ok((0..16u32)
        .map(|mask| {
            let mut q = [0.0; 4];
            for (k, qk) in q.iter_mut().enumerate() {
                *qk = if mask & (1 << k) != 0 {
                    bx[k].1
                } else {
                    bx[k].0
                };
            }
            Vertex {
                phi: &eye + p.a_matrix(q) * tc,
                g: &b * tc,
            }
        })
        .collect())
}

/// The PLDI parameters at an error state `e` and reference turn rate `omega_r`.
pub fn pldi_parameters(p: &RobotParams, e: &[f64; 5], omega_r: f64) -> [f64; 4] {
    let th = e[3];
    let v = p.v_ref + e[2];
    [th.cos(), p.v_ref * cosm1_over_x(th), v * sinc(th), omega_r]
}

/// Whether the PLDI box still contains the parameters at `(e, omega_r)` (with a relative
/// slack `tol` for round-off).
pub fn pldi_valid(p: &RobotParams, x_max: &[f64], e: &[f64; 5], omega_r: f64, tol: f64) -> bool {
    let bx = p.parameter_box(x_max);
    let q = pldi_parameters(p, e, omega_r);
    e[3].abs() <= x_max[3] * (1.0 + tol)
        && e[2].abs() <= x_max[2] * (1.0 + tol)
        && q.iter().zip(bx.iter()).all(|(v, (lo, hi))| {
            let s = tol * (1.0 + lo.abs().max(hi.abs()));
            *v >= lo - s && *v <= hi + s
        })
}

/// Right-hand side of the truth model at absolute state `s = [x, y, v, theta, omega]`
/// under absolute torques `u = [T_L, T_R]`.
pub fn dynamics(p: &RobotParams, s: &[f64; 5], u: &[f64; 2]) -> [f64; 5] {
    let [_, _, v, th, w] = *s;
    let [tl, tr] = *u;
    [
        v * th.cos(),
        v * th.sin(),
        (tr + tl) / (p.wheel_radius * p.mass) - p.b_v * v / p.mass,
        w,
        p.half_axle * (tr - tl) / (p.wheel_radius * p.inertia) - p.b_w * w / p.inertia,
    ]
}

/// Nominal torques `u_hat = [T_L, T_R]` that keep the reference on its path at speed
/// `v_r` (constant) with turn rate `omega_r` and turn acceleration `omega_r_dot`.
pub fn nominal_torques(p: &RobotParams, omega_r: f64, omega_r_dot: f64) -> [f64; 2] {
    let sum = p.wheel_radius * p.b_v * p.v_ref;
    let diff = p.wheel_radius * (p.inertia * omega_r_dot + p.b_w * omega_r) / p.half_axle;
    [(sum - diff) / 2.0, (sum + diff) / 2.0]
}

/// Path-frame tracking error of absolute state `s` against reference state `r`
/// (both `[x, y, v, theta, omega]`).
pub fn tracking_error(s: &[f64; 5], r: &[f64; 5]) -> [f64; 5] {
    let (c, sn) = (r[3].cos(), r[3].sin());
    let dx = s[0] - r[0];
    let dy = s[1] - r[1];
    [
        c * dx + sn * dy,
        -sn * dx + c * dy,
        s[2] - r[2],
        wrap_angle(s[3] - r[3]),
        s[4] - r[4],
    ]
}

/// Absolute state from a reference state `r` and a path-frame error `e` (inverse of
/// [`tracking_error`]).
pub fn state_from_error(r: &[f64; 5], e: &[f64; 5]) -> [f64; 5] {
    let (c, sn) = (r[3].cos(), r[3].sin());
    [
        r[0] + c * e[0] - sn * e[1],
        r[1] + sn * e[0] + c * e[1],
        r[2] + e[2],
        r[3] + e[3],
        r[4] + e[4],
    ]
}

/// Wrap an angle to `(-pi, pi]`.
pub fn wrap_angle(a: f64) -> f64 {
    let tau = 2.0 * std::f64::consts::PI;
    let mut w = a % tau;
    if w > std::f64::consts::PI {
        w -= tau;
    } else if w <= -std::f64::consts::PI {
        w += tau;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> RobotParams {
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

    /// The quasi-LPV form reproduces the nonlinear error dynamics exactly.
    #[test]
    fn lpv_form_is_exact() {
        let p = params();
        let e = [0.3, -0.2, 0.1, 0.9, 0.4];
        let wr = 0.3;
        let u = [0.1, -0.2];
        let a = p.a_matrix(pldi_parameters(&p, &e, wr));
        let lin =
            &a * Mat::from_column_slice(5, 1, &e) + p.b_matrix() * Mat::from_column_slice(2, 1, &u);
        let v = p.v_ref + e[2];
        let exact = [
            v * e[3].cos() - p.v_ref + wr * e[1],
            v * e[3].sin() - wr * e[0],
            (u[0] + u[1]) / (p.wheel_radius * p.mass) - p.b_v * e[2] / p.mass,
            e[4],
            p.half_axle * (u[1] - u[0]) / (p.wheel_radius * p.inertia) - p.b_w * e[4] / p.inertia,
        ];
        for k in 0..5 {
            assert!(
                (lin[k] - exact[k]).abs() < 1e-12,
                "row {k}: {} vs {}",
                lin[k],
                exact[k]
            );
        }
    }

    #[test]
    fn sixteen_vertices_and_validity() {
        let p = params();
        let x_max = [1.0, 1.0, 0.3, 1.2, 3.0];
        let v = pldi_vertices(&p, &x_max, 0.01).unwrap();
        assert_eq!(v.len(), 16);
        assert!(pldi_valid(
            &p,
            &x_max,
            &[0.5, 0.3, 0.0, std::f64::consts::FRAC_PI_3, 0.0],
            0.4,
            1e-9
        ));
        assert!(!pldi_valid(
            &p,
            &x_max,
            &[0.0, 0.0, 0.0, 1.3, 0.0],
            0.0,
            1e-9
        ));
        assert!(!pldi_valid(
            &p,
            &x_max,
            &[0.0, 0.0, 0.0, 0.0, 0.0],
            0.6,
            1e-9
        ));
    }

    #[test]
    fn error_round_trip_and_nominal_torques() {
        let p = params();
        let r = [1.0, 2.0, 0.5, 0.7, 0.2];
        let e = [0.1, -0.2, 0.05, 0.3, -0.1];
        let s = state_from_error(&r, &e);
        let back = tracking_error(&s, &r);
        for k in 0..5 {
            assert!((back[k] - e[k]).abs() < 1e-12);
        }
        // Nominal torques hold v and omega steady when omega_r is constant.
        let u = nominal_torques(&p, 0.2, 0.0);
        let d = dynamics(&p, &[0.0, 0.0, p.v_ref, 0.0, 0.2], &u);
        assert!(d[2].abs() < 1e-12 && d[4].abs() < 1e-12);
    }

    #[test]
    fn invalid_box_is_rejected() {
        let p = params();
        assert!(pldi_vertices(&p, &[1.0, 1.0, 0.6, 1.2, 3.0], 0.01).is_err());
        assert!(pldi_vertices(&p, &[1.0, 1.0, 0.3, 3.2, 3.0], 0.01).is_err());
    }
}
