//! The sampling-period hint of a failed terminal law (docs/tuning.md, "Read the error
//! first"; `synth::tc_probe`): the error re-runs the failed test at `T_c / 2` and `2 T_c`
//! (the network bounds kept in seconds) and says whether a shorter or longer period helps.
use netmpc_design::model_file::parse_model;
use netmpc_design::synth::tc_probe::{probe, FailedLaw, Outcome, Period};
use netmpc_design::synth::{design, DesignError, DesignSettings};
use std::path::PathBuf;

fn settings() -> DesignSettings {
    DesignSettings::default().certify(false)
}

/// The failing step and its reason.
fn step_error(text: &str) -> (String, String) {
    let m = parse_model(text, "m.toml").unwrap();
    match design(&m, &settings(), &|_| {}) {
        Err(DesignError::Step { step, reason, .. }) => (step, reason),
        other => panic!("expected a step error, got {other:?}"),
    }
}

/// The step of the design's error, if it fails.
fn failing_step(text: &str) -> Option<String> {
    let m = parse_model(text, "m.toml").unwrap();
    match design(&m, &settings(), &|_| {}) {
        Ok(_) => None,
        Err(DesignError::Step { step, .. }) => Some(step),
        Err(e) => Some(e.to_string()),
    }
}

/// A stiff stable scalar plant `x' = a x + b u` discretised by Euler at `T_c = 0.1`:
/// `Phi = 1 + 0.1 a = -2`, unstable, and no gain stabilises it under one sample of delay
/// (`Phi <= -1` needs `k > 0` without delay and `k < 0` with it). At `T_c / 2`,
/// `Phi = -0.5`.
const STIFF_EULER: &str = r#"
name = "stiff-euler"
sampling_time = 0.1
discretization = "euler"
u_max = [1.0]
x_max = [1.0]
[[vertex]]
a = [[-30.0]]
b = [[10.0]]
[[vertex]]
a = [[-32.0]]
b = [[8.0]]
[network]
mati = 4
tau_c_max = 1
[design]
horizon = 2
"#;

/// The tau_max search fails at T_c; the probe finds the law at T_c/2 with the bounds
/// doubled in samples, and a design at that period gets past the terminal laws.
#[test]
fn shorter_period_helps_the_tau_max_search_and_the_message_says_so() {
    let t0 = std::time::Instant::now();
    let (step, reason) = step_error(STIFF_EULER);
    assert!(step.starts_with("tau_max search"), "{step}");
    // The existing advice is kept, the probe is appended.
    assert!(
        reason.contains("infeasible for every h in [1, 2]"),
        "{reason}"
    );
    assert!(
        reason.contains(
            "; T_c probe: at T_c/2 = 0.05 s (re-discretised (euler); the bounds in samples: mati = 8, tau_c_max = 2) a DD terminal law (tau_max) exists"
        ),
        "{reason}"
    );
    assert!(
        reason.contains("at 2 T_c = 0.2 s (re-discretised (euler); the bounds in samples: mati = 2, tau_c_max = 1 (0.2 s for 0.1 s)) it is infeasible too"),
        "{reason}"
    );
    assert!(
        reason.ends_with(": a shorter sampling period would help the terminal law (the later design steps were not run at that period)"),
        "{reason}"
    );
    eprintln!(
        "stiff-euler error with probe: {:.2} s",
        t0.elapsed().as_secs_f64()
    );
    // The advice holds: at 0.05 s with the bounds doubled in samples (the same in seconds)
    // the terminal laws exist.
    let shorter = STIFF_EULER
        .replace("sampling_time = 0.1", "sampling_time = 0.05")
        .replace("mati = 4\ntau_c_max = 1", "mati = 8\ntau_c_max = 2");
    let s = failing_step(&shorter);
    eprintln!("design at 0.05 s: {s:?}");
    assert!(
        !s.as_deref()
            .is_some_and(|s| s.contains("terminal") || s.starts_with("tau_max search")),
        "{s:?}"
    );
}

/// The same plant with `tau_max = 1` given: the DD law at the given bound fails, and
/// the probe converts `tau_max` too (2 samples at T_c/2).
#[test]
fn given_tau_max_is_converted_and_probed() {
    let text = STIFF_EULER.replace("tau_c_max = 1\n", "tau_c_max = 1\ntau_max = 1\n");
    let (step, reason) = step_error(&text);
    assert!(step.starts_with("dd terminal synthesis at h=1"), "{step}");
    assert!(
        reason.contains("at T_c/2 = 0.05 s (re-discretised (euler); the bounds in samples: mati = 8, tau_c_max = 2, tau_max = 2) the DD terminal law at tau_max exists"),
        "{reason}"
    );
    assert!(
        reason.ends_with("a shorter sampling period would help the terminal law (the later design steps were not run at that period)"),
        "{reason}"
    );
}

/// An unstable scalar plant given in continuous form (ZOH): the IOD law at
/// `h = mati - 1 = 5` fails at 0.1 s and at 0.05 s (h = 11), and exists at 0.2 s
/// (mati = 3, h = 2); the design at 0.2 s gets past the IOD terminal law.
const UNSTABLE_ZOH: &str = r#"
name = "unstable-zoh"
sampling_time = 0.1
u_max = [1.0]
x_max = [1.0]
[[vertex]]
a = [[1.0]]
b = [[10.0]]
[[vertex]]
a = [[1.2]]
b = [[8.0]]
[network]
mati = 6
tau_c_max = 1
tau_max = 1
[design]
horizon = 2
"#;

#[test]
fn longer_period_helps_the_iod_terminal_law() {
    let (step, reason) = step_error(UNSTABLE_ZOH);
    assert!(step.starts_with("iod terminal synthesis"), "{step}");
    assert!(reason.contains("set network.mati <= "), "{reason}");
    assert!(
        reason.contains("; T_c probe: at T_c/2 = 0.05 s (re-discretised (zoh); the bounds in samples: mati = 12, tau_c_max = 2, tau_max = 2) the IOD terminal law is infeasible as well; at 2 T_c = 0.2 s (re-discretised (zoh); the bounds in samples: mati = 3, tau_c_max = 1 (0.2 s for 0.1 s), tau_max = 1 (0.2 s for 0.1 s)) it exists: a longer sampling period would help the terminal law (the later design steps were not run at that period)"),
        "{reason}"
    );
    let longer = UNSTABLE_ZOH
        .replace("sampling_time = 0.1", "sampling_time = 0.2")
        .replace("mati = 6", "mati = 3");
    let s = failing_step(&longer);
    eprintln!("design at 0.2 s: {s:?}");
    assert!(
        !s.as_deref().is_some_and(|s| s.starts_with("iod terminal")),
        "{s:?}"
    );
}

/// A faster unstable mode: neither period helps, and the message says so.
#[test]
fn neither_period_helps() {
    let text = UNSTABLE_ZOH
        .replace("a = [[1.0]]", "a = [[3.0]]")
        .replace("a = [[1.2]]", "a = [[3.2]]");
    let (step, reason) = step_error(&text);
    assert!(step.starts_with("iod terminal synthesis"), "{step}");
    assert!(
        reason.ends_with(": neither T_c/2 nor 2 T_c helps; at 2 T_c the rounding to whole samples lengthened the bounds, and that alone may be what fails"),
        "{reason}"
    );
    // Both periods were tested and found infeasible.
    assert!(
        reason.contains("the IOD terminal law is infeasible as well"),
        "{reason}"
    );
    assert!(reason.contains(") it is infeasible too"), "{reason}");
}

/// Discrete vertices (`examples/benchmarks/unstable_scalar.toml`, the shipped benchmark
/// plant): T_c/2 is reported untestable; 2 T_c is tested on the two-sample
/// hold polytope (l^2 = 4 vertices) with mati = ceil(12 / 2) = 6.
#[test]
fn discrete_only_model_says_the_shorter_period_cannot_be_tested() {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/benchmarks/unstable_scalar.toml");
    let text = &std::fs::read_to_string(p).unwrap();
    let (step, reason) = step_error(text);
    assert!(step.starts_with("iod terminal synthesis"), "{step}");
    assert!(
        reason.contains("; T_c probe: T_c/2 = 0.05 s not tested (the model is discrete-only, and a shorter period cannot be derived from discrete vertices)"),
        "{reason}"
    );
    assert!(
        reason.contains("at 2 T_c = 0.2 s (two-sample hold of the discrete vertices, 4 vertices; the bounds in samples: mati = 6, tau_c_max = 1 (0.2 s for 0.1 s), tau_max = 1 (0.2 s for 0.1 s)) the IOD terminal law is infeasible as well"),
        "{reason}"
    );
    assert!(
        reason.ends_with(": a longer sampling period does not help (T_c/2 not tested); at 2 T_c the rounding to whole samples lengthened the bounds, and that alone may be what fails"),
        "{reason}"
    );
    // Off: no probe, the message ends with the old advice.
    let m = parse_model(text, "m.toml").unwrap();
    match design(&m, &settings().tc_probe(false), &|_| {}) {
        Err(DesignError::Step { reason, .. }) => {
            assert!(!reason.contains("T_c probe"), "{reason}");
            assert!(reason.ends_with("or shorten the delays"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

/// Vertices edited after loading no longer match their continuous source: the probe
/// treats the model as discrete-only instead of re-discretising stale data.
#[test]
fn edited_vertices_are_not_re_discretised() {
    let mut m = parse_model(STIFF_EULER, "m.toml").unwrap();
    assert!(m.continuous.is_some());
    m.vertices[0].phi[(0, 0)] = -1.9;
    let c = probe(&m, &settings(), FailedLaw::TauMaxSearch);
    assert_eq!(c[0].period, Period::Half);
    match &c[0].outcome {
        Outcome::NotTested(why) => assert!(why.contains("changed after loading"), "{why}"),
        o => panic!("{o:?}"),
    }
    assert!(c[1].source.starts_with("two-sample hold"), "{:?}", c[1]);
}

/// A large discrete model is not probed (l' n^6 above `PROBE_MAX_COST`): the robot's 16
/// vertices without their generator lift to 256 at 2 T_c, 256 x 5^6 = 4e6; no SDP is run.
#[test]
fn large_models_are_skipped_with_a_note() {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/robot/robot.toml");
    let mut m = netmpc_design::model_file::load_model(&p).unwrap();
    m.robot = None;
    let c = probe(&m, &settings(), FailedLaw::Iod);
    match &c[1].outcome {
        Outcome::NotTested(why) => {
            assert!(
                why.starts_with("skipped, too large to probe: 256 vertices (limit 256), vertices x n^6 = 4.00e6 (limit 4e5)"),
                "{why}"
            )
        }
        o => panic!("{o:?}"),
    }
    // Skipped before the 256 pair products are built: no source description.
    assert!(c[1].source.is_empty(), "{:?}", c[1]);
    let msg = netmpc_design::synth::tc_probe::describe(&m, FailedLaw::Iod, &c);
    assert!(
        msg.ends_with(": no sampling period could be tested"),
        "{msg}"
    );
}

/// The Kothare two-mass benchmark (discrete vertices) with the stiff vertex at K = 20
/// instead of 10 fails the tau_max search at 0.1 s, and the probe's verdict at 2 T_c (the
/// two-sample hold polytope, mati = 2, tau_c_max = 1) agrees with a design of that
/// polytope at 0.2 s. Until 2026-12-25 the probe found the DD law at 2 T_c and the design
/// at 0.2 s got past the search; both rested on solves that end `almost_solved` with LK
/// margins below zero, which the re-check of docs/theory.md §2, "Terminal laws",
/// paragraph "Re-checked solutions" now rejects: the verdict is "infeasible as well", and
/// the direct design fails in the same search.
#[test]
fn discrete_benchmark_probe_agrees_with_the_design_at_2tc() {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/benchmarks/kothare_two_mass.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    let stiff = text
        .replace("[-1.0, 1.0, 1.0, 0.0]", "[-2.0, 2.0, 1.0, 0.0]")
        .replace("[1.0, -1.0, 0.0, 1.0]", "[2.0, -2.0, 0.0, 1.0]");
    assert_ne!(
        stiff, text,
        "the K = 10 vertex rows are where the test expects them"
    );
    let m = parse_model(&stiff, "kothare_k20.toml").unwrap();
    let reason = match design(&m, &settings(), &|_| {}) {
        Err(DesignError::Step { step, reason, .. }) => {
            assert!(step.starts_with("tau_max search"), "{step}");
            reason
        }
        other => panic!("expected a step error, got {other:?}"),
    };
    let probe = "; T_c probe: T_c/2 = 0.05 s not tested (the model is discrete-only, and a shorter period cannot be derived from discrete vertices); at 2 T_c = 0.2 s (two-sample hold of the discrete vertices, 4 vertices; the bounds in samples: mati = 2 (0.4 s for 0.3 s), tau_c_max = 1 (0.2 s for 0.1 s)) a DD terminal law (tau_max) ";
    let exists = reason.contains(&format!(
        "{probe}exists: a longer sampling period would help"
    ));
    let infeasible = reason.contains(&format!("{probe}is infeasible as well"));
    assert!(exists || infeasible, "{reason}");
    let mut m2 = m.clone();
    m2.vertices = netmpc_design::synth::tc_probe::two_sample_vertices(&m.vertices);
    m2.sampling_time = 0.2;
    m2.network.mati = 2;
    let r = design(&m2, &settings(), &|_| {});
    eprintln!(
        "kothare two-mass at 0.2 s: {:?}; probe verdict: {}",
        r.as_ref().err().map(|e| e.to_string()),
        if exists { "exists" } else { "infeasible" }
    );
    let search_fails =
        matches!(&r, Err(DesignError::Step { step, .. }) if step.starts_with("tau_max search"));
    assert_eq!(search_fails, infeasible, "{:?}", r.err());
}

/// When both terminal laws fail (the stiff plant: the `tau_max` search and the IOD law
/// at `mati - 1` both fail at 0.1 s), only the reported error runs the probe: one probe
/// stage, one `T_c probe` in the message.
#[test]
fn one_probe_when_both_terminal_laws_fail() {
    use netmpc_design::synth::Progress;
    use std::sync::Mutex;
    // The IOD law at h = mati - 1 = 3 fails as well: no gain stabilises Phi <= -1 under
    // one sample of delay (the plant's comment), so both branches of the parallel stage
    // end in a terminal-law error, and before the probe was deferred both ran it.
    let m = parse_model(STIFF_EULER, "m.toml").unwrap();
    let stages = Mutex::new(Vec::new());
    let r = design(&m, &settings(), &|p| {
        if let Progress::Stage { name } = p {
            stages.lock().unwrap().push(name);
        }
    });
    let reason = match r {
        Err(DesignError::Step { step, reason, .. }) => {
            assert!(step.starts_with("tau_max search"), "{step}");
            reason
        }
        other => panic!("expected a step error, got {other:?}"),
    };
    assert_eq!(reason.matches("T_c probe").count(), 1, "{reason}");
    let probes = stages
        .lock()
        .unwrap()
        .iter()
        .filter(|s| s.starts_with("T_c probe"))
        .count();
    assert_eq!(probes, 1, "{:?}", stages.lock().unwrap());
}
