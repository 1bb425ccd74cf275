//! Rigorous containment of zonotopes in an ellipsoid (docs/theory.md §5, "Rigorous
//! certificates"), for `F.increment.contains` and `prediction.contains`, and the
//! triangle bound of `F.increment.contains` for a ball U ([`prove_ball_triangle`]).
//!
//! `E(D) = {v : v'D^-1 v <= 1}` contains the zonotope `M X_box + N U_box` iff it contains
//! its vertices `v = M x + N u` (`x`, `u` vertices of the boxes; the gauge is convex).
//! For one vertex, `v'D^-1 v < 1` iff `[[1, v'], [v, D]] > 0` iff (Schur complement)
//! `D - v v' > 0`, a matrix built from the data without an inverse. Each `D - v v'` is
//! proved positive definite by [`prove_pd`] with the formation error of `D`, `M`, `N`
//! and the box bounds carried by [`Bounded`], so a proof holds for the exact stored
//! numbers, not only for the rounded gauges.
use super::eig::spec_norm_sq;
use super::rigorous::{prove_pd, Bounded};
use crate::matrix::Mat;

/// The vertices `(±b_0, ..., ±b_{n-1})` of a box, each entry known to within
/// `rel_ops` roundings of its computed value (0: exact).
fn vertices(b: &[f64], rel_ops: usize) -> Vec<Bounded> {
    let n = b.len();
    (0..1usize << n)
        .map(|mask| {
            let v = Mat::from_fn(n, 1, |k, _| if mask >> k & 1 == 1 { b[k] } else { -b[k] });
            if rel_ops == 0 {
                Bounded::exact(&v)
            } else {
                Bounded::rounded(v, rel_ops)
            }
        })
        .collect()
}

/// Proves that `E(D)` strictly contains every zonotope `M_j X + N_j U` (`maps[j] = (M_j,
/// N_j)`), with `X = {|x_k| <= xbar_k}` (`xbar` computed with one rounding per entry) and
/// `U = {|u_k| <= u_box_k}` (exact): `D - v v' > 0` for every vertex `v = M_j x + N_j u`.
/// `false` when any proof fails (the containment may still hold within rounding).
pub(super) fn prove_zonotopes_in_ellipsoid(
    d: &Bounded,
    maps: &[(Bounded, Bounded)],
    xbar: &[f64],
    u_box: &[f64],
) -> bool {
    let xv = vertices(xbar, 1);
    let uv = vertices(u_box, 0);
    maps.iter().all(|(mj, nj)| {
        let cx: Vec<Bounded> = xv.iter().map(|x| mj.mul(x)).collect();
        let cu: Vec<Bounded> = uv.iter().map(|u| nj.mul(u)).collect();
        cx.iter().all(|a| {
            cu.iter().all(|b| {
                let v = a.add(b);
                prove_pd(&d.sub(&v.mul(&v.transpose()))).proved
            })
        })
    })
}

/// Proves the triangle bound for a ball `U = {||u|| <= r}` (`m >= 2`):
/// `||L_D^-1 M_j x|| + r ||L_D^-1 N_j||_2 < 1` for every vertex `x` of `X_op` and every
/// map, which implies that `E(D)` contains every `M_j X_op + N_j U`. The float norms
/// (Cholesky factor `ld` of `d.v`) suggest bounds `alpha_x = ||L_D^-1 M_j x|| + s/4`,
/// `beta_j = r ||L_D^-1 N_j|| + s/4` from the float slack `s` of the map; each is proved
/// as a positive definite matrix of the stored data:
/// `alpha^2 D - v v' > 0` (`v = M_j x`, Schur complement of `[[alpha^2, v'], [v, D]]`) and
/// `[[(beta / r)^2 I, N_j'], [N_j, D]] > 0` (`N_j' D^-1 N_j < (beta / r)^2 I`), and the sum
/// `alpha + beta <= fl(fl(alpha + beta) (1 + 2u)) <= 1`.
pub(super) fn prove_ball_triangle(
    d: &Bounded,
    ld: &Mat,
    maps: &[(Bounded, Bounded)],
    xbar: &[f64],
    u_radius: f64,
) -> bool {
    let u = f64::EPSILON / 2.0;
    let inv = |v: &Mat| ld.solve_lower_triangular(v);
    let xv = vertices(xbar, 1);
    maps.iter().all(|(mj, nj)| {
        let Some(bn) = inv(&nj.v).map(|b| u_radius * spec_norm_sq(&b).max(0.0).sqrt()) else {
            return false;
        };
        let cx: Vec<Bounded> = xv.iter().map(|x| mj.mul(x)).collect();
        let Some(an): Option<Vec<f64>> = cx.iter().map(|c| inv(&c.v).map(|w| w.norm())).collect()
        else {
            return false;
        };
        let s = 1.0 - (an.iter().fold(0.0f64, |a, b| a.max(*b)) + bn);
        if s.is_nan() || s <= 0.0 {
            return false;
        }
        let beta = bn + s / 4.0;
        let q = beta / u_radius;
        let w = q * q;
        let m = nj.v.ncols();
        let wi = Bounded::identity(m).scale_bounded(w, w * 4.0 * f64::EPSILON);
        prove_pd(&Bounded::block2(&wi, &nj.transpose(), d)).proved
            && cx.iter().zip(&an).all(|(v, a)| {
                let alpha = a + s / 4.0;
                let a2 = alpha * alpha;
                (alpha + beta) * (1.0 + 2.0 * u) <= 1.0
                    && prove_pd(
                        &d.scale_bounded(a2, a2 * f64::EPSILON)
                            .sub(&v.mul(&v.transpose())),
                    )
                    .proved
            })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ex(r: usize, c: usize, v: &[f64]) -> Bounded {
        Bounded::exact(&Mat::from_row_slice(r, c, v))
    }

    /// `E(I)` (unit disc) and the segment `M [-1, 1]`, `M = (a, 0)'`: contained iff
    /// `a < 1`. Proved at `a = 1 - 1e-6`, not at `a = 1` (equality) nor beyond, where a
    /// tolerance test (`1 - a^2 >= -1e-9`) would still accept `a = 1 + 1e-10`.
    #[test]
    fn proves_strict_containment_only() {
        let d = ex(2, 2, &[1.0, 0.0, 0.0, 1.0]);
        let none = ex(2, 1, &[0.0, 0.0]);
        let seg = |a: f64| vec![(ex(2, 1, &[a, 0.0]), none.clone())];
        let prove = |a: f64| prove_zonotopes_in_ellipsoid(&d, &seg(a), &[1.0], &[0.0]);
        assert!(prove(1.0 - 1e-6));
        assert!(!prove(1.0));
        assert!(!prove(1.0 + 1e-10));
        // a box of inputs: N = I on U = [-0.6, 0.6]^2 has corners at radius 0.85 < 1 ...
        let m0 = ex(2, 1, &[0.0, 0.0]);
        let maps = vec![(m0.clone(), ex(2, 2, &[1.0, 0.0, 0.0, 1.0]))];
        assert!(prove_zonotopes_in_ellipsoid(&d, &maps, &[1.0], &[0.6, 0.6]));
        // ... while [-0.71, 0.71]^2 has corners at radius 1.004 > 1
        assert!(!prove_zonotopes_in_ellipsoid(
            &d,
            &maps,
            &[1.0],
            &[0.71, 0.71]
        ));
    }

    /// The formation error of `D` enters: a margin below it is not proved.
    #[test]
    fn formation_error_of_d_enters_the_proof() {
        let none = ex(1, 1, &[0.0]);
        let maps = vec![(ex(1, 1, &[1.0]), none)];
        // v = 1 against D = 1 + 1e-13 exactly: proved; with |D - 1.0000000000001| <= 1e-12,
        // D may be below 1: not proved
        let v = Mat::from_element(1, 1, 1.0 + 1e-13);
        assert!(prove_zonotopes_in_ellipsoid(
            &Bounded::exact(&v),
            &maps,
            &[1.0],
            &[0.0]
        ));
        let d_loose = Bounded {
            v: v.clone(),
            e: Mat::from_element(1, 1, 1e-12),
        };
        assert!(!prove_zonotopes_in_ellipsoid(
            &d_loose,
            &maps,
            &[1.0],
            &[0.0]
        ));
        let d_ok = Bounded {
            v: Mat::from_element(1, 1, 1.1),
            e: Mat::from_element(1, 1, 1e-12),
        };
        assert!(prove_zonotopes_in_ellipsoid(&d_ok, &maps, &[1.0], &[0.0]));
    }

    /// The segment `0.5 [-1, 1] e_1` plus the ball of radius `r` inside the unit disc:
    /// the triangle bound `0.5 + r < 1` is exact here. Proved at `r = 0.5 - 1e-6`, not at
    /// `r = 0.5` (equality: the float bound `(0.5 + r)^2 = 1` passes a tolerance test)
    /// nor at `r = 0.5 + 1e-12`.
    #[test]
    fn ball_triangle_proves_strict_bounds_only() {
        let d = ex(2, 2, &[1.0, 0.0, 0.0, 1.0]);
        let ld = Mat::identity(2, 2);
        let maps = vec![(ex(2, 1, &[0.5, 0.0]), ex(2, 2, &[1.0, 0.0, 0.0, 1.0]))];
        let prove = |r: f64| prove_ball_triangle(&d, &ld, &maps, &[1.0], r);
        assert!(prove(0.5 - 1e-6));
        assert!(prove(0.25));
        assert!(!prove(0.5));
        assert!(!prove(0.5 + 1e-12));
        // the formation error of D enters: D = (1 + 1e-12) I is enough for r = 0.5 when
        // exact, not when only known to 1e-11
        let dv = Mat::identity(2, 2) * (1.0 + 1e-12);
        let ld = dv.clone().cholesky().unwrap().l();
        let exact = Bounded::exact(&dv);
        assert!(prove_ball_triangle(&exact, &ld, &maps, &[1.0], 0.5));
        let loose = Bounded {
            v: dv,
            e: Mat::from_element(2, 2, 1e-11),
        };
        assert!(!prove_ball_triangle(&loose, &ld, &maps, &[1.0], 0.5));
    }
}
