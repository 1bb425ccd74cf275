//! Discretisation of continuous-time vertices `(A_j, B_j)` into `(Phi_j, G_j)`.
//!
//! - **zoh** (zero-order hold, exact per vertex): `exp([[A, B], [0, 0]] T_c) =
//!   [[Phi, G], [0, I]]`, computed with [`expm`].
//! - **euler**: `Phi = I + T_c A`, `G = T_c B`. Affine in `(A, B)`, so it maps the
//!   continuous polytope exactly onto the discrete one.
//!
//! Per-vertex ZOH is exact at each vertex, but the convex hull of the ZOH images is only an
//! `O(T_c^2)` approximation of the ZOH of the continuous polytope (the matrix exponential
//! is not affine); see `docs/model-format.md` and docs/theory.md §10, "The robot example".
use crate::matrix::Mat;
use serde::{Deserialize, Serialize};

/// How continuous-time vertices are discretised (`discretization` in the model file).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Discretization {
    /// Zero-order hold via the matrix exponential (default).
    #[default]
    Zoh,
    /// Forward Euler `Phi = I + T_c A`, `G = T_c B`.
    Euler,
}

impl Discretization {
    /// Parse the file spelling (`"zoh"` or `"euler"`).
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "zoh" => Some(Self::Zoh),
            "euler" => Some(Self::Euler),
            _ => None,
        }
    }

    /// Discretise one vertex `(A, B)` (n-by-n, n-by-m) at sampling time `tc`.
    pub fn apply(self, a: &Mat, b: &Mat, tc: f64) -> Result<(Mat, Mat), String> {
        match self {
            Self::Zoh => zoh(a, b, tc),
            Self::Euler => Ok(euler(a, b, tc)),
        }
    }
}

/// Forward Euler: `Phi = I + T_c A`, `G = T_c B`.
pub fn euler(a: &Mat, b: &Mat, tc: f64) -> (Mat, Mat) {
    let n = a.nrows();
    (Mat::identity(n, n) + a * tc, b * tc)
}

/// Exact zero-order hold of `x' = A x + B u` over `tc`: the top blocks of
/// `exp([[A, B], [0, 0]] tc)` (Van Loan).
pub fn zoh(a: &Mat, b: &Mat, tc: f64) -> Result<(Mat, Mat), String> {
    let n = a.nrows();
    let m = b.ncols();
    let mut big = Mat::zeros(n + m, n + m);
    big.view_mut((0, 0), (n, n)).copy_from(&(a * tc));
    big.view_mut((0, n), (n, m)).copy_from(&(b * tc));
    let e = expm(&big)?;
    Ok((
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    ))
}

/// Padé(13) coefficients of Higham (2005), "The scaling and squaring method for the matrix
/// exponential revisited", SIAM J. Matrix Anal. Appl. 26(4), table 2.3.
const PADE13: [f64; 14] = [
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
];
/// Largest 1-norm for which Padé(13) reaches double precision without scaling (Higham 2005).
const THETA13: f64 = 5.371920351148152;

/// Matrix exponential by scaling and squaring with a Padé(13) approximant (Higham 2005).
/// Errors on a non-square or non-finite input, a singular Padé denominator, or overflow.
///
/// Kept instead of nalgebra's `Matrix::exp` (the same Higham 2005 Padé(13) scaling and
/// squaring): nalgebra 0.33 solves the Padé system with `lu().solve(..).unwrap()` and so
/// panics on a singular denominator, where a model file must get an error naming the
/// field (the project's bad-input rule); this version returns that error and also rejects
/// non-finite input and overflow of the result.
pub fn expm(a: &Mat) -> Result<Mat, String> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(format!(
            "expm needs a square matrix, got {}x{}",
            n,
            a.ncols()
        ));
    }
    if a.iter().any(|x| !x.is_finite()) {
        return Err("expm input is not finite".into());
    }
    if n == 0 {
        return Ok(Mat::zeros(0, 0));
    }
    let norm1 = (0..n)
        .map(|j| a.column(j).iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let s = if norm1 > THETA13 {
        (norm1 / THETA13).log2().ceil() as i32
    } else {
        0
    };
    let a = a * 2f64.powi(-s);
    let b = &PADE13;
    let eye = Mat::identity(n, n);
    let a2 = &a * &a;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let u_inner = &a6 * (&a6 * b[13] + &a4 * b[11] + &a2 * b[9])
        + &a6 * b[7]
        + &a4 * b[5]
        + &a2 * b[3]
        + &eye * b[1];
    let u = &a * u_inner;
    let v = &a6 * (&a6 * b[12] + &a4 * b[10] + &a2 * b[8])
        + &a6 * b[6]
        + &a4 * b[4]
        + &a2 * b[2]
        + &eye * b[0];
    let den = &v - &u;
    let num = &v + &u;
    let mut r = den
        .lu()
        .solve(&num)
        .ok_or_else(|| "expm: singular Pade denominator".to_string())?;
    for _ in 0..s {
        r = &r * &r;
        if r.iter().any(|x| !x.is_finite()) {
            return Err("the matrix exponential overflows (A * sampling_time is too large)".into());
        }
    }
    if r.iter().any(|x| !x.is_finite()) {
        return Err("the matrix exponential is not finite".into());
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn max_abs_diff(a: &Mat, b: &Mat) -> f64 {
        (a - b).iter().map(|x| x.abs()).fold(0.0, f64::max)
    }

    /// Taylor series with many terms: an independent reference for small norms.
    fn expm_taylor(a: &Mat, terms: usize) -> Mat {
        let n = a.nrows();
        let mut sum = Mat::identity(n, n);
        let mut term = Mat::identity(n, n);
        for k in 1..terms {
            term = &term * a / k as f64;
            sum += &term;
        }
        sum
    }

    #[test]
    fn double_integrator_closed_form() {
        // exp([[0, 1], [0, 0]] t) = [[1, t], [0, 1]]; ZOH G = [t^2/2, t].
        let a = Mat::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = Mat::from_row_slice(2, 1, &[0.0, 1.0]);
        for t in [1e-3, 0.1, 1.0, 37.0] {
            let (phi, g) = zoh(&a, &b, t).unwrap();
            let phi_ref = Mat::from_row_slice(2, 2, &[1.0, t, 0.0, 1.0]);
            let g_ref = Mat::from_row_slice(2, 1, &[t * t / 2.0, t]);
            assert!(max_abs_diff(&phi, &phi_ref) <= 1e-13 * (1.0 + t), "t = {t}");
            assert!(max_abs_diff(&g, &g_ref) <= 1e-13 * (1.0 + t * t), "t = {t}");
        }
    }

    #[test]
    fn diagonal_closed_form() {
        let d = [-50.0, -1.0, 0.0, 0.5, 3.0];
        let a = Mat::from_diagonal(&nalgebra::DVector::from_row_slice(&d));
        let e = expm(&a).unwrap();
        for (i, di) in d.iter().enumerate() {
            let r = di.exp();
            assert!(
                (e[(i, i)] - r).abs() <= 1e-14 * r.max(1.0),
                "{i}: {} vs {r}",
                e[(i, i)]
            );
        }
        assert!(e
            .iter()
            .enumerate()
            .all(|(k, x)| k % 6 == 0 || x.abs() < 1e-300));
        // Scalar ZOH of x' = a x + u: G = (e^{a t} - 1)/a.
        let (phi, g) = zoh(
            &Mat::from_element(1, 1, -2.0),
            &Mat::from_element(1, 1, 1.0),
            0.3,
        )
        .unwrap();
        assert!((phi[(0, 0)] - (-0.6f64).exp()).abs() < 1e-15);
        assert!((g[(0, 0)] - (1.0 - (-0.6f64).exp()) / 2.0).abs() < 1e-15);
    }

    #[test]
    fn rotation_closed_form_with_scaling() {
        // exp([[0, w], [-w, 0]]) = [[cos w, sin w], [-sin w, cos w]], w large forces squaring.
        for w in [0.3, 4.0, 25.0] {
            let a = Mat::from_row_slice(2, 2, &[0.0, w, -w, 0.0]);
            let e = expm(&a).unwrap();
            let r = Mat::from_row_slice(2, 2, &[w.cos(), w.sin(), -w.sin(), w.cos()]);
            assert!(max_abs_diff(&e, &r) < 1e-12 * (1.0 + w), "w = {w}");
        }
    }

    #[test]
    fn matches_taylor_and_inverse_on_non_normal_matrix() {
        let a = Mat::from_row_slice(3, 3, &[-0.3, 1.2, 0.0, 0.1, -0.5, 2.0, 0.0, 0.4, -0.2]);
        let e = expm(&a).unwrap();
        assert!(max_abs_diff(&e, &expm_taylor(&a, 40)) < 1e-14);
        let prod = &e * expm(&(-&a)).unwrap();
        assert!(max_abs_diff(&prod, &Mat::identity(3, 3)) < 1e-13);
    }

    #[test]
    fn euler_is_affine_and_zoh_agrees_to_second_order() {
        let a = Mat::from_row_slice(2, 2, &[0.0, 1.0, -4.0, -0.5]);
        let b = Mat::from_row_slice(2, 1, &[0.0, 1.0]);
        let (pe, ge) = euler(&a, &b, 1e-3);
        let (pz, gz) = zoh(&a, &b, 1e-3).unwrap();
        // |Phi_zoh - Phi_euler| = O(tc^2 |A|^2 / 2): 1e-6 * 17/2 < 1e-5.
        assert!(max_abs_diff(&pe, &pz) < 1e-5);
        assert!(max_abs_diff(&ge, &gz) < 1e-6);
        assert!(
            max_abs_diff(&pe, &pz) > 1e-8,
            "the two methods must differ at O(tc^2)"
        );
    }

    #[test]
    fn overflow_is_an_error_not_a_panic() {
        let a = Mat::from_element(1, 1, 1e6);
        assert!(expm(&a).is_err());
        assert!(expm(&Mat::from_element(1, 1, f64::NAN)).is_err());
        assert!(expm(&Mat::zeros(2, 3)).is_err());
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 200, ..Default::default() })]

        /// Symmetric A: compare with the independent eigen-decomposition
        /// `exp(A) = V diag(exp(lambda)) V'`, over norms that need up to ~4 squarings.
        #[test]
        fn symmetric_matches_eigen_decomposition(
            v in proptest::collection::vec(-8.0f64..8.0, 16)
        ) {
            let m = Mat::from_row_slice(4, 4, &v);
            let a = (&m + m.transpose()) * 0.5;
            let e = expm(&a).unwrap();
            let eig = a.clone().symmetric_eigen();
            let d = Mat::from_diagonal(&eig.eigenvalues.map(f64::exp));
            let r = &eig.eigenvectors * d * eig.eigenvectors.transpose();
            let scale = r.iter().map(|x| x.abs()).fold(1.0, f64::max);
            // Both sides carry rounding that grows with ||A|| (squarings here, the
            // eigenvector round-off there): a CI run found a 1e-11-relative gap at ||A|| ~ 15.
            // 1e-9 relative still rejects any wrong Pade coefficient or squaring count,
            // which give errors of 1e-4 or more.
            proptest::prop_assert!(max_abs_diff(&e, &r) <= 1e-9 * scale, "diff {}", max_abs_diff(&e, &r));
        }

        /// Non-normal A of moderate norm: compare with a 60-term Taylor series, and check
        /// `exp(A) exp(-A) = I`.
        #[test]
        fn general_matches_taylor(v in proptest::collection::vec(-1.0f64..1.0, 9)) {
            let a = Mat::from_row_slice(3, 3, &v);
            let e = expm(&a).unwrap();
            proptest::prop_assert!(max_abs_diff(&e, &expm_taylor(&a, 60)) < 1e-13);
            let prod = &e * expm(&(-&a)).unwrap();
            proptest::prop_assert!(max_abs_diff(&prod, &Mat::identity(3, 3)) < 1e-12);
        }
    }
}
