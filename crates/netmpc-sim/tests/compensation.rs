//! Delay compensation in the simulator: scenario fields (`[scheme]` compensation options,
//! `[disturbance]`) with their errors, and the robot evidence of `docs/results.md`
//! ("Delay compensation") as a test that can fail.
use netmpc_core::predict::{Compensation, NominalModel};
use netmpc_design::artifact::DesignArtifact;
use netmpc_sim::disturbance::ProcessKind;
use netmpc_sim::ncs_roles::{DeliveryOption, NcsOptions};
use netmpc_sim::ndc::compare::run_pair;
use netmpc_sim::ndc::NdcSettings;
use netmpc_sim::run::{run_ncs, RunError};
use netmpc_sim::scenario::{load_scenario, parse_scenario, Scenario, ScenarioError};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

const OK: &str = "duration = 1.0\n[plant]\nkind = \"polytopic\"\nalpha = \"random_vertex\"\ninitial_state = [1.0, 0.0]\n";

fn parse(extra: &str) -> Result<Scenario, ScenarioError> {
    parse_scenario(&format!("{OK}{extra}"), "s.toml", Path::new("."))
}

#[test]
fn scheme_fields_parse_and_apply() {
    let s = parse(
        "[scheme]\ncompensation = \"predict\"\ndelivery = \"playback\"\nplayback_delay = 3\nprediction_model = \"vertex\"\nprediction_vertex = 1\nmax_prediction_age = 40\n",
    )
    .unwrap();
    let mut o = NcsOptions::paper();
    s.compensation.apply(&mut o);
    assert_eq!(o.compensation, Compensation::Predict);
    assert_eq!(o.delivery, DeliveryOption::Playback(Some(3)));
    assert_eq!(o.model, NominalModel::Vertex(1));
    assert_eq!(o.max_age, Some(40));
    assert_eq!(o.playback_delay(), Some(3));
    // Defaults: predictive, playback d = 0; the paper's scheme has no playback.
    let s = parse("").unwrap();
    let mut o = NcsOptions::default();
    s.compensation.apply(&mut o);
    assert_eq!(o.compensation, Compensation::Predict);
    assert_eq!(o.playback_delay(), Some(0));
    assert_eq!(NcsOptions::paper().playback_delay(), None);
    let s = parse("[scheme]\ncompensation = \"none\"\n").unwrap();
    let mut o = NcsOptions::default();
    s.compensation.apply(&mut o);
    assert_eq!(o.compensation, Compensation::None);
}

#[test]
fn scheme_field_errors_name_the_field() {
    for (extra, field, why) in [
        (
            "[scheme]\ncompensation = \"maybe\"\n",
            "scheme.compensation",
            "expected",
        ),
        (
            "[scheme]\nplayback_delay = 40\n",
            "scheme.playback_delay",
            "pending",
        ),
        (
            "[scheme]\ndelivery = \"last_seen\"\nplayback_delay = 2\n",
            "scheme.playback_delay",
            "only used",
        ),
        (
            "[scheme]\nprediction_vertex = 2\n",
            "scheme.prediction_vertex",
            "only used",
        ),
        (
            "[scheme]\nprediction_model = \"vertex\"\n",
            "scheme.prediction_vertex",
            "vertex",
        ),
        (
            "[scheme]\ndelivery = \"carrier pigeon\"\n",
            "scheme.delivery",
            "expected",
        ),
        (
            "[scheme]\nplayback_delay = -1\n",
            "scheme.playback_delay",
            ">= 0",
        ),
    ] {
        let e = parse(extra).unwrap_err();
        assert_eq!(e.field(), Some(field), "{extra}: {e}");
        assert!(e.to_string().contains(why), "{extra}: {e}");
    }
}

#[test]
fn disturbance_fields_parse_and_fail_clearly() {
    let s = parse(
        "[disturbance]\nprocess = { kind = \"uniform\", bound = [0.1, 0.0] }\nfrom = 1.0\nuntil = 2.0\nmeasurement_noise = [0.01, 0.02]\n",
    )
    .unwrap();
    let p = s.disturbance.process.as_ref().unwrap();
    assert_eq!(p.kind, ProcessKind::Uniform(vec![0.1, 0.0]));
    assert_eq!((p.from, p.until), (1.0, 2.0));
    assert_eq!(s.disturbance.noise, Some(vec![0.01, 0.02]));
    for (extra, field) in [
        ("[disturbance]\nprocess = { kind = \"gaussian\" }\n", "disturbance.process.kind"),
        (
            "[disturbance]\nprocess = { kind = \"uniform\", bound = [-1.0, 0.0] }\n",
            "disturbance.process.bound[0]",
        ),
        (
            "[disturbance]\nprocess = { kind = \"constant\", value = [1.0, 0.0] }\nfrom = 3.0\nuntil = 2.0\n",
            "disturbance.until",
        ),
        ("[disturbance]\nmeasurement_noise = [0.0, inf]\n", "disturbance.measurement_noise[1]"),
        ("[disturbance]\nwind = 3\n", "disturbance.wind"),
        ("[disturbance.mismatch]\nmass = 0.0\n", "disturbance.mismatch.mass"),
    ] {
        let e = parse(extra).unwrap_err();
        assert_eq!(e.field(), Some(field), "{extra}: {e}");
    }
}

fn textbook() -> DesignArtifact {
    DesignArtifact::load(&root().join("crates/netmpc-design/tests/fixtures/designs/textbook.json"))
        .unwrap()
}

#[test]
fn disturbance_dimensions_and_mismatch_are_checked_at_setup() {
    let d = textbook();
    let s = parse("[disturbance]\nmeasurement_noise = [0.1]\n").unwrap();
    let e = run_ncs(&d, &s, 1, NcsOptions::default(), None)
        .err()
        .unwrap();
    assert!(
        matches!(e, RunError::DisturbanceDim { got: 1, n: 2, .. }),
        "{e}"
    );
    let s = parse("[disturbance.mismatch]\nmass = 2.0\n").unwrap();
    let e = run_ncs(&d, &s, 1, NcsOptions::default(), None)
        .err()
        .unwrap();
    assert!(matches!(e, RunError::MismatchNotRobot { .. }), "{e}");
}

#[test]
fn a_process_disturbance_changes_the_run_and_is_reproducible() {
    let d = textbook();
    let calm = parse("").unwrap();
    let windy =
        parse("[disturbance]\nprocess = { kind = \"uniform\", bound = [0.05, 0.05] }\n").unwrap();
    let a = run_ncs(&d, &calm, 3, NcsOptions::default(), None)
        .unwrap()
        .summary;
    let b = run_ncs(&d, &windy, 3, NcsOptions::default(), None)
        .unwrap()
        .summary;
    let c = run_ncs(&d, &windy, 3, NcsOptions::default(), None)
        .unwrap()
        .summary;
    assert!(a.iae != b.iae, "the disturbance acts");
    assert_eq!(b.iae, c.iae, "same seed, same draws");
    assert_eq!(b.compensation.as_deref(), Some("predict"));
}

/// The claim of `docs/results.md`: on the paper's robot scenario the predictive scheme
/// tracks within 1.2x of MPC-NDC, the paper's scheme does not, with one 96-bit command.
#[test]
fn robot_paper_scenario_predictive_matches_mpc_ndc() {
    let d = DesignArtifact::load(
        &root().join("crates/netmpc-design/tests/fixtures/designs/robot.json"),
    )
    .unwrap();
    let sc = load_scenario(&root().join("examples/robot/paper.toml")).unwrap();
    let p = run_pair(&d, &sc, 1, &NdcSettings::default(), NcsOptions::default()).unwrap();
    let (paper, pred, ndc) = (&p.ncs.metrics, &p.ncs_pred.metrics, &p.ndc.metrics);
    assert!(
        pred.iae <= 1.2 * ndc.iae,
        "predictive {} vs MPC-NDC {}",
        pred.iae,
        ndc.iae
    );
    assert!(
        paper.iae >= 10.0 * ndc.iae,
        "paper {} vs MPC-NDC {}",
        paper.iae,
        ndc.iae
    );
    for m in [paper, pred, ndc] {
        assert_eq!(m.input_violations, 0);
    }
    assert_eq!(pred.packet_payload_bits, 96);
    assert_eq!(paper.packet_payload_bits, 96);
    assert!(
        pred.saturated_fraction < 0.05,
        "{}",
        pred.saturated_fraction
    );
}

/// The performance gain in `T_0` (docs/theory.md §8, "Delay compensation", paragraph "The
/// performance gain in T_0") on the textbook plant: the LQ gain of `[design.performance]`
/// is taken whole or in part in `T_0`, every command stays in U, and the closed loop
/// converges faster than with `K_0` alone (same seed, same channel).
#[test]
fn the_performance_gain_speeds_up_t0_without_leaving_u() {
    let base = textbook();
    let mut fast = base.clone();
    let w = netmpc_design::model::CostWeights {
        qc: vec![100.0, 10.0],
        rc: vec![0.1],
    };
    fast.performance = Some(
        netmpc_design::dare::performance_gain(&fast.model.vertices, fast.model.sampling_time, &w)
            .unwrap(),
    );
    let s = parse_scenario(
        &OK.replace("duration = 1.0", "duration = 10.0"),
        "s.toml",
        Path::new("."),
    )
    .unwrap();
    let a = run_ncs(&base, &s, 3, NcsOptions::default(), None)
        .unwrap()
        .summary;
    let b = run_ncs(&fast, &s, 3, NcsOptions::default(), None)
        .unwrap()
        .summary;
    let count = |s: &netmpc_sim::output::Summary, k: &str| {
        s.rejected
            .get(&format!("controller.{k}"))
            .copied()
            .unwrap_or(0)
    };
    assert_eq!(
        count(&a, "performance_full") + count(&a, "performance_blended"),
        0
    );
    assert!(count(&b, "performance_full") > 0);
    assert_eq!(b.input_violations, 0);
    assert!(b.iae < a.iae, "{} vs {}", b.iae, a.iae);
}
