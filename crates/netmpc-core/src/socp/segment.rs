//! The largest step along a segment of commands that keeps the one-step condition (27) into
//! a target set and the input set U, in closed form (docs/theory.md §8, "Delay
//! compensation", paragraph "The performance gain in T_0").
//!
//! For `u(theta) = u0 + theta du`, vertex `j` of target `T_k` asks
//! `||p_j + theta q_j|| <= c_j` with `p_j = L_k'(Phi_j x + G_j u0)` and `q_j = L_k' G_j du`:
//! the quadratic `|q_j|^2 theta^2 + 2 (p_j . q_j) theta + |p_j|^2 - c_j^2 <= 0`. When `u0`
//! meets it, the `theta >= 0` that do form `[0, theta_j]`, `theta_j` its larger root
//! (computed without cancellation). A box input bounds `theta` linearly per input; a ball
//! by the same quadratic with `p = u0`, `q = du`. The step is the smallest of these bounds
//! and 1. It replaces a bisection on the blend (which evaluated (27) once per halving);
//! its result is exact up to round-off, so the caller still re-checks the command.
use crate::design::{CoreDesign, Family, InputBound};
use crate::linalg;
use num_traits::Float;

use super::{one_step_image, Tightening};

/// Largest `theta >= 0` with `||p + theta q||^2 <= c2` (`c2 = c^2`), given `|p|^2 = pp`,
/// `p . q = pq`, `|q|^2 = qq`; `+inf` when `q = 0` and `p` passes, `0` when `p` fails.
fn root<T: Float>(pp: T, pq: T, qq: T, c2: T) -> T {
    let c0 = pp - c2;
    if !(c0 <= T::zero()) {
        return T::zero();
    }
    if !(qq > T::zero()) {
        return T::infinity();
    }
    let sq = (pq * pq - qq * c0).sqrt();
    if pq > T::zero() {
        // -c0 / (pq + sq): the larger root without cancellation.
        -c0 / (pq + sq)
    } else {
        (sq - pq) / qq
    }
}

/// The largest `theta` in `[0, 1]` for which `u0 + theta du` lies in U and meets the
/// one-step condition into `T_k^family` with the caps of `tightening` (module docs). `0`
/// when `u0` itself fails either, or when a bound is not a number (overflow); `None` for
/// an out-of-range `k` or short `x`.
#[allow(clippy::too_many_arguments)]
pub fn largest_step<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const NS: usize,
>(
    d: &CoreDesign<T, NX, NU, NV, NS>,
    family: Family,
    k: usize,
    tightening: Tightening<T>,
    x: &[T],
    u0: &[T; NU],
    du: &[T; NU],
) -> Option<T> {
    let (n, m, l) = (d.n(), d.m(), d.l());
    let fam = d.family(family);
    if k >= fam.len() || x.len() < n {
        return None;
    }
    // The smaller of `theta` and `t`; a NaN bound gives 0 (`Float::min` would ignore it).
    let tighter = |theta: T, t: T| {
        if t >= theta {
            theta
        } else if t < theta {
            t
        } else {
            T::zero()
        }
    };
    let mut theta = T::one();
    match d.input() {
        InputBound::Box { u_max } => {
            for c in 0..m {
                if !(u0[c].abs() <= u_max[c]) {
                    return Some(T::zero());
                }
                let room = if du[c] > T::zero() {
                    (u_max[c] - u0[c]) / du[c]
                } else if du[c] < T::zero() {
                    (-u_max[c] - u0[c]) / du[c]
                } else {
                    T::infinity()
                };
                theta = tighter(theta, room);
            }
        }
        InputBound::Ball { radius } => {
            let t = root(
                linalg::dot(u0, u0, m),
                linalg::dot(u0, du, m),
                linalg::dot(du, du, m),
                *radius * *radius,
            );
            theta = tighter(theta, t);
        }
    }
    for j in 0..l {
        let Some(c) = tightening.cap(fam, k, j) else {
            break;
        };
        if !(c >= T::zero()) {
            return Some(T::zero());
        }
        let p = one_step_image(d, fam.lt(k), j, x, &u0[..m]);
        let mut gd = [T::zero(); NX];
        linalg::mat_vec(d.g(j), n, m, du, &mut gd);
        let mut q = [T::zero(); NX];
        linalg::upper_mat_vec(fam.lt(k), n, &gd, &mut q);
        let t = root(
            linalg::dot(&p, &p, n),
            linalg::dot(&p, &q, n),
            linalg::dot(&q, &q, n),
            c * c,
        );
        theta = tighter(theta, t);
    }
    // `> 0`, not `max`: no `-0.0` share.
    Some(if theta > T::zero() { theta } else { T::zero() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn root_is_the_boundary() {
        // p = (0.3, 0), q = (1, 0), c = 1: theta = 0.7.
        assert!((root(0.09f64, 0.3, 1.0, 1.0) - 0.7).abs() < 1e-15);
        // q points inward first: p = (0.3, 0), q = (-1, 0): theta = 1.3.
        assert!((root(0.09f64, -0.3, 1.0, 1.0) - 1.3).abs() < 1e-15);
        // p on the boundary moving out: 0; p outside: 0; q = 0 and p inside: unbounded.
        assert_eq!(root(1.0f64, 0.5, 1.0, 1.0), 0.0);
        assert_eq!(root(1.5f64, -0.5, 1.0, 1.0), 0.0);
        assert_eq!(root(0.5f64, 0.0, 0.0, 1.0), f64::INFINITY);
        // f32 and a tangent direction: p = (0.6, 0), q = (0, 1): theta = 0.8.
        assert!((root(0.36f32, 0.0, 1.0, 1.0) - 0.8).abs() < 1e-6);
    }
}
