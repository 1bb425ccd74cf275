//! Small dense helpers shared by the synthesis modules (nalgebra only, no solver).
use crate::matrix::Mat;

pub use super::sdp::{max_eig, min_eig};

/// Symmetric square root of a symmetric positive semidefinite matrix (negative
/// eigenvalues from round-off are clipped to 0).
pub fn sqrtm_psd(m: &Mat) -> Mat {
    let s = (m + m.transpose()) * 0.5;
    let e = s.symmetric_eigen();
    let d = e.eigenvalues.map(|v| v.max(0.0).sqrt());
    &e.eigenvectors * Mat::from_diagonal(&d) * e.eigenvectors.transpose()
}

/// Inverse of a symmetric positive definite matrix, symmetrised. `None` if not PD.
pub fn inv_spd(m: &Mat) -> Option<Mat> {
    let s = (m + m.transpose()) * 0.5;
    let c = s.cholesky()?;
    let i = c.inverse();
    Some((&i + i.transpose()) * 0.5)
}

/// `log det` of a symmetric positive definite matrix (`-inf` if not PD).
pub fn logdet_spd(m: &Mat) -> f64 {
    let s = (m + m.transpose()) * 0.5;
    match s.cholesky() {
        Some(c) => 2.0 * c.l().diagonal().iter().map(|v| v.ln()).sum::<f64>(),
        None => f64::NEG_INFINITY,
    }
}

/// 2-norm condition number of a symmetric positive definite matrix.
pub fn cond_spd(m: &Mat) -> f64 {
    let s = (m + m.transpose()) * 0.5;
    let ev = s.symmetric_eigenvalues();
    let lo = ev.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = ev.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if lo <= 0.0 {
        f64::INFINITY
    } else {
        hi / lo
    }
}

/// Spectral norm `||M||_2`.
pub fn norm2(m: &Mat) -> f64 {
    m.clone().svd(false, false).singular_values.max()
}

/// Spectral radius `max |lambda_i(M)|` of a square matrix.
pub fn spectral_radius(m: &Mat) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// Diagonal matrix from a slice.
pub fn diag(v: &[f64]) -> Mat {
    Mat::from_diagonal(&nalgebra::DVector::from_column_slice(v))
}
