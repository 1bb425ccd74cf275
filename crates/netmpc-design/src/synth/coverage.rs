//! Coverage of given points by the certified region (docs/theory.md §14, "Coverage").
//!
//! For an ellipsoid `E(P) = {x : x'Px <= 1}` and a point `x != 0`, the largest `t` with
//! `t x` in `E(P)` is `1 / sqrt(x'Px)` (closed form). A family's certified region is its
//! largest set `T_N` (the sets are nested), so the coverage of `x` by a family is
//! `1 / sqrt(x' P_N x)`; `t >= 1` means `x` itself lies in `T_N`.
use crate::artifact::{DesignArtifact, FamilyRecord};
use crate::matrix::Mat;
use serde::{Deserialize, Serialize};

/// Coverage of one point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointCoverage {
    /// The point (original coordinates).
    pub point: Vec<f64>,
    /// Largest `t` with `t x` in `T_N^DD`, `T_N^IOD`.
    pub t: [f64; 2],
    /// The same for the terminal sets `T_0^DD`, `T_0^IOD`: `t / t_terminal` is what the
    /// one-step sequence adds (summaries written before this field read 0).
    #[serde(default)]
    pub t_terminal: [f64; 2],
    /// Smallest index `i` with `x` in `T_i`, per family (`None`: outside `T_N`).
    pub index: [Option<usize>; 2],
}

impl PointCoverage {
    /// The larger of the two families' `t`.
    pub fn best(&self) -> f64 {
        self.t[0].max(self.t[1])
    }
}

/// `x'Px`.
fn quad(p: &Mat, x: &[f64]) -> f64 {
    let n = x.len();
    let mut s = 0.0;
    for i in 0..n {
        for j in 0..n {
            s += x[i] * p[(i, j)] * x[j];
        }
    }
    s
}

/// Largest `t >= 0` with `t x` in `E(P)`: `1 / sqrt(x'Px)` (`inf` for `x = 0`).
pub fn scale_into(p: &Mat, x: &[f64]) -> f64 {
    let q = quad(p, x);
    if q <= 0.0 {
        f64::INFINITY
    } else {
        1.0 / q.sqrt()
    }
}

/// Largest `t` for a family (its last set) and the smallest set index containing `x`.
pub fn family_coverage(f: &FamilyRecord, x: &[f64]) -> (f64, Option<usize>) {
    let t = f.sets.last().map(|p| scale_into(p, x)).unwrap_or(0.0);
    let idx = f.sets.iter().position(|p| quad(p, x) <= 1.0);
    (t, idx)
}

/// Coverage of `x` by both families of a design.
pub fn point_coverage(a: &DesignArtifact, x: &[f64]) -> PointCoverage {
    let (td, id) = family_coverage(&a.dd, x);
    let (ti, ii) = family_coverage(&a.iod, x);
    let t0 = |f: &FamilyRecord| f.sets.first().map(|p| scale_into(p, x)).unwrap_or(0.0);
    PointCoverage {
        point: x.to_vec(),
        t: [td, ti],
        t_terminal: [t0(&a.dd), t0(&a.iod)],
        index: [id, ii],
    }
}

/// Whether `x` lies in the certified region (a stored set of either family).
pub fn in_certified_region(a: &DesignArtifact, x: &[f64]) -> bool {
    point_coverage(a, x).best() >= 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_on_a_diagonal_ellipsoid() {
        // E(diag(1/4, 1)): semi-axes 2 and 1. x = (1, 1): x'Px = 1.25, t = 1/sqrt(1.25).
        let p = Mat::from_row_slice(2, 2, &[0.25, 0.0, 0.0, 1.0]);
        let t = scale_into(&p, &[1.0, 1.0]);
        assert!((t - 1.0 / 1.25f64.sqrt()).abs() < 1e-15);
        // t x lies on the boundary.
        assert!((quad(&p, &[t, t]) - 1.0).abs() < 1e-12);
        // Along an axis: the semi-axis.
        assert!((scale_into(&p, &[1.0, 0.0]) - 2.0).abs() < 1e-15);
        assert!(scale_into(&p, &[0.0, 0.0]).is_infinite());
    }
}
