//! Diagonal state scaling (docs/theory.md §3, "One-step controllable sequences" "Scaling"): every SDP is solved in the
//! coordinates `x = S x_hat`, `S = diag(options.state_scaling)` (default `x_max`), where
//! `A_hat = S^-1 A S`, `B_hat = S^-1 B`. Back-conversion: `W = S W_hat S`,
//! `K = K_hat S^-1`, `P = S^-1 P_hat S^-1`.
use crate::matrix::Mat;
use crate::model::Model;

/// The plant in scaled coordinates.
#[derive(Clone, Debug)]
pub struct Scaled {
    /// Diagonal of `S`.
    pub s: Vec<f64>,
    /// `A_hat_j = S^-1 Phi_j S`.
    pub a: Vec<Mat>,
    /// `B_hat_j = S^-1 G_j`.
    pub b: Vec<Mat>,
    /// X_op bounds in scaled coordinates, `x_max[k] / s[k]`.
    pub xbar: Vec<f64>,
}

impl Scaled {
    pub fn new(model: &Model) -> Self {
        let n = model.n();
        let s: Vec<f64> = if model.options.state_scaling.len() == n {
            model.options.state_scaling.clone()
        } else {
            model.x_max.clone()
        };
        let sm = Mat::from_diagonal(&nalgebra::DVector::from_vec(s.clone()));
        let si = Mat::from_diagonal(&nalgebra::DVector::from_iterator(
            n,
            s.iter().map(|v| 1.0 / v),
        ));
        let a = model.vertices.iter().map(|v| &si * &v.phi * &sm).collect();
        let b = model.vertices.iter().map(|v| &si * &v.g).collect();
        let xbar = model.x_max.iter().zip(&s).map(|(x, s)| x / s).collect();
        Self { s, a, b, xbar }
    }
    pub fn n(&self) -> usize {
        self.s.len()
    }
    pub fn m(&self) -> usize {
        self.b[0].ncols()
    }
    pub fn l(&self) -> usize {
        self.a.len()
    }
    fn smat(&self) -> Mat {
        Mat::from_diagonal(&nalgebra::DVector::from_vec(self.s.clone()))
    }
    fn sinv(&self) -> Mat {
        Mat::from_diagonal(&nalgebra::DVector::from_iterator(
            self.n(),
            self.s.iter().map(|v| 1.0 / v),
        ))
    }
    /// `W = S W_hat S`.
    pub fn w_to_orig(&self, w_hat: &Mat) -> Mat {
        let s = self.smat();
        &s * w_hat * &s
    }
    /// `P = S^-1 P_hat S^-1`.
    pub fn p_to_orig(&self, p_hat: &Mat) -> Mat {
        let si = self.sinv();
        &si * p_hat * &si
    }
    /// `P_hat = S P S`.
    pub fn p_to_scaled(&self, p: &Mat) -> Mat {
        let s = self.smat();
        &s * p * &s
    }
    /// `W_hat = S^-1 W S^-1`.
    pub fn w_to_scaled(&self, w: &Mat) -> Mat {
        let si = self.sinv();
        &si * w * &si
    }
    /// `K = K_hat S^-1`.
    pub fn k_to_orig(&self, k_hat: &Mat) -> Mat {
        k_hat * self.sinv()
    }
}
