//! Stabilisability precondition (docs/tuning.md, "Read the error first"): every vertex
//! `(Phi_j, G_j)` must be stabilisable, because the plant may sit at any vertex for ever.
//! The PBH test: a mode `lambda` of `Phi_j` with `|lambda| >= 1` is uncontrollable when
//! `rank [Phi_j - lambda I, G_j] < n`, measured by the smallest singular value of that
//! complex `n x (n + m)` matrix relative to its norm.
use crate::matrix::Mat;
use crate::model::Model;
use nalgebra::{Complex, DMatrix};

/// An unstable (or marginal) mode no input reaches.
#[derive(Clone, Debug, PartialEq)]
pub struct UncontrollableMode {
    pub vertex: usize,
    pub eigenvalue: Complex<f64>,
    /// `sigma_min [Phi_j - lambda I, G_j] / ||[Phi_j, G_j]||`.
    pub rel_sigma_min: f64,
}

/// Relative singular value below which the PBH matrix counts as rank deficient.
pub const PBH_TOL: f64 = 1e-9;
/// Modes with `|lambda| >= 1 - MODULUS_TOL` count as not asymptotically stable.
pub const MODULUS_TOL: f64 = 1e-9;

/// The first uncontrollable mode with `|lambda| >= 1` of one pair, if any.
pub fn uncontrollable_unstable_mode(phi: &Mat, g: &Mat) -> Option<(Complex<f64>, f64)> {
    let n = phi.nrows();
    let m = g.ncols();
    let scale = phi.norm().max(g.norm()).max(1e-300);
    for lam in phi.complex_eigenvalues().iter() {
        if lam.norm() < 1.0 - MODULUS_TOL {
            continue;
        }
        let pbh = DMatrix::<Complex<f64>>::from_fn(n, n + m, |i, j| {
            if j < n {
                let d = if i == j { *lam } else { Complex::new(0.0, 0.0) };
                Complex::new(phi[(i, j)], 0.0) - d
            } else {
                Complex::new(g[(i, j - n)], 0.0)
            }
        });
        let sv = pbh.singular_values();
        let smin = sv.iter().cloned().fold(f64::INFINITY, f64::min);
        if smin / scale < PBH_TOL {
            return Some((*lam, smin / scale));
        }
    }
    None
}

/// The first vertex of `model` with an uncontrollable mode `|lambda| >= 1`, if any.
pub fn check_stabilisable(model: &Model) -> Option<UncontrollableMode> {
    model.vertices.iter().enumerate().find_map(|(j, v)| {
        uncontrollable_unstable_mode(&v.phi, &v.g).map(|(eigenvalue, rel_sigma_min)| {
            UncontrollableMode {
                vertex: j,
                eigenvalue,
                rel_sigma_min,
            }
        })
    })
}

impl UncontrollableMode {
    /// The design error's reason.
    pub fn describe(&self) -> String {
        let l = self.eigenvalue;
        let lam = if l.im.abs() < 1e-12 {
            format!("{:.6}", l.re)
        } else {
            format!(
                "{:.6} {} {:.6}i",
                l.re,
                if l.im < 0.0 { "-" } else { "+" },
                l.im.abs()
            )
        };
        format!(
            "the plant is not stabilisable: vertex {} has the mode lambda = {lam} (|lambda| = {:.6} >= 1) that no input reaches (PBH test: rank [Phi_{} - lambda I, G_{}] < n, relative smallest singular value {:.1e}). No controller stabilises it under any network bounds; change the plant (add an actuator on that mode) or its model",
            self.vertex,
            l.norm(),
            self.vertex,
            self.vertex,
            self.rel_sigma_min
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pbh_finds_the_uncontrollable_unstable_mode() {
        // x1 unstable (1.1) and not actuated; x2 actuated.
        let phi = Mat::from_row_slice(2, 2, &[1.1, 0.0, 0.0, 0.5]);
        let g = Mat::from_row_slice(2, 1, &[0.0, 1.0]);
        let (lam, s) = uncontrollable_unstable_mode(&phi, &g).expect("found");
        assert!((lam.re - 1.1).abs() < 1e-12 && lam.im.abs() < 1e-12);
        assert!(s < PBH_TOL);
        // Actuate x1: stabilisable.
        let g2 = Mat::from_row_slice(2, 1, &[1.0, 0.0]);
        assert!(uncontrollable_unstable_mode(&phi, &g2).is_none());
        // Uncontrollable but stable mode: stabilisable.
        let phi3 = Mat::from_row_slice(2, 2, &[0.9, 0.0, 0.0, 1.5]);
        assert!(uncontrollable_unstable_mode(&phi3, &g).is_none());
    }

    #[test]
    fn pbh_complex_pair() {
        // A rotation with radius 1.05 on (x1, x2), not actuated; x3 actuated.
        let (c, s) = (1.05 * 0.3f64.cos(), 1.05 * 0.3f64.sin());
        let phi = Mat::from_row_slice(3, 3, &[c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 0.2]);
        let g = Mat::from_row_slice(3, 1, &[0.0, 0.0, 1.0]);
        let (lam, _) = uncontrollable_unstable_mode(&phi, &g).expect("found");
        assert!((lam.norm() - 1.05).abs() < 1e-9 && lam.im.abs() > 0.1);
        // Actuating x1 reaches the pair (a rotation couples x1 and x2).
        let g2 = Mat::from_row_slice(3, 1, &[1.0, 0.0, 1.0]);
        assert!(uncontrollable_unstable_mode(&phi, &g2).is_none());
    }
}
