//! The scaled coordinates `x = S x_hat`, `S = diag(model.state_scaling)` (identity when
//! empty), in which the SDPs were solved and in which every margin is evaluated.
//! Congruence does not change the sign of an LMI, so a margin evaluated here proves the
//! same property in the original coordinates; the scaled matrices are better
//! conditioned (docs/theory.md §3, "One-step controllable sequences", "Scaling").
use crate::artifact::DesignArtifact;
use crate::matrix::Mat;
use crate::model::InputSet;

/// Vertices, bounds and maps of one artifact in scaled coordinates.
pub struct Scaled {
    pub n: usize,
    pub m: usize,
    /// Diagonal of `S`.
    pub s: Vec<f64>,
    /// `A_hat_j = S^-1 Phi_j S`.
    pub a: Vec<Mat>,
    /// `B_hat_j = S^-1 G_j`.
    pub b: Vec<Mat>,
    /// `x_max / s`: X_op in scaled coordinates.
    pub xbar: Vec<f64>,
    pub input: InputSet,
}

impl Scaled {
    /// Build the scaled data. An unusable `state_scaling` (wrong length, not finite and
    /// positive) is reported as `Err` with the identity used instead.
    pub fn new(a: &DesignArtifact) -> (Self, Result<(), String>) {
        let md = &a.model;
        let n = md.vertices[0].phi.nrows();
        let m = md.vertices[0].g.ncols();
        let (s, status) = if md.state_scaling.is_empty() {
            (vec![1.0; n], Ok(()))
        } else if md.state_scaling.len() != n {
            (
                vec![1.0; n],
                Err(format!(
                    "model.state_scaling has {} entries, expected {n}",
                    md.state_scaling.len()
                )),
            )
        } else if md.state_scaling.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            (
                vec![1.0; n],
                Err("model.state_scaling must be finite and positive".into()),
            )
        } else {
            (md.state_scaling.clone(), Ok(()))
        };
        let mut me = Self {
            n,
            m,
            s,
            a: Vec::new(),
            b: Vec::new(),
            xbar: Vec::new(),
            input: md.input.clone(),
        };
        me.a = md.vertices.iter().map(|v| me.state_map(&v.phi)).collect();
        me.b = md
            .vertices
            .iter()
            .map(|v| Mat::from_fn(n, m, |r, c| v.g[(r, c)] / me.s[r]))
            .collect();
        me.xbar = md.x_max.iter().zip(&me.s).map(|(x, s)| x / s).collect();
        (me, status)
    }

    /// `S^-1 A S` (a state-to-state map).
    pub fn state_map(&self, a: &Mat) -> Mat {
        Mat::from_fn(self.n, self.n, |r, c| a[(r, c)] * self.s[c] / self.s[r])
    }

    /// Shape matrix `P_hat = S P S` (so that `x'Px = x_hat' P_hat x_hat`).
    pub fn shape(&self, p: &Mat) -> Mat {
        Mat::from_fn(self.n, self.n, |r, c| p[(r, c)] * self.s[r] * self.s[c])
    }

    /// Inverse of [`Self::shape`]: `P = S^-1 P_hat S^-1`.
    pub fn shape_back(&self, p_hat: &Mat) -> Mat {
        Mat::from_fn(self.n, self.n, |r, c| {
            p_hat[(r, c)] / (self.s[r] * self.s[c])
        })
    }

    /// Covariance-type matrix `W_hat = S^-1 W S^-1` (e.g. the increment shape `D`).
    pub fn cov(&self, w: &Mat) -> Mat {
        self.shape_back(w)
    }

    /// Gain `K_hat = K S`.
    pub fn gain(&self, k: &Mat) -> Mat {
        Mat::from_fn(k.nrows(), self.n, |r, c| k[(r, c)] * self.s[c])
    }

    /// Inverse of [`Self::gain`]: `K = K_hat S^-1`.
    pub fn gain_back(&self, k_hat: &Mat) -> Mat {
        Mat::from_fn(k_hat.nrows(), self.n, |r, c| k_hat[(r, c)] / self.s[c])
    }

    /// Squared input gauge of `K E(P)` in U, from `K W K'` (`W = P^-1`, scaled or not:
    /// the input is not scaled): box `max_l (K W K')_ll / ubar_l^2`, ball
    /// `lambda_max(K W K') / r^2`. `<= 1` iff `K E(P) ⊆ U`.
    pub fn input_gauge_sq(&self, kwk: &Mat) -> f64 {
        match &self.input {
            InputSet::Box { u_max } => (0..kwk.nrows())
                .map(|l| kwk[(l, l)] / (u_max[l] * u_max[l]))
                .fold(f64::NEG_INFINITY, f64::max),
            InputSet::Ball { u_radius } => super::eig::lambda_max(kwk) / (u_radius * u_radius),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::certify::analytic::analytic_design;
    use crate::matrix::Mat;

    #[test]
    fn scaling_maps_are_consistent() {
        let mut a = analytic_design(3);
        a.model.state_scaling = vec![2.0, 5.0];
        let (sc, ok) = super::Scaled::new(&a);
        assert!(ok.is_ok());
        let p = Mat::from_row_slice(2, 2, &[3.0, 1.0, 1.0, 2.0]);
        let k = Mat::from_row_slice(1, 2, &[0.5, -1.5]);
        let x = Mat::from_row_slice(2, 1, &[0.7, -0.2]);
        let xh = Mat::from_row_slice(2, 1, &[0.35, -0.04]); // S^-1 x
                                                            // x'Px = x_hat' P_hat x_hat, K x = K_hat x_hat, A x = S A_hat x_hat.
        let q = (x.transpose() * &p * &x)[(0, 0)];
        let qh = (xh.transpose() * sc.shape(&p) * &xh)[(0, 0)];
        assert!((q - qh).abs() < 1e-14);
        assert!(((&k * &x) - sc.gain(&k) * &xh).norm() < 1e-14);
        let ax = &a.model.vertices[0].phi * &x;
        let axh = &sc.a[0] * &xh;
        assert!((ax[(1, 0)] / 5.0 - axh[(1, 0)]).abs() < 1e-14);
        assert!((sc.shape_back(&sc.shape(&p)) - &p).norm() < 1e-14);
        assert!((sc.gain_back(&sc.gain(&k)) - &k).norm() < 1e-14);
        assert_eq!(sc.xbar, vec![5.0, 2.0]);
        a.model.state_scaling = vec![1.0, -1.0];
        assert!(super::Scaled::new(&a).1.is_err());
    }
}
