//! MPC-NDC on the robot of paper section 5 (examples/robot/robot.toml).
use nalgebra::{DMatrix, DVector};
use netmpc_design::model::{InputSet, Model};
use netmpc_design::model_file::load_model;
use netmpc_sim::channel::{ChannelSpec, DelayDist, DelaySpec, Link, LinkModel, LossSpec};
use netmpc_sim::engine::{Engine, EngineConfig, Scheme};
use netmpc_sim::ndc::tape::{FateTape, TapeChannel};
use netmpc_sim::ndc::{
    BoxQp, NdcActuatorRole, NdcControllerRole, NdcDesign, NdcSensorRole, NdcSettings, QpMethod,
    QpSettings, QpStatus,
};
use netmpc_sim::plant::{ReferenceProfile, RobotPlant};
use std::path::Path;
use std::sync::Arc;

fn robot() -> Model {
    load_model(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/robot/robot.toml"))
        .expect("robot model")
}

const E0: [f64; 5] = [0.5, 0.3, 0.0, std::f64::consts::FRAC_PI_3, 0.0];

/// With the bounds inactive and `Pf` the DARE solution, the condensed optimum is the
/// infinite-horizon LQ law: `u_k = -K (A - BK)^k x0` (principle of optimality). This
/// checks condensing, DARE and the QP solver against a closed form.
#[test]
fn unconstrained_optimum_is_the_lq_law() {
    let m = robot();
    let input = InputSet::Box {
        u_max: vec![1e6, 1e6],
    };
    let d = NdcDesign::from_vertices(&m.vertices, &input, NdcSettings::default()).unwrap();
    let x0 = [0.05, -0.03, 0.01, 0.02, -0.05];
    let mut g = vec![0.0; d.qp.dim()];
    d.qp.linear_term(&x0, &mut g);
    // Solve H u = -g directly (no solver) and with Clarabel.
    let hu =
        d.qp.h
            .clone()
            .cholesky()
            .unwrap()
            .solve(&(-DVector::from_vec(g.clone())));
    let mut qp = BoxQp::new(
        &d.qp.h,
        &d.qp.ubar,
        QpSettings {
            method: QpMethod::Clarabel,
            tol: 1e-10,
            max_iter: 100,
        },
    )
    .unwrap();
    let mut u = vec![0.0; d.qp.dim()];
    assert_eq!(qp.solve(&g, &mut u).status, QpStatus::Solved);
    let k = &d.dare.k;
    let acl = &d.model.a - &d.model.b * k;
    let mut x = DMatrix::from_column_slice(5, 1, &x0);
    for step in 0..d.settings.horizon {
        let lq = -(k * &x);
        for i in 0..2 {
            let j = step * 2 + i;
            let scale = lq[i].abs().max(1e-3);
            assert!(
                (hu[j] - lq[i]).abs() < 1e-6 * scale.max(1.0),
                "step {step}: {} vs {}",
                hu[j],
                lq[i]
            );
            assert!(
                (u[j] - lq[i]).abs() < 1e-5 * scale.max(1.0),
                "clarabel step {step}: {} vs {}",
                u[j],
                lq[i]
            );
        }
        x = &acl * x;
    }
}

/// FISTA and Clarabel agree on the robot QP at the paper's initial
/// error, where the torque bounds are active.
#[test]
fn fista_and_clarabel_agree_on_the_robot_qp() {
    let m = robot();
    let d = NdcDesign::from_vertices(&m.vertices, &m.input, NdcSettings::default()).unwrap();
    let mut g = vec![0.0; d.qp.dim()];
    let mut f = BoxQp::new(&d.qp.h, &d.qp.ubar, QpSettings::for_method(QpMethod::Fista)).unwrap();
    let mut c = BoxQp::new(
        &d.qp.h,
        &d.qp.ubar,
        QpSettings {
            method: QpMethod::Clarabel,
            tol: 1e-9,
            max_iter: 100,
        },
    )
    .unwrap();
    for scale in [1.0, 0.3, 0.05] {
        let x0: Vec<f64> = E0.iter().map(|v| v * scale).collect();
        d.qp.linear_term(&x0, &mut g);
        let (mut uf, mut uc) = (vec![0.0; d.qp.dim()], vec![0.0; d.qp.dim()]);
        assert_eq!(f.solve(&g, &mut uf).status, QpStatus::Solved);
        assert_eq!(c.solve(&g, &mut uc).status, QpStatus::Solved);
        let (jf, jc) = (d.qp.cost(&x0, &uf), d.qp.cost(&x0, &uc));
        assert!(
            (jf - jc).abs() <= 1e-6 * jc.abs().max(1.0),
            "scale {scale}: {jf} vs {jc}"
        );
        if scale == 1.0 {
            assert!(
                uf.iter().any(|v| (v.abs() - 0.5).abs() < 1e-9),
                "bounds inactive: vacuous"
            );
        }
        assert!(uf.iter().all(|v| v.abs() <= 0.5 + 1e-12));
    }
}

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

fn run_robot(sc_delay: u32, ca_delay: u32, seconds: f64) -> netmpc_sim::output::Summary {
    let m = robot();
    let d = NdcDesign::from_vertices(&m.vertices, &m.input, NdcSettings::default()).unwrap();
    let steps = (seconds / m.sampling_time).round() as u64;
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
    let sc = TapeChannel::new(Arc::new(FateTape::draw(link(sc_delay), 1, steps)));
    let ca = TapeChannel::new(Arc::new(FateTape::draw(link(ca_delay), 2, steps)));
    let scheme = Scheme {
        name: "mpc-ndc".into(),
        sensor: Box::new(NdcSensorRole),
        actuator: Box::new(NdcActuatorRole::for_design(&d)),
        controller: Box::new(NdcControllerRole::new(d).unwrap()),
    };
    let cfg = EngineConfig {
        steps,
        sampling_time: m.sampling_time,
        input_set: m.input.clone(),
        escape_sets: vec![],
        data_loss_age: m.network.mati - m.network.tau_c_max,
        seed: 0,
    };
    let mut e = Engine::new(cfg, scheme, Box::new(plant), Box::new(sc), Box::new(ca)).unwrap();
    e.run(&mut |_| {})
}

/// Closed loop on the nonlinear robot: the tracking error is regulated, inputs stay in
/// U, under no delay and under constant delays (5 samples up, 3 down) that the NDC
/// prediction and the buffering actuator compensate.
#[test]
fn robot_closed_loop_regulates_with_and_without_delay() {
    for (dsc, dca) in [(0, 0), (5, 3)] {
        let s = run_robot(dsc, dca, 20.0);
        assert_eq!(s.input_violations, 0, "delays {dsc}/{dca}");
        let n0 = E0.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(
            s.final_state_norm < 0.05 * n0,
            "delays {dsc}/{dca}: final |e| = {}",
            s.final_state_norm
        );
        assert_eq!(s.infeasible_steps, 0);
    }
}
