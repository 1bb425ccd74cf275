//! The volume objective of the one-step sets, two forms of the same maximiser
//! (docs/theory.md §3, "One-step controllable sequences", paragraph "The volume
//! objective"). Both use the standard lower-triangular construction:
//! `[W, Z; Z', diag(Z)] >= 0` with `Z` lower-triangular implies `det W >= prod_i Z_ii`.
//! - [`add_logdet`]: `t_i <= log Z_ii` is `(t_i, 1, Z_ii)` in `K_exp`; maximising
//!   `sum t_i` maximises `log det W`.
//! - [`add_geomean`] (the default): `g <= (prod_i Z_ii)^(1/n)` by a tree of rotated
//!   second-order cones; maximising `g` maximises `det(W)^(1/n)`, a monotone transform of
//!   `log det W`, with symmetric cones only (fewer interior-point iterations in Clarabel).
//!
//! The objective needs `W` bounded, e.g. by the X_op containment `e_k' W e_k <= xbar_k^2`.
use super::sdp::{Affine, MatExpr, Problem};
use crate::matrix::Mat;

/// The lower-triangular `Z` with `[W, Z; Z', diag(Z)] >= 0` (its variables, then that
/// cone): then `det W >= prod_i Z_ii` (module doc).
fn triangular_bound(p: &mut Problem, w: &MatExpr, label: &str) -> MatExpr {
    let n = w.rows;
    let z = p.lower_var(n);
    let mut dz = MatExpr::zeros(n, n);
    for i in 0..n {
        dz.set(i, i, z.get(i, i).clone());
    }
    let zt = z.transpose();
    p.psd(
        &MatExpr::blocks(&[vec![Some(w), Some(&z)], vec![Some(&zt), Some(&dz)]]),
        label.to_string(),
    );
    z
}

/// Add the variables and cones of the hypograph of `log det W`; returns the affine
/// expression `sum t_i <= log det W` to maximise.
pub fn add_logdet(p: &mut Problem, w: &MatExpr, label: &str) -> Affine {
    let n = w.rows;
    let z = triangular_bound(p, w, &format!("{label}.logdet"));
    let mut sum = Affine::default();
    for i in 0..n {
        let t = p.var();
        p.log_ge(&t, z.get(i, i), format!("{label}.log{i}"));
        sum = sum.add(&t);
    }
    sum
}

/// The hypograph of `det(W)^(1/n)`, by the same triangular construction and a tree of
/// rotated second-order cones on the diagonal of `Z` (padded with the result itself to a
/// power of two): returns `g <= (prod_i Z_ii)^(1/n) <= det(W)^(1/n)`. Maximising `g`
/// has the same maximiser as `log det W` (a monotone transform), with symmetric cones only.
pub fn add_geomean(p: &mut Problem, w: &MatExpr, label: &str) -> Affine {
    let n = w.rows;
    let z = triangular_bound(p, w, &format!("{label}.geomean"));
    let g = p.var();
    if n == 1 {
        p.le(&g, z.get(0, 0), format!("{label}.geo"));
        return g;
    }
    let mut leaves: Vec<Affine> = (0..n).map(|i| z.get(i, i).clone()).collect();
    let size = n.next_power_of_two();
    while leaves.len() < size {
        leaves.push(g.clone());
    }
    let mut level = 0;
    while leaves.len() > 1 {
        let mut next = Vec::with_capacity(leaves.len() / 2);
        for (k, pair) in leaves.chunks(2).enumerate() {
            let u = if leaves.len() == 2 {
                g.clone()
            } else {
                p.var()
            };
            p.geo2(&u, &pair[0], &pair[1], format!("{label}.geo{level}.{k}"));
            next.push(u);
        }
        leaves = next;
        level += 1;
    }
    g
}

/// Which form of the volume objective a design maximises (module doc). The maximiser is
/// the same; the solver's path, and so the last bits of the sets, differ.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VolumeObjective {
    /// `det(W)^(1/n)` through second-order cones (default since 2026-12-25).
    #[default]
    GeoMean,
    /// `log det W` through exponential cones (the designs made before 2026-12-25, among
    /// them the shipped robot fixture).
    LogDet,
}

impl VolumeObjective {
    /// Add the objective's variables and cones for `W`; returns the expression to maximise.
    /// `reference` is a matrix of the size `W` is expected to have (the previous set of a
    /// sequence): the geometric mean is divided by `det(reference)^(1/n)`, so that the
    /// objective is near 1 and the solver's absolute gap tolerance is a relative one (at
    /// `det(W)^(1/n) ~ 0.01` an absolute gap of 1e-8 is 1e-6 of the volume). `log det`
    /// needs no scale (the solver's gap is relative to `max(1, |objective|)`).
    pub fn add(self, p: &mut Problem, w: &MatExpr, label: &str, reference: &Mat) -> Affine {
        match self {
            VolumeObjective::GeoMean => {
                let n = reference.nrows().max(1) as f64;
                let r = (super::linalg::logdet_spd(reference) / n).exp();
                let g = add_geomean(p, w, label);
                if r.is_finite() && r > 0.0 {
                    g.scaled(1.0 / r)
                } else {
                    g
                }
            }
            VolumeObjective::LogDet => add_logdet(p, w, label),
        }
    }
    /// The name used by `netmpc design --volume-objective`.
    pub fn as_str(self) -> &'static str {
        match self {
            VolumeObjective::GeoMean => "geomean",
            VolumeObjective::LogDet => "logdet",
        }
    }
}

impl std::str::FromStr for VolumeObjective {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        const ALL: [VolumeObjective; 2] = [VolumeObjective::GeoMean, VolumeObjective::LogDet];
        ALL.into_iter().find(|v| v.as_str() == s).ok_or_else(|| {
            format!(
                "unknown volume objective {s:?} (expected {:?} or {:?})",
                ALL[0].as_str(),
                ALL[1].as_str()
            )
        })
    }
}
