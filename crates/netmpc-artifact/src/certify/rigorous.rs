//! Rigorous positive-definiteness proofs in floating point (docs/theory.md §5, "Rigorous
//! certificates").
//!
//! A certified claim must hold for the *exact* numbers stored in the artifact, not only
//! for the rounded matrix `verify` happens to form. Two error sources are bounded:
//!
//! 1. **Forming the matrix.** [`Bounded`] carries a computed matrix `v` and an entrywise
//!    bound `e` with `|M - v| <= e` for the exact matrix `M`. Products use the standard
//!    bound `|fl(AB) - AB| <= gamma_k |A||B|` (Higham, *Accuracy and Stability of
//!    Numerical Algorithms*, 2nd ed., (3.13)), sums `|fl(a + b) - (a + b)| <= u |a + b|`,
//!    with `u = 2^-53` and `gamma_k = k u / (1 - k u)`.
//! 2. **Deciding definiteness.** If the Cholesky factorisation of a symmetric `H` of order
//!    `n` runs to completion in floating point, `R'R = H + dH` with
//!    `|dH| <= gamma_{n+1} |R'||R|` (Demmel 1989; Higham Theorem 10.3), hence (Cauchy-Schwarz
//!    on the columns of `R`) `||dH||_2 <= gamma_{n+1} / (1 - gamma_{n+1}) trace(H)`, the bound
//!    Rump uses in *Verification of positive definiteness* (BIT 46, 2006). So
//!    `lambda_min(H) >= -gamma_{n+1} / (1 - gamma_{n+1}) trace(H)`.
//!
//! [`prove_pd`] factors `H = fl(v - c I)` with a shift `c` twice the sum of both bounds
//! (plus the rounding of the shift itself); when that factorisation succeeds,
//! `lambda_min(M) >= c / 2 > 0` for the exact `M`. Underflow is not modelled: inputs whose
//! entries are subnormal are refused (no proof).
use crate::matrix::Mat;

/// Unit roundoff of `f64`.
const U: f64 = f64::EPSILON / 2.0;

/// `gamma_k = k u / (1 - k u)`.
pub(super) fn gamma(k: usize) -> f64 {
    let ku = k as f64 * U;
    ku / (1.0 - ku)
}

/// Safety factor for the rounding of the error bounds themselves (sums of nonnegative
/// terms, each computed with fewer than `k + 4` roundings).
pub(super) fn inflate(k: usize) -> f64 {
    1.0 + 2.0 * gamma(k + 4)
}

/// A matrix computed in floating point and an entrywise bound on its distance to the
/// exact matrix it stands for: `|M - v| <= e`.
#[derive(Clone, Debug)]
pub struct Bounded {
    pub v: Mat,
    pub e: Mat,
}

impl Bounded {
    /// Exact data (stored numbers).
    pub fn exact(m: &Mat) -> Self {
        Self {
            v: m.clone(),
            e: Mat::zeros(m.nrows(), m.ncols()),
        }
    }

    /// A value computed from exact data with at most `ops` roundings per entry, each a
    /// multiplication or division (relative error `gamma_ops`).
    pub fn rounded(v: Mat, ops: usize) -> Self {
        let e = v.abs() * (gamma(ops) * inflate(1));
        Self { v, e }
    }

    pub fn identity(n: usize) -> Self {
        Self::exact(&Mat::identity(n, n))
    }

    pub fn transpose(&self) -> Self {
        Self {
            v: self.v.transpose(),
            e: self.e.transpose(),
        }
    }

    /// `self * o`: `|A*B* - fl(AB)| <= gamma_k |A||B| + E_A (|B| + E_B) + |A| E_B`.
    pub fn mul(&self, o: &Bounded) -> Self {
        let k = self.v.ncols();
        let v = &self.v * &o.v;
        let (aa, ab) = (self.v.abs(), o.v.abs());
        let e = (&aa * &ab * gamma(k) + &self.e * (&ab + &o.e) + &aa * &o.e) * inflate(k);
        Self { v, e }
    }

    /// `self + s o` for an exactly representable `s = +-1` or a power of two; general
    /// scalars go through [`Bounded::scale`] first.
    fn combine(&self, o: &Bounded, s: f64) -> Self {
        let v = &self.v + &o.v * s;
        let e = (&self.e + &o.e * s.abs() + v.abs() * (U / (1.0 - U))) * inflate(1);
        Self { v, e }
    }

    pub fn add(&self, o: &Bounded) -> Self {
        self.combine(o, 1.0)
    }

    pub fn sub(&self, o: &Bounded) -> Self {
        self.combine(o, -1.0)
    }

    /// `s * self` for an exact scalar `s`.
    pub fn scale(&self, s: f64) -> Self {
        let v = &self.v * s;
        let e = (&self.e * s.abs() + v.abs() * (U / (1.0 - U))) * inflate(1);
        Self { v, e }
    }

    /// `s * self` for a scalar known only as `s_v` with `|s - s_v| <= s_e`.
    pub fn scale_bounded(&self, s_v: f64, s_e: f64) -> Self {
        let v = &self.v * s_v;
        let e = (&self.e * (s_v.abs() + s_e) + self.v.abs() * s_e + v.abs() * (U / (1.0 - U)))
            * inflate(2);
        Self { v, e }
    }

    /// The block matrix `[[a, b], [b', d]]` (exact assembly).
    pub fn block2(a: &Bounded, b: &Bounded, d: &Bounded) -> Self {
        let (p, q) = (a.v.nrows(), d.v.nrows());
        let mut v = Mat::zeros(p + q, p + q);
        let mut e = Mat::zeros(p + q, p + q);
        for (m, src) in [(&mut v, 0), (&mut e, 1)] {
            let pick = |x: &Bounded| if src == 0 { x.v.clone() } else { x.e.clone() };
            m.view_mut((0, 0), (p, p)).copy_from(&pick(a));
            m.view_mut((0, p), (p, q)).copy_from(&pick(b));
            m.view_mut((p, 0), (q, p)).copy_from(&pick(b).transpose());
            m.view_mut((p, p), (q, q)).copy_from(&pick(d));
        }
        Self { v, e }
    }

    /// Assemble a square block matrix from a grid of equally sized blocks (exact).
    pub fn blocks(grid: &[Vec<Bounded>]) -> Self {
        let nb = grid.len();
        let bs = grid[0][0].v.nrows();
        let mut v = Mat::zeros(nb * bs, nb * bs);
        let mut e = Mat::zeros(nb * bs, nb * bs);
        for (r, row) in grid.iter().enumerate() {
            for (c, b) in row.iter().enumerate() {
                v.view_mut((r * bs, c * bs), (bs, bs)).copy_from(&b.v);
                e.view_mut((r * bs, c * bs), (bs, bs)).copy_from(&b.e);
            }
        }
        Self { v, e }
    }
}

/// Outcome of [`prove_pd`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PdProof {
    /// `lambda_min(M) > 0` is proved for the exact matrix.
    pub proved: bool,
    /// The Cholesky shift `c` (a proved lower bound on `lambda_min(M)` is `c / 2`).
    pub shift: f64,
}

/// Prove that the exact symmetric matrix `M` with `|M - m.v| <= m.e` is positive
/// definite (module doc). Never panics; a non-finite or subnormal input is not proved.
pub fn prove_pd(m: &Bounded) -> PdProof {
    let n = m.v.nrows();
    let no = PdProof {
        proved: false,
        shift: f64::NAN,
    };
    if n == 0 || m.v.ncols() != n || m.e.shape() != m.v.shape() {
        return no;
    }
    if m.v.iter().chain(m.e.iter()).any(|x| !x.is_finite())
        || m.v.iter().any(|x| *x != 0.0 && !x.is_normal())
    {
        return no;
    }
    // M is symmetric: |M - (v + v')/2| <= (e + e')/2, plus the rounding of the sum
    // (the halving is exact). fl((a + b) / 2) is exactly symmetric.
    let vs = (&m.v + m.v.transpose()) * 0.5;
    let es = (&m.e + m.e.transpose()) * 0.5 + vs.abs() * U;
    // ||E||_2 <= ||E||_F.
    let ef = es.norm() * inflate(n * n);
    let g = gamma(n + 1);
    let tr: f64 = (0..n).map(|i| vs[(i, i)].max(0.0)).sum::<f64>() * inflate(n);
    let dmax = (0..n).map(|i| vs[(i, i)].abs()).fold(0.0, f64::max);
    // lambda_min(M) >= lambda_min(vs) - ef; with H = fl(vs - c I) factored,
    // lambda_min(vs) >= c - |fl rounding of the diagonal| + lambda_min(H)
    //               >= c - u (dmax + c) - g/(1-g) trace(H), trace(H) <= tr.
    let c = 2.0 * (ef + g / (1.0 - g) * tr + U * dmax) * inflate(4);
    if !c.is_finite() || c <= 0.0 {
        return no;
    }
    let mut h = vs;
    for i in 0..n {
        h[(i, i)] -= c;
    }
    let proved = nalgebra::Cholesky::new(h).is_some();
    PdProof { proved, shift: c }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proves_a_definite_matrix_and_refuses_a_singular_one() {
        let m = Mat::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]);
        assert!(prove_pd(&Bounded::exact(&m)).proved);
        // Singular: [1, 1; 1, 1] has eigenvalue 0; floating point alone cannot prove it.
        let s = Mat::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        assert!(!prove_pd(&Bounded::exact(&s)).proved);
        // Indefinite at -1e-15 relative: an eigenvalue test at tolerance 1e-9 accepts
        // it, the proof does not.
        let t = Mat::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1e-15]);
        assert!(!prove_pd(&Bounded::exact(&t)).proved);
    }

    #[test]
    fn tiny_positive_margin_below_the_error_bound_is_not_proved() {
        // lambda_min = 1e-17 relative: positive, but below gamma_3 trace: no proof.
        let m = Mat::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1e-17]);
        assert!(!prove_pd(&Bounded::exact(&m)).proved);
        let m = Mat::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1e-12]);
        assert!(prove_pd(&Bounded::exact(&m)).proved);
    }

    #[test]
    fn formation_error_enters_the_proof() {
        // v = diag(1, 1e-12) is definite, but an entrywise error 1e-11 allows an
        // indefinite exact matrix: no proof.
        let v = Mat::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1e-12]);
        let e = Mat::from_element(2, 2, 1e-11);
        assert!(!prove_pd(&Bounded { v, e }).proved);
    }

    #[test]
    fn product_bound_covers_the_exact_product() {
        // (1 + 2^-30)^2 in floating point loses 2^-60; the bound covers it.
        let a = Mat::from_row_slice(1, 1, &[1.0 + 2f64.powi(-30)]);
        let p = Bounded::exact(&a).mul(&Bounded::exact(&a));
        let exact_minus_fl = 2f64.powi(-60);
        assert!(p.e[(0, 0)] >= exact_minus_fl);
    }
}
