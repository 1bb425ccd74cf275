//! Fixed-capacity storage of an NCS-MPC design (paper Initialization 0.1-0.3).
//!
//! # API summary (sets and solver half of `netmpc-core`)
//!
//! * [`CoreDesign<T, NX, NU, NV, NS>`]: the whole design with capacities `NX` states, `NU`
//!   inputs, `NV` PLDI vertices and `NS` sets per family, runtime dimensions
//!   [`CoreDesign::n`], [`CoreDesign::m`], [`CoreDesign::l`]. Aliases [`RobotDesign`]
//!   (`5, 2, 16, 51`: exactly the paper's robot, N = 50) and [`DefaultDesign`]
//!   (`8, 4, 16, 64`). Built by `netmpc_design::to_core::load_core` from `DESIGN.json`, or
//!   by hand with [`CoreDesign::new`] + [`CoreDesign::set_vertex`] +
//!   [`CoreDesign::push_set`] (which factors `P_i = L_i L_i'` and rejects non-PD sets).
//! * Per family ([`Family::Dd`] / [`Family::Iod`], [`CoreDesign::family`] ->
//!   [`FamilySets`]): `P_i`, `L_i'`, `K_i`, radii `r_{i,j}`, `delay_bound`,
//!   `certified_delay_margin`; [`FamilySets::len`] is `N+1`.
//! * Network data: [`CoreDesign::tau_max`], [`CoreDesign::mati`], [`CoreDesign::tau_c_max`],
//!   [`CoreDesign::t_sup`] ([`SetRef`]).
//! * Helpers: [`CoreDesign::contains`] (`x'P_i x <= 1`), [`CoreDesign::level`]
//!   (`x'P_i x`), [`CoreDesign::gain_input`] (`K_i x`), [`CoreDesign::project_input`] (into
//!   U), [`CoreDesign::input_ratio`] (`<= 1` means `u` in U).
//! * Set lookup: [`crate::lookup::find_set`] (smallest `i` with `x'P_i x <= 1`, bisection,
//!   [`crate::lookup::Membership`]) and [`crate::lookup::locate`] (both families).
//! * Online problem (25)-(27): [`crate::socp::OnlineSolver`] (= [`crate::socp::SocpSettings`]
//!   and [`crate::socp::SocpWorkspace`]); `solver.solve(&design, &OnlineProblem::new(family,
//!   target k, &x))` -> [`crate::socp::SocpSolution`] `{ u, s, status, iterations }`. The
//!   tightening is chosen with [`crate::socp::Tightening`]: `Design` (`c_j = 1 - r_{k,j}`),
//!   `AgeScaled(a / h_d)` (step 1.2.1.1) or `Unconstrained` (state outside every set; always
//!   feasible, uncertified). `u` is always admissible (in U); on any failure it is the
//!   fallback `K_{k+1} x` projected into U, flagged by the status.
//!
//! # Capacity and memory
//!
//! All storage is inline arrays (no heap). Per family: `P_i` and `L_i'` (`2 NS NX^2`
//! scalars), `K_i` (`NS NU NX`), radii (`NS NV`); shared: vertices `NV (NX^2 + NX NU)`.
//! The online solver precomputes the per-call data `L_k' G_j` in its workspace (O(l n^2 m)
//! flops per solve), so nothing per (set, vertex) pair is stored: the design stays
//! `O(NS NX^2 + NV NX^2)`. `size_of::<RobotDesign<f64>>()` and `<f32>` are reported by
//! `netmpc bench-online` and in BENCHMARKS.md; [`CoreDesign::storage_bytes`] returns it.
//! A loader must reject designs exceeding any capacity (see [`DesignError::Capacity`]).
// Dense kernels index several arrays over runtime dimensions, and `!(a <= b)` is used on
// purpose so that NaN counts as a failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
use crate::linalg;
pub use num_traits::Float;

/// The two set families of the paper (Section 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Family {
    /// Delay-dependent family, valid for measurement ages up to `tau_max`.
    Dd,
    /// Delay-independent family (robust to every age below the MATI).
    Iod,
}

impl Family {
    pub const fn as_str(self) -> &'static str {
        match self {
            Family::Dd => "dd",
            Family::Iod => "iod",
        }
    }
}

/// A stored set: family and index `i` of `T_i^F`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SetRef {
    pub family: Family,
    pub index: usize,
}

/// The input set U (paper (4), docs/theory.md §1, "Conventions").
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InputBound<T, const NU: usize> {
    /// `|u_k| <= u_max[k]` (first `m` entries used).
    Box { u_max: [T; NU] },
    /// `||u||_2 <= radius`.
    Ball { radius: T },
}

/// Which dimension overflowed a capacity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dim {
    /// `n` against `NX`.
    States,
    /// `m` against `NU`.
    Inputs,
    /// `l` against `NV`.
    Vertices,
    /// `N+1` against `NS`.
    Sets,
}

impl Dim {
    pub const fn as_str(self) -> &'static str {
        match self {
            Dim::States => "states n",
            Dim::Inputs => "inputs m",
            Dim::Vertices => "vertices l",
            Dim::Sets => "sets per family N+1",
        }
    }
}

/// Errors building a [`CoreDesign`] (bad input, never a panic).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DesignError {
    /// A dimension exceeds the storage capacity.
    Capacity {
        dim: Dim,
        value: usize,
        limit: usize,
    },
    /// A dimension is zero.
    EmptyDimension { dim: Dim },
    /// `P_i` of this family is not positive definite (its Cholesky factorisation fails at
    /// the given leading minor).
    NotPositiveDefinite {
        family: Family,
        index: usize,
        order: usize,
    },
    /// A number is not finite (NaN, inf, or overflowed the scalar type, e.g. f32).
    NonFinite { what: &'static str },
    /// A slice has the wrong length.
    Shape {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// A radius is outside `[0, 1)`.
    BadRadius { family: Family, index: usize },
    /// A vertex index is out of range.
    VertexIndex { index: usize },
}

impl core::fmt::Display for DesignError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            DesignError::Capacity { dim, value, limit } => write!(
                f,
                "{} = {} exceeds the storage capacity {}",
                dim.as_str(),
                value,
                limit
            ),
            DesignError::EmptyDimension { dim } => write!(f, "{} is zero", dim.as_str()),
            DesignError::NotPositiveDefinite {
                family,
                index,
                order,
            } => write!(
                f,
                "{}.sets[{}] is not positive definite (Cholesky fails at order {})",
                family.as_str(),
                index,
                order
            ),
            DesignError::NonFinite { what } => {
                write!(
                    f,
                    "{what} holds a non-finite number (or overflows the scalar type)"
                )
            }
            DesignError::Shape {
                what,
                expected,
                found,
            } => write!(f, "{what} has {found} entries, expected {expected}"),
            DesignError::BadRadius { family, index } => write!(
                f,
                "{}.radii[{}] holds a radius outside [0, 1)",
                family.as_str(),
                index
            ),
            DesignError::VertexIndex { index } => write!(f, "vertex index {index} out of range"),
        }
    }
}

/// One family of nested sets `T_0 ⊂ T_1 ⊂ ... ⊂ T_N` with their laws (paper 3.2).
#[derive(Clone, Debug)]
pub struct FamilySets<T, const NX: usize, const NU: usize, const NV: usize, const NS: usize> {
    len: usize,
    /// `P_i` (shape matrices, `T_i = {x : x'P_i x <= 1}`).
    p: [[[T; NX]; NX]; NS],
    /// `L_i'` (upper triangular) with `P_i = L_i L_i'`, so `x'P_i x = ||L_i' x||^2`.
    lt: [[[T; NX]; NX]; NS],
    /// `K_i` (`m x n`), `K_0` the terminal law.
    k: [[[T; NX]; NU]; NS],
    /// `r_{i,j}`: target radius tightening when `T_i` is the target.
    radii: [[T; NV]; NS],
    /// DD: `tau_max`; IOD: `mati - 1`.
    pub delay_bound: u32,
    /// The delay `h_d` actually charged by the construction (docs/theory.md §3, "One-step controllable sequences").
    pub certified_delay_margin: u32,
    /// `rho_{i,j}`: prediction-error tightening per unit of prediction age when `T_i` is
    /// the target (`docs/theory.md` §8, "Delay compensation"): `||L_i' Phi_j D_p^{1/2}|| +
    /// ||L_i' D_p^{1/2}||`. All zero when the design carries no prediction bound.
    pred_radii: [[T; NV]; NS],
    /// Whether [`FamilySets::pred_radii`] holds a prediction bound of the design.
    pub has_prediction_bound: bool,
    /// The largest prediction age `a` for which every stored one-step certificate of the
    /// family still holds with the tightening `a rho_{i,j}` (0: only exact states).
    pub certified_predictive_margin: u32,
    /// Whether the offline design certified what a command of this family relies on: the
    /// increment model is `global` and every deterministic claim of the family (terminal
    /// law, sets, steps, radii) and (21)-(22) is `certified` or `vacuous`, none `marginal`
    /// (docs/online.md, "The selection rule and certification"). `false` makes every command of the family
    /// uncertified ([`crate::outcome::Reason::ClaimNotCertified`]). Hand-built designs
    /// default to `true` (the builder vouches for its sets); the artifact loader sets it
    /// from the design's claims.
    pub claims_certified: bool,
}

impl<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>
    FamilySets<T, NX, NU, NV, NS>
{
    fn new() -> Self {
        FamilySets {
            len: 0,
            p: [[[T::zero(); NX]; NX]; NS],
            lt: [[[T::zero(); NX]; NX]; NS],
            k: [[[T::zero(); NX]; NU]; NS],
            radii: [[T::zero(); NV]; NS],
            delay_bound: 0,
            certified_delay_margin: 0,
            pred_radii: [[T::zero(); NV]; NS],
            has_prediction_bound: false,
            certified_predictive_margin: 0,
            claims_certified: true,
        }
    }
    /// Number of stored sets, `N+1`.
    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// `P_i` (leading `n x n` block used).
    pub fn p(&self, i: usize) -> &[[T; NX]; NX] {
        &self.p[i]
    }
    /// `L_i'` (upper triangular, `P_i = L_i L_i'`).
    pub fn lt(&self, i: usize) -> &[[T; NX]; NX] {
        &self.lt[i]
    }
    /// `K_i` (leading `m x n` block used).
    pub fn k(&self, i: usize) -> &[[T; NX]; NU] {
        &self.k[i]
    }
    /// `r_{i,j}` for every vertex (first `l` entries used).
    pub fn radii(&self, i: usize) -> &[T; NV] {
        &self.radii[i]
    }
    /// `rho_{i,j}` for every vertex (first `l` entries used; zero without a bound).
    pub fn pred_radii(&self, i: usize) -> &[T; NV] {
        &self.pred_radii[i]
    }
}

/// Fixed-capacity NCS-MPC design: vertices `(Phi_j, G_j)`, input set, both families and the
/// network constants. Capacities: `NX >= n`, `NU >= m`, `NV >= l`, `NS >= N+1`.
#[derive(Clone, Debug)]
pub struct CoreDesign<T, const NX: usize, const NU: usize, const NV: usize, const NS: usize> {
    n: usize,
    m: usize,
    l: usize,
    phi: [[[T; NX]; NX]; NV],
    g: [[[T; NU]; NX]; NV],
    input: InputBound<T, NU>,
    dd: FamilySets<T, NX, NU, NV, NS>,
    iod: FamilySets<T, NX, NU, NV, NS>,
    /// DD bound `tau_max` (samples).
    pub tau_max: u32,
    /// MATI `taubar` (samples).
    pub mati: u32,
    /// Controller-to-actuator delay bound `taubar_c` (samples).
    pub tau_c_max: u32,
    /// `T_sup` of condition (22).
    pub t_sup: SetRef,
    /// Performance gain `K_p` (leading `m x n` block) that the predictive controller tries
    /// in `T_0` before `K_0` (docs/theory.md §8, "Delay compensation", paragraph "The
    /// performance gain in T_0"); `None`: `K_0` only.
    perf: Option<[[T; NX]; NU]>,
}

/// Capacity that fits exactly the paper's robot: n = 5, m = 2, l = 16, N + 1 = 51.
pub type RobotDesign<T> = CoreDesign<T, 5, 2, 16, 51>;
/// General default capacity: n <= 8, m <= 4, l <= 16, N + 1 <= 64.
pub type DefaultDesign<T> = CoreDesign<T, 8, 4, 16, 64>;

impl<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>
    CoreDesign<T, NX, NU, NV, NS>
{
    /// An empty design with dimensions `n, m, l` and input set `input`; vertices default to
    /// zero, both families are empty. Network constants default to 0 and `T_sup` to
    /// `T_0^DD` until set.
    pub fn new(
        n: usize,
        m: usize,
        l: usize,
        input: InputBound<T, NU>,
    ) -> Result<Self, DesignError> {
        for (dim, value, limit) in [
            (Dim::States, n, NX),
            (Dim::Inputs, m, NU),
            (Dim::Vertices, l, NV),
        ] {
            if value == 0 {
                return Err(DesignError::EmptyDimension { dim });
            }
            if value > limit {
                return Err(DesignError::Capacity { dim, value, limit });
            }
        }
        match input {
            InputBound::Box { u_max } => {
                if u_max[..m].iter().any(|v| !v.is_finite() || *v <= T::zero()) {
                    return Err(DesignError::NonFinite {
                        what: "input box u_max",
                    });
                }
            }
            InputBound::Ball { radius } => {
                if !radius.is_finite() || radius <= T::zero() {
                    return Err(DesignError::NonFinite {
                        what: "input ball radius",
                    });
                }
            }
        }
        Ok(CoreDesign {
            n,
            m,
            l,
            phi: [[[T::zero(); NX]; NX]; NV],
            g: [[[T::zero(); NU]; NX]; NV],
            input,
            dd: FamilySets::new(),
            iod: FamilySets::new(),
            tau_max: 0,
            mati: 0,
            tau_c_max: 0,
            t_sup: SetRef {
                family: Family::Dd,
                index: 0,
            },
            perf: None,
        })
    }

    /// Store the performance gain `K_p` (row-major `m*n`, finite) of the predictive
    /// controller in `T_0` (docs/theory.md §8, "Delay compensation", paragraph "The
    /// performance gain in T_0").
    pub fn set_performance_gain(&mut self, k: &[T]) -> Result<(), DesignError> {
        let (n, m) = (self.n, self.m);
        check_len("performance gain", k, m * n)?;
        check_finite("performance gain", k)?;
        let mut kp = [[T::zero(); NX]; NU];
        for r in 0..m {
            for c in 0..n {
                kp[r][c] = k[r * n + c];
            }
        }
        self.perf = Some(kp);
        Ok(())
    }

    /// `K_p x` when the design carries a performance gain.
    pub fn performance_input(&self, x: &[T]) -> Option<[T; NU]> {
        let kp = self.perf.as_ref()?;
        let mut u = [T::zero(); NU];
        if x.len() >= self.n {
            linalg::mat_vec(kp, self.m, self.n, x, &mut u);
        }
        Some(u)
    }

    /// Set vertex `j` from row-major slices: `phi` (`n*n`) and `g` (`n*m`).
    pub fn set_vertex(&mut self, j: usize, phi: &[T], g: &[T]) -> Result<(), DesignError> {
        let (n, m) = (self.n, self.m);
        if j >= self.l {
            return Err(DesignError::VertexIndex { index: j });
        }
        check_len("vertex phi", phi, n * n)?;
        check_len("vertex g", g, n * m)?;
        check_finite("vertex matrices", phi)?;
        check_finite("vertex matrices", g)?;
        for r in 0..n {
            for c in 0..n {
                self.phi[j][r][c] = phi[r * n + c];
            }
            for c in 0..m {
                self.g[j][r][c] = g[r * m + c];
            }
        }
        Ok(())
    }

    /// Append the next set `T_i` (i = current length) to `family`: `p` row-major `n*n`
    /// (symmetrised as `(P + P')/2`), `k` row-major `m*n`, `radii` `l` entries in `[0, 1)`.
    /// Factors `P_i = L_i L_i'` (rejects non-PD). Nesting is NOT checked here: it is a
    /// certified claim of the offline design (see [`crate::lookup`]).
    pub fn push_set(
        &mut self,
        family: Family,
        p: &[T],
        k: &[T],
        radii: &[T],
    ) -> Result<usize, DesignError> {
        let (n, m, l) = (self.n, self.m, self.l);
        check_len("set P", p, n * n)?;
        check_len("gain K", k, m * n)?;
        check_len("radii", radii, l)?;
        check_finite("set P", p)?;
        check_finite("gain K", k)?;
        check_finite("radii", radii)?;
        let fam = self.family_mut(family);
        let i = fam.len;
        if i >= NS {
            return Err(DesignError::Capacity {
                dim: Dim::Sets,
                value: i + 1,
                limit: NS,
            });
        }
        if radii.iter().any(|r| *r < T::zero() || *r >= T::one()) {
            return Err(DesignError::BadRadius { family, index: i });
        }
        let half = T::from(0.5).unwrap_or_else(T::one);
        let mut pm = [[T::zero(); NX]; NX];
        for r in 0..n {
            for c in 0..n {
                pm[r][c] = (p[r * n + c] + p[c * n + r]) * half;
            }
        }
        let mut lo = [[T::zero(); NX]; NX];
        linalg::cholesky(&pm, n, &mut lo).map_err(|e| DesignError::NotPositiveDefinite {
            family,
            index: i,
            order: e.order,
        })?;
        linalg::transpose(&lo, n, &mut fam.lt[i]);
        fam.p[i] = pm;
        for r in 0..m {
            for c in 0..n {
                fam.k[i][r][c] = k[r * n + c];
            }
        }
        for (j, rj) in radii.iter().enumerate() {
            fam.radii[i][j] = *rj;
        }
        fam.len = i + 1;
        Ok(i)
    }

    /// Store the prediction-error radii `rho_{i,j}` (`l` finite entries, `>= 0`) of the
    /// already pushed set `T_i` of `family`, and mark the family as carrying a prediction
    /// bound (`docs/theory.md` §8, "Delay compensation").
    pub fn set_pred_radii(
        &mut self,
        family: Family,
        i: usize,
        rho: &[T],
    ) -> Result<(), DesignError> {
        let l = self.l;
        check_len("prediction radii", rho, l)?;
        check_finite("prediction radii", rho)?;
        let fam = self.family_mut(family);
        if i >= fam.len {
            return Err(DesignError::BadRadius { family, index: i });
        }
        if rho.iter().any(|r| *r < T::zero()) {
            return Err(DesignError::BadRadius { family, index: i });
        }
        fam.pred_radii[i][..l].copy_from_slice(rho);
        fam.has_prediction_bound = true;
        Ok(())
    }

    /// Number of states `n`.
    pub fn n(&self) -> usize {
        self.n
    }
    /// Number of inputs `m`.
    pub fn m(&self) -> usize {
        self.m
    }
    /// Number of PLDI vertices `l`.
    pub fn l(&self) -> usize {
        self.l
    }
    /// `Phi_j` (leading `n x n`).
    pub fn phi(&self, j: usize) -> &[[T; NX]; NX] {
        &self.phi[j]
    }
    /// `G_j` (leading `n x m`).
    pub fn g(&self, j: usize) -> &[[T; NU]; NX] {
        &self.g[j]
    }
    /// The input set U.
    pub fn input(&self) -> &InputBound<T, NU> {
        &self.input
    }
    /// The sets of `family`.
    pub fn family(&self, family: Family) -> &FamilySets<T, NX, NU, NV, NS> {
        match family {
            Family::Dd => &self.dd,
            Family::Iod => &self.iod,
        }
    }
    /// Mutable access (delay bounds, margins).
    pub fn family_mut(&mut self, family: Family) -> &mut FamilySets<T, NX, NU, NV, NS> {
        match family {
            Family::Dd => &mut self.dd,
            Family::Iod => &mut self.iod,
        }
    }
    /// Whether `r` names a stored set.
    pub fn has_set(&self, r: SetRef) -> bool {
        r.index < self.family(r.family).len
    }

    /// `x' P_i x` (`x` has at least `n` entries). Panics if `i` is out of range.
    pub fn level(&self, family: Family, i: usize, x: &[T]) -> T {
        linalg::quad_form(&self.family(family).p[i], self.n, x)
    }

    /// `x in T_i^F`, i.e. `x' P_i x <= 1`; false for out-of-range `i` or non-finite `x`.
    pub fn contains(&self, family: Family, i: usize, x: &[T]) -> bool {
        if i >= self.family(family).len || x.len() < self.n {
            return false;
        }
        self.level(family, i, x) <= T::one()
    }

    /// `K_i x` (not projected). Out-of-range `i` gives zero.
    pub fn gain_input(&self, family: Family, i: usize, x: &[T]) -> [T; NU] {
        let mut u = [T::zero(); NU];
        let f = self.family(family);
        if i < f.len && x.len() >= self.n {
            linalg::mat_vec(&f.k[i], self.m, self.n, x, &mut u);
        }
        u
    }

    /// `max_k |u_k|/u_max_k` (box) or `||u||/r` (ball): `<= 1` means `u` in U.
    pub fn input_ratio(&self, u: &[T]) -> T {
        match &self.input {
            InputBound::Box { u_max } => {
                let mut r = T::zero();
                for k in 0..self.m {
                    let v = u[k].abs() / u_max[k];
                    if !(v <= r) {
                        r = v;
                    }
                }
                r
            }
            InputBound::Ball { radius } => linalg::dot(u, u, self.m).sqrt() / *radius,
        }
    }

    /// Project `u` into U (clip for a box, radial scaling for a ball). Non-finite entries
    /// become 0, so the result is always admissible.
    pub fn project_input(&self, u: &mut [T; NU]) {
        project_into(&self.input, self.m, u);
    }

    /// Bytes of this storage type (`core::mem::size_of::<Self>()`).
    pub const fn storage_bytes() -> usize {
        core::mem::size_of::<Self>()
    }
}

/// Project `u` into U (`m` inputs used, the rest zeroed; non-finite entries become 0):
/// clamp per entry for a box, radial scaling for a ball.
pub fn project_into<T: Float, const NU: usize>(
    input: &InputBound<T, NU>,
    m: usize,
    u: &mut [T; NU],
) {
    for v in u.iter_mut() {
        if !v.is_finite() {
            *v = T::zero();
        }
    }
    for v in u[m..].iter_mut() {
        *v = T::zero();
    }
    match input {
        InputBound::Box { u_max } => {
            for k in 0..m {
                u[k] = u[k].max(-u_max[k]).min(u_max[k]);
            }
        }
        InputBound::Ball { radius } => {
            let nu = linalg::dot(u, u, m).sqrt();
            if nu > *radius {
                let s = *radius / nu;
                for v in u[..m].iter_mut() {
                    *v = *v * s;
                }
            }
        }
    }
}

fn check_len<T>(what: &'static str, s: &[T], expected: usize) -> Result<(), DesignError> {
    if s.len() != expected {
        return Err(DesignError::Shape {
            what,
            expected,
            found: s.len(),
        });
    }
    Ok(())
}

fn check_finite<T: Float>(what: &'static str, s: &[T]) -> Result<(), DesignError> {
    if s.iter().any(|v| !v.is_finite()) {
        return Err(DesignError::NonFinite { what });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check<T: Float + core::fmt::Debug>() {
        let c = |v: f64| T::from(v).unwrap();
        let ub = [c(1.0); 2];
        type D<T> = CoreDesign<T, 3, 2, 2, 2>;
        assert_eq!(
            D::<T>::new(4, 1, 1, InputBound::Box { u_max: ub }).unwrap_err(),
            DesignError::Capacity {
                dim: Dim::States,
                value: 4,
                limit: 3
            }
        );
        let mut d = D::<T>::new(2, 1, 1, InputBound::Box { u_max: ub }).unwrap();
        let eye = [c(1.0), c(0.0), c(0.0), c(1.0)];
        let bad = [c(1.0), c(2.0), c(2.0), c(1.0)];
        assert!(matches!(
            d.push_set(Family::Dd, &bad, &[c(0.0); 2], &[c(0.0)]),
            Err(DesignError::NotPositiveDefinite {
                index: 0,
                order: 2,
                ..
            })
        ));
        assert!(matches!(
            d.push_set(Family::Dd, &eye, &[c(0.0); 2], &[c(1.0)]),
            Err(DesignError::BadRadius { .. })
        ));
        d.push_set(Family::Dd, &eye, &[c(-0.5), c(3.0)], &[c(0.1)])
            .unwrap();
        d.push_set(Family::Dd, &eye, &[c(0.0); 2], &[c(0.1)])
            .unwrap();
        assert!(matches!(
            d.push_set(Family::Dd, &eye, &[c(0.0); 2], &[c(0.1)]),
            Err(DesignError::Capacity { dim: Dim::Sets, .. })
        ));
        // K x, projection into U, membership
        let x = [c(0.2), c(0.5)];
        let mut u = d.gain_input(Family::Dd, 0, &x);
        assert!((u[0] - c(1.4)).abs() < c(1e-6));
        d.project_input(&mut u);
        assert_eq!(u[0], c(1.0));
        assert!(d.input_ratio(&u) <= c(1.0));
        assert!(d.contains(Family::Dd, 0, &x));
        assert!(!d.contains(Family::Dd, 5, &x));
        assert!(!d.contains(Family::Iod, 0, &x));
    }

    #[test]
    fn capacity_pd_and_helpers_f64() {
        check::<f64>();
    }

    #[test]
    fn capacity_pd_and_helpers_f32() {
        check::<f32>();
    }
}
