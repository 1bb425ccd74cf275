//! Sequences keep growing when a coordinate saturates X_op (docs/theory.md §13, "Growth and
//! saturated directions"): a double integrator whose velocity bound is reached after a few
//! steps, while the position extent can still grow by about `T_c v_max` per step.
use netmpc_design::artifact::ClaimStatus;
use netmpc_design::model_file::parse_model;
use netmpc_design::synth::{design, DesignSettings};

const MODEL: &str = r#"
name = "saturating-double-integrator"
sampling_time = 0.1
u_max = [1.0]
x_max = [10.0, 0.2]
[[vertex]]
phi = [[1.0, 0.1], [0.0, 1.0]]
g = [[0.005], [0.1]]
[[vertex]]
phi = [[1.0, 0.1], [0.0, 0.95]]
g = [[0.004], [0.08]]
[network]
mati = 4
tau_c_max = 1
[design]
horizon = 24
cover = [[1.0, 0.0]]
"#;

#[test]
fn sequences_grow_past_a_saturated_coordinate_and_verify() {
    let m = parse_model(MODEL, "sat.toml").unwrap();
    let out = design(&m, &DesignSettings::default(), &|_| {}).expect("design");
    for f in &out.summary.families {
        // The velocity coordinate touches its bound, and the summary names it (the
        // unnamed second state is `x1`) with its `x_max` entry ...
        assert!(
            f.frozen_at_end >= 1,
            "{:?}: no coordinate saturated",
            f.family
        );
        assert_eq!(f.frozen_names.len(), f.frozen_at_end);
        assert!(
            f.frozen_names.iter().any(|s| s == "x1 (x_max[1] = 0.2)"),
            "{:?}",
            f.frozen_names
        );
        // ... and still (almost) every step enlarges the set.
        assert_eq!(f.growth.len(), 24);
        assert!(
            f.growing_steps >= 22,
            "{:?}: only {} of 24 steps grow: {:?} ({:?})",
            f.family,
            f.growing_steps,
            f.growth,
            f.growth_end
        );
        assert!(f.growth.iter().all(|g| *g >= 0.0));
    }
    // The sets are nested and verified by the solver-free certificate.
    let violated: Vec<_> = out
        .artifact
        .claims
        .iter()
        .filter(|c| c.status == ClaimStatus::Violated)
        .map(|c| c.name.clone())
        .collect();
    assert!(violated.is_empty(), "violated: {violated:?}");
    // Coverage: the closed form 1/sqrt(x' P_N x) of each family's last set.
    let c = &out.summary.coverage[0];
    for (k, f) in [&out.artifact.dd, &out.artifact.iod].iter().enumerate() {
        let p = f.sets.last().unwrap();
        let t = 1.0 / p[(0, 0)].sqrt();
        assert!((c.t[k] - t).abs() <= 1e-12 * t, "{} vs {t}", c.t[k]);
    }
}
