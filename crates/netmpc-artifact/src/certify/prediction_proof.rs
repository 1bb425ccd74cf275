//! Rigorous proof of the certified predictive margin of
//! `docs/theory.md` §7, "Delay compensation: the prediction-error bound" (its paragraph
//! on the certified predictive margin), with the machinery of §5, "Rigorous certificates".
//!
//! The margin `a` of a family needs, for every stored step `k >= 1` and vertex `j`,
//! `g_{k,j} + a rho_{k-1,j} <= 1` for the **exact** stored numbers, with
//! `g_{k,j} = ||L_{k-1}'(Phi_j + G_j K_k) W_k^(1/2)||_2` and
//! `rho_{k-1,j} = ||L_{k-1}' Phi_j D_p^(1/2)||_2 + ||L_{k-1}' D_p^(1/2)||_2`. The floating-point
//! values of these spectral norms come from an eigensolver without an error bound, so they
//! only suggest upper bounds: with the float slack `s = 1 - (g + a rho) > 0` the proof
//! picks `g^ = g + s/4`, `c_1 = ||.||_1 + s/(4a)`, `c_2 = ||.||_2 + s/(4a)` and proves each
//! as a positive definite matrix built from the stored data ([`super::rigorous`]):
//!
//! - `g < g^`: `g^2 P_k - A_cl' P_{k-1} A_cl > 0`, `A_cl = Phi_j + G_j K_k`
//!   ([`super::sequence::prove_step`] with the radius `r_g = 1 - g^`, whose own rounding
//!   it bounds);
//! - `||L' A D_p^(1/2)|| < c`: `[[c^2 P_{k-1}, P_{k-1} A D_p]; [D_p A' P_{k-1}, D_p]] > 0`
//!   for `A = Phi_j` and `A = I` (the radius proof of [`super::radii`] with `h = 1`);
//! - the scalar sum: `a (c_1 + c_2) <= r_g` with the a-priori bound
//!   `a (c_1 + c_2) <= fl(a fl(c_1 + c_2)) / (1 - u)^2 <= fl(fl(a fl(c_1 + c_2)) (1 + 4u))`.
//!
//! Then `g + a rho < g^ + a (c_1 + c_2) <= 1` exactly. A step that does not prove at the
//! float margin is retried at up to [`RETRIES`] smaller ages (each adds `rho` of slack);
//! the family's proved margin is the smallest age proved over all steps and vertices.
use super::radii::prove_radius;
use super::rigorous::Bounded;
use super::sequence::prove_step;
use crate::matrix::Mat;

/// Unit roundoff of `f64`.
const U: f64 = f64::EPSILON / 2.0;

/// Smaller ages tried when a step does not prove at the float margin.
pub const RETRIES: u32 = 2;

/// Floating-point values of one step `k` and vertex `j`: `g_{k,j}` and the two terms of
/// `rho_{k-1,j}` (`image = ||L_{k-1}' Phi_j D_p^(1/2)||`, `own = ||L_{k-1}' D_p^(1/2)||`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepTerms {
    pub g: f64,
    pub image: f64,
    pub own: f64,
}

/// The stored data of one family in scaled coordinates, each with its formation-error
/// bound: `p[k] = P_hat_k`, `k[k] = K_hat_k`, `a[j] = A_hat_j`, `b[j] = B_hat_j`, and
/// `d_p = D_p_hat`.
pub struct MarginData<'a> {
    pub p: &'a [Bounded],
    pub k: &'a [Bounded],
    pub a: &'a [Bounded],
    pub b: &'a [Bounded],
    pub d_p: &'a Bounded,
}

/// Outcome of [`prove_predictive_margin`].
#[derive(Clone, Debug, PartialEq)]
pub struct MarginProof {
    /// Largest age `<= target` proved for every step and vertex; `None` when even `a = 0`
    /// (or a retried smaller age) fails somewhere, or the input containments are unproved.
    pub proved: Option<u32>,
    /// The step `k` and vertex `j` whose proof lowered `proved` below the target.
    pub limiting: Option<(usize, usize)>,
}

/// A rigorous upper bound on `a (x + y)` for nonnegative floats (module doc).
fn upper_scaled_sum(a: f64, x: f64, y: f64) -> f64 {
    (a * (x + y)) * (1.0 + 4.0 * U)
}

/// `g_{k,j} + a rho_{k-1,j} <= 1` for the exact data (module doc). `false` when the float
/// slack is not positive or any proof fails.
fn prove_at(d: &MarginData, k: usize, j: usize, t: &StepTerms, a: u32) -> bool {
    let af = a as f64;
    let s = 1.0 - (t.g + af * (t.image + t.own));
    if s.is_nan() || s <= 0.0 {
        return false;
    }
    let r_g = 1.0 - t.g - s / 4.0;
    if r_g.is_nan()
        || r_g < 0.0
        || !prove_step(&d.p[k], &d.p[k - 1], &d.a[j], &d.b[j], &d.k[k], r_g)
    {
        return false;
    }
    if a == 0 {
        return true;
    }
    let e = s / (4.0 * af);
    let (c1, c2) = (t.image + e, t.own + e);
    let n = d.p[k - 1].v.nrows();
    upper_scaled_sum(af, c1, c2) <= r_g
        && prove_radius(&d.p[k - 1], &d.a[j], Some(d.d_p), c1, 1.0)
        && prove_radius(&d.p[k - 1], &Bounded::identity(n), Some(d.d_p), c2, 1.0)
}

/// Prove the predictive margin `target` (the float margin of
/// [`super::prediction::predictive_margin`]): `terms[k - 1][j]` holds the float values of
/// step `k`, vertex `j`; `skip(k)` marks steps that repeat an earlier one bit for bit
/// (copies, whose proof is that of the first); `inputs_proved`: every `K_k E(P_k) ⊆ U`
/// was proved with a rounding-error bound.
pub fn prove_predictive_margin(
    d: &MarginData,
    terms: &[Vec<StepTerms>],
    target: u32,
    skip: &dyn Fn(usize) -> bool,
    inputs_proved: bool,
) -> MarginProof {
    let mut proved = inputs_proved.then_some(target);
    let mut limiting = None;
    for (k, row) in (1..).zip(terms) {
        if skip(k) {
            continue;
        }
        for (j, t) in row.iter().enumerate() {
            let Some(cur) = proved else {
                return MarginProof { proved, limiting };
            };
            if prove_at(d, k, j, t, cur) {
                continue;
            }
            proved = (cur.saturating_sub(RETRIES)..cur)
                .rev()
                .find(|&a| prove_at(d, k, j, t, a));
            limiting = Some((k, j));
        }
    }
    MarginProof { proved, limiting }
}

/// The float terms of every step of a family from its Cholesky factors (`l[k]`, `None`
/// when not positive definite), the scaled vertex maps and `D_p_hat`, and the gauges of
/// [`super::prediction::step_gauges`] (`gauges[k - 1][j] = g_{k,j}`).
pub fn step_terms(
    l: &[Option<Mat>],
    a: &[Mat],
    d_p: &Mat,
    gauges: &[Vec<f64>],
) -> Vec<Vec<StepTerms>> {
    gauges
        .iter()
        .enumerate()
        .map(|(k1, row)| {
            let (images, own) = match l.get(k1).and_then(Option::as_ref) {
                Some(l) => super::prediction::pred_radius_terms(l, a, d_p),
                None => (vec![f64::NAN; a.len()], f64::NAN),
            };
            row.iter()
                .zip(images)
                .map(|(&g, image)| StepTerms { g, image, own })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::certify::prediction::predictive_margin;

    fn ex(v: f64) -> Bounded {
        Bounded::exact(&Mat::from_element(1, 1, v))
    }

    /// One step in one dimension: `P_0 = 1`, `P_1 = 4`, `A = 1`, `B = K = 0`, so
    /// `g = 1/2` and `rho_0 = 2 sqrt(d)`; the float margin and the proved one.
    fn case(d: f64, a_max: u32) -> (u32, MarginProof) {
        let (p, k) = ([ex(1.0), ex(4.0)], [ex(0.0), ex(0.0)]);
        let (a, b, dp) = ([ex(1.0)], [ex(0.0)], ex(d));
        let data = MarginData {
            p: &p,
            k: &k,
            a: &a,
            b: &b,
            d_p: &dp,
        };
        let l = vec![Some(Mat::from_element(1, 1, 1.0))];
        let gauges = vec![vec![0.5]];
        let terms = step_terms(&l, &[Mat::from_element(1, 1, 1.0)], &dp.v, &gauges);
        let rho = vec![vec![terms[0][0].image + terms[0][0].own]];
        let m = predictive_margin(&gauges, &rho, a_max, true).margin;
        (
            m,
            prove_predictive_margin(&data, &terms, m, &|_| false, true),
        )
    }

    /// `d = 1/100`: `rho = 0.2`, `(1 - 0.5) / 0.2 = 2.5`, margin 2 with slack 0.1: proved.
    #[test]
    fn a_clear_margin_is_proved() {
        let (m, p) = case(0.01, 10);
        assert_eq!(m, 2);
        assert_eq!(p.proved, Some(2));
        assert_eq!(p.limiting, None);
        // capped by a_max, with more slack
        assert_eq!(case(0.01, 1).1.proved, Some(1));
    }

    /// `d = 1/16`: `g + rho = 0.5 + 0.5 = 1` exactly, so the float margin is 1 with slack
    /// 0: holds with equality, no proof of a strict bound; the proof falls back to 0.
    /// With `d` one ulp above `1/16` the float sum still rounds to 1 (margin 1) although
    /// the exact `g + rho` exceeds 1: passes only within rounding, not proved.
    #[test]
    fn a_margin_that_holds_only_within_rounding_is_not_proved() {
        let (m, p) = case(0.0625, 10);
        assert_eq!(m, 1);
        assert_eq!(p.proved, Some(0));
        assert_eq!(p.limiting, Some((1, 0)));
        let above = f64::from_bits(0.0625f64.to_bits() + 1);
        let (m, p) = case(above, 10);
        assert_eq!(m, 1, "float arithmetic accepts a = 1");
        assert!(0.5 + 2.0 * above.sqrt() <= 1.0);
        assert_eq!(p.proved, Some(0));
    }

    /// Unproved input containments, a gauge at 1 (float slack 0 at `a = 0`) or NaN
    /// terms prove nothing.
    #[test]
    fn no_proof_without_inputs_or_at_a_tight_gauge() {
        let (p, k) = ([ex(1.0), ex(1.0)], [ex(0.0), ex(0.0)]);
        let (a, b, dp) = ([ex(1.0)], [ex(0.0)], ex(0.01));
        let data = MarginData {
            p: &p,
            k: &k,
            a: &a,
            b: &b,
            d_p: &dp,
        };
        let t = |g| {
            vec![vec![StepTerms {
                g,
                image: 0.1,
                own: 0.1,
            }]]
        };
        let none = &|_| false;
        // A = 1 between equal sets: g = 1 exactly, nothing is provable
        assert_eq!(
            prove_predictive_margin(&data, &t(1.0), 0, none, true).proved,
            None
        );
        assert_eq!(
            prove_predictive_margin(&data, &t(f64::NAN), 0, none, true).proved,
            None
        );
        // the same step skipped as a repeat: nothing left to prove
        assert_eq!(
            prove_predictive_margin(&data, &t(1.0), 0, &|_| true, true).proved,
            Some(0)
        );
        assert_eq!(
            prove_predictive_margin(&data, &t(1.0), 0, &|_| true, false).proved,
            None
        );
    }

    /// The bound covers the exact `a (x + y)` of the stored floats: the exact value is
    /// `p + e + a t` with `x + y = s + t` (TwoSum) and `a s = p + e` (TwoProduct by fma),
    /// and `ub - p` is exact (Sterbenz), so the comparison is exact up to `a t`'s rounding.
    #[test]
    fn the_scaled_sum_bound_covers_the_exact_value() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..10_000 {
            let (x, y, a) = (next(), next() * 1e-3, (next() * 100.0).floor());
            let s = x + y;
            let bb = s - x;
            let t = (x - (s - bb)) + (y - bb);
            let p = a * s;
            let e = a.mul_add(s, -p);
            let ub = upper_scaled_sum(a, x, y);
            assert!(ub - p >= e + a * t, "a = {a}, x = {x}, y = {y}");
            assert!(ub <= p * (1.0 + 1e-15), "not overly loose");
        }
    }
}
