//! The one-vertex problem in closed form (see the parent module's docs, "Working set").
//!
//! Restricted to one vertex, the reduced QCQP is `min q(u)` over the box
//! `|u_c| <= ubar_c`, with `q(u) = alpha + 2 beta'u + u'Q u` and `Q = M'M >= 0`: a convex
//! quadratic programme in `m` unknowns with bounds only. Its KKT conditions (with
//! `g = beta + Q u`, half the gradient) are, coordinate by coordinate,
//!
//! ```text
//! |u_c| <= ubar_c and g_c = 0   (free),     u_c = ubar_c and g_c <= 0,     u_c = -ubar_c and g_c >= 0,
//! ```
//!
//! and for a convex problem every KKT point is a global minimiser. [`box_minimiser`]
//! applies when `Q` is numerically positive definite (the minimiser is then unique; a
//! singular `Q` has a whole set of minimisers, and the interior-point iteration, which
//! returns a central one, is left to choose) and `m <= MAX_INPUTS`. It tries the `3^m`
//! faces of the box (each coordinate free, at its upper or at its lower bound; all free
//! first): on a face it fixes the bound coordinates, solves `Q_FF u_F = -(beta_F + Q_FB
//! u_B)` for the free ones by Cholesky, and returns the first point that meets the
//! conditions above, with its KKT residual. `None` (the caller then iterates) for a
//! singular or non-finite `Q`, more than `MAX_INPUTS` inputs, or when round-off lets no
//! face pass.
// Dense kernels index several arrays over runtime dimensions, and `!(a <= b)` is used on
// purpose so that NaN counts as a failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
use crate::linalg;
use num_traits::Float;

/// Where coordinate `c` sits on face `face` (base-3 digit `c`: 0 free, 1 at `+ubar_c`,
/// 2 at `-ubar_c`).
#[inline(always)]
fn digit(face: usize, c: usize) -> usize {
    let mut f = face;
    for _ in 0..c {
        f /= 3;
    }
    f % 3
}

/// Most inputs the closed form is tried for: `3^4 = 81` faces (the face count and its
/// cost, `3^m` Cholesky solves of size `m`, grow fast; above it the caller iterates).
pub(super) const MAX_INPUTS: usize = 4;

/// The minimiser of `alpha + 2 beta'u + u'Q u` over `|u_c| <= ub_c` (`c < m`), by the face
/// enumeration of the module docs, with its KKT residual (the norm of the gradient of the
/// Lagrangian, `2 sqrt(sum of squares)` of `g_c` on the free coordinates and of the wrong-
/// signed `g_c` on the bound ones, all within the round-off tolerance), or `None` (the
/// caller iterates). Only the first `m` entries of each argument are read; `Q` must be
/// symmetric. The bound coordinates of the result equal `±ub_c` exactly, so the result is
/// in the box.
pub(super) fn box_minimiser<T: Float, const NU: usize>(
    q: &[[T; NU]; NU],
    beta: &[T; NU],
    ub: &[T; NU],
    m: usize,
) -> Option<([T; NU], T)> {
    if m > NU || m > MAX_INPUTS {
        return None;
    }
    // Q itself numerically positive definite: the all-free face's Cholesky (its solution
    // is the unconstrained minimiser, tried first below)
    let all: [usize; MAX_INPUTS] = [0, 1, 2, 3];
    let mut u_free = [T::zero(); NU];
    if m > 0 && !solve_free(q, beta, m, &all[..m], &mut u_free) {
        return None;
    }
    let mut faces = 1usize;
    for _ in 0..m {
        faces *= 3;
    }
    for face in 0..faces {
        let mut u = [T::zero(); NU];
        if face == 0 {
            u = u_free;
        } else {
            // free coordinates of this face, in order
            let mut free = [0usize; MAX_INPUTS];
            let mut nf = 0usize;
            for c in 0..m {
                match digit(face, c) {
                    0 => {
                        free[nf] = c;
                        nf += 1;
                    }
                    1 => u[c] = ub[c],
                    _ => u[c] = -ub[c],
                }
            }
            // a principal submatrix of a positive definite Q is positive definite; the
            // pivot test can still refuse it by round-off
            if nf > 0 && !solve_free(q, beta, m, &free[..nf], &mut u) {
                continue;
            }
        }
        if let Some(r) = kkt_residual(q, beta, ub, m, face, &u) {
            return Some((u, r));
        }
    }
    None
}

/// On a face: `u_F = -Q_FF^{-1} (beta_F + Q_FB u_B)` by Cholesky
/// ([`linalg::spd_solve_in_place`], written into `u`), with the bound coordinates already
/// in `u`. `false` when a pivot `d_i` of the factor is not above `8 eps Q_ii` (numerically
/// singular) or is NaN.
fn solve_free<T: Float, const NU: usize>(
    q: &[[T; NU]; NU],
    beta: &[T; NU],
    m: usize,
    free: &[usize],
    u: &mut [T; NU],
) -> bool {
    let nf = free.len();
    let Some(eight) = T::from(8.0) else {
        return false;
    };
    // Q_FF and the right-hand side with the bound coordinates (u_F is still 0 in `u`)
    let mut a = [[T::zero(); NU]; NU];
    let mut rhs = [T::zero(); NU];
    for (i, &r) in free.iter().enumerate() {
        let mut s = beta[r];
        for c in 0..m {
            s = s + q[r][c] * u[c];
        }
        rhs[i] = -s;
        for (j, &c) in free.iter().enumerate() {
            a[i][j] = q[r][c];
        }
    }
    if linalg::spd_solve_in_place(&mut a, nf, &mut rhs).is_err() {
        return false;
    }
    // the factor's diagonal holds the square roots of the pivots
    if (0..nf).any(|i| !(a[i][i] * a[i][i] > eight * T::epsilon() * q[free[i]][free[i]])) {
        return false;
    }
    for (i, &c) in free.iter().enumerate() {
        u[c] = rhs[i];
    }
    true
}

/// The KKT conditions of the module docs at `u` on face `face`, with round-off tolerated
/// in the sign of the gradient (`8 eps` of the terms that form it): `Some(residual)` (see
/// [`box_minimiser`]) when they hold, else `None`.
fn kkt_residual<T: Float, const NU: usize>(
    q: &[[T; NU]; NU],
    beta: &[T; NU],
    ub: &[T; NU],
    m: usize,
    face: usize,
    u: &[T; NU],
) -> Option<T> {
    let tol_eps = T::from(8.0)? * T::epsilon();
    let mut r2 = T::zero();
    for c in 0..m {
        let mut g = beta[c];
        let mut size = beta[c].abs();
        for c2 in 0..m {
            let t = q[c][c2] * u[c2];
            g = g + t;
            size = size + t.abs();
        }
        let tol = tol_eps * size;
        // the part of g_c the multiplier of this coordinate cannot absorb
        let off = match digit(face, c) {
            0 => {
                if !(u[c].abs() <= ub[c]) {
                    return None;
                }
                g
            }
            1 => {
                if !(g <= tol) {
                    return None;
                }
                g.max(T::zero())
            }
            _ => {
                if !(g >= -tol) {
                    return None;
                }
                g.min(T::zero())
            }
        };
        r2 = r2 + off * off;
    }
    let two = T::one() + T::one();
    Some(two * r2.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q_of(u: &[f64; 2], q: &[[f64; 2]; 2], b: &[f64; 2]) -> f64 {
        2.0 * (b[0] * u[0] + b[1] * u[1])
            + u[0] * (q[0][0] * u[0] + q[0][1] * u[1])
            + u[1] * (q[1][0] * u[0] + q[1][1] * u[1])
    }

    /// Interior minimiser: the unconstrained `-Q^-1 beta`.
    #[test]
    fn interior_minimiser_is_the_stationary_point() {
        let q = [[2.0, 0.5], [0.5, 1.0]];
        let b = [-0.3, 0.1];
        let (u, r) = box_minimiser(&q, &b, &[10.0, 10.0], 2).unwrap();
        assert!(r < 1e-15, "{r}");
        // Q u = -b
        assert!((q[0][0] * u[0] + q[0][1] * u[1] + b[0]).abs() < 1e-15);
        assert!((q[1][0] * u[0] + q[1][1] * u[1] + b[1]).abs() < 1e-15);
    }

    /// A minimiser on an edge and one in a corner, against a fine grid of the box.
    #[test]
    fn bound_minimisers_beat_a_grid() {
        let q = [[1.0, 0.9], [0.9, 1.0]];
        for b in [[-3.0, 0.2], [-3.0, -3.0], [0.4, -0.1]] {
            let ub = [0.5, 0.8];
            let (u, _) = box_minimiser(&q, &b, &ub, 2).unwrap();
            assert!(u[0].abs() <= ub[0] && u[1].abs() <= ub[1]);
            let best = q_of(&u, &q, &b);
            for i in 0..=200 {
                for j in 0..=200 {
                    let v = [
                        -ub[0] + 2.0 * ub[0] * i as f64 / 200.0,
                        -ub[1] + 2.0 * ub[1] * j as f64 / 200.0,
                    ];
                    assert!(q_of(&v, &q, &b) >= best - 1e-12, "{b:?}: {v:?} beats {u:?}");
                }
            }
        }
    }

    /// A singular `Q` (rank one) has a set of minimisers: the closed form declines it, as
    /// it declines more inputs than `MAX_INPUTS`.
    #[test]
    fn singular_hessian_and_too_many_inputs_are_declined() {
        let q = [[1.0, 1.0], [1.0, 1.0]];
        assert!(box_minimiser(&q, &[-0.2, -0.2], &[1.0, 1.0], 2).is_none());
        assert!(box_minimiser(&q, &[-5.0, -5.0], &[1.0, 1.0], 2).is_none());
        let mut q6 = [[0.0f64; 6]; 6];
        for (c, row) in q6.iter_mut().enumerate() {
            row[c] = 1.0;
        }
        assert!(box_minimiser(&q6, &[0.0; 6], &[1.0; 6], 6).is_none());
        assert!(box_minimiser(&q6, &[0.0; 6], &[1.0; 6], 4).is_some());
    }

    #[test]
    fn one_input_and_f32() {
        // q = 4u^2 - 16u: the bound u = 1, where the multiplier takes the whole gradient
        let (u, r) = box_minimiser::<f32, 1>(&[[4.0]], &[-8.0], &[1.0], 1).unwrap();
        assert_eq!((u, r), ([1.0], 0.0));
        let (u, _) = box_minimiser::<f32, 1>(&[[4.0]], &[-2.0], &[1.0], 1).unwrap();
        assert_eq!(u, [0.5]);
        assert!(box_minimiser::<f64, 1>(&[[f64::NAN]], &[0.0], &[1.0], 1).is_none());
    }
}
