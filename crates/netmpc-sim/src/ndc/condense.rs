//! Prediction matrices and the condensed QP of MPC-NDC (docs/theory.md §9, "MPC-NDC baseline").
//!
//! With the nominal model `x_{k+1} = A x_k + B u_k` and the stacked inputs
//! `U = [u_0; ...; u_{Nc-1}]`, the predicted states are `X = [x_1; ...; x_Nc] = Sx x_0 + Su U`
//! with `Sx = [A; A^2; ...; A^Nc]` and `Su[k][j] = A^{k-j} B` for `j <= k`. The cost
//!
//! `J(U) = sum_{k<Nc} x_k'Q x_k + u_k'R u_k + x_Nc' Pf x_Nc`
//!
//! condenses to `J = 1/2 U'H U + (F x_0)'U + x_0'C x_0` with
//! `H = 2 (Su' Qbar Su + Rbar)`, `F = 2 Su' Qbar Sx`, `C = Q + Sx' Qbar Sx`,
//! `Qbar = diag(Q, ..., Q, Pf)`, `Rbar = diag(R, ..., R)`. The constraint is the box
//! `|u_k,i| <= u_max[i]` on every element.
use crate::ndc::NdcError;
use nalgebra::DMatrix;
use netmpc_artifact::model::Vertex;

/// The nominal prediction model `x+ = A x + B u` of the NDC controller.
#[derive(Clone, Debug, PartialEq)]
pub struct NominalModel {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
}

impl NominalModel {
    /// Check dimensions and finiteness.
    pub fn new(a: DMatrix<f64>, b: DMatrix<f64>) -> Result<Self, NdcError> {
        let n = a.nrows();
        if n == 0 || a.ncols() != n || b.nrows() != n || b.ncols() == 0 {
            return Err(NdcError::Dimension(format!(
                "nominal model: A is {}x{}, B is {}x{}",
                a.nrows(),
                a.ncols(),
                b.nrows(),
                b.ncols()
            )));
        }
        if a.iter().chain(b.iter()).any(|v| !v.is_finite()) {
            return Err(NdcError::NonFinite("nominal model".into()));
        }
        Ok(Self { a, b })
    }

    /// The vertex mean `(1/l) sum_j (Phi_j, G_j)`: the polytope's barycentre. For the robot
    /// PLDI this is the linearisation at the centre of the parameter box (docs/theory.md §10, "The robot example").
    pub fn vertex_mean(vertices: &[Vertex]) -> Result<Self, NdcError> {
        let first = vertices
            .first()
            .ok_or_else(|| NdcError::Dimension("model has no vertices".into()))?;
        let (n, m) = (first.phi.nrows(), first.g.ncols());
        let mut a = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, m);
        for v in vertices {
            if v.phi.shape() != (n, n) || v.g.shape() != (n, m) {
                return Err(NdcError::Dimension("vertices of different sizes".into()));
            }
            a += &v.phi;
            b += &v.g;
        }
        let l = vertices.len() as f64;
        Self::new(a / l, b / l)
    }

    pub fn n(&self) -> usize {
        self.a.nrows()
    }
    pub fn m(&self) -> usize {
        self.b.ncols()
    }

    /// One nominal step `x <- A x + B u` (in place, `tmp` of length n is scratch).
    pub fn step(&self, x: &mut [f64], u: &[f64], tmp: &mut [f64]) {
        let (n, m) = (self.n(), self.m());
        for i in 0..n {
            let mut s = 0.0;
            for j in 0..n {
                s += self.a[(i, j)] * x[j];
            }
            for j in 0..m {
                s += self.b[(i, j)] * u[j];
            }
            tmp[i] = s;
        }
        x.copy_from_slice(&tmp[..n]);
    }
}

/// The condensed box-QP `min 1/2 U'HU + (F x0)'U  s.t. |U| <= ubar` (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct CondensedQp {
    /// Horizon `Nc`.
    pub nc: usize,
    pub n: usize,
    pub m: usize,
    /// `H = 2 (Su'Qbar Su + Rbar)`, `Nc m` square, symmetric positive definite.
    pub h: DMatrix<f64>,
    /// `F = 2 Su'Qbar Sx`, `Nc m` by `n`.
    pub f: DMatrix<f64>,
    /// `C = Q + Sx'Qbar Sx`: the constant term `x0'C x0` of the cost.
    pub c: DMatrix<f64>,
    /// Element bound per scalar of `U` (`u_max` repeated `Nc` times).
    pub ubar: Vec<f64>,
}

impl CondensedQp {
    /// Build the condensed problem (module docs). `u_max` holds one positive bound per input.
    pub fn new(
        model: &NominalModel,
        nc: usize,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
        pf: &DMatrix<f64>,
        u_max: &[f64],
    ) -> Result<Self, NdcError> {
        let (n, m) = (model.n(), model.m());
        if nc == 0 {
            return Err(NdcError::Dimension("horizon Nc must be >= 1".into()));
        }
        if q.shape() != (n, n) || pf.shape() != (n, n) || r.shape() != (m, m) {
            return Err(NdcError::Dimension(format!(
                "weights: Q {:?}, R {:?}, Pf {:?} for n = {n}, m = {m}",
                q.shape(),
                r.shape(),
                pf.shape()
            )));
        }
        if u_max.len() != m || u_max.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return Err(NdcError::Dimension(format!(
                "u_max must hold {m} finite positive bounds, got {u_max:?}"
            )));
        }
        // Sx (Nc n x n), Su (Nc n x Nc m).
        let mut sx = DMatrix::zeros(nc * n, n);
        let mut su = DMatrix::zeros(nc * n, nc * m);
        let mut apow = model.a.clone(); // A^{k+1}
        let mut ab = vec![model.b.clone()]; // A^i B, i = 0..Nc-1
        for k in 1..nc {
            let next = &model.a * &ab[k - 1];
            ab.push(next);
        }
        for k in 0..nc {
            sx.view_mut((k * n, 0), (n, n)).copy_from(&apow);
            apow = &model.a * &apow;
            for j in 0..=k {
                su.view_mut((k * n, j * m), (n, m)).copy_from(&ab[k - j]);
            }
        }
        let mut qbar = DMatrix::zeros(nc * n, nc * n);
        for k in 0..nc {
            let w = if k + 1 == nc { pf } else { q };
            qbar.view_mut((k * n, k * n), (n, n)).copy_from(w);
        }
        let mut rbar = DMatrix::zeros(nc * m, nc * m);
        for k in 0..nc {
            rbar.view_mut((k * m, k * m), (m, m)).copy_from(r);
        }
        let qsu = &qbar * &su;
        let mut h = (su.transpose() * &qsu + rbar) * 2.0;
        // Symmetrise against round-off.
        let ht = h.transpose();
        h = (h + ht) * 0.5;
        let f = qsu.transpose() * &sx * 2.0;
        let c = q + sx.transpose() * &qbar * &sx;
        let ubar = (0..nc).flat_map(|_| u_max.iter().copied()).collect();
        Ok(Self {
            nc,
            n,
            m,
            h,
            f,
            c,
            ubar,
        })
    }

    /// Number of decision variables `Nc m`.
    pub fn dim(&self) -> usize {
        self.nc * self.m
    }

    /// Linear term `g = F x0` (written into `g`, length `Nc m`).
    pub fn linear_term(&self, x0: &[f64], g: &mut [f64]) {
        for (i, gi) in g.iter_mut().enumerate() {
            let mut s = 0.0;
            for (j, xj) in x0.iter().enumerate() {
                s += self.f[(i, j)] * xj;
            }
            *gi = s;
        }
    }

    /// The full cost `J(U) = 1/2 U'HU + g'U + x0'C x0` for `g = F x0`.
    pub fn cost(&self, x0: &[f64], u: &[f64]) -> f64 {
        let d = self.dim();
        let mut g = vec![0.0; d];
        self.linear_term(x0, &mut g);
        let mut j = 0.0;
        for i in 0..d {
            let mut hu = 0.0;
            for k in 0..d {
                hu += self.h[(i, k)] * u[k];
            }
            j += 0.5 * u[i] * hu + g[i] * u[i];
        }
        let n = self.n;
        for i in 0..n {
            for k in 0..n {
                j += x0[i] * self.c[(i, k)] * x0[k];
            }
        }
        j
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toy() -> NominalModel {
        NominalModel::new(
            DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]),
            DMatrix::from_row_slice(2, 1, &[0.005, 0.1]),
        )
        .unwrap()
    }

    /// The condensed cost equals the cost of simulating the model forward.
    #[test]
    fn condensed_cost_matches_simulation() {
        let model = toy();
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::from_element(1, 1, 0.3);
        let pf = DMatrix::from_row_slice(2, 2, &[5.0, 1.0, 1.0, 4.0]);
        let nc = 7;
        let qp = CondensedQp::new(&model, nc, &q, &r, &pf, &[1.0]).unwrap();
        let x0 = [0.7, -0.4];
        let u: Vec<f64> = (0..nc).map(|k| (k as f64 * 0.9).sin()).collect();
        let mut x = x0.to_vec();
        let mut tmp = [0.0; 2];
        let mut direct = 0.0;
        for uk in &u {
            direct += x[0] * x[0] + x[1] * x[1] + 0.3 * uk * uk;
            model.step(&mut x, &[*uk], &mut tmp);
        }
        let xv = DMatrix::from_column_slice(2, 1, &x);
        direct += (xv.transpose() * &pf * &xv)[(0, 0)];
        let cond = qp.cost(&x0, &u);
        assert!(
            (direct - cond).abs() < 1e-10 * direct.abs().max(1.0),
            "{direct} vs {cond}"
        );
    }

    #[test]
    fn vertex_mean_and_bad_input() {
        let v = |s: f64| Vertex {
            phi: DMatrix::from_element(1, 1, s),
            g: DMatrix::from_element(1, 1, 2.0 * s),
        };
        let nm = NominalModel::vertex_mean(&[v(1.0), v(3.0)]).unwrap();
        assert_eq!(nm.a[(0, 0)], 2.0);
        assert_eq!(nm.b[(0, 0)], 4.0);
        assert!(NominalModel::vertex_mean(&[]).is_err());
        let model = toy();
        let i2 = DMatrix::identity(2, 2);
        let i1 = DMatrix::identity(1, 1);
        assert!(CondensedQp::new(&model, 0, &i2, &i1, &i2, &[1.0]).is_err());
        assert!(CondensedQp::new(&model, 3, &i2, &i1, &i2, &[-1.0]).is_err());
        assert!(CondensedQp::new(&model, 3, &i1, &i1, &i2, &[1.0]).is_err());
    }
}
