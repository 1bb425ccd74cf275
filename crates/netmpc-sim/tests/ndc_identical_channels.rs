//! Two different schemes driven by the same fate tapes and plant seed see identical
//! channel realisations: the same measurement age at every sample, the same fate for a
//! command sent at the same tick, and the same initial state (the property
//! `netmpc compare` relies on).
use nalgebra::DMatrix;
use netmpc_design::model::{InputSet, Vertex};
use netmpc_sim::channel::{ChannelSpec, DelayDist, DelaySpec, Link, LinkModel, LossSpec};
use netmpc_sim::engine::{Engine, EngineConfig, Scheme, StepRecord};
use netmpc_sim::ndc::tape::{FateTape, TapeChannel};
use netmpc_sim::ndc::{NdcActuatorRole, NdcControllerRole, NdcDesign, NdcSensorRole, NdcSettings};
use netmpc_sim::plant::polytopic::AdversarySets;
use netmpc_sim::plant::{AlphaPolicy, PolytopicPlant};
use netmpc_sim::simple_roles::{SimpleActuator, SimpleController, SimpleSensor};
use std::sync::Arc;

fn vertices() -> Vec<Vertex> {
    [0.8, 1.2]
        .iter()
        .map(|k| Vertex {
            phi: DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]),
            g: DMatrix::from_row_slice(2, 1, &[0.005 * k, 0.1 * k]),
        })
        .collect()
}

fn lossy(max: u32, p: f64) -> ChannelSpec {
    ChannelSpec {
        base: Link::Model(LinkModel {
            delay: DelaySpec {
                dist: DelayDist::Uniform { min: 0, max },
                hold: 1,
            },
            loss: LossSpec::Bernoulli { p },
            duplicate: 0.05,
        }),
        windows: vec![],
    }
}

struct Obs {
    tau_sc: Vec<i64>,
    x0: Vec<f64>,
    sent: Vec<bool>,
    tau_ca: Vec<i64>,
}

fn run(scheme: Scheme, sc: &Arc<FateTape>, ca: &Arc<FateTape>, steps: u64) -> Obs {
    let plant = PolytopicPlant::new(
        vertices(),
        &[1.0, -0.5],
        AlphaPolicy::RandomSimplex,
        AdversarySets::default(),
        11,
    )
    .unwrap();
    let cfg = EngineConfig {
        steps,
        sampling_time: 0.1,
        input_set: InputSet::Box { u_max: vec![1.0] },
        escape_sets: vec![],
        data_loss_age: 9,
        seed: 3,
    };
    let mut e = Engine::new(
        cfg,
        scheme,
        Box::new(plant),
        Box::new(TapeChannel::new(sc.clone())),
        Box::new(TapeChannel::new(ca.clone())),
    )
    .unwrap();
    let mut o = Obs {
        tau_sc: vec![],
        x0: vec![],
        sent: vec![],
        tau_ca: vec![],
    };
    e.run(&mut |r: &StepRecord| {
        if r.t == 0 {
            o.x0 = r.x.to_vec();
        }
        o.tau_sc.push(r.tau_sc);
        o.sent.push(r.tx_bits > 0);
        o.tau_ca.push(r.tau_ca);
    });
    o
}

#[test]
fn identical_realisations_across_schemes() {
    let steps = 400;
    let sc = Arc::new(FateTape::draw(lossy(6, 0.2), 101, steps));
    let ca = Arc::new(FateTape::draw(lossy(2, 0.1), 202, steps));
    assert!(
        sc.fates.iter().any(|f| f.delay.is_none()),
        "no loss drawn: vacuous"
    );
    let d = NdcDesign::from_vertices(
        &vertices(),
        &InputSet::Box { u_max: vec![1.0] },
        NdcSettings::default(),
    )
    .unwrap();
    let ndc = Scheme {
        name: "mpc-ndc".into(),
        sensor: Box::new(NdcSensorRole),
        actuator: Box::new(NdcActuatorRole::for_design(&d)),
        controller: Box::new(NdcControllerRole::new(d).unwrap()),
    };
    let simple = Scheme {
        name: "simple".into(),
        sensor: Box::new(SimpleSensor),
        actuator: Box::new(SimpleActuator::new(1)),
        controller: Box::new(SimpleController::new(vec![-3.0, -2.5], 2, 1)),
    };
    let a = run(ndc, &sc, &ca, steps);
    let b = run(simple, &sc, &ca, steps);
    assert_eq!(a.x0, b.x0);
    // The sensor sends every sample in both schemes: identical ages.
    assert_eq!(a.tau_sc, b.tau_sc);
    // Commands: the newest-command age differs only where one scheme did not send; when
    // both sent at every tick up to t, the ages agree.
    let first_sent = a
        .sent
        .iter()
        .zip(&b.sent)
        .position(|(x, y)| *x && *y)
        .unwrap();
    let all_from: usize = (first_sent..steps as usize)
        .take_while(|&t| a.sent[t] && b.sent[t])
        .count();
    assert!(
        all_from > 50,
        "schemes did not both send for long: {all_from}"
    );
    assert_eq!(
        a.tau_ca[first_sent..first_sent + all_from],
        b.tau_ca[first_sent..first_sent + all_from]
    );
    // And the delays really vary (the check is not vacuous).
    assert!(
        a.tau_sc
            .iter()
            .collect::<std::collections::BTreeSet<_>>()
            .len()
            > 3
    );
}
