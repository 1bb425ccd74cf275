//! Dense symmetric linear algebra for the certificates (plain nalgebra, no solver).
//!
//! Every margin here is **normalised** so that margins of differently scaled matrices
//! are comparable: an LMI margin is an eigenvalue divided by the largest eigenvalue
//! magnitude of the matrix, a containment margin is `1 - gauge^2` (scale-free).
use crate::matrix::Mat;
use nalgebra::{Cholesky, Dyn, SymmetricEigen};

/// `(M + M') / 2`.
pub fn sym(m: &Mat) -> Mat {
    (m + m.transpose()) * 0.5
}

/// Relative asymmetry `||M - M'||_F / max(||M||_F, tiny)`.
pub fn asymmetry(m: &Mat) -> f64 {
    let d = (m - m.transpose()).norm();
    d / m.norm().max(f64::MIN_POSITIVE)
}

/// Eigenvalues of the symmetric part of `m`, ascending. All `NaN` when `m` holds a
/// non-finite number or the iteration does not converge (never loops forever).
pub fn sym_eigenvalues(m: &Mat) -> Vec<f64> {
    let n = m.nrows();
    if n == 0 {
        return Vec::new();
    }
    if m.iter().any(|v| !v.is_finite()) {
        return vec![f64::NAN; n];
    }
    match SymmetricEigen::try_new(sym(m), f64::EPSILON, 10_000) {
        Some(e) => {
            let mut v: Vec<f64> = e.eigenvalues.iter().copied().collect();
            v.sort_by(f64::total_cmp);
            v
        }
        None => vec![f64::NAN; n],
    }
}

/// Smallest eigenvalue of `m` divided by its largest eigenvalue magnitude: `> 0` iff
/// `m` is positive definite; scale-free. `NaN` for non-finite input.
pub fn psd_margin(m: &Mat) -> f64 {
    let e = sym_eigenvalues(m);
    if e.is_empty() || e.iter().any(|v| v.is_nan()) {
        return f64::NAN;
    }
    let scale = e.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if scale == 0.0 {
        return 0.0;
    }
    e[0] / scale
}

/// `-lambda_max(m) / max|lambda(m)|`: `> 0` iff `m` is negative definite.
pub fn nd_margin(m: &Mat) -> f64 {
    psd_margin(&(-m))
}

/// Lower Cholesky factor `L` with `P = L L'`, or `None` when `P` (symmetrised) is not
/// numerically positive definite.
pub fn chol(p: &Mat) -> Option<Mat> {
    if p.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Cholesky::<f64, Dyn>::new(sym(p)).map(|c| c.l())
}

/// `L^{-1} B` for lower-triangular `L`.
pub fn solve_lower(l: &Mat, b: &Mat) -> Option<Mat> {
    l.solve_lower_triangular(b)
}

/// `L^{-T} B` for lower-triangular `L`.
pub fn solve_lower_t(l: &Mat, b: &Mat) -> Option<Mat> {
    l.transpose().solve_upper_triangular(b)
}

/// `W = P^{-1}` from the Cholesky factor of `P`.
pub fn inv_from_chol(l: &Mat) -> Option<Mat> {
    let n = l.nrows();
    let li = solve_lower(l, &Mat::identity(n, n))?;
    Some(li.transpose() * li)
}

/// Largest eigenvalue of a symmetric matrix.
pub fn lambda_max(m: &Mat) -> f64 {
    *sym_eigenvalues(m).last().unwrap_or(&f64::NAN)
}

/// Squared spectral norm `||G||_2^2 = lambda_max(G G')`.
pub fn spec_norm_sq(g: &Mat) -> f64 {
    if g.nrows() <= g.ncols() {
        lambda_max(&(g * g.transpose()))
    } else {
        lambda_max(&(g.transpose() * g))
    }
}

/// Squared gauge of the image `M E(P_from)` in `E(P_to)`:
/// `max_{x'P_from x <= 1} (Mx)' P_to (Mx) = ||L_to' M L_from^{-T}||_2^2`, with the Cholesky
/// factors `P = L L'`. `<= 1` iff `M E(P_from) ⊆ E(P_to)`.
pub fn image_gauge_sq(l_to: &Mat, m: &Mat, l_from: &Mat) -> Option<f64> {
    // G = L_to' M L_from^{-T};  G' = L_from^{-1} M' L_to.
    let gt = solve_lower(l_from, &(m.transpose() * l_to))?;
    Some(spec_norm_sq(&gt))
}

/// Condition number `lambda_max / lambda_min` of a symmetric positive definite matrix
/// (`inf` if not positive definite).
pub fn cond(p: &Mat) -> f64 {
    let e = sym_eigenvalues(p);
    if e.is_empty() || e[0].is_nan() || e[0] <= 0.0 {
        return f64::INFINITY;
    }
    e[e.len() - 1] / e[0]
}

/// Relative Frobenius distance `||a - b|| / max(||b||, tiny)`.
pub fn rel_diff(a: &Mat, b: &Mat) -> f64 {
    if a.shape() != b.shape() {
        return f64::INFINITY;
    }
    (a - b).norm() / b.norm().max(f64::MIN_POSITIVE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psd_margin_matches_closed_form_2x2() {
        // [[2, 1], [1, 2]] has eigenvalues 1 and 3.
        let m = Mat::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]);
        assert!((psd_margin(&m) - 1.0 / 3.0).abs() < 1e-14);
        assert!((nd_margin(&(-m.clone())) - 1.0 / 3.0).abs() < 1e-14);
        assert!(nd_margin(&m) < 0.0);
    }

    #[test]
    fn image_gauge_of_scaled_ball() {
        // E(I) scaled by 0.5 inside E(2 I): gauge^2 = 0.25 * 2 = 0.5.
        let i2 = Mat::identity(2, 2);
        let l_to = chol(&(i2.clone() * 2.0)).unwrap();
        let l_from = chol(&i2).unwrap();
        let g = image_gauge_sq(&l_to, &(i2 * 0.5), &l_from).unwrap();
        assert!((g - 0.5).abs() < 1e-14);
    }

    #[test]
    fn chol_rejects_indefinite_and_inverse_is_correct() {
        let bad = Mat::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(chol(&bad).is_none());
        let p = Mat::from_row_slice(2, 2, &[4.0, 1.0, 1.0, 3.0]);
        let w = inv_from_chol(&chol(&p).unwrap()).unwrap();
        assert!((&p * &w - Mat::identity(2, 2)).norm() < 1e-14);
        assert!((cond(&p) - (7.0 + 5f64.sqrt()) / (7.0 - 5f64.sqrt())).abs() < 1e-12);
    }

    use proptest::prelude::*;

    fn spd(v: &[f64]) -> Mat {
        let g = Mat::from_row_slice(2, 2, v);
        &g * g.transpose() + Mat::identity(2, 2) * 0.1
    }

    proptest! {
        /// The image gauge is the maximum of `(Mx)'P_to(Mx)` over the boundary of
        /// `E(P_from)`: no boundary point exceeds it, and a dense sampling of the (2-D)
        /// boundary comes within 0.1 % of it.
        #[test]
        fn image_gauge_is_the_boundary_maximum(
            a in prop::collection::vec(-2.0f64..2.0, 4),
            b in prop::collection::vec(-2.0f64..2.0, 4),
            m in prop::collection::vec(-2.0f64..2.0, 4),
        ) {
            let (pf, pt) = (spd(&a), spd(&b));
            let mm = Mat::from_row_slice(2, 2, &m);
            let lf = chol(&pf).unwrap();
            let g = image_gauge_sq(&chol(&pt).unwrap(), &mm, &lf).unwrap();
            let lft = solve_lower_t(&lf, &Mat::identity(2, 2)).unwrap();
            let mut best = 0.0f64;
            for k in 0..2000 {
                let t = k as f64 * std::f64::consts::TAU / 2000.0;
                let x = &lft * Mat::from_row_slice(2, 1, &[t.cos(), t.sin()]);
                prop_assert!(((x.transpose() * &pf * &x)[(0, 0)] - 1.0).abs() < 1e-9);
                let y = &mm * &x;
                let v = (y.transpose() * &pt * &y)[(0, 0)];
                prop_assert!(v <= g * (1.0 + 1e-9) + 1e-12);
                best = best.max(v);
            }
            prop_assert!(best >= g * (1.0 - 1e-3) - 1e-12);
        }
    }
}
