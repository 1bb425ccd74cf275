//! Ellipsoids `E(P) = {x : x'Px <= 1}` (docs/theory.md §1, "Conventions") as borrowed views into a
//! [`crate::design::CoreDesign`].
// Dense kernels index several arrays over runtime dimensions, and `!(a <= b)` is used on
// purpose so that NaN counts as a failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
use crate::linalg;
use num_traits::Float;

/// A borrowed ellipsoid `{x : x'Px <= 1}` with its factor `L'` (`P = L L'`).
#[derive(Clone, Copy, Debug)]
pub struct Ellipsoid<'a, T, const NX: usize> {
    n: usize,
    p: &'a [[T; NX]; NX],
    lt: &'a [[T; NX]; NX],
}

impl<'a, T: Float, const NX: usize> Ellipsoid<'a, T, NX> {
    /// View of the leading `n x n` blocks of `p` and of its upper factor `lt` (`P = lt' lt`).
    pub fn new(n: usize, p: &'a [[T; NX]; NX], lt: &'a [[T; NX]; NX]) -> Self {
        Ellipsoid { n, p, lt }
    }
    /// Dimension `n`.
    pub fn dim(&self) -> usize {
        self.n
    }
    /// `x'Px`.
    pub fn level(&self, x: &[T]) -> T {
        linalg::quad_form(self.p, self.n, x)
    }
    /// `||x||_P = ||L'x||` (the norm of the paper's (25)).
    pub fn norm(&self, x: &[T]) -> T {
        let mut y = [T::zero(); NX];
        linalg::upper_mat_vec(self.lt, self.n, x, &mut y);
        linalg::dot(&y, &y, self.n).sqrt()
    }
    /// `x'Px <= 1` (false for non-finite `x`).
    pub fn contains(&self, x: &[T]) -> bool {
        self.level(x) <= T::one()
    }
}

impl<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>
    crate::design::CoreDesign<T, NX, NU, NV, NS>
{
    /// The ellipsoid `T_i^F`. Panics if `i` is out of range (check with `has_set`).
    pub fn ellipsoid(&self, family: crate::design::Family, i: usize) -> Ellipsoid<'_, T, NX> {
        let f = self.family(family);
        Ellipsoid::new(self.n(), f.p(i), f.lt(i))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn norm_squared_equals_level() {
        let p = [[2.0f64, 0.5], [0.5, 1.0]];
        let mut l = [[0.0; 2]; 2];
        linalg::cholesky(&p, 2, &mut l).unwrap();
        let mut lt = [[0.0; 2]; 2];
        linalg::transpose(&l, 2, &mut lt);
        let e = Ellipsoid::new(2, &p, &lt);
        let x = [0.3, -0.7];
        assert!((e.norm(&x).powi(2) - e.level(&x)).abs() < 1e-14);
        assert!(e.contains(&x));
        assert!(!e.contains(&[1.0, 1.0]));
        assert!(!e.contains(&[f64::NAN, 0.0]));
    }
}
