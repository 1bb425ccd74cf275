//! NCS-MPC roles in the closed loop, on a real design fixture (Kothare's antenna, written
//! by `netmpc design examples/textbook/kothare_antenna.toml`).
use netmpc_design::artifact::DesignArtifact;
use netmpc_sim::ncs_roles::NcsOptions;
use netmpc_sim::run::run_ncs;
use netmpc_sim::scenario::{parse_scenario, Precision};
use std::path::Path;

fn design() -> DesignArtifact {
    DesignArtifact::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/kothare.json"))
        .unwrap()
}

fn scenario(extra: &str) -> netmpc_sim::scenario::Scenario {
    let text = format!(
        "duration = 10.0\nseed = 4\n[plant]\nkind = \"polytopic\"\nalpha = \"adversarial\"\ninitial_state = {{ boundary = \"either\", scale = 0.99 }}\n{extra}"
    );
    parse_scenario(&text, "test.toml", Path::new(".")).unwrap()
}

#[test]
fn ideal_network_adversarial_alpha_no_violation_no_escape() {
    let d = design();
    let sc = scenario("");
    // Both schemes: on an ideal network the predictive controller's age is 0, so it
    // computes exactly the paper's certified commands.
    for (seed, opts) in (0..40).flat_map(|s| [(s, NcsOptions::paper()), (s, NcsOptions::default())])
    {
        let s = run_ncs(&d, &sc, seed, opts, None).unwrap().summary;
        assert_eq!(s.steps, 100);
        assert_eq!(s.input_violations, 0, "seed {seed}");
        assert_eq!(s.escapes, 0, "seed {seed}");
        assert!(s.max_input_ratio <= 1.0 + 1e-9);
        assert_eq!(s.data_loss_steps, 0);
        assert!(s.final_state_norm < s.max_state_norm);
        // 96-bit payload (stamp + one f32 value) plus a header with the sequence: 128 bit.
        assert_eq!(s.bits_per_step, 128.0);
    }
}

#[test]
fn same_seed_same_run_and_f32_core_works() {
    let d = design();
    let sc = scenario("[channel.sc]\ndelay = { dist = \"uniform\", min = 0, max = 3 }\n");
    let a = run_ncs(&d, &sc, 9, NcsOptions::default(), None)
        .unwrap()
        .summary;
    let b = run_ncs(&d, &sc, 9, NcsOptions::default(), None)
        .unwrap()
        .summary;
    assert_eq!(
        (a.iae, a.escapes, a.uncertified_steps),
        (b.iae, b.escapes, b.uncertified_steps)
    );
    assert_eq!(a.controller_branches, b.controller_branches);
    // f32 core on the ideal network: same guarantees, nearly the same trajectory.
    let ideal = scenario("");
    let a = run_ncs(&d, &ideal, 9, NcsOptions::default(), None)
        .unwrap()
        .summary;
    let f = run_ncs(
        &d,
        &ideal,
        9,
        NcsOptions {
            precision: Precision::F32,
            ..Default::default()
        },
        None,
    )
    .unwrap()
    .summary;
    assert_eq!(f.input_violations, 0);
    assert_eq!(f.escapes, 0);
    assert!(
        (f.iae - a.iae).abs() < 0.05 * a.iae.max(1e-3),
        "{} vs {}",
        f.iae,
        a.iae
    );
}

#[test]
fn beyond_bounds_runs_complete_and_count() {
    let d = design();
    let sc = scenario(
        "[channel.sc]\ndelay = { dist = \"uniform\", min = 0, max = 30, hold = 10 }\nloss = { kind = \"bernoulli\", p = 0.3 }\nduplicate = 0.2\n[channel.ca]\ndelay = { dist = \"uniform\", min = 0, max = 8 }\nloss = { kind = \"bernoulli\", p = 0.3 }\n",
    );
    let mut total_loss = 0;
    let mut total_unc = 0;
    for seed in 0..10 {
        let s = run_ncs(&d, &sc, seed, NcsOptions::default(), None)
            .unwrap()
            .summary;
        assert_eq!(s.steps, 100);
        assert_eq!(s.input_violations, 0, "the core always projects into U");
        total_loss += s.data_loss_steps;
        total_unc += s.uncertified_steps;
    }
    assert!(total_loss > 0 && total_unc > 0);
}

#[test]
fn outputs_are_written() {
    let d = design();
    let sc = scenario("");
    let dir = std::env::temp_dir().join(format!("netmpc-sim-out-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = run_ncs(&d, &sc, 1, NcsOptions::default(), Some(&dir)).unwrap();
    let text = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        netmpc_sim::output::trace_header(2, 1)
    );
    assert_eq!(lines.count() as u64, out.summary.steps);
    // The first state of the trace is the initial state on the boundary of 0.99 T_N.
    let first: Vec<f64> = text
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .skip(2)
        .take(2)
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(first, out.initial_state);
    std::fs::remove_dir_all(&dir).ok();
}
