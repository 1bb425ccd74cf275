//! Shared by the prediction-bound tests: a [`Model`] for an artifact's plant, and the
//! analytic design with its prediction-error bound attached.
#![allow(dead_code)] // not every test file uses every helper
use netmpc_design::artifact::DesignArtifact;
use netmpc_design::certify::{analytic::analytic_design, certify, CertifySettings};
use netmpc_design::model::{
    CostWeights, DesignOptions, IncrementModel, Model, Network, SequenceOptions, SolverTolerances,
};
use netmpc_design::synth::prediction::{attach, prediction_bound};
use netmpc_design::synth::scaling::Scaled;

pub fn settings() -> CertifySettings {
    CertifySettings::default()
        .with_samples(200)
        .with_sim_steps(50)
}

/// The plant of an artifact as a [`Model`] (the design options are irrelevant here).
pub fn model_of(a: &DesignArtifact) -> Model {
    let seq = SequenceOptions {
        increment_model: IncrementModel::Global,
        delay_budget: None,
    };
    let n = a.model.x_max.len();
    let m = a.model.vertices[0].g.ncols();
    Model {
        name: a.model.name.clone(),
        sampling_time: a.model.sampling_time,
        vertices: a.model.vertices.clone(),
        input: a.model.input.clone(),
        x_max: a.model.x_max.clone(),
        network: Network {
            mati: a.model.network.mati,
            tau_c_max: a.model.network.tau_c_max,
            tau_max: Some(a.tau_max),
        },
        options: DesignOptions {
            horizon: a.dd.sets.len() - 1,
            dd: seq.clone(),
            iod: seq,
            cost: CostWeights {
                qc: vec![1.0; n],
                rc: vec![1.0; m],
            },
            state_scaling: a.model.state_scaling.clone(),
            solver: SolverTolerances::default(),
            cover: Vec::new(),
            performance: None,
            window: None,
        },
        robot: None,
        signals: a.model.signals.clone(),
        continuous: None,
    }
}

/// Compute and attach the bound to `a`, then refill its claims.
pub fn with_bound(mut a: DesignArtifact) -> DesignArtifact {
    let model = model_of(&a);
    let b = prediction_bound(&model, &Scaled::new(&model))
        .map_err(|e| e.0)
        .expect("prediction SDP");
    attach(&mut a, &b, 1e-9).expect("bound attaches");
    a.claims = certify(&a, &settings()).to_claims();
    a
}

/// The analytic design (`certify::analytic`) with its bound.
pub fn analytic_with_bound() -> DesignArtifact {
    with_bound(analytic_design(4))
}
