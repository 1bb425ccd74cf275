//! Design errors that say what to change (docs/tuning.md): one test per message.
use netmpc_design::model_file::parse_model;
use netmpc_design::synth::{design, DesignError, DesignSettings};

fn settings() -> DesignSettings {
    DesignSettings::default().certify(false)
}

/// An unstable mode that no input reaches is reported as "not stabilisable" (PBH test),
/// before any SDP and not as a delay problem.
#[test]
fn uncontrollable_unstable_mode_is_not_stabilisable() {
    // x1 is unstable (1.2x per sample) and not actuated; x2 is actuated.
    let text = r#"
name = "uncontrollable"
sampling_time = 0.1
u_max = [1.0]
x_max = [1.0, 1.0]
[[vertex]]
phi = [[1.2, 0.0], [0.0, 0.9]]
g = [[0.0], [1.0]]
[[vertex]]
phi = [[1.2, 0.0], [0.0, 0.8]]
g = [[0.0], [1.0]]
[network]
mati = 4
tau_c_max = 1
[design]
horizon = 2
"#;
    let m = parse_model(text, "uncontrollable.toml").unwrap();
    let t0 = std::time::Instant::now();
    match design(&m, &settings(), &|_| {}) {
        Err(DesignError::Model(why)) => {
            assert!(why.contains("not stabilisable"), "{why}");
            assert!(why.contains("vertex 0"), "{why}");
            assert!(why.contains("lambda = 1.2"), "{why}");
            assert!(why.contains("PBH"), "{why}");
        }
        other => panic!("expected a model error, got {other:?}"),
    }
    // Reported before any SDP (a generous bound; the check is a few eigenvalue problems).
    assert!(t0.elapsed().as_secs_f64() < 5.0);
}

/// A marginal (|lambda| = 1) uncontrollable mode cannot be made asymptotically stable
/// either; a stable uncontrollable mode is fine (the design proceeds).
#[test]
fn marginal_uncontrollable_mode_is_refused_stable_one_is_not() {
    let base = |phi: &str| {
        format!(
            r#"
name = "m"
sampling_time = 0.1
u_max = [1.0]
x_max = [1.0, 1.0]
[[vertex]]
phi = {phi}
g = [[0.0], [0.1]]
[network]
mati = 4
tau_c_max = 1
[design]
horizon = 1
"#
        )
    };
    let m = parse_model(&base("[[1.0, 0.0], [0.0, 1.0]]"), "m.toml").unwrap();
    assert!(
        matches!(design(&m, &settings(), &|_| {}), Err(DesignError::Model(w)) if w.contains("not stabilisable"))
    );
    let m = parse_model(&base("[[0.5, 0.0], [0.1, 1.0]]"), "m.toml").unwrap();
    // Stabilisable: whatever the outcome, it is not the stabilisability error (asserted on
    // every outcome, not only inside a matching branch).
    let r = design(&m, &settings(), &|_| {});
    assert!(
        !matches!(&r, Err(DesignError::Model(w)) if w.contains("not stabilisable")),
        "{:?}",
        r.as_ref().err().map(|e| e.to_string())
    );
}

/// When the IOD terminal law at `h = mati - 1` is infeasible, the error names the
/// largest MATI for which it exists, and a design with that MATI succeeds.
#[test]
fn infeasible_iod_terminal_names_the_largest_mati_that_works() {
    // examples/benchmarks/unstable_scalar.toml: an unstable scalar plant, mati = 12.
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/benchmarks/unstable_scalar.toml");
    let m = netmpc_design::model_file::load_model(&p).unwrap();
    let reason = match design(&m, &settings(), &|_| {}) {
        Err(DesignError::Step { step, reason, .. }) => {
            assert!(step.starts_with("iod terminal synthesis"), "{step}");
            reason
        }
        other => panic!("expected a step error, got {other:?}"),
    };
    let tail = reason
        .split("set network.mati <= ")
        .nth(1)
        .unwrap_or_else(|| panic!("no MATI advice in {reason}"));
    let mati: u32 = tail
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(mati < 12, "{reason}");
    let mut m2 = m.clone();
    m2.network.mati = mati;
    design(&m2, &settings(), &|_| {}).expect("the advised MATI designs");
}
