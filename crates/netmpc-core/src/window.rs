//! Fixed-capacity storage of an LK window sequence (docs/theory.md §12, "LK window
//! sequences") for the countdown controller ([`crate::controller::window`]).
//!
//! The window of the last `h + 1` samples is `z(t) = [x(t); x(t-1); ...; x(t-h)]`
//! (`nz = n (h + 1)` entries, newest first). The sequence holds the level sets
//! `{z : z'M_i z <= 1}`, `i = 0..N`, and the gains `K_i` acting on one sample
//! `x(t - tau)`, `tau <= h`. `netmpc verify` proves for the stored numbers (the claims
//! `F.window.step{i}.*` and `F.window.margin`): from any window with `V_i(z) <= 1`, one step
//! of any vertex mix with the input `K_i x(t - tau)`, `tau <= h_w`, lands in
//! `{V_{i-1} <= 1}` (in `{V_0 <= 1}` again for `i = 0`), with the input in U and every
//! sample in X_op.
//!
//! # Capacity
//!
//! `NX` states, `NU` inputs, `NZ >= n (h + 1)` window entries and `NW >= N + 1` sets.
//! Storage: `NW NZ^2` scalars for the `M_i` and `NW NU NX` for the gains.
//!
//! # The online level test and its rounding ([`WindowDesign::level`])
//!
//! The controller decides `V_i(z) <= 1` in the core's arithmetic on a window decoded from
//! the wire. Three roundings separate the computed value from `z_true' M z_true` (`M` the
//! verified matrix, `z_true` the plant's samples):
//! - the conversion of `M` to the scalar `T`: `|M_T - M| <= u_T |M|`;
//! - the wire: each sample was rounded once by the sensor, `|z - z_true| <= u_w |z_true|`;
//! - the evaluation of `z'M_T z` as `sum_k z_k (sum_l m_kl z_l)`:
//!   `|fl - exact| <= gamma_{nz+1} |z|'|M_T||z|` (Higham, *Accuracy and Stability of
//!   Numerical Algorithms*, 2nd ed., §3.1, `gamma_k = k u / (1 - k u)`).
//!
//! With `a = |z|'|M_T||z|` (computed alongside) every one is a multiple of `a`:
//! `z_true'M z_true <= fl(z'M_T z) + c a` with `c = (nz + 4) eps_T + 3 eps_w`, where
//! `eps` is the machine epsilon (`2u`, so `c` is about twice the sum of the first-order
//! terms and covers the second-order ones and the rounding of `a` for every `nz` below
//! `1 / (8 eps_T)`). [`Level::certainly_inside`] tests `fl(z'M_T z) + c a <= 1 - 4 eps_T`.
//! The wire is taken as f32 (`eps_w = 2^-23`), which covers an f64 wire as well.
// Dense kernels over run-time dimensions; `!(a <= b)` makes NaN count as a failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
use crate::design::{project_into, InputBound};
use num_traits::Float;

/// Why a window sequence cannot be stored (bad input, never a panic).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WindowDesignError {
    /// `n (h + 1)` exceeds `NZ`, `n` exceeds `NX`, `m` exceeds `NU`, or `N + 1`
    /// exceeds `NW`.
    Capacity {
        what: &'static str,
        value: usize,
        limit: usize,
    },
    /// `h = 0`, `n = 0` or `m = 0`.
    EmptyDimension { what: &'static str },
    /// A slice has the wrong length.
    Shape {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// A number is not finite (or overflows the scalar type).
    NonFinite { what: &'static str, index: usize },
    /// `M_i` is not exactly symmetric.
    NotSymmetric { index: usize },
    /// `M_i` is not positive definite (its Cholesky factorisation fails).
    NotPositiveDefinite { index: usize },
}

impl core::fmt::Display for WindowDesignError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            WindowDesignError::Capacity { what, value, limit } => {
                write!(
                    f,
                    "window {what} = {value} exceeds the storage capacity {limit}"
                )
            }
            WindowDesignError::EmptyDimension { what } => write!(f, "window {what} is zero"),
            WindowDesignError::Shape {
                what,
                expected,
                found,
            } => write!(f, "window {what} has {found} entries, expected {expected}"),
            WindowDesignError::NonFinite { what, index } => write!(
                f,
                "window {what}[{index}] holds a non-finite number (or overflows the scalar type)"
            ),
            WindowDesignError::NotSymmetric { index } => {
                write!(f, "window sets[{index}] is not symmetric")
            }
            WindowDesignError::NotPositiveDefinite { index } => {
                write!(f, "window sets[{index}] is not positive definite")
            }
        }
    }
}

/// `V_i(z)` with the quantities of its rounding-error bound (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Level<T> {
    /// `fl(z'M_i z)`.
    pub value: T,
    /// `fl(|z|'|M_i||z|)`.
    pub abs: T,
    /// The bound factor `c` of the module docs.
    pub c: T,
}

impl<T: Float> Level<T> {
    /// An upper bound of the true level `z_true' M_i z_true` (module docs).
    pub fn upper(&self) -> T {
        self.value + self.c * self.abs
    }
    /// Whether `V_i(z_true) <= 1` holds despite every rounding (module docs).
    pub fn certainly_inside(&self) -> bool {
        let four = T::from(4.0).unwrap_or_else(T::one);
        self.upper() <= T::one() - four * T::epsilon()
    }
}

/// An LK window sequence in core storage (module docs).
#[derive(Clone, Debug)]
pub struct WindowDesign<T, const NX: usize, const NU: usize, const NZ: usize, const NW: usize> {
    n: usize,
    m: usize,
    h: usize,
    len: usize,
    /// `M_i` (symmetric, first `nz` rows and columns used).
    sets: [[[T; NZ]; NZ]; NW],
    /// `K_i` (`m x n`).
    gains: [[[T; NX]; NU]; NW],
    input: InputBound<T, NU>,
    /// The certified window delay margin `h_w` (`F.window.margin`, samples); 0 when the
    /// design did not certify one.
    pub margin: u32,
    /// Whether every `F.window.*` claim of the design is certified (set by the loader).
    /// Without it no countdown command is certified.
    pub claims_certified: bool,
}

impl<T: Float, const NX: usize, const NU: usize, const NZ: usize, const NW: usize>
    WindowDesign<T, NX, NU, NZ, NW>
{
    /// Empty storage for `n` states, `m` inputs and window length `h` (`h >= 1`), with the
    /// input set `input`. `margin = 0`, `claims_certified = false` until the loader sets
    /// them.
    pub fn new(
        n: usize,
        m: usize,
        h: usize,
        input: InputBound<T, NU>,
    ) -> Result<Self, WindowDesignError> {
        for (what, v) in [("states n", n), ("inputs m", m), ("length h", h)] {
            if v == 0 {
                return Err(WindowDesignError::EmptyDimension { what });
            }
        }
        let nz = n.saturating_mul(h + 1);
        for (what, value, limit) in [
            ("states n", n, NX),
            ("inputs m", m, NU),
            ("dimension n (h + 1)", nz, NZ),
        ] {
            if value > limit {
                return Err(WindowDesignError::Capacity { what, value, limit });
            }
        }
        Ok(WindowDesign {
            n,
            m,
            h,
            len: 0,
            sets: [[[T::zero(); NZ]; NZ]; NW],
            gains: [[[T::zero(); NX]; NU]; NW],
            input,
            margin: 0,
            claims_certified: false,
        })
    }

    /// Append `(M_i, K_i)`, both row-major (`nz x nz` and `m x n`). Rejects a wrong shape,
    /// a non-finite entry, an asymmetric or non-positive-definite `M_i`, and overflow of
    /// `NW`; the storage is unchanged on error.
    pub fn push(&mut self, m_i: &[T], k_i: &[T]) -> Result<(), WindowDesignError> {
        let (nz, n, m, i) = (self.nz(), self.n, self.m, self.len);
        if i >= NW {
            return Err(WindowDesignError::Capacity {
                what: "sets N + 1",
                value: i + 1,
                limit: NW,
            });
        }
        for (what, s, e) in [("sets", m_i.len(), nz * nz), ("gains", k_i.len(), m * n)] {
            if s != e {
                return Err(WindowDesignError::Shape {
                    what,
                    expected: e,
                    found: s,
                });
            }
        }
        for (what, s) in [("sets", m_i), ("gains", k_i)] {
            if s.iter().any(|v| !v.is_finite()) {
                return Err(WindowDesignError::NonFinite { what, index: i });
            }
        }
        for r in 0..nz {
            for c in 0..r {
                if m_i[r * nz + c] != m_i[c * nz + r] {
                    return Err(WindowDesignError::NotSymmetric { index: i });
                }
            }
        }
        if !positive_definite::<T, NZ>(m_i, nz) {
            return Err(WindowDesignError::NotPositiveDefinite { index: i });
        }
        for r in 0..nz {
            self.sets[i][r][..nz].copy_from_slice(&m_i[r * nz..(r + 1) * nz]);
        }
        for r in 0..m {
            self.gains[i][r][..n].copy_from_slice(&k_i[r * n..(r + 1) * n]);
        }
        self.len += 1;
        Ok(())
    }

    pub fn n(&self) -> usize {
        self.n
    }
    pub fn m(&self) -> usize {
        self.m
    }
    /// Window length `h` (the window holds `h + 1` samples).
    pub fn h(&self) -> usize {
        self.h
    }
    /// `n (h + 1)`.
    pub fn nz(&self) -> usize {
        self.n * (self.h + 1)
    }
    /// `N + 1` (the terminal `M_0` and `N` steps).
    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// `N`, the largest index (0 when only the terminal is stored).
    pub fn top(&self) -> usize {
        self.len.saturating_sub(1)
    }
    pub fn input(&self) -> &InputBound<T, NU> {
        &self.input
    }

    /// `V_i(z) = z'M_i z` for the window `z` (`nz` entries, newest sample first) with the
    /// terms of its rounding-error bound (module docs). `i` must be `< len()`.
    pub fn level(&self, i: usize, z: &[T]) -> Level<T> {
        let nz = self.nz();
        let mat = &self.sets[i.min(NW - 1)];
        let (mut v, mut a) = (T::zero(), T::zero());
        for r in 0..nz {
            let (mut s, mut sa) = (T::zero(), T::zero());
            for c in 0..nz {
                s = s + mat[r][c] * z[c];
                sa = sa + mat[r][c].abs() * z[c].abs();
            }
            v = v + z[r] * s;
            a = a + z[r].abs() * sa;
        }
        let eps = T::epsilon();
        let eps_w = T::from(f32::EPSILON).unwrap_or(eps);
        let k = |x: usize| T::from(x).unwrap_or_else(T::max_value);
        Level {
            value: v,
            abs: a,
            c: k(nz + 4) * eps + k(3) * eps_w,
        }
    }

    /// The smallest `i` with [`Level::certainly_inside`] for `z`, if any.
    pub fn smallest_containing(&self, z: &[T]) -> Option<usize> {
        (0..self.len).find(|&i| self.level(i, z).certainly_inside())
    }

    /// `u = K_i x` projected into U (the projection only absorbs round-off: the window
    /// input rows certify `K_i x(t - tau)` in U over `{V_i <= 1}`). Entries past `m` are 0.
    pub fn gain_input(&self, i: usize, x: &[T], u: &mut [T; NU]) {
        let k = &self.gains[i.min(NW - 1)];
        for r in 0..NU {
            u[r] = T::zero();
        }
        for r in 0..self.m {
            let mut s = T::zero();
            for c in 0..self.n {
                s = s + k[r][c] * x[c];
            }
            u[r] = s;
        }
        project_into(&self.input, self.m, u);
    }

    /// Bytes of this storage type.
    pub const fn storage_bytes() -> usize {
        core::mem::size_of::<Self>()
    }
}

/// Whether the symmetric row-major `nz x nz` matrix is positive definite (a Cholesky
/// factorisation in `T` runs to the end with positive pivots).
fn positive_definite<T: Float, const NZ: usize>(a: &[T], nz: usize) -> bool {
    let mut l = [[T::zero(); NZ]; NZ];
    for j in 0..nz {
        let mut d = a[j * nz + j];
        for k in 0..j {
            d = d - l[j][k] * l[j][k];
        }
        if !(d > T::zero()) {
            return false;
        }
        let dj = d.sqrt();
        l[j][j] = dj;
        for i in j + 1..nz {
            let mut s = a[i * nz + j];
            for k in 0..j {
                s = s - l[i][k] * l[j][k];
            }
            l[i][j] = s / dj;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design() -> WindowDesign<f64, 2, 1, 6, 4> {
        WindowDesign::new(1, 1, 1, InputBound::Box { u_max: [1.0] }).unwrap()
    }

    #[test]
    fn push_checks_shape_symmetry_and_definiteness() {
        let mut d = design();
        assert!(matches!(
            d.push(&[1.0, 0.0, 0.0], &[0.5]),
            Err(WindowDesignError::Shape { .. })
        ));
        assert_eq!(
            d.push(&[1.0, 0.1, 0.2, 1.0], &[0.5]),
            Err(WindowDesignError::NotSymmetric { index: 0 })
        );
        assert_eq!(
            d.push(&[1.0, 2.0, 2.0, 1.0], &[0.5]),
            Err(WindowDesignError::NotPositiveDefinite { index: 0 })
        );
        assert!(matches!(
            d.push(&[f64::NAN, 0.0, 0.0, 1.0], &[0.5]),
            Err(WindowDesignError::NonFinite { .. })
        ));
        assert!(d.is_empty());
        d.push(&[2.0, 0.5, 0.5, 1.0], &[-0.5]).unwrap();
        assert_eq!(d.len(), 1);
    }

    #[test]
    fn capacity_is_enforced() {
        let e = WindowDesign::<f64, 2, 1, 6, 4>::new(2, 1, 3, InputBound::Box { u_max: [1.0] });
        assert!(matches!(
            e,
            Err(WindowDesignError::Capacity { value: 8, .. })
        ));
        let mut d = design();
        for _ in 0..4 {
            d.push(&[1.0, 0.0, 0.0, 1.0], &[0.0]).unwrap();
        }
        assert!(matches!(
            d.push(&[1.0, 0.0, 0.0, 1.0], &[0.0]),
            Err(WindowDesignError::Capacity { .. })
        ));
    }

    #[test]
    fn level_matches_the_quadratic_form_and_its_bound_is_conservative() {
        let mut d = design();
        d.push(&[2.0, 0.5, 0.5, 1.0], &[-0.5]).unwrap();
        let z = [0.3, -0.4];
        let l = d.level(0, &z);
        let exact = 2.0 * 0.09 + 2.0 * 0.5 * 0.3 * -0.4 + 0.16;
        assert!((l.value - exact).abs() < 1e-15);
        assert!((l.abs - (0.18 + 0.12 + 0.16)).abs() < 1e-15);
        assert!(l.upper() > l.value);
        // A window just inside the boundary in exact arithmetic, but within the rounding
        // bound of it, is not certainly inside.
        let s = (1.0 / exact).sqrt() * (1.0 - 1e-9);
        let zb = [z[0] * s, z[1] * s];
        assert!(d.level(0, &zb).value < 1.0);
        assert!(!d.level(0, &zb).certainly_inside());
        let zc = [z[0] * 0.5, z[1] * 0.5];
        assert!(d.level(0, &zc).certainly_inside());
        assert_eq!(d.smallest_containing(&zc), Some(0));
        assert_eq!(d.smallest_containing(&[10.0, 10.0]), None);
    }

    #[test]
    fn gain_input_is_projected_into_u() {
        let mut d = design();
        d.push(&[1.0, 0.0, 0.0, 1.0], &[-4.0]).unwrap();
        let mut u = [0.0];
        d.gain_input(0, &[0.1], &mut u);
        assert!((u[0] + 0.4).abs() < 1e-15);
        d.gain_input(0, &[1.0], &mut u);
        assert_eq!(u[0], -1.0);
    }
}
