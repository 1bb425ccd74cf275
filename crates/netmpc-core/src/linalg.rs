//! Dense fixed-capacity linear algebra on arrays with runtime dimensions.
//!
//! Matrices are row-major `[[T; C]; R]` arrays of which only the leading `rows x cols`
//! block is used; entries outside it are ignored (the storage keeps them at zero). No heap,
//! no `unsafe`, generic over [`num_traits::Float`] (`f32`, `f64`).
// Dense kernels index several arrays over runtime dimensions, and `!(a <= b)` is used on
// purpose so that NaN counts as a failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
use num_traits::Float;

/// Failure of a Cholesky factorisation: the leading minor of this order (1-based) is not
/// positive (or not finite).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NotPositiveDefinite {
    pub order: usize,
}

/// Cholesky factorisation `A = L L'` of the leading `n x n` block of a symmetric matrix
/// (only the lower triangle of `a` is read). Writes the lower-triangular `L` into `l`
/// (upper part zeroed).
pub fn cholesky<T: Float, const N: usize>(
    a: &[[T; N]; N],
    n: usize,
    l: &mut [[T; N]; N],
) -> Result<(), NotPositiveDefinite> {
    for row in l.iter_mut() {
        for v in row.iter_mut() {
            *v = T::zero();
        }
    }
    for j in 0..n {
        let mut d = a[j][j];
        for k in 0..j {
            d = d - l[j][k] * l[j][k];
        }
        if !(d > T::zero()) || !d.is_finite() {
            return Err(NotPositiveDefinite { order: j + 1 });
        }
        let dj = d.sqrt();
        l[j][j] = dj;
        for i in (j + 1)..n {
            let mut s = a[i][j];
            for k in 0..j {
                s = s - l[i][k] * l[j][k];
            }
            l[i][j] = s / dj;
        }
    }
    Ok(())
}

/// Transpose of the leading `n x n` block: `out = a'`.
pub fn transpose<T: Float, const N: usize>(a: &[[T; N]; N], n: usize, out: &mut [[T; N]; N]) {
    for i in 0..n {
        for j in 0..n {
            out[i][j] = a[j][i];
        }
    }
}

/// `y = A x` for the leading `rows x cols` block of `a`.
#[inline]
pub fn mat_vec<T: Float, const R: usize, const C: usize>(
    a: &[[T; C]; R],
    rows: usize,
    cols: usize,
    x: &[T],
    y: &mut [T],
) {
    for i in 0..rows {
        let mut s = T::zero();
        for j in 0..cols {
            s = s + a[i][j] * x[j];
        }
        y[i] = s;
    }
}

/// `y = U x` for an upper-triangular leading `n x n` block `u` (entries below the diagonal
/// are not read). Used with `U = L'` to evaluate `||L' v||`, i.e. `sqrt(v' P v)`.
#[inline]
pub fn upper_mat_vec<T: Float, const N: usize>(u: &[[T; N]; N], n: usize, x: &[T], y: &mut [T]) {
    for i in 0..n {
        let mut s = T::zero();
        for j in i..n {
            s = s + u[i][j] * x[j];
        }
        y[i] = s;
    }
}

/// Quadratic form `x' A x` over the leading `n x n` block.
#[inline]
pub fn quad_form<T: Float, const N: usize>(a: &[[T; N]; N], n: usize, x: &[T]) -> T {
    let mut acc = T::zero();
    for i in 0..n {
        let mut s = T::zero();
        for j in 0..n {
            s = s + a[i][j] * x[j];
        }
        acc = acc + x[i] * s;
    }
    acc
}

/// Forward substitution `L y = b` (lower-triangular leading `n x n` block).
pub fn solve_lower<T: Float, const N: usize>(l: &[[T; N]; N], n: usize, b: &[T], y: &mut [T]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s = s - l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
}

/// Back substitution `L' x = y` with `L` lower-triangular (leading `n x n` block).
pub fn solve_lower_transpose<T: Float, const N: usize>(
    l: &[[T; N]; N],
    n: usize,
    y: &[T],
    x: &mut [T],
) {
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in (i + 1)..n {
            s = s - l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
}

/// Solve `A x = b` for symmetric positive definite `A` (leading `n x n` block) in place via
/// Cholesky; `a` is overwritten by its factor. Errors if `A` is not positive definite.
pub fn spd_solve_in_place<T: Float, const N: usize>(
    a: &mut [[T; N]; N],
    n: usize,
    b: &mut [T; N],
) -> Result<(), NotPositiveDefinite> {
    for j in 0..n {
        let mut d = a[j][j];
        for k in 0..j {
            d = d - a[j][k] * a[j][k];
        }
        if !(d > T::zero()) || !d.is_finite() {
            return Err(NotPositiveDefinite { order: j + 1 });
        }
        let dj = d.sqrt();
        a[j][j] = dj;
        for i in (j + 1)..n {
            let mut s = a[i][j];
            for k in 0..j {
                s = s - a[i][k] * a[j][k];
            }
            a[i][j] = s / dj;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s = s - a[i][k] * b[k];
        }
        b[i] = s / a[i][i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in (i + 1)..n {
            s = s - a[k][i] * b[k];
        }
        b[i] = s / a[i][i];
    }
    Ok(())
}

/// Euclidean inner product of the first `n` entries.
#[inline]
pub fn dot<T: Float>(a: &[T], b: &[T], n: usize) -> T {
    let mut s = T::zero();
    for i in 0..n {
        s = s + a[i] * b[i];
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd3<T: Float>() -> [[T; 4]; 4] {
        let f = |v: f64| T::from(v).unwrap();
        let mut a = [[T::zero(); 4]; 4];
        let vals = [[4.0, 1.0, 0.5], [1.0, 3.0, -0.2], [0.5, -0.2, 2.0]];
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] = f(vals[i][j]);
            }
        }
        a
    }

    fn check_cholesky<T: Float + core::fmt::Debug>(tol: f64) {
        let a = spd3::<T>();
        let mut l = [[T::zero(); 4]; 4];
        cholesky(&a, 3, &mut l).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let mut s = T::zero();
                for k in 0..3 {
                    s = s + l[i][k] * l[j][k];
                }
                assert!((s - a[i][j]).abs().to_f64().unwrap() < tol);
            }
        }
        // solve A x = b by the two triangular solves and compare with spd_solve_in_place
        let b = [
            T::one(),
            T::from(2.0).unwrap(),
            T::from(-1.0).unwrap(),
            T::zero(),
        ];
        let mut y = [T::zero(); 4];
        let mut x = [T::zero(); 4];
        solve_lower(&l, 3, &b, &mut y);
        solve_lower_transpose(&l, 3, &y, &mut x);
        let mut ax = [T::zero(); 4];
        mat_vec(&a, 3, 3, &x, &mut ax);
        for i in 0..3 {
            assert!((ax[i] - b[i]).abs().to_f64().unwrap() < tol);
        }
        let mut a2 = a;
        let mut b2 = b;
        spd_solve_in_place(&mut a2, 3, &mut b2).unwrap();
        for i in 0..3 {
            assert!((b2[i] - x[i]).abs().to_f64().unwrap() < tol);
        }
        // ||L' x||^2 = x' A x
        let mut lt = [[T::zero(); 4]; 4];
        transpose(&l, 3, &mut lt);
        let mut z = [T::zero(); 4];
        upper_mat_vec(&lt, 3, &x, &mut z);
        let lhs = dot(&z, &z, 3);
        let rhs = quad_form(&a, 3, &x);
        assert!((lhs - rhs).abs().to_f64().unwrap() < tol * 10.0);
    }

    #[test]
    fn cholesky_and_solves_f64() {
        check_cholesky::<f64>(1e-12);
    }

    #[test]
    fn cholesky_and_solves_f32() {
        check_cholesky::<f32>(1e-5);
    }

    #[test]
    fn indefinite_matrix_is_rejected() {
        let mut a = [[0.0f64; 2]; 2];
        a[0][0] = 1.0;
        a[0][1] = 2.0;
        a[1][0] = 2.0;
        a[1][1] = 1.0;
        let mut l = [[0.0; 2]; 2];
        assert_eq!(
            cholesky(&a, 2, &mut l),
            Err(NotPositiveDefinite { order: 2 })
        );
        a[1][1] = f64::NAN;
        assert!(cholesky(&a, 2, &mut l).is_err());
    }
}
