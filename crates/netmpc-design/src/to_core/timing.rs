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
use netmpc_core::socp::{OnlineProblem, OnlineSolver, SocpSettings};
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
    /// SOCPs that the closed form of the one-vertex round ended without an
    /// interior-point iteration (`netmpc_core::socp::SocpSettings::closed_form`).
    pub closed_form_solves: usize,
    /// [`OnlineBenchReport::socp_only`] with `closed_form = false` (the one-vertex round
    /// iterated, as before 2026-12-22), on the same states.
    pub socp_only_iterative: Percentiles,
    pub mean_newton_iterations_iterative: f64,
    /// Largest relative difference of `J` between the two (accepted results of both).
    pub closed_vs_iterative_gap: f64,
    /// Largest difference of a command entry between the two (accepted results of both):
    /// where the optimum is flat, the iteration's tolerance on `J` leaves `u` uncertain
    /// by about its square root.
    pub closed_vs_iterative_du: f64,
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

fn time_controller<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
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
        let meas =
            Measurement::new(t as u32, x).map_err(|e| CoreLoadError::Invalid(format!("{e:?}")))?;
        std::hint::black_box(ctl.step(d, t as u32, Some(meas)));
    }
    for (q, x) in xs.iter().enumerate() {
        let t = (q + 1000) as u32;
        let meas =
            Measurement::new(t - age, x).map_err(|e| CoreLoadError::Invalid(format!("{e:?}")))?;
        let t0 = Instant::now();
        let out = ctl.step(d, t, Some(meas));
        let dt = t0.elapsed().as_nanos() as u64;
        std::hint::black_box(&out);
        ns.push(dt);
        targets.push(
            out.socp
                .map(|s| (s.target.family, s.target.index, s.status.is_accepted(), s.s)),
        );
    }
    Ok(Timed { ns, targets })
}

/// What [`time_socp`] counted.
struct SocpTally {
    solves: usize,
    fallbacks: usize,
    iters_sum: u64,
    iters_max: u32,
    /// Optimal with 0 iterations: ended by the closed form.
    closed: usize,
    /// `J = s^2` and `u` of each state's accepted solve (`None`: no SOCP, or not
    /// accepted).
    j: Vec<Option<(f64, Vec<f64>)>>,
}

/// Lookup + SOCP only on every state (the paper's selection, IOD first; design radii),
/// timed one by one.
fn time_socp<const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
    d: &CoreDesign<f64, NX, NU, NV, NS>,
    xs: &[Vec<f64>],
    settings: SocpSettings<f64>,
) -> (Vec<u64>, SocpTally) {
    let mut solver = OnlineSolver::<f64, NX, NU, NV>::new(settings);
    let mut ns = Vec::with_capacity(xs.len());
    let mut t = SocpTally {
        solves: 0,
        fallbacks: 0,
        iters_sum: 0,
        iters_max: 0,
        closed: 0,
        j: Vec::with_capacity(xs.len()),
    };
    for x in xs {
        let t0 = Instant::now();
        let sel = match find_set(d, Family::Iod, x) {
            Membership::In(i) => Some((Family::Iod, i)),
            Membership::Outside => find_set(d, Family::Dd, x).index().map(|i| (Family::Dd, i)),
        };
        let sol = match sel {
            Some((f, i)) if i > 0 => Some(solver.solve(d, &OnlineProblem::new(f, i - 1, x))),
            _ => None,
        };
        ns.push(t0.elapsed().as_nanos() as u64);
        let mut j = None;
        if let Some(s) = std::hint::black_box(sol) {
            t.solves += 1;
            t.iters_sum += s.iterations as u64;
            t.iters_max = t.iters_max.max(s.iterations);
            if s.iterations == 0 && s.status.is_optimal() {
                t.closed += 1;
            }
            if s.status.used_fallback() {
                t.fallbacks += 1;
            } else if s.status.is_accepted() {
                j = Some((s.s * s.s, s.u[..d.m()].to_vec()));
            }
        }
        t.j.push(j);
    }
    (ns, t)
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
    // lookup + SOCP only, with the paper's selection (IOD first), design radii; the same
    // states again with the one-vertex round iterated instead of closed
    let (mut socp_ns, so) = time_socp(&*d64, &xs64, SocpSettings::new());
    let (mut socp_it_ns, so_it) = time_socp(&*d64, &xs64, SocpSettings::new().closed_form(false));
    let (mut closed_vs_iterative, mut closed_vs_iterative_du) = (0.0f64, 0.0f64);
    for (a, b) in so.j.iter().zip(&so_it.j) {
        if let (Some((ja, ua)), Some((jb, ub))) = (a, b) {
            closed_vs_iterative = closed_vs_iterative.max((ja - jb).abs() / jb.max(1e-12));
            for (x, y) in ua.iter().zip(ub) {
                closed_vs_iterative_du = closed_vs_iterative_du.max((x - y).abs());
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
            let r =
                ReferenceSocp::new(a, key.0, k, Some(1.0), x).map_err(CoreLoadError::Invalid)?;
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
    let pso_it = percentiles(&mut socp_it_ns);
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
        socp_solves: so.solves,
        socp_fallbacks: so.fallbacks,
        mean_newton_iterations: so.iters_sum as f64 / so.solves.max(1) as f64,
        max_newton_iterations: so.iters_max,
        closed_form_solves: so.closed,
        socp_only_iterative: pso_it,
        mean_newton_iterations_iterative: so_it.iters_sum as f64 / so_it.solves.max(1) as f64,
        closed_vs_iterative_gap: closed_vs_iterative,
        closed_vs_iterative_du,
        controller_state_bytes_f32: Controller::<f32, NX, NU, NV>::state_bytes(),
        design_bytes_f64: CoreDesign::<f64, NX, NU, NV, NS>::storage_bytes(),
        design_bytes_f32: CoreDesign::<f32, NX, NU, NV, NS>::storage_bytes(),
        actuator_state_bytes_f64: core::mem::size_of::<Actuator<f64, NU>>(),
        actuator_state_bytes_f32: core::mem::size_of::<Actuator<f32, NU>>(),
        predictive: ppred,
        predictive_age,
    })
}
