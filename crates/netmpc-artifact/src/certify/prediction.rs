//! The prediction-error bound of the delay-compensated mode (`docs/theory.md` §7, "Delay
//! compensation: the prediction-error bound"): the solver-free formulas, shared by the
//! design (which stores their values) and by `netmpc verify` (which recomputes them from
//! the stored matrices and compares, [`super::prediction_checks`]).
//!
//! The controller predicts `x_hat` from a measurement of age `a` with the nominal model
//! `A_nom = mean_j Phi_j`, `B_nom = mean_j G_j` and the inputs it knows were applied. The
//! error `e = x - x_hat` obeys `e(k+1) = A_nom e(k) + w(k)`,
//! `w(k) = (A(alpha) - A_nom) x(k) + (B(alpha) - B_nom) u(k)`, so `w(k)` lies in
//! `conv_j S_j`, `S_j = (Phi_j - A_nom) X_op + (G_j - B_nom) U`, while `x(k)` is in X_op,
//! `u(k)` in U, the applied inputs are exactly known and the PLDI holds. If `E(D)`
//! contains every `S_j`, `e_a = sum_{p<a} A_nom^p w(p)` lies in
//! `a conv(U_{p<a} A_nom^p E(D))`, and `A_nom^p E(D) ⊆ gamma E(D)` with
//! `gamma = max_{p < a_max} ||D^(-1/2) A_nom^p D^(1/2)||_2`, so `e_a ∈ a E(D_p)`,
//! `D_p = gamma^2 D`, for every `a <= a_max`.
//!
//! A predictive command for target `T_k = E(P_k)`, `P_k = L_k L_k'`, is certified when
//! `||L_k'(Phi_j x_hat + G_j u)|| <= 1 - a rho_{k,j}` for every vertex, with
//! `rho_{k,j} = ||L_k' Phi_j D_p^(1/2)||_2 + ||L_k' D_p^(1/2)||_2`: the first term covers
//! the error of `x_hat` propagated one step, the second keeps the next prediction inside
//! `T_k`. All norms are invariant under the diagonal scaling, so they are evaluated in
//! scaled coordinates.
use super::coords::Scaled;
use super::eig::{chol, image_gauge_sq, lambda_max, solve_lower, spec_norm_sq};
use super::prediction_proof::{prove_gamma, prove_pred_radius};
use super::rigorous::Bounded;
use super::sequence::FamilyScaled;
use crate::matrix::Mat;
use crate::model::Vertex;

/// The nominal model `(A_nom, B_nom) = (mean_j Phi_j, mean_j G_j)` (the `"vertex_mean"`
/// rule). `None` when there are no vertices.
pub fn vertex_mean(vertices: &[Vertex]) -> Option<(Mat, Mat)> {
    let first = vertices.first()?;
    let l = vertices.len() as f64;
    let mut a = Mat::zeros(first.phi.nrows(), first.phi.ncols());
    let mut b = Mat::zeros(first.g.nrows(), first.g.ncols());
    for v in vertices {
        a += &v.phi;
        b += &v.g;
    }
    Some((a / l, b / l))
}

/// Relative outward rounding of [`pred_radii`] (the design stores the adaptive
/// [`family_pred_radii`], which starts at this factor): so that `verify` can prove with
/// rounding-error bounds that each stored number is an upper bound of the exact one
/// (`docs/theory.md` §7; a float value itself is as likely below the exact value as above).
pub const OUTWARD: f64 = 1e-9;

/// Relative outward roundings tried for the stored `gamma` and `rho_{k,j}`, smallest
/// first (for `rho`: the first that proves, [`family_pred_radii`]): the design
/// stores `(1 + f)` times the float value for the first `f` at which
/// [`prove_gamma`] proves the float value times `(1 + f/10)` (the remaining `0.9 f`
/// is the slack of the proof of `D_p - gamma^2 D >= 0`, `docs/theory.md` §7).
pub const GAMMA_OUTWARD: [f64; 6] = [1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4];

/// The stored `gamma`: [`gamma_float`] rounded outward by the first of
/// [`GAMMA_OUTWARD`] that proves (the last one when none does; `verify` then reports the
/// claim marginal). `a`, `d` are the scaled `A_nom_hat`, `D_hat` (two and three roundings
/// from the stored numbers).
pub fn gamma(a: &Mat, d: &Mat, a_max: u32) -> Option<f64> {
    let g = gamma_float(a, d, a_max)?;
    let (ab, db) = (
        Bounded::rounded(a.clone(), 2),
        Bounded::rounded(d.clone(), 3),
    );
    Some(gamma_outward(&ab, &db, a_max, g).0)
}

/// The outward rounding of a float `gamma` `g` ([`gamma`]; `ab`, `db` the bounded
/// `A_nom_hat`, `D_hat`): `(g (1 + f), Some(g (1 + f/10)))` for the first `f` of
/// [`GAMMA_OUTWARD`] at which [`prove_gamma`] proves `g (1 + f/10)`, or `(g (1 + f_last),
/// None)` when none does. `verify` reuses the proved bound (one ladder of proofs).
pub fn gamma_outward(ab: &Bounded, db: &Bounded, a_max: u32, g: f64) -> (f64, Option<f64>) {
    GAMMA_OUTWARD
        .iter()
        .map(|f| (g * (1.0 + f), g * (1.0 + f / 10.0)))
        .find(|&(_, c)| prove_gamma(ab, db, a_max, c))
        .map_or(
            (g * (1.0 + GAMMA_OUTWARD[GAMMA_OUTWARD.len() - 1]), None),
            |(stored, c)| (stored, Some(c)),
        )
}

/// `gamma = max_{p < a_max} ||D^(-1/2) A^p D^(1/2)||_2` (`>= 1`: `p = 0` is included) in
/// floating point. With the Cholesky factor `D = L L'` the norm is `||L^-1 A^p L||_2`
/// (`D^(1/2) = L Q` for an orthogonal `Q`). `None` when `D` is not positive definite or
/// `a_max = 0`.
pub fn gamma_float(a: &Mat, d: &Mat, a_max: u32) -> Option<f64> {
    if a_max == 0 {
        return None;
    }
    let l = chol(d)?;
    let n = a.nrows();
    let mut ap = Mat::identity(n, n);
    let mut g2 = 0.0f64;
    for _ in 0..a_max {
        let m = solve_lower(&l, &(&ap * &l))?;
        let v = spec_norm_sq(&m);
        if !v.is_finite() {
            return None;
        }
        g2 = g2.max(v);
        ap = a * ap;
    }
    Some(g2.sqrt())
}

/// `rho_j = ||L' A_j D_p^(1/2)||_2 + ||L' D_p^(1/2)||_2` for every vertex map `A_j`, with
/// `L` the lower Cholesky factor of the target `P = L L'`, rounded outward by [`OUTWARD`]
/// (the stored value).
pub fn pred_radii(l: &Mat, a: &[Mat], d_p: &Mat) -> Vec<f64> {
    let (images, own) = pred_radius_terms(l, a, d_p);
    images
        .into_iter()
        .map(|v| (v + own) * (1.0 + OUTWARD))
        .collect()
}

/// The two terms of [`pred_radii`]: `(||L' A_j D_p^(1/2)||_2 for every j, ||L' D_p^(1/2)||_2)`
/// (floating point, eigenvalues; the rigorous bounds are in [`super::prediction_proof`]).
pub fn pred_radius_terms(l: &Mat, a: &[Mat], d_p: &Mat) -> (Vec<f64>, f64) {
    let own = lambda_max(&(l.transpose() * d_p * l)).max(0.0).sqrt();
    let images = a
        .iter()
        .map(|aj| {
            let g = l.transpose() * aj;
            lambda_max(&(&g * d_p * g.transpose())).max(0.0).sqrt()
        })
        .collect();
    (images, own)
}

/// The certified predictive margin of a family and where it binds.
#[derive(Clone, Debug, PartialEq)]
pub struct PredictiveMargin {
    /// Largest `a <= a_max` with `g_{k,j} + a rho_{k-1,j} <= 1` for every step and vertex
    /// (0 when even `a = 0` fails, see `holds_at_zero`).
    pub margin: u32,
    /// `min_{k,j} 1 - (g_{k,j} + margin rho_{k-1,j})` (`+inf` without steps).
    pub slack: f64,
    /// The binding step `k` and vertex `j` (the minimiser of `(1 - g) / rho`).
    pub binding: Option<(usize, usize)>,
    /// Whether every step holds at `a = 0` (`g_{k,j} <= 1`) and every `K_k E(P_k) ⊆ U`.
    pub holds_at_zero: bool,
}

/// `g_{k,j} = ||L_{k-1}'(Phi_j + G_j K_k) W_k^(1/2)||_2` for `k = 1..N` (row `k - 1`), and
/// whether every `K_k E(P_k)` (`k >= 1`) lies in U. `NaN` where a set is not positive
/// definite.
pub fn step_gauges(fs: &FamilyScaled, sc: &Scaled, tol: f64) -> (Vec<Vec<f64>>, bool) {
    let mut input_ok = true;
    let mut out = Vec::new();
    for i in 1..fs.p.len() {
        match &fs.w[i] {
            Some(w) => {
                let k = &fs.k[i];
                input_ok &= sc.input_gauge_sq(&(k * w * k.transpose())) <= 1.0 + tol;
            }
            None => input_ok = false,
        }
        let row = (0..sc.a.len())
            .map(|j| match (&fs.l[i - 1], &fs.l[i]) {
                (Some(lp), Some(li)) => {
                    let acl = &sc.a[j] + &sc.b[j] * &fs.k[i];
                    image_gauge_sq(lp, &acl, li).map_or(f64::NAN, |g| g.max(0.0).sqrt())
                }
                _ => f64::NAN,
            })
            .collect();
        out.push(row);
    }
    (out, input_ok)
}

/// The largest integer `a <= a_max` with `g_{k,j} + a rho_{k-1,j} <= 1` for all `k, j`
/// (`gauges[k-1][j] = g_{k,j}`, `rho[k][j] = rho_{k,j}`), evaluated exactly as written in
/// floating point. Requires `input_ok` (every `K_k E(P_k) ⊆ U`); otherwise the margin is 0.
/// This is the stored margin; `verify` certifies it only when
/// [`super::prediction_proof::prove_predictive_margin`] proves it with rounding-error
/// bounds (docs/theory.md §7, "Delay compensation: the prediction-error bound").
pub fn predictive_margin(
    gauges: &[Vec<f64>],
    rho: &[Vec<f64>],
    a_max: u32,
    input_ok: bool,
) -> PredictiveMargin {
    let mut a = a_max;
    let mut holds_at_zero = input_ok;
    let mut binding = None;
    let mut best_ratio = f64::INFINITY;
    for (k1, row) in gauges.iter().enumerate() {
        for (j, &g) in row.iter().enumerate() {
            let r = rho
                .get(k1)
                .and_then(|v| v.get(j))
                .copied()
                .unwrap_or(f64::NAN);
            if g.is_nan() || g > 1.0 || r.is_nan() || r < 0.0 {
                holds_at_zero = false;
                binding = Some((k1 + 1, j));
                best_ratio = f64::NEG_INFINITY;
                continue;
            }
            if r == 0.0 {
                continue;
            }
            let ratio = (1.0 - g) / r;
            if ratio < best_ratio {
                best_ratio = ratio;
                binding = Some((k1 + 1, j));
            }
            let mut c = ratio.floor().min(a_max as f64) as u32;
            while c > 0 && g + c as f64 * r > 1.0 {
                c -= 1;
            }
            a = a.min(c);
        }
    }
    if !holds_at_zero {
        a = 0;
    }
    let slack = gauges
        .iter()
        .enumerate()
        .flat_map(|(k1, row)| {
            row.iter().enumerate().map(move |(j, &g)| {
                let r = rho
                    .get(k1)
                    .and_then(|v| v.get(j))
                    .copied()
                    .unwrap_or(f64::NAN);
                1.0 - (g + a as f64 * r)
            })
        })
        .fold(
            f64::INFINITY,
            |m, v| if v.is_nan() { f64::NAN } else { m.min(v) },
        );
    PredictiveMargin {
        margin: a,
        slack,
        binding,
        holds_at_zero,
    }
}

/// Every stored `rho_{k,j}` of a family (scaled coordinates, `d_p_hat = S^-1 D_p S^-1`):
/// the float sum of the two norms rounded outward by the first factor of
/// [`GAMMA_OUTWARD`] at which [`prove_pred_radius`] proves it an upper bound (the last
/// one when none does; `verify` then reports `F.pred_radii` marginal). A set that is not
/// positive definite gets `NaN`s.
pub fn family_pred_radii(fs: &FamilyScaled, sc: &Scaled, d_p_hat: &Mat) -> Vec<Vec<f64>> {
    let a_b: Vec<Bounded> =
        sc.a.iter()
            .map(|a| Bounded::rounded(a.clone(), 2))
            .collect();
    let d_b = Bounded::rounded(d_p_hat.clone(), 3);
    fs.l.iter()
        .zip(&fs.p)
        .map(|(l, p)| match l {
            Some(l) => {
                let p_b = Bounded::rounded(p.clone(), 2);
                let (images, own) = pred_radius_terms(l, &sc.a, d_p_hat);
                images
                    .iter()
                    .zip(&a_b)
                    .map(|(&image, a_j)| {
                        let t = image + own;
                        GAMMA_OUTWARD
                            .iter()
                            .map(|f| t * (1.0 + f))
                            .find(|&r| prove_pred_radius(&p_b, a_j, &d_b, r, image, own))
                            .unwrap_or(t * (1.0 + GAMMA_OUTWARD[GAMMA_OUTWARD.len() - 1]))
                    })
                    .collect()
            }
            None => vec![f64::NAN; sc.a.len()],
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_of_a_scalar_and_of_a_rotation() {
        // 1-state: ||a^p|| = |a|^p, p < 3.
        let a = Mat::from_element(1, 1, 1.5);
        let d = Mat::from_element(1, 1, 4.0);
        assert!((gamma_float(&a, &d, 3).unwrap() - 2.25).abs() < 1e-14);
        assert!((gamma_float(&(&a * 0.5), &d, 3).unwrap() - 1.0).abs() < 1e-14);
        // the stored value: rounded outward by the first factor that proves (here 1e-9)
        assert_eq!(gamma(&a, &d, 3).unwrap(), 2.25 * (1.0 + GAMMA_OUTWARD[0]));
        assert_eq!(gamma(&(a * 0.5), &d, 3).unwrap(), 1.0 + GAMMA_OUTWARD[0]);
        // A rotation with D = I: every power is orthogonal.
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let r = Mat::from_row_slice(2, 2, &[c, -s, s, c]);
        assert!((gamma_float(&r, &Mat::identity(2, 2), 10).unwrap() - 1.0).abs() < 1e-12);
        let g = gamma(&r, &Mat::identity(2, 2), 10).unwrap();
        assert!(g > 1.0 && g <= 1.0 + 1e-8, "{g}");
        assert!(gamma(&r, &Mat::zeros(2, 2), 10).is_none());
    }

    #[test]
    fn margin_is_the_largest_admissible_age() {
        let g = vec![vec![0.5, 0.9]];
        let rho = vec![vec![0.1, 0.03]];
        // (1 - 0.5)/0.1 = 5, (1 - 0.9)/0.03 = 3.33: a = 3, binding vertex 1.
        let m = predictive_margin(&g, &rho, 10, true);
        assert_eq!(m.margin, 3);
        assert_eq!(m.binding, Some((1, 1)));
        assert!((m.slack - 0.01).abs() < 1e-12);
        assert!(m.holds_at_zero);
        assert_eq!(predictive_margin(&g, &rho, 2, true).margin, 2);
        assert_eq!(predictive_margin(&g, &rho, 10, false).margin, 0);
        let m = predictive_margin(&[vec![1.0 + 1e-9]], &[vec![0.0]], 10, true);
        assert_eq!(m.margin, 0);
        assert!(!m.holds_at_zero);
    }
}
