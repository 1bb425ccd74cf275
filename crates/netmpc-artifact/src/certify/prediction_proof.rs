//! Rigorous proof of the certified predictive margin of
//! `docs/theory.md` §7, "Delay compensation: the prediction-error bound" (its paragraph
//! on the certified predictive margin), with the machinery of §5, "Rigorous certificates".
//!
//! The margin `a` of a family needs, for every stored step `k >= 1` and vertex `j`,
//! `g_{k,j} + a rho_{k-1,j} <= 1` for the **exact** `g_{k,j} =
//! ||L_{k-1}'(Phi_j + G_j K_k) W_k^(1/2)||_2` and the **stored** `rho_{k-1,j}` (the number
//! the controller subtracts; that it bounds the exact
//! `||L_{k-1}' Phi_j D_p^(1/2)||_2 + ||L_{k-1}' D_p^(1/2)||_2` is the claim `F.pred_radii`,
//! [`prove_pred_radius`]). The floating-point value of `g` comes from an eigensolver
//! without an error bound, so it only suggests an upper bound: with the float slack
//! `s = 1 - (g + a rho) > 0` the proof picks `r_g = 1 - g - s/2` and proves
//!
//! - `g < 1 - r_g`: `(1 - r_g)^2 P_k - A_cl' P_{k-1} A_cl > 0`, `A_cl = Phi_j + G_j K_k`
//!   ([`super::sequence::prove_step`], which bounds its own rounding);
//! - the scalar part: `a rho <= r_g` with the a-priori bound
//!   `a x <= fl(fl(a x) (1 + 4u))` ([`upper_scaled_sum`]).
//!
//! A step that does not prove at the float margin is retried at up to [`RETRIES`] smaller
//! ages (each adds `rho` of slack); the family's proved margin is the smallest age proved
//! over all steps and vertices. The same machinery proves the other stored numbers of
//! the bound: each norm of `rho` as `[[c^2 P, P A D_p]; [D_p A' P, D_p]] > 0`
//! ([`super::radii`] with `h = 1`), `gamma` ([`prove_gamma`]), `D_p >= gamma^2 D`
//! ([`prove_dominates`]) and the vertex mean ([`mean_error_bound`]).
use super::radii::prove_radius;
use super::rigorous::{self, prove_pd, Bounded};
use super::sequence::prove_step;
use crate::matrix::Mat;

/// Unit roundoff of `f64`.
const U: f64 = f64::EPSILON / 2.0;

/// Smaller ages tried when a step does not prove at the float margin.
pub const RETRIES: u32 = 2;

/// Values of one step `k` and vertex `j`: the float `g_{k,j}` and the stored
/// `rho_{k-1,j}` (the number the controller subtracts, proved an upper bound of the
/// exact sum of norms by the `F.pred_radii` claim, [`prove_pred_radius`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepTerms {
    pub g: f64,
    pub rho: f64,
}

/// The stored data of one family in scaled coordinates, each with its formation-error
/// bound: `p[k] = P_hat_k`, `k[k] = K_hat_k`, `a[j] = A_hat_j`, `b[j] = B_hat_j`.
pub struct MarginData<'a> {
    pub p: &'a [Bounded],
    pub k: &'a [Bounded],
    pub a: &'a [Bounded],
    pub b: &'a [Bounded],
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

/// `g_{k,j} + a rho_{k-1,j} <= 1` for the exact `g` and the stored `rho` (module doc).
/// `false` when the float slack is not positive or any proof fails.
fn prove_at(d: &MarginData, k: usize, j: usize, t: &StepTerms, a: u32) -> bool {
    let af = a as f64;
    let s = 1.0 - (t.g + af * t.rho);
    if s.is_nan() || s <= 0.0 {
        return false;
    }
    let r_g = 1.0 - t.g - s / 2.0;
    r_g >= 0.0
        && (a == 0 || upper_scaled_sum(af, t.rho, 0.0) <= r_g)
        && prove_step(&d.p[k], &d.p[k - 1], &d.a[j], &d.b[j], &d.k[k], r_g)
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

/// `rho >= ||L' A D_p^(1/2)||_2 + ||L' D_p^(1/2)||_2` for the exact stored `P = L L'`
/// (`p`), vertex map `a` and `d_p` (the stored `rho_{k,j}` is an upper bound,
/// `docs/theory.md` §7): with the float terms `image`, `own` and the float slack
/// `s = rho - (image + own) > 0`, `c_1 = image + s/4`, `c_2 = own + s/4` are proved as
/// in [`prove_predictive_margin`] and `c_1 + c_2 <= rho` by the a-priori bound of the sum.
/// `false` when the float slack is not positive or a proof fails.
pub fn prove_pred_radius(
    p: &Bounded,
    a: &Bounded,
    d_p: &Bounded,
    rho: f64,
    image: f64,
    own: f64,
) -> bool {
    let s = rho - (image + own);
    if s.is_nan() || s <= 0.0 {
        return false;
    }
    let (c1, c2) = (image + s / 4.0, own + s / 4.0);
    let n = p.v.nrows();
    upper_scaled_sum(1.0, c1, c2) <= rho
        && prove_radius(p, a, Some(d_p), c1, 1.0)
        && prove_radius(p, &Bounded::identity(n), Some(d_p), c2, 1.0)
}

/// `||D^(-1/2) A^p D^(1/2)||_2 <= g` for every `p < a_max` and the exact `A`, `D` (the
/// stored `gamma` bound, `docs/theory.md` §7): `p = 0` is `g >= 1` (exact), `p >= 1` is
/// `g^2 D - A^p D A^p' > 0` proved with [`prove_pd`] (the powers formed with
/// [`Bounded::mul`], so their rounding is in the bound). `false` when any fails.
pub fn prove_gamma(a: &Bounded, d: &Bounded, a_max: u32, g: f64) -> bool {
    if g.is_nan() || g < 1.0 || !g.is_finite() || a_max == 0 {
        return false;
    }
    let g2 = g * g;
    let gd = d.scale_bounded(g2, g2 * 4.0 * f64::EPSILON);
    let mut ap = a.clone();
    for _ in 1..a_max {
        let m = gd.sub(&ap.mul(d).mul(&ap.transpose()));
        if !prove_pd(&m).proved {
            return false;
        }
        ap = a.mul(&ap);
    }
    true
}

/// `D_p - g^2 D` is positive semidefinite for the exact stored `D_p`, `D` and the float
/// `g` (`D_p` may only be larger than `g^2 D`, `docs/theory.md` §7): exactly zero when
/// `g = 1` and `D_p = D` entry for entry, otherwise proved positive definite.
pub fn prove_dominates(d_p: &Bounded, d: &Bounded, g: f64, exact_equal: bool) -> bool {
    if g == 1.0 && exact_equal {
        return true;
    }
    let g2 = g * g;
    prove_pd(&d_p.sub(&d.scale_bounded(g2, g2 * 4.0 * f64::EPSILON))).proved
}

/// The a-priori bound of a mean of `l` terms (`docs/theory.md` §7): a floating-point
/// `fl(sum_j X_j) / l` differs from the exact mean entrywise by at most
/// `gamma_l mean_j |X_j|` (`l - 1` additions and one division). Returns that bound,
/// inflated for its own rounding.
pub fn mean_error_bound(terms: &[&Mat]) -> Option<Mat> {
    let first = terms.first()?;
    let l = terms.len();
    let mut s = Mat::zeros(first.nrows(), first.ncols());
    for t in terms {
        s += t.abs();
    }
    Some(s * (rigorous::gamma(l) / l as f64 * rigorous::inflate(l)))
}

/// The terms of every step of a family: `gauges[k - 1][j] = g_{k,j}` of
/// [`super::prediction::step_gauges`] and `rho[k - 1][j] = rho_{k-1,j}` as stored
/// (`NaN` where missing).
pub fn step_terms(gauges: &[Vec<f64>], rho: &[Vec<f64>]) -> Vec<Vec<StepTerms>> {
    gauges
        .iter()
        .enumerate()
        .map(|(k1, row)| {
            row.iter()
                .enumerate()
                .map(|(j, &g)| StepTerms {
                    g,
                    rho: rho
                        .get(k1)
                        .and_then(|r| r.get(j))
                        .copied()
                        .unwrap_or(f64::NAN),
                })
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
        let (a, b) = ([ex(1.0)], [ex(0.0)]);
        let data = MarginData {
            p: &p,
            k: &k,
            a: &a,
            b: &b,
        };
        let gauges = vec![vec![0.5]];
        let rho = vec![vec![2.0 * d.sqrt()]];
        let terms = step_terms(&gauges, &rho);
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
        let (a, b) = ([ex(1.0)], [ex(0.0)]);
        let data = MarginData {
            p: &p,
            k: &k,
            a: &a,
            b: &b,
        };
        let t = |g| vec![vec![StepTerms { g, rho: 0.2 }]];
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

    /// `P = 1`, `A = 2`, `D_p = 1/100`: `image = 0.2`, `own = 0.1`. A stored `rho` with
    /// positive slack is proved an upper bound; the float sum itself (slack 0) and a value
    /// below it are not.
    #[test]
    fn stored_radius_is_proved_an_upper_bound_only_with_slack() {
        let (p, a, dp) = (ex(1.0), ex(2.0), ex(0.01));
        let (image, own) = (0.2, 0.1);
        let t = image + own;
        assert!(prove_pred_radius(&p, &a, &dp, t * (1.0 + 1e-9), image, own));
        assert!(!prove_pred_radius(&p, &a, &dp, t, image, own));
        assert!(!prove_pred_radius(
            &p,
            &a,
            &dp,
            t * (1.0 - 1e-12),
            image,
            own
        ));
        // float terms that understate the norms do not help: the proof is of the matrices
        assert!(!prove_pred_radius(&p, &a, &dp, 0.25, 0.1, 0.1));
        assert!(!prove_pred_radius(&p, &a, &dp, f64::NAN, image, own));
    }

    /// `A = 1.5`, `D = 4`, `a_max = 3`: the norms are `1, 1.5, 2.25`; `2.25` itself
    /// (equality) is not proved, `2.25 (1 + 1e-9)` is; a contraction has `gamma = 1`
    /// (`p = 0` exact); `gamma < 1` never.
    #[test]
    fn gamma_bound_is_proved_with_slack_and_p_zero_exactly() {
        let (a, d) = (ex(1.5), ex(4.0));
        assert!(!prove_gamma(&a, &d, 3, 2.25));
        assert!(prove_gamma(&a, &d, 3, 2.25 * (1.0 + 1e-9)));
        assert!(!prove_gamma(&a, &d, 4, 2.25 * (1.0 + 1e-9)), "1.5^3 > 2.25");
        assert!(prove_gamma(&ex(0.5), &d, 10, 1.0));
        assert!(!prove_gamma(&ex(0.5), &d, 10, 1.0 - 1e-12));
        assert!(!prove_gamma(&a, &d, 0, 3.0));
    }

    /// `D_p = 4.84` against `g^2 D` with `D = 4`, `g = 1.1`: `fl(1.1^2) 4` is not
    /// proved (equality up to rounding); a slightly smaller `g` is; `g = 1` with
    /// `D_p = D` holds exactly.
    #[test]
    fn dominance_of_d_p_needs_slack_or_exact_equality() {
        let (dp, d) = (ex(4.84), ex(4.0));
        assert!(!prove_dominates(&dp, &d, 1.1, false));
        assert!(prove_dominates(&dp, &d, 1.1 * (1.0 - 1e-9), false));
        assert!(prove_dominates(&d, &d, 1.0, true));
        assert!(!prove_dominates(&d, &d, 1.0, false));
    }

    /// The mean of `0.1, 0.2, 0.4` (none exact in binary): the float mean lies within
    /// the bound of the exact one, computed in integer arithmetic on the binary values.
    #[test]
    fn mean_bound_covers_the_float_mean() {
        let xs = [0.1f64, 0.2, 0.4];
        let ms: Vec<Mat> = xs.iter().map(|x| Mat::from_element(1, 1, *x)).collect();
        let b = mean_error_bound(&ms.iter().collect::<Vec<_>>()).unwrap()[(0, 0)];
        let fmean = (xs[0] + xs[1] + xs[2]) / 3.0;
        // exact: each x = m 2^-56 exactly (exponents >= -56 here), so 3 mean = sum m 2^-56
        let scaled: i128 = xs.iter().map(|x| (x * 2f64.powi(56)) as i128).sum();
        for x in xs {
            assert_eq!(((x * 2f64.powi(56)) as i128) as f64, x * 2f64.powi(56));
        }
        let three_f = (fmean * 2f64.powi(56) * 3.0) as i128; // exact: fmean 2^56 is an integer times a power of two
        let err = ((three_f - scaled).abs() as f64) / 3.0 * 2f64.powi(-56);
        assert!(err <= b, "err {err:e}, bound {b:e}");
        assert!(b < 1e-15);
        assert!(mean_error_bound(&[]).is_none());
    }
}
