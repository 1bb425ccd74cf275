//! The dual active-set QP solver (`ndc::active_set`) against Clarabel and closed forms:
//! robot NDC QPs from a closed-loop trajectory and from random states of the operating
//! region, and property tests on random dense box QPs.
use nalgebra::{DMatrix, DVector};
use netmpc_design::model::Model;
use netmpc_design::model_file::load_model;
use netmpc_sim::channel::{ChannelSpec, DelayDist, DelaySpec, Link, LinkModel, LossSpec};
use netmpc_sim::engine::{Engine, EngineConfig, Scheme, StepRecord};
use netmpc_sim::ndc::tape::{FateTape, TapeChannel};
use netmpc_sim::ndc::{
    BoxQp, NdcActuatorRole, NdcControllerRole, NdcDesign, NdcSensorRole, NdcSettings, QpMethod,
    QpSettings, QpStatus,
};
use netmpc_sim::plant::{ReferenceProfile, RobotPlant};
use proptest::prelude::*;
use std::path::Path;
use std::sync::Arc;

fn robot() -> Model {
    load_model(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/robot/robot.toml"))
        .expect("robot model")
}

const E0: [f64; 5] = [0.5, 0.3, 0.0, std::f64::consts::FRAC_PI_3, 0.0];

fn link(delay: u32) -> ChannelSpec {
    let mut lm = LinkModel::ideal();
    lm.delay = DelaySpec {
        dist: DelayDist::Fixed(delay),
        hold: 1,
    };
    lm.loss = LossSpec::None;
    ChannelSpec {
        base: Link::Model(lm),
        windows: vec![],
    }
}

/// True states of a 20 s NDC closed loop on the nonlinear robot (delays 5 up, 3 down).
fn trajectory(m: &Model, d: &NdcDesign) -> Vec<Vec<f64>> {
    let steps = (20.0 / m.sampling_time).round() as u64;
    let plant = RobotPlant::new(
        m.robot.clone().unwrap(),
        m.x_max.clone(),
        ReferenceProfile::Constant { omega: 0.2 },
        m.sampling_time,
        4,
        &E0,
        false,
    )
    .unwrap();
    let scheme = Scheme {
        name: "mpc-ndc".into(),
        sensor: Box::new(NdcSensorRole),
        actuator: Box::new(NdcActuatorRole::for_design(d)),
        controller: Box::new(NdcControllerRole::new(d.clone()).unwrap()),
    };
    let cfg = EngineConfig {
        steps,
        sampling_time: m.sampling_time,
        input_set: m.input.clone(),
        escape_sets: vec![],
        data_loss_age: m.network.mati - m.network.tau_c_max,
        seed: 0,
    };
    let sc = TapeChannel::new(Arc::new(FateTape::draw(link(5), 1, steps)));
    let ca = TapeChannel::new(Arc::new(FateTape::draw(link(3), 2, steps)));
    let mut e = Engine::new(cfg, scheme, Box::new(plant), Box::new(sc), Box::new(ca)).unwrap();
    let mut xs = Vec::new();
    e.run(&mut |r: &StepRecord| xs.push(r.x.to_vec()));
    xs
}

fn clarabel(h: &DMatrix<f64>, ubar: &[f64]) -> BoxQp {
    BoxQp::new(
        h,
        ubar,
        QpSettings {
            method: QpMethod::Clarabel,
            tol: 1e-10,
            max_iter: 200,
        },
    )
    .unwrap()
}

/// The previous solution shifted by one element of `m` scalars, zero-padded (the
/// controller's warm start).
fn shift(prev: &[f64], m: usize, out: &mut [f64]) {
    let d = prev.len();
    out[..d - m].copy_from_slice(&prev[m..]);
    out[d - m..].iter_mut().for_each(|v| *v = 0.0);
}

/// Robot NDC QPs at the states of a closed-loop trajectory and at random states of the
/// operating region: objective within 1e-7 (relative) of Clarabel's and never worse,
/// box to 1e-12, KKT residual below 1e-9, warm and cold start give the same optimum.
#[test]
fn robot_qps_agree_with_clarabel() {
    let m = robot();
    let d = NdcDesign::from_vertices(&m.vertices, &m.input, NdcSettings::default()).unwrap();
    let dim = d.qp.dim();
    let mut states = trajectory(&m, &d);
    let n_traj = states.len();
    // Random states in the operating region (a deterministic LCG).
    let mut s = 7u64;
    let mut r = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let half = [0.6, 0.4, 0.5, 1.2, 1.0];
    for _ in 0..300 {
        states.push(half.iter().map(|h| h * r()).collect());
    }
    let mut cl = clarabel(&d.qp.h, &d.qp.ubar);
    let mut asq = BoxQp::new(&d.qp.h, &d.qp.ubar, QpSettings::default()).unwrap();
    assert_eq!(asq.settings().method, QpMethod::ActiveSet);
    let mut g = vec![0.0; dim];
    let (mut uc, mut uw, mut u0, mut prev) = (
        vec![0.0; dim],
        vec![0.0; dim],
        vec![0.0; dim],
        vec![0.0; dim],
    );
    let (mut active_qps, mut worst_rel, mut warm_iters, mut cold_iters) = (0, 0.0f64, 0, 0);
    for (k, x0) in states.iter().enumerate() {
        d.qp.linear_term(x0, &mut g);
        assert_eq!(cl.solve(&g, &mut uc).status, QpStatus::Solved);
        shift(&prev, 2, &mut uw);
        let ow = asq.solve(&g, &mut uw);
        assert_eq!(ow.status, QpStatus::Solved);
        u0.iter_mut().for_each(|v| *v = 0.0);
        let oc = asq.solve(&g, &mut u0);
        assert_eq!(oc.status, QpStatus::Solved);
        if k < n_traj {
            warm_iters += ow.iterations;
            cold_iters += oc.iterations;
        }
        prev.copy_from_slice(&uw);
        let (jw, jc) = (d.qp.cost(x0, &uw), d.qp.cost(x0, &uc));
        let rel = (jw - jc).abs() / jc.abs().max(1e-300);
        worst_rel = worst_rel.max(rel);
        assert!(rel <= 1e-7, "x0 {x0:?}: {jw} vs clarabel {jc}");
        assert!(jw <= jc + 1e-12 * jc.abs().max(1e-12), "{jw} > {jc}");
        for i in 0..dim {
            assert!(uw[i].abs() <= d.qp.ubar[i] + 1e-12);
            assert!((uw[i] - u0[i]).abs() <= 1e-10, "warm vs cold at {i}");
        }
        assert!(asq.kkt_residual(&g, &uw) <= 1e-9);
        if uw.iter().any(|v| (v.abs() - 0.5).abs() < 1e-12) {
            active_qps += 1;
        }
    }
    assert!(
        active_qps > 100,
        "only {active_qps} QPs with an active bound"
    );
    eprintln!(
        "{} QPs, {active_qps} with active bounds, worst relative objective gap {worst_rel:.2e}, \
         iterations on the {n_traj} trajectory QPs: warm {warm_iters}, cold {cold_iters}",
        states.len()
    );
    assert!(warm_iters <= cold_iters);
}

fn spd(n: usize, entries: &[f64]) -> DMatrix<f64> {
    let m = DMatrix::from_row_slice(n, n, &entries[..n * n]);
    &m * m.transpose() + DMatrix::identity(n, n) * 0.1
}

fn grad(h: &DMatrix<f64>, g: &[f64], u: &[f64]) -> DVector<f64> {
    h * DVector::from_column_slice(u) + DVector::from_column_slice(g)
}

fn active_set(h: &DMatrix<f64>, ubar: &[f64]) -> BoxQp {
    BoxQp::new(h, ubar, QpSettings::default()).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Random dense SPD `H`, random `g` and box: the objective matches Clarabel's, the
    /// KKT residual vanishes, warm start (from a random point) and cold start agree.
    #[test]
    fn random_box_qps_match_clarabel(
        n in 1usize..=12,
        entries in prop::collection::vec(-1.0f64..1.0, 144),
        g in prop::collection::vec(-5.0f64..5.0, 12),
        ubar in prop::collection::vec(0.0f64..2.0, 12),
        start in prop::collection::vec(-3.0f64..3.0, 12),
    ) {
        let h = spd(n, &entries);
        let (g, ubar) = (&g[..n], &ubar[..n]);
        let mut a = active_set(&h, ubar);
        let mut c = clarabel(&h, ubar);
        let mut uc = vec![0.0; n];
        prop_assert_eq!(c.solve(g, &mut uc).status, QpStatus::Solved);
        let mut cold = vec![0.0; n];
        prop_assert_eq!(a.solve(g, &mut cold).status, QpStatus::Solved);
        // Warm start from a random point clamped into the box (some entries on bounds).
        let mut warm: Vec<f64> = (0..n).map(|i| start[i].clamp(-ubar[i], ubar[i])).collect();
        prop_assert_eq!(a.solve(g, &mut warm).status, QpStatus::Solved);
        let (ja, jc) = (a.objective(g, &cold), c.objective(g, &uc));
        prop_assert!(ja <= jc + 1e-9 * (1.0 + jc.abs()), "{} vs {}", ja, jc);
        prop_assert!((ja - jc).abs() <= 1e-7 * (1.0 + jc.abs()), "{} vs {}", ja, jc);
        prop_assert!(a.kkt_residual(g, &cold) <= 1e-9);
        for i in 0..n {
            prop_assert!(cold[i].abs() <= ubar[i]);
            prop_assert!((cold[i] - warm[i]).abs() <= 1e-9, "warm vs cold {}", i);
        }
    }

    /// Diagonal `H`: the optimum is the clamp of the unconstrained one.
    #[test]
    fn diagonal_is_the_clamp(
        diag in prop::collection::vec(0.01f64..10.0, 1..20),
        seed_g in prop::collection::vec(-10.0f64..10.0, 20),
        ubar in prop::collection::vec(0.0f64..2.0, 20),
    ) {
        let n = diag.len();
        let h = DMatrix::from_diagonal(&DVector::from_vec(diag.clone()));
        let mut a = active_set(&h, &ubar[..n]);
        let mut u = vec![0.0; n];
        prop_assert_eq!(a.solve(&seed_g[..n], &mut u).status, QpStatus::Solved);
        for i in 0..n {
            let want = (-seed_g[i] / diag[i]).clamp(-ubar[i], ubar[i]);
            prop_assert!((u[i] - want).abs() <= 1e-12 * (1.0 + want.abs()), "{} vs {}", u[i], want);
        }
    }

    /// Degenerate boxes: huge bounds give the unconstrained optimum (none active); a
    /// huge linear term drives every variable of a diagonally dominant `H` to the bound
    /// of sign `-sign(g)` (all active); both from cold and from an all-active warm start.
    #[test]
    fn none_and_all_active(
        n in 1usize..=12,
        entries in prop::collection::vec(-1.0f64..1.0, 144),
        g in prop::collection::vec(-1.0f64..1.0, 12),
    ) {
        let h = spd(n, &entries);
        let g = &g[..n];
        let huge = vec![1e8; n];
        let mut a = active_set(&h, &huge);
        let free = h.clone().cholesky().unwrap().solve(&(-DVector::from_column_slice(g)));
        for start in [vec![0.0; n], huge.clone()] {
            let mut u = start;
            prop_assert_eq!(a.solve(g, &mut u).status, QpStatus::Solved);
            for i in 0..n {
                prop_assert!((u[i] - free[i]).abs() <= 1e-9 * (1.0 + free[i].abs()));
            }
        }
        // All active: H diagonally dominant, g_i of magnitude >= 1e3 * sum_j |H_ij|.
        let hd = DMatrix::from_fn(n, n, |i, j| if i == j { n as f64 + 1.0 } else { 0.5 * entries[i * n + j] });
        let hd = (&hd + hd.transpose()) * 0.5;
        let big: Vec<f64> = g.iter().map(|v| if *v >= 0.0 { 1e4 } else { -1e4 }).collect();
        let ubar = vec![1.0; n];
        let mut a = active_set(&hd, &ubar);
        for start in [vec![0.0; n], vec![1.0; n], vec![-1.0; n]] {
            let mut u = start;
            prop_assert_eq!(a.solve(&big, &mut u).status, QpStatus::Solved);
            for i in 0..n {
                prop_assert_eq!(u[i], -big[i].signum());
            }
            prop_assert!(grad(&hd, &big, &u).iter().zip(&u).all(|(gi, ui)| gi * ui <= 0.0));
        }
    }
}

/// Through the controller (its shifted-sequence warm start), on the nominal robot model
/// from the paper's initial error: every solve ends `Solved`, and once the working set
/// settles each sample needs exactly one iteration.
#[test]
fn controller_warm_start_needs_one_iteration_in_steady_state() {
    use netmpc_sim::ndc::NdcController;
    let m = robot();
    let d = NdcDesign::from_vertices(&m.vertices, &m.input, NdcSettings::default()).unwrap();
    let model = d.model.clone();
    let mut c = NdcController::new(d).unwrap();
    let (mut x, mut tmp) = (E0.to_vec(), vec![0.0; 5]);
    let mut iters = Vec::new();
    for t in 0..400u64 {
        c.offer(t, t, &x);
        let o = c.compute(t).unwrap();
        assert_eq!(o.status, QpStatus::Solved, "t = {t}");
        iters.push(o.iterations);
        let u = c.sequence().0[..2].to_vec();
        model.step(&mut x, &u, &mut tmp);
    }
    assert!(
        iters[0] > 1,
        "the cold first solve should change the working set"
    );
    assert!(iters[200..].iter().all(|&i| i == 1), "{:?}", &iters[200..]);
    assert_eq!(c.stats().infeasible_solves, 0);
}
