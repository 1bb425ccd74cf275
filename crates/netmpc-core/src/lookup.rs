//! Set lookup (paper step 1.1.3): the smallest `i` with `x'P_i x <= 1`.
//!
//! **Bisection relies on nesting** `T_0 ⊂ T_1 ⊂ ... ⊂ T_N`, which is imposed by the offline
//! synthesis (`W_i >= W_{i-1}`, docs/theory.md §3, "One-step controllable sequences") and certified by `netmpc verify`;
//! on nested sets membership is monotone in `i`, so `O(log N)` quadratic forms suffice.
//! [`find_set_linear`] is the nesting-free scan, used by tests as the reference.
// Dense kernels index several arrays over runtime dimensions, and `!(a <= b)` is used on
// purpose so that NaN counts as a failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
use crate::design::{CoreDesign, Family};
use num_traits::Float;

/// Where a state lies in one family.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Membership {
    /// `x in T_i` and (by nesting) `x not in T_{i-1}`.
    In(usize),
    /// Outside every stored set of the family (also for non-finite `x`).
    Outside,
}

impl Membership {
    /// The index, if inside.
    pub fn index(self) -> Option<usize> {
        match self {
            Membership::In(i) => Some(i),
            Membership::Outside => None,
        }
    }
}

/// The smallest `i` of both families at once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    pub dd: Membership,
    pub iod: Membership,
}

/// Smallest `i` with `x'P_i x <= 1` in `family`, by bisection over the nested sets
/// (`1 + ceil(log2(N+1))` quadratic forms at most). `x` must have at least `n` entries,
/// otherwise [`Membership::Outside`].
pub fn find_set<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
    d: &CoreDesign<T, NX, NU, NV, NS>,
    family: Family,
    x: &[T],
) -> Membership {
    let len = d.family(family).len();
    if len == 0 || x.len() < d.n() || !d.contains(family, len - 1, x) {
        return Membership::Outside;
    }
    // invariant: x in T_hi; x not in T_i for i < lo
    let (mut lo, mut hi) = (0usize, len - 1);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if d.contains(family, mid, x) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    Membership::In(hi)
}

/// Reference linear scan (no nesting assumption): the first `i` with `x'P_i x <= 1`.
pub fn find_set_linear<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const NS: usize,
>(
    d: &CoreDesign<T, NX, NU, NV, NS>,
    family: Family,
    x: &[T],
) -> Membership {
    for i in 0..d.family(family).len() {
        if d.contains(family, i, x) {
            return Membership::In(i);
        }
    }
    Membership::Outside
}

/// [`find_set`] in both families.
pub fn locate<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
    d: &CoreDesign<T, NX, NU, NV, NS>,
    x: &[T],
) -> Location {
    Location {
        dd: find_set(d, Family::Dd, x),
        iod: find_set(d, Family::Iod, x),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::{CoreDesign, InputBound};

    /// Nested ellipses `P_i = diag(1, 4) / rho_i^2`, `rho_i = 0.5 * 1.2^i`.
    fn nested<T: Float>() -> CoreDesign<T, 2, 1, 1, 16> {
        let mut ub = [T::zero(); 1];
        ub[0] = T::one();
        let mut d = CoreDesign::new(2, 1, 1, InputBound::Box { u_max: ub }).unwrap();
        let c = |v: f64| T::from(v).unwrap();
        for i in 0..12 {
            let r2 = (0.5 * 1.2f64.powi(i)).powi(2);
            let p = [c(1.0 / r2), c(0.0), c(0.0), c(4.0 / r2)];
            d.push_set(Family::Iod, &p, &[c(0.0), c(0.0)], &[c(0.0)])
                .unwrap();
        }
        d
    }

    fn check<T: Float + core::fmt::Debug>() {
        let d = nested::<T>();
        let c = |v: f64| T::from(v).unwrap();
        for k in 0..200 {
            let a = k as f64 * 0.037;
            let r = 0.05 + 0.02 * k as f64;
            let x = [c(r * a.cos()), c(r * a.sin() * 0.5)];
            let b = find_set(&d, Family::Iod, &x);
            assert_eq!(b, find_set_linear(&d, Family::Iod, &x), "x = {x:?}");
            if let Membership::In(i) = b {
                assert!(d.contains(Family::Iod, i, &x));
                assert!(i == 0 || !d.contains(Family::Iod, i - 1, &x));
            }
        }
        assert_eq!(
            find_set(&d, Family::Iod, &[c(100.0), c(0.0)]),
            Membership::Outside
        );
        assert_eq!(
            find_set(&d, Family::Iod, &[T::nan(), c(0.0)]),
            Membership::Outside
        );
        assert_eq!(
            find_set(&d, Family::Dd, &[c(0.0), c(0.0)]),
            Membership::Outside
        );
        assert_eq!(
            find_set(&d, Family::Iod, &[c(0.0), c(0.0)]),
            Membership::In(0)
        );
        let loc = locate(&d, &[c(0.0), c(0.0)]);
        assert_eq!(loc.iod.index(), Some(0));
        assert_eq!(loc.dd, Membership::Outside);
    }

    #[test]
    fn bisection_matches_scan_f64() {
        check::<f64>();
    }

    #[test]
    fn bisection_matches_scan_f32() {
        check::<f32>();
    }
}
