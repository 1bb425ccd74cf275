//! The engine's timing and bookkeeping, with the minimal linear scheme of
//! `netmpc_sim::simple_roles` (independent of netmpc-core) on a polytopic plant.
use netmpc_design::matrix::Mat;
use netmpc_design::model::{InputSet, Vertex};
use netmpc_sim::channel::{
    ChannelSpec, DelayDist, DelaySpec, Link, LinkModel, LossSpec, SimChannel,
};
use netmpc_sim::engine::{Engine, EngineConfig, Scheme, StepRecord};
use netmpc_sim::plant::{AlphaPolicy, PolytopicPlant};
use netmpc_sim::simple_roles::{SimpleActuator, SimpleController, SimpleSensor};

fn vertex() -> Vertex {
    Vertex {
        phi: Mat::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]),
        g: Mat::from_row_slice(2, 1, &[0.005, 0.1]),
    }
}

const K: [f64; 2] = [-3.0, -2.5];

fn fixed(d: u32) -> ChannelSpec {
    ChannelSpec {
        base: Link::Model(LinkModel {
            delay: DelaySpec {
                dist: DelayDist::Fixed(d),
                hold: 1,
            },
            loss: LossSpec::None,
            duplicate: 0.0,
        }),
        windows: vec![],
    }
}

fn engine(sc: ChannelSpec, ca: ChannelSpec, steps: u64, u_max: f64) -> Engine {
    let plant = PolytopicPlant::new(
        vec![vertex()],
        &[1.0, 0.0],
        AlphaPolicy::Fixed(0),
        Default::default(),
        0,
    )
    .unwrap();
    let scheme = Scheme {
        name: "linear".into(),
        sensor: Box::new(SimpleSensor),
        controller: Box::new(SimpleController::new(K.to_vec(), 2, 1)),
        actuator: Box::new(SimpleActuator::new(1)),
    };
    let cfg = EngineConfig {
        steps,
        sampling_time: 0.1,
        input_set: InputSet::Box { u_max: vec![u_max] },
        escape_sets: vec![Mat::identity(2, 2) * 0.25], // |x| <= 2
        data_loss_age: 3,
        seed: 0,
    };
    Engine::new(
        cfg,
        scheme,
        Box::new(plant),
        Box::new(SimChannel::new(sc, 1)),
        Box::new(SimChannel::new(ca, 2)),
    )
    .unwrap()
}

/// Closed form of the delayed loop: u(t) = K x(t - d_sc - d_ca) (zero before).
fn reference(d: usize, steps: usize) -> Vec<[f64; 3]> {
    let v = vertex();
    let mut xs = vec![[1.0, 0.0]];
    let mut out = Vec::new();
    for t in 0..steps {
        let u = if t >= d {
            let x = xs[t - d];
            K[0] * x[0] + K[1] * x[1]
        } else {
            0.0
        };
        let x = xs[t];
        out.push([x[0], x[1], u]);
        xs.push([
            v.phi[(0, 0)] * x[0] + v.phi[(0, 1)] * x[1] + v.g[(0, 0)] * u,
            v.phi[(1, 0)] * x[0] + v.phi[(1, 1)] * x[1] + v.g[(1, 0)] * u,
        ]);
    }
    out
}

#[test]
fn delay_zero_acts_in_the_same_sample_and_delays_add() {
    for (dsc, dca) in [(0, 0), (2, 0), (0, 3), (1, 2)] {
        let mut e = engine(fixed(dsc), fixed(dca), 60, 100.0);
        let want = reference((dsc + dca) as usize, 60);
        let mut k = 0;
        let s = e.run(&mut |r: &StepRecord| {
            let w = want[k];
            assert!(
                (r.x[0] - w[0]).abs() < 1e-12 && (r.x[1] - w[1]).abs() < 1e-12,
                "t={} ({dsc},{dca})",
                r.t
            );
            assert!(
                (r.u[0] - w[2]).abs() < 1e-12,
                "u at t={} ({dsc},{dca}): {} vs {}",
                r.t,
                r.u[0],
                w[2]
            );
            // Ages are the fixed delays once the first packet arrived.
            if r.t >= dsc as u64 {
                assert_eq!(r.tau_sc, dsc as i64);
            } else {
                assert_eq!(r.tau_sc, -1);
            }
            if r.t >= (dsc + dca) as u64 {
                assert_eq!(r.tau_ca, dca as i64);
                assert!(!r.feedback_loss);
            } else {
                assert!(r.feedback_loss);
            }
            assert_eq!(r.data_loss, r.tau_sc < 0 || r.tau_sc >= 3);
            k += 1;
        });
        assert_eq!(s.steps, 60);
        assert_eq!(s.feedback_loss_steps, (dsc + dca) as u64);
        assert_eq!(s.data_loss_steps, dsc as u64);
    }
}

#[test]
fn violations_escapes_and_integrals_are_counted() {
    // |u| <= 1 is violated by K x(0) = -3.
    let mut e = engine(fixed(0), fixed(0), 50, 1.0);
    let want = reference(0, 50);
    let mut norms = 0.0;
    let mut viol = 0;
    let mut esc = 0;
    let s = e.run(&mut |r: &StepRecord| {
        norms += 0.1 * (r.x[0] * r.x[0] + r.x[1] * r.x[1]);
        viol += (r.u[0].abs() > 1.0) as u64;
        esc += (0.25 * (r.x[0] * r.x[0] + r.x[1] * r.x[1]) > 1.0) as u64;
    });
    assert!(viol > 0);
    assert_eq!(s.input_violations, viol);
    assert_eq!(s.escapes, esc);
    assert!((s.max_input_ratio - 3.0).abs() < 1e-12);
    assert!((s.ise - norms).abs() < 1e-12);
    assert_eq!(s.uncertified_steps, 50); // the linear scheme certifies nothing
    assert_eq!(s.bits_per_step, 8.0 * 16.0); // stamp + one f64
    assert!(s.final_state_norm < (want[0][0].powi(2)).sqrt());
    assert_eq!(s.controller_branches.get("linear"), Some(&50));
}

#[test]
fn lossy_channel_never_panics_and_counts_losses() {
    let lossy = ChannelSpec {
        base: Link::Model(LinkModel {
            delay: DelaySpec {
                dist: DelayDist::Uniform { min: 0, max: 8 },
                hold: 3,
            },
            loss: LossSpec::Bernoulli { p: 0.5 },
            duplicate: 0.3,
        }),
        windows: vec![],
    };
    let mut e = engine(lossy.clone(), lossy, 2000, 100.0);
    let mut dl = 0;
    let s = e.run(&mut |r: &StepRecord| dl += r.data_loss as u64);
    assert_eq!(s.steps, 2000);
    assert_eq!(s.data_loss_steps, dl);
    assert!(dl > 0);
    assert!(s.feedback_loss_steps > 0);
}
