//! The packing convention of Clarabel's `PSDTriangleConeT` (DEPENDENCY-NOTES "Clarabel"):
//! the **upper triangle, column by column**, with every off-diagonal entry scaled by
//! `sqrt(2)`. With this scaling `svec(X) . svec(Y) = trace(X Y)` for symmetric `X, Y`.
//!
//! This module is the single owner of that convention: every other part of the synthesis
//! goes through [`index`], [`scale`], [`svec`] and [`smat`].
use crate::matrix::Mat;

/// `sqrt(2)`, the off-diagonal scale.
pub const SQRT2: f64 = std::f64::consts::SQRT_2;

/// Length of the packed vector of an `n x n` symmetric matrix: `n (n + 1) / 2`.
pub fn len(n: usize) -> usize {
    n * (n + 1) / 2
}

/// Position of entry `(i, j)` (either triangle) in the packed vector.
pub fn index(i: usize, j: usize) -> usize {
    let (r, c) = if i <= j { (i, j) } else { (j, i) };
    c * (c + 1) / 2 + r
}

/// The packing scale of entry `(i, j)`: 1 on the diagonal, `sqrt(2)` off it.
pub fn scale(i: usize, j: usize) -> f64 {
    if i == j {
        1.0
    } else {
        SQRT2
    }
}

/// Pack a symmetric matrix (only the upper triangle is read).
pub fn svec(x: &Mat) -> Vec<f64> {
    let n = x.nrows();
    assert_eq!(n, x.ncols(), "svec needs a square matrix");
    let mut v = Vec::with_capacity(len(n));
    for c in 0..n {
        for r in 0..=c {
            v.push(x[(r, c)] * scale(r, c));
        }
    }
    v
}

/// Unpack into a full symmetric matrix. Errors when `v.len()` is not a triangular number.
pub fn smat(v: &[f64]) -> Result<Mat, String> {
    let n = dim_of(v.len()).ok_or_else(|| {
        format!(
            "packed length {} is not a triangular number n(n+1)/2",
            v.len()
        )
    })?;
    let mut x = Mat::zeros(n, n);
    for c in 0..n {
        for r in 0..=c {
            let val = v[index(r, c)] / scale(r, c);
            x[(r, c)] = val;
            x[(c, r)] = val;
        }
    }
    Ok(x)
}

/// The `n` with `n (n + 1) / 2 = l`, if any.
pub fn dim_of(l: usize) -> Option<usize> {
    let n = (((8 * l + 1) as f64).sqrt() as usize).saturating_sub(1) / 2;
    (n..n + 2).find(|&k| len(k) == l)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_is_column_major_upper() {
        // Column 0: (0,0); column 1: (0,1), (1,1); column 2: (0,2), (1,2), (2,2).
        assert_eq!(index(0, 0), 0);
        assert_eq!(index(0, 1), 1);
        assert_eq!(index(1, 1), 2);
        assert_eq!(index(0, 2), 3);
        assert_eq!(index(2, 1), 4);
        assert_eq!(index(2, 2), 5);
        assert_eq!(dim_of(6), Some(3));
        assert_eq!(dim_of(7), None);
    }
}
