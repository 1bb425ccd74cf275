//! Loading a design artifact into the fixed-capacity storage of `netmpc-core`, and the
//! Clarabel reference formulation of the online SOCP ([`socp_reference`]).
//!
//! [`load_core`] returns a `Box<CoreDesign>`: the storage is tens of KB
//! ([`netmpc_core::design::DefaultDesign`]`<f64>` about 190 KB, `RobotDesign<f64>` about 70
//! KB), so it is kept off the caller's stack after construction.
use crate::artifact::{DesignArtifact, FamilyId, FamilyRecord};
use crate::model::InputSet;
use netmpc_core::design::Float;
use netmpc_core::design::{
    CoreDesign, DefaultDesign, DesignError, Dim, Family, InputBound, RobotDesign, SetRef,
};

/// Why an artifact does not fit the core storage.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CoreLoadError {
    #[error("design does not fit the core storage: {dim} = {value} exceeds the capacity {limit}")]
    Capacity {
        dim: &'static str,
        value: usize,
        limit: usize,
    },
    #[error(
        "{family}.sets[{index}] is not positive definite (Cholesky fails at leading minor {order})"
    )]
    NotPositiveDefinite {
        family: &'static str,
        index: usize,
        order: usize,
    },
    #[error("{what}: value {value:e} overflows the core scalar type (max {max:e})")]
    Overflow { what: String, value: f64, max: f64 },
    #[error("design rejected by the core storage: {0}")]
    Invalid(String),
}

fn map_err(e: DesignError) -> CoreLoadError {
    match e {
        DesignError::Capacity { dim, value, limit } => CoreLoadError::Capacity {
            dim: dim.as_str(),
            value,
            limit,
        },
        DesignError::NotPositiveDefinite {
            family,
            index,
            order,
        } => CoreLoadError::NotPositiveDefinite {
            family: family.as_str(),
            index,
            order,
        },
        other => CoreLoadError::Invalid(other.to_string()),
    }
}

fn family_of(id: FamilyId) -> Family {
    match id {
        FamilyId::Dd => Family::Dd,
        FamilyId::Iod => Family::Iod,
    }
}

/// Convert to the core scalar, rejecting overflow (e.g. `|v| > f32::MAX`).
fn cv<T: Float>(v: f64, what: &dyn Fn() -> String) -> Result<T, CoreLoadError> {
    match T::from(v) {
        Some(t) if t.is_finite() => Ok(t),
        _ => Err(CoreLoadError::Overflow {
            what: what(),
            value: v,
            max: T::max_value().to_f64().unwrap_or(f64::MAX),
        }),
    }
}

fn cvec<T: Float>(
    vals: impl Iterator<Item = f64>,
    what: &dyn Fn() -> String,
) -> Result<Vec<T>, CoreLoadError> {
    vals.map(|v| cv(v, what)).collect()
}

/// Row-major entries of a matrix.
fn row_major(m: &crate::matrix::Mat) -> impl Iterator<Item = f64> + '_ {
    (0..m.nrows()).flat_map(move |i| (0..m.ncols()).map(move |j| m[(i, j)]))
}

/// Load `a` into core storage of capacity `NX, NU, NV, NS` and scalar `T` (f32 or f64).
/// `P_i` are factored at load (`P_i = L_i L_i'`). Errors name the dimension and limit on a
/// capacity overflow, the set on a non-PD `P_i`, the entry on an f32 overflow.
pub fn load_core<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
    a: &DesignArtifact,
) -> Result<Box<CoreDesign<T, NX, NU, NV, NS>>, CoreLoadError> {
    let mdl = &a.model;
    let l = mdl.vertices.len();
    let n = mdl.vertices.first().map(|v| v.phi.nrows()).unwrap_or(0);
    let m = mdl.vertices.first().map(|v| v.g.ncols()).unwrap_or(0);
    for (dim, value, limit) in [
        (Dim::States, n, NX),
        (Dim::Inputs, m, NU),
        (Dim::Vertices, l, NV),
        (Dim::Sets, a.dd.len(), NS),
        (Dim::Sets, a.iod.len(), NS),
    ] {
        if value > limit {
            return Err(CoreLoadError::Capacity {
                dim: dim.as_str(),
                value,
                limit,
            });
        }
    }
    let input = match &mdl.input {
        InputSet::Box { u_max } => {
            if u_max.len() != m {
                return Err(CoreLoadError::Invalid(format!(
                    "input box has {} bounds for {m} inputs",
                    u_max.len()
                )));
            }
            let mut ub = [T::zero(); NU];
            for (k, v) in u_max.iter().enumerate() {
                ub[k] = cv(*v, &|| format!("model.input.u_max[{k}]"))?;
            }
            InputBound::Box { u_max: ub }
        }
        InputSet::Ball { u_radius } => InputBound::Ball {
            radius: cv(*u_radius, &|| "model.input.u_radius".into())?,
        },
    };
    let mut d = Box::new(CoreDesign::<T, NX, NU, NV, NS>::new(n, m, l, input).map_err(map_err)?);
    for (j, v) in mdl.vertices.iter().enumerate() {
        let phi = cvec(row_major(&v.phi), &|| format!("model.vertices[{j}].phi"))?;
        let g = cvec(row_major(&v.g), &|| format!("model.vertices[{j}].g"))?;
        d.set_vertex(j, &phi, &g).map_err(map_err)?;
    }
    for (id, fr) in [(FamilyId::Dd, &a.dd), (FamilyId::Iod, &a.iod)] {
        load_family(&mut d, family_of(id), id.as_str(), fr)?;
        d.family_mut(family_of(id)).claims_certified = a.family_claims_certified(id);
    }
    d.tau_max = a.tau_max;
    d.mati = mdl.network.mati;
    d.tau_c_max = mdl.network.tau_c_max;
    d.t_sup = SetRef {
        family: family_of(a.t_sup.family),
        index: a.t_sup.index,
    };
    if !d.has_set(d.t_sup) {
        return Err(CoreLoadError::Invalid(format!(
            "t_sup {}[{}] is not a stored set",
            a.t_sup.family.as_str(),
            a.t_sup.index
        )));
    }
    Ok(d)
}

fn load_family<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
    d: &mut CoreDesign<T, NX, NU, NV, NS>,
    fam: Family,
    name: &str,
    fr: &FamilyRecord,
) -> Result<(), CoreLoadError> {
    for i in 0..fr.len() {
        let p = cvec(row_major(&fr.sets[i]), &|| format!("{name}.sets[{i}]"))?;
        let k = cvec(row_major(&fr.gains[i]), &|| format!("{name}.gains[{i}]"))?;
        let r = cvec(fr.radii[i].iter().copied(), &|| {
            format!("{name}.radii[{i}]")
        })?;
        d.push_set(fam, &p, &k, &r).map_err(map_err)?;
    }
    // The prediction bound (`docs/theory.md`, "Delay compensation"): absent in older
    // artifacts, then the core defaults (no bound, margin 0) stay.
    for (i, rho) in fr.pred_radii.iter().enumerate() {
        let r = cvec(rho.iter().copied(), &|| format!("{name}.pred_radii[{i}]"))?;
        d.set_pred_radii(fam, i, &r).map_err(map_err)?;
    }
    let f = d.family_mut(fam);
    f.delay_bound = fr.delay_bound;
    f.certified_delay_margin = fr.certified_delay_margin;
    if !fr.pred_radii.is_empty() {
        f.certified_predictive_margin = fr.certified_predictive_margin;
    }
    Ok(())
}

/// The default-capacity designs ([`DefaultDesign`]: n <= 8, m <= 4, l <= 16, N+1 <= 64) in
/// f64 and f32.
#[allow(clippy::type_complexity)]
pub fn load_default(
    a: &DesignArtifact,
) -> Result<(Box<DefaultDesign<f64>>, Box<DefaultDesign<f32>>), CoreLoadError> {
    Ok((load_core(a)?, load_core(a)?))
}

/// The robot-capacity designs ([`RobotDesign`]: n <= 5, m <= 2, l <= 16, N+1 <= 51) in f64
/// and f32.
#[allow(clippy::type_complexity)]
pub fn load_robot(
    a: &DesignArtifact,
) -> Result<(Box<RobotDesign<f64>>, Box<RobotDesign<f32>>), CoreLoadError> {
    Ok((load_core(a)?, load_core(a)?))
}

pub mod socp_reference {
    //! Reference formulation of the online SOCP (paper (25)-(27), docs/theory.md, "Online phase")
    //! for Clarabel, built directly from the artifact (nalgebra Cholesky of `P_k`, not the
    //! core's), used by the tests and by `netmpc bench-online`.
    //!
    //! Variables `z = (u, s)`, objective `min s`; cones: per vertex the SOC
    //! `(s, L_k'(Phi_j x + G_j u))`, per vertex the SOC `(c_j, L_k'(Phi_j x + G_j u))` when
    //! tightened, and U as `NonnegativeConeT` rows `u_max -+ u >= 0` (box) or the SOC
    //! `(r, u)` (ball). Only `b` depends on `x`, so one solver per target set is reused with
    //! `update_b` (`presolve_enable = false`, which that requires).
    use crate::artifact::{DesignArtifact, FamilyId};
    use crate::matrix::Mat;
    use crate::model::InputSet;
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
        SupportedConeT,
    };

    /// Outcome of a reference solve.
    #[derive(Clone, Debug)]
    pub struct RefSolution {
        pub status: SolverStatus,
        pub u: Vec<f64>,
        pub s: f64,
    }

    /// One target set's SOCP, ready for repeated solves at different `x`.
    pub struct ReferenceSocp {
        n: usize,
        m: usize,
        /// `L_k' Phi_j` per vertex (for `b = a_j`).
        lphi: Vec<Mat>,
        /// Row offset of each vertex's `y_j` rows in `b`, objective cone and cap cone.
        y_rows: Vec<(usize, Option<usize>)>,
        b: Vec<f64>,
        solver: DefaultSolver<f64>,
    }

    /// Tight Clarabel settings used as the reference.
    pub fn tight_settings() -> DefaultSettings<f64> {
        DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .tol_gap_abs(1e-9)
            .tol_gap_rel(1e-9)
            .tol_feas(1e-9)
            .tol_ktratio(1e-7)
            .max_iter(200)
            .build()
            .expect("valid Clarabel settings")
    }

    impl ReferenceSocp {
        /// Build the SOCP with target `T_k` of `family` and radii scale `scale` (`Some(1)`:
        /// design radii, `Some(a/h_d)`: age-aware, `None`: no `c_j` rows). `x` is the
        /// initial state (may be changed by [`ReferenceSocp::solve_at`]).
        pub fn new(
            a: &DesignArtifact,
            family: FamilyId,
            k: usize,
            scale: Option<f64>,
            x: &[f64],
        ) -> Result<Self, String> {
            let fr = a.family(family);
            let p = fr.sets.get(k).ok_or("target index out of range")?;
            let chol = nalgebra::Cholesky::new(p.clone()).ok_or("P_k is not PD")?;
            let lt = chol.l().transpose();
            let verts = &a.model.vertices;
            let n = p.nrows();
            let m = verts[0].g.ncols();
            let nz = m + 1;
            let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
            let mut b = Vec::new();
            let mut cones = Vec::new();
            let mut lphi = Vec::new();
            let mut y_rows = Vec::new();
            let mut row = 0usize;
            for (j, v) in verts.iter().enumerate() {
                let lg = &lt * &v.g;
                lphi.push(&lt * &v.phi);
                let push_y =
                    |row0: usize, ii: &mut Vec<usize>, jj: &mut Vec<usize>, vv: &mut Vec<f64>| {
                        for r in 0..n {
                            for c in 0..m {
                                if lg[(r, c)] != 0.0 {
                                    ii.push(row0 + r);
                                    jj.push(c);
                                    vv.push(-lg[(r, c)]);
                                }
                            }
                        }
                    };
                // objective cone (s; y_j): -s row then -M_j u rows
                ii.push(row);
                jj.push(m);
                vv.push(-1.0);
                b.push(0.0);
                push_y(row + 1, &mut ii, &mut jj, &mut vv);
                let obj_row = row + 1;
                b.extend(std::iter::repeat_n(0.0, n));
                row += n + 1;
                cones.push(SupportedConeT::SecondOrderConeT(n + 1));
                let mut cap_row = None;
                if let Some(sc) = scale {
                    b.push(1.0 - fr.radii[k][j] * sc);
                    push_y(row + 1, &mut ii, &mut jj, &mut vv);
                    cap_row = Some(row + 1);
                    b.extend(std::iter::repeat_n(0.0, n));
                    row += n + 1;
                    cones.push(SupportedConeT::SecondOrderConeT(n + 1));
                }
                y_rows.push((obj_row, cap_row));
            }
            match &a.model.input {
                InputSet::Box { u_max } => {
                    for (c, ub) in u_max.iter().enumerate().take(m) {
                        ii.push(row + c);
                        jj.push(c);
                        vv.push(1.0);
                        b.push(*ub);
                        ii.push(row + m + c);
                        jj.push(c);
                        vv.push(-1.0);
                    }
                    b.extend(u_max.iter().copied());
                    row += 2 * m;
                    cones.push(SupportedConeT::NonnegativeConeT(2 * m));
                }
                InputSet::Ball { u_radius } => {
                    b.push(*u_radius);
                    for c in 0..m {
                        ii.push(row + 1 + c);
                        jj.push(c);
                        vv.push(-1.0);
                        b.push(0.0);
                    }
                    row += m + 1;
                    cones.push(SupportedConeT::SecondOrderConeT(m + 1));
                }
            }
            let amat = CscMatrix::new_from_triplets(row, nz, ii, jj, vv);
            let pmat = CscMatrix::zeros((nz, nz));
            let mut q = vec![0.0; nz];
            q[m] = 1.0;
            fill_b(&lphi, &y_rows, n, x, &mut b);
            let solver = DefaultSolver::new(&pmat, &q, &amat, &b, &cones, tight_settings())
                .map_err(|e| format!("Clarabel setup: {e:?}"))?;
            Ok(ReferenceSocp {
                n,
                m,
                lphi,
                y_rows,
                b,
                solver,
            })
        }

        /// Solve at state `x` (reusing the factorisation structure via `update_b`).
        pub fn solve_at(&mut self, x: &[f64]) -> RefSolution {
            fill_b(&self.lphi, &self.y_rows, self.n, x, &mut self.b);
            let _ = self.solver.update_b(&self.b);
            self.solver.solve();
            let sol = &self.solver.solution;
            RefSolution {
                status: sol.status,
                u: sol.x[..self.m].to_vec(),
                s: sol.x[self.m],
            }
        }
    }

    /// `b` rows `a_j = L_k' Phi_j x` of the objective and cap cones.
    fn fill_b(lphi: &[Mat], y_rows: &[(usize, Option<usize>)], n: usize, x: &[f64], b: &mut [f64]) {
        let xv = nalgebra::DVector::from_column_slice(&x[..n]);
        for (j, lp) in lphi.iter().enumerate() {
            let aj = lp * &xv;
            let (o, c) = y_rows[j];
            for r in 0..n {
                b[o + r] = aj[r];
                if let Some(c) = c {
                    b[c + r] = aj[r];
                }
            }
        }
    }

    /// One-shot convenience: build and solve.
    pub fn solve_once(
        a: &DesignArtifact,
        family: FamilyId,
        k: usize,
        scale: Option<f64>,
        x: &[f64],
    ) -> Result<RefSolution, String> {
        let mut r = ReferenceSocp::new(a, family, k, scale, x)?;
        Ok(r.solve_at(x))
    }
}

pub mod sampling {
    //! Random states drawn from a design's sets, for `netmpc bench-online`, the SOCP tests
    //! and the benchmarks: `x` uniform in direction with `x'P_i x = rho^2`, in the shell
    //! `T_i \ T_{i-1}` (rejection on `T_{i-1}`) or near the boundary of `T_i`.
    use crate::artifact::{DesignArtifact, FamilyId};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// One sampled state.
    #[derive(Clone, Debug)]
    pub struct Instance {
        pub family: FamilyId,
        /// The set `i` the state was drawn in (`x in T_i \ T_{i-1}` up to rejection).
        pub set: usize,
        pub x: Vec<f64>,
        /// Drawn within `1e-9` (relative) of the boundary of `T_i`.
        pub boundary_near: bool,
    }

    fn normal(rng: &mut StdRng) -> f64 {
        // Box-Muller
        let u1: f64 = rng.random::<f64>().max(1e-300);
        let u2: f64 = rng.random();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// A state with `x'P_i x = rho^2` in a uniformly random direction of the `P_i` metric.
    pub fn state_on_level(
        a: &DesignArtifact,
        family: FamilyId,
        i: usize,
        rho: f64,
        rng: &mut StdRng,
    ) -> Option<Vec<f64>> {
        let p = a.family(family).sets.get(i)?;
        let n = p.nrows();
        let chol = nalgebra::Cholesky::new(p.clone())?;
        let mut z = nalgebra::DVector::from_fn(n, |_, _| normal(rng));
        let nz = z.norm();
        if nz == 0.0 {
            return None;
        }
        z *= rho / nz;
        // x'Px = ||L'x||^2 = rho^2  <=>  L' x = z
        let x = chol.l().transpose().solve_upper_triangular(&z)?;
        Some(x.iter().copied().collect())
    }

    fn level(a: &DesignArtifact, family: FamilyId, i: usize, x: &[f64]) -> f64 {
        let p = &a.family(family).sets[i];
        let xv = nalgebra::DVector::from_column_slice(x);
        (xv.transpose() * p * &xv)[(0, 0)]
    }

    /// A state in `T_i \ T_{i-1}` (`i >= 1`), at level `rho in [0.3, 1]` of `T_i` or, if
    /// `boundary_near`, at `rho = 1 - 1e-9`. `None` if 50 draws all fell in `T_{i-1}`.
    pub fn shell_state(
        a: &DesignArtifact,
        family: FamilyId,
        i: usize,
        boundary_near: bool,
        rng: &mut StdRng,
    ) -> Option<Vec<f64>> {
        for _ in 0..50 {
            let rho = if boundary_near {
                1.0 - 1e-9
            } else {
                0.3 + 0.7 * rng.random::<f64>().sqrt()
            };
            let x = state_on_level(a, family, i, rho, rng)?;
            if i == 0 || level(a, family, i - 1, &x) > 1.0 {
                return Some(x);
            }
        }
        None
    }

    /// `count` instances over random sets `i >= 1` of both families (`boundary_fraction` of
    /// them near the boundary), reproducible from `seed`.
    pub fn draw_instances(
        a: &DesignArtifact,
        count: usize,
        boundary_fraction: f64,
        seed: u64,
    ) -> Vec<Instance> {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut out = Vec::with_capacity(count);
        let mut attempts = 0usize;
        while out.len() < count && attempts < 20 * count + 100 {
            attempts += 1;
            let family = if rng.random::<bool>() {
                FamilyId::Dd
            } else {
                FamilyId::Iod
            };
            let len = a.family(family).len();
            if len < 2 {
                continue;
            }
            let i = rng.random_range(1..len);
            let boundary_near = rng.random::<f64>() < boundary_fraction;
            if let Some(x) = shell_state(a, family, i, boundary_near, &mut rng) {
                out.push(Instance {
                    family,
                    set: i,
                    x,
                    boundary_near,
                });
            }
        }
        out
    }
}

pub mod timing {
    //! Timing of the online controller step against Clarabel on the same SOCPs, shared by
    //! `netmpc bench-online` and the `online_step` criterion benchmark.
    //!
    //! The timed "controller step" is `netmpc_core::controller::Controller::step` with a
    //! fresh measurement (age 0) of each drawn state: arrival selection, set lookup in both
    //! families, the selection rule, the SOCP (25)-(27), the certification checks and the
    //! buffer update. Clarabel is timed on the SOCP the controller solved (same target set,
    //! same radii), as `update_b` + `solve` on one prebuilt solver per target set
    //! (`presolve_enable = false`), i.e. without setup cost.
    use super::sampling::draw_instances;
    use super::socp_reference::ReferenceSocp;
    use super::{load_core, CoreLoadError};
    use crate::artifact::{DesignArtifact, FamilyId};
    use netmpc_core::actuator::Actuator;
    use netmpc_core::codec::Measurement;
    use netmpc_core::controller::{Controller, ControllerSettings};
    use netmpc_core::design::{CoreDesign, Family, Float};
    use netmpc_core::lookup::{find_set, Membership};
    use netmpc_core::socp::{OnlineProblem, OnlineSolver, SocpStatus};
    use serde::Serialize;
    use std::collections::HashMap;
    use std::time::Instant;

    /// Percentiles of a set of per-step timings (ns).
    #[derive(Clone, Copy, Debug, Default, Serialize)]
    pub struct Percentiles {
        pub p50_ns: u64,
        pub p99_ns: u64,
        pub max_ns: u64,
        pub mean_ns: f64,
    }

    /// p50/p99/max/mean of `ns` (sorted in place).
    pub fn percentiles(ns: &mut [u64]) -> Percentiles {
        if ns.is_empty() {
            return Percentiles::default();
        }
        ns.sort_unstable();
        let at = |q: f64| ns[((ns.len() as f64 - 1.0) * q).round() as usize];
        Percentiles {
            p50_ns: at(0.5),
            p99_ns: at(0.99),
            max_ns: *ns.last().unwrap(),
            mean_ns: ns.iter().sum::<u64>() as f64 / ns.len() as f64,
        }
    }

    /// The JSON report of `netmpc bench-online`.
    #[derive(Clone, Debug, Serialize)]
    pub struct OnlineBenchReport {
        pub p50_ns: u64,
        pub p99_ns: u64,
        pub max_ns: u64,
        pub clarabel_p50_ns: u64,
        pub clarabel_p99_ns: u64,
        /// Largest relative difference of `J = s^2` between the core and Clarabel over the
        /// compared SOCPs (`|J - J_ref| / max(J_ref, 1e-12)`).
        pub max_objective_gap: f64,
        /// `size_of` the f64 `Controller` at the capacity used.
        pub controller_state_bytes: usize,
        pub step: &'static str,
        pub capacity: &'static str,
        pub steps: usize,
        pub seed: u64,
        pub mean_ns: f64,
        pub f32: Percentiles,
        /// Lookup + SOCP only (no controller bookkeeping), f64.
        pub socp_only: Percentiles,
        pub clarabel: Percentiles,
        pub clarabel_mode: &'static str,
        /// `clarabel_p50_ns / p50_ns`.
        pub clarabel_ratio_p50: f64,
        pub clarabel_ratio_p99: f64,
        pub compared: usize,
        pub clarabel_not_solved: usize,
        pub socp_solves: usize,
        pub socp_fallbacks: usize,
        pub mean_newton_iterations: f64,
        pub max_newton_iterations: u32,
        pub controller_state_bytes_f32: usize,
        pub design_bytes_f64: usize,
        pub design_bytes_f32: usize,
        pub actuator_state_bytes_f64: usize,
        pub actuator_state_bytes_f32: usize,
        /// The predictive controller step (`compensation = predict`, playback `d = 0`),
        /// f64, on measurements `predictive_age` samples old: prediction over that many
        /// samples included.
        pub predictive: Percentiles,
        pub predictive_age: u32,
    }

    fn fam(f: Family) -> FamilyId {
        match f {
            Family::Dd => FamilyId::Dd,
            Family::Iod => FamilyId::Iod,
        }
    }

    /// Time `steps` controller steps (f64 and f32) and `clarabel_steps` Clarabel solves on
    /// states drawn from `a` (seed `seed`; 10 % boundary-near). Chooses the robot capacity
    /// (5, 2, 16, 51) when the design fits, else the default (8, 4, 16, 64).
    pub fn run(
        a: &DesignArtifact,
        steps: usize,
        clarabel_steps: usize,
        seed: u64,
    ) -> Result<OnlineBenchReport, CoreLoadError> {
        let fits_robot = a.model.vertices[0].phi.nrows() <= 5
            && a.model.vertices[0].g.ncols() <= 2
            && a.model.vertices.len() <= 16
            && a.dd.len() <= 51
            && a.iod.len() <= 51;
        if fits_robot {
            run_cap::<5, 2, 16, 51>(
                a,
                steps,
                clarabel_steps,
                seed,
                "robot (NX 5, NU 2, NV 16, NS 51)",
            )
        } else {
            run_cap::<8, 4, 16, 64>(
                a,
                steps,
                clarabel_steps,
                seed,
                "default (NX 8, NU 4, NV 16, NS 64)",
            )
        }
    }

    struct Timed {
        ns: Vec<u64>,
        targets: Vec<Option<(Family, usize, bool, f64)>>,
    }

    fn time_controller<
        T: Float,
        const NX: usize,
        const NU: usize,
        const NV: usize,
        const NS: usize,
    >(
        d: &CoreDesign<T, NX, NU, NV, NS>,
        xs: &[Vec<T>],
        settings: ControllerSettings<T>,
        age: u32,
    ) -> Result<Timed, CoreLoadError> {
        let mut ctl = Controller::<T, NX, NU, NV>::new(d, settings)
            .map_err(|e| CoreLoadError::Invalid(e.to_string()))?;
        let mut ns = Vec::with_capacity(xs.len());
        let mut targets = Vec::with_capacity(xs.len());
        // warm-up
        for (t, x) in xs.iter().take(200).enumerate() {
            let meas = Measurement::new(t as u32, x)
                .map_err(|e| CoreLoadError::Invalid(format!("{e:?}")))?;
            std::hint::black_box(ctl.step(d, t as u32, Some(meas)));
        }
        for (q, x) in xs.iter().enumerate() {
            let t = (q + 1000) as u32;
            let meas = Measurement::new(t - age, x)
                .map_err(|e| CoreLoadError::Invalid(format!("{e:?}")))?;
            let t0 = Instant::now();
            let out = ctl.step(d, t, Some(meas));
            let dt = t0.elapsed().as_nanos() as u64;
            std::hint::black_box(&out);
            ns.push(dt);
            targets.push(out.socp.map(|s| {
                (
                    s.target.family,
                    s.target.index,
                    s.status == SocpStatus::Solved,
                    s.s,
                )
            }));
        }
        Ok(Timed { ns, targets })
    }

    fn run_cap<const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
        a: &DesignArtifact,
        steps: usize,
        clarabel_steps: usize,
        seed: u64,
        capacity: &'static str,
    ) -> Result<OnlineBenchReport, CoreLoadError> {
        let d64: Box<CoreDesign<f64, NX, NU, NV, NS>> = load_core(a)?;
        let d32: Box<CoreDesign<f32, NX, NU, NV, NS>> = load_core(a)?;
        let inst = draw_instances(a, steps.max(1), 0.1, seed);
        let xs64: Vec<Vec<f64>> = inst.iter().map(|i| i.x.clone()).collect();
        let xs32: Vec<Vec<f32>> = inst
            .iter()
            .map(|i| i.x.iter().map(|v| *v as f32).collect())
            .collect();
        let t64 = time_controller(&*d64, &xs64, ControllerSettings::default(), 0)?;
        let t32 = time_controller(&*d32, &xs32, ControllerSettings::default(), 0)?;
        let predictive_age = d64.mati.saturating_sub(1);
        let pred = ControllerSettings::default()
            .compensation(netmpc_core::predict::Compensation::Predict)
            .prediction(
                netmpc_core::predict::PredictionSettings::default()
                    .delivery(netmpc_core::predict::Delivery::Playback(0)),
            );
        let tp = time_controller(&*d64, &xs64, pred, predictive_age)?;
        // lookup + SOCP only, with the paper's selection (IOD first), design radii
        let mut solver = OnlineSolver::<f64, NX, NU, NV>::default();
        let mut socp_ns = Vec::with_capacity(xs64.len());
        let (mut iters_sum, mut iters_max, mut solves, mut fallbacks) =
            (0u64, 0u32, 0usize, 0usize);
        for x in &xs64 {
            let t0 = Instant::now();
            let sel = match find_set(&*d64, Family::Iod, x) {
                Membership::In(i) => Some((Family::Iod, i)),
                Membership::Outside => find_set(&*d64, Family::Dd, x)
                    .index()
                    .map(|i| (Family::Dd, i)),
            };
            let sol = match sel {
                Some((f, i)) if i > 0 => {
                    Some(solver.solve(&*d64, &OnlineProblem::new(f, i - 1, x)))
                }
                _ => None,
            };
            socp_ns.push(t0.elapsed().as_nanos() as u64);
            if let Some(s) = std::hint::black_box(sol) {
                solves += 1;
                iters_sum += s.iterations as u64;
                iters_max = iters_max.max(s.iterations);
                if s.status != SocpStatus::Solved {
                    fallbacks += 1;
                }
            }
        }
        // Clarabel on the controller's SOCPs (update_b + solve)
        let mut refs: HashMap<(FamilyId, usize), ReferenceSocp> = HashMap::new();
        let mut cl_ns = Vec::new();
        let (mut gap, mut compared, mut not_solved) = (0.0f64, 0usize, 0usize);
        for (q, tg) in t64.targets.iter().enumerate() {
            if cl_ns.len() >= clarabel_steps {
                break;
            }
            let Some((f, k, solved, s_core)) = *tg else {
                continue;
            };
            let x = &xs64[q];
            let key = (fam(f), k);
            if let std::collections::hash_map::Entry::Vacant(e) = refs.entry(key) {
                let r = ReferenceSocp::new(a, key.0, k, Some(1.0), x)
                    .map_err(CoreLoadError::Invalid)?;
                e.insert(r);
            }
            let r = refs.get_mut(&key).expect("inserted");
            let t0 = Instant::now();
            let rs = r.solve_at(x);
            cl_ns.push(t0.elapsed().as_nanos() as u64);
            if !matches!(rs.status, clarabel::solver::SolverStatus::Solved) {
                not_solved += 1;
                continue;
            }
            if solved {
                let (jc, jr) = (s_core * s_core, rs.s * rs.s);
                gap = gap.max((jc - jr).abs() / jr.max(1e-12));
                compared += 1;
            }
        }
        let mut ns64 = t64.ns;
        let mut ns32 = t32.ns;
        let p64 = percentiles(&mut ns64);
        let p32 = percentiles(&mut ns32);
        let mut nsp = tp.ns;
        let ppred = percentiles(&mut nsp);
        let pcl = percentiles(&mut cl_ns);
        let pso = percentiles(&mut socp_ns);
        Ok(OnlineBenchReport {
            p50_ns: p64.p50_ns,
            p99_ns: p64.p99_ns,
            max_ns: p64.max_ns,
            clarabel_p50_ns: pcl.p50_ns,
            clarabel_p99_ns: pcl.p99_ns,
            max_objective_gap: gap,
            controller_state_bytes: Controller::<f64, NX, NU, NV>::state_bytes(),
            step: "netmpc_core::controller::Controller::step (arrival, lookup, selection, SOCP, certification, buffer)",
            capacity,
            steps: ns64.len(),
            seed,
            mean_ns: p64.mean_ns,
            f32: p32,
            socp_only: pso,
            clarabel: pcl,
            clarabel_mode: "update_b + solve on one prebuilt solver per target set (presolve off, tol 1e-9); setup not timed",
            clarabel_ratio_p50: pcl.p50_ns as f64 / p64.p50_ns.max(1) as f64,
            clarabel_ratio_p99: pcl.p99_ns as f64 / p64.p99_ns.max(1) as f64,
            compared,
            clarabel_not_solved: not_solved,
            socp_solves: solves,
            socp_fallbacks: fallbacks,
            mean_newton_iterations: iters_sum as f64 / solves.max(1) as f64,
            max_newton_iterations: iters_max,
            controller_state_bytes_f32: Controller::<f32, NX, NU, NV>::state_bytes(),
            design_bytes_f64: CoreDesign::<f64, NX, NU, NV, NS>::storage_bytes(),
            design_bytes_f32: CoreDesign::<f32, NX, NU, NV, NS>::storage_bytes(),
            actuator_state_bytes_f64: core::mem::size_of::<Actuator<f64, NU>>(),
            actuator_state_bytes_f32: core::mem::size_of::<Actuator<f32, NU>>(),
            predictive: ppred,
            predictive_age,
        })
    }
}
