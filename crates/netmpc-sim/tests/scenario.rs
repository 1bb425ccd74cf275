//! The scenario files shipped under `examples/` parse, and bad files give precise errors
//! (file, field, reason).
use netmpc_sim::channel::{DelayDist, LossSpec};
use netmpc_sim::plant::{AlphaPolicy, ReferenceProfile};
use netmpc_sim::scenario::{
    load_scenario, parse_scenario, BoundaryFamily, InitialState, LinkSource, PlantSpec,
    ScenarioError,
};
use std::path::{Path, PathBuf};

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

#[test]
fn paper_scenario_matches_the_paper() {
    let s = load_scenario(&examples().join("robot/paper.toml")).unwrap();
    assert_eq!(s.duration, 120.0);
    assert_eq!(s.sampling_time, Some(0.01));
    match &s.plant {
        PlantSpec::Robot {
            initial,
            reference,
            substeps,
        } => {
            let want = [0.5, 0.3, 0.0, std::f64::consts::FRAC_PI_3, 0.0];
            assert_eq!(initial.len(), 5);
            assert!(
                initial.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12),
                "{initial:?}"
            );
            assert_eq!(*substeps, 10);
            assert!(
                matches!(reference, ReferenceProfile::Sine { amplitude, .. } if *amplitude <= 0.5)
            );
        }
        other => panic!("{other:?}"),
    }
    // tau_m + tau_c_max < mati = 20 outside the window; up to 30 inside [40, 90).
    let LinkSource::Model(base) = &s.sc.base else {
        panic!()
    };
    assert_eq!(base.delay.dist, DelayDist::Uniform { min: 0, max: 18 });
    assert_eq!(s.sc.windows.len(), 1);
    assert_eq!((s.sc.windows[0].from, s.sc.windows[0].until), (40.0, 90.0));
    let LinkSource::Model(w) = &s.sc.windows[0].link else {
        panic!()
    };
    assert_eq!(w.delay.dist.max() + 1, 30);
    let LinkSource::Model(ca) = &s.ca.base else {
        panic!()
    };
    assert_eq!(ca.delay.dist, DelayDist::Fixed(0));
    let LinkSource::Model(caw) = &s.ca.windows[0].link else {
        panic!()
    };
    assert_eq!(caw.delay.dist, DelayDist::Uniform { min: 0, max: 10 });
    // Converted to ticks with T_c = 0.01 s: the window is [4000, 9000).
    let spec = s.sc.to_spec(0.01).unwrap();
    assert_eq!((spec.windows[0].from, spec.windows[0].until), (4000, 9000));
    assert_eq!(s.steps(0.01), 12000);
}

#[test]
fn textbook_scenarios_parse() {
    let w = load_scenario(&examples().join("textbook/within-bounds.toml")).unwrap();
    assert_eq!(
        w.plant,
        PlantSpec::Polytopic {
            alpha: AlphaPolicy::Adversarial,
            initial: InitialState::Boundary {
                family: BoundaryFamily::Either,
                scale: 0.99
            }
        }
    );
    let b = load_scenario(&examples().join("textbook/beyond-bounds.toml")).unwrap();
    let LinkSource::Model(m) = &b.sc.base else {
        panic!()
    };
    assert!(matches!(m.loss, LossSpec::GilbertElliott { .. }));
    assert!(m.duplicate > 0.0);
}

fn err(text: &str) -> ScenarioError {
    parse_scenario(text, "s.toml", Path::new(".")).unwrap_err()
}

const OK: &str = "duration = 1.0\n[plant]\nkind = \"polytopic\"\nalpha = \"random_vertex\"\ninitial_state = [1.0, 0.0]\n";

#[test]
fn errors_name_file_field_and_reason() {
    assert!(parse_scenario(OK, "s.toml", Path::new(".")).is_ok());
    let e = err("[plant]\nkind = \"robot\"\n");
    assert_eq!(e.field(), Some("duration"));
    assert!(
        e.to_string()
            .starts_with("s.toml: missing field `duration`"),
        "{e}"
    );

    let e = err(&OK.replace("duration = 1.0", "duration = -1.0"));
    assert_eq!(
        e.to_string(),
        "s.toml: field `duration` has an invalid value: -1 must be > 0"
    );

    let e = err(&format!(
        "{OK}[channel.sc]\ndelay = {{ dist = \"uniform\", min = 5, max = 2 }}\n"
    ));
    assert_eq!(e.field(), Some("channel.sc.delay.max"));
    assert!(e.to_string().contains("2 must be >= min = 5"), "{e}");

    let e = err(&format!(
        "{OK}[channel.ca]\nloss = {{ kind = \"bernoulli\", p = 1.5 }}\n"
    ));
    assert_eq!(e.field(), Some("channel.ca.loss.p"));

    let e = err(&format!(
        "{OK}[channel.sc]\ndelay = {{ dist = \"fixed\", value = 2.5 }}\n"
    ));
    assert_eq!(e.field(), Some("channel.sc.delay.value"));
    assert!(
        e.to_string().contains("an integer number of samples"),
        "{e}"
    );

    let e = err(&format!(
        "{OK}[[channel.sc.window]]\nfrom = 5.0\nuntil = 4.0\n"
    ));
    assert_eq!(e.field(), Some("channel.sc.window[0].until"));

    let e = err(&format!("{OK}[channel.sc]\ndelai = 3\n"));
    assert_eq!(e.field(), Some("channel.sc.delai"));
    assert!(e.to_string().contains("unknown field"), "{e}");

    let e = err(&OK.replace("random_vertex", "worst"));
    assert_eq!(e.field(), Some("plant.alpha"));

    let e = err(&OK.replace("[1.0, 0.0]", "[1.0, \"a\"]"));
    assert_eq!(e.field(), Some("plant.initial_state[1]"));

    let e = err("duration = \n");
    assert!(matches!(e, ScenarioError::Syntax { .. }), "{e}");

    let e = err(&format!(
        "{OK}[channel.sc]\nreplay = {{ file = \"no-such-file.csv\" }}\n"
    ));
    assert_eq!(e.field(), Some("channel.sc.replay.file"));

    let e = load_scenario(Path::new("/nonexistent/x.toml")).unwrap_err();
    assert!(matches!(e, ScenarioError::Io { .. }));
}

#[test]
fn replay_files_are_read_relative_to_the_scenario() {
    let dir = std::env::temp_dir().join(format!("netmpc-sim-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("tr.csv"), "t,delay,lost\n0,2,0\n0.5,0,1\n").unwrap();
    std::fs::write(
        dir.join("s.toml"),
        format!("{OK}[channel.sc]\nreplay = {{ file = \"tr.csv\" }}\n"),
    )
    .unwrap();
    let s = load_scenario(&dir.join("s.toml")).unwrap();
    let spec = s.sc.to_spec(0.1).unwrap();
    let mut m = netmpc_sim::channel::ChannelModel::new(spec, 0);
    assert_eq!(m.decide(0).delay, Some(2));
    assert_eq!(m.decide(4).delay, Some(2));
    assert_eq!(m.decide(5).delay, None);
    std::fs::write(dir.join("bad.csv"), "t,delay,lost\n0,x,0\n").unwrap();
    std::fs::write(
        dir.join("b.toml"),
        format!("{OK}[channel.sc]\nreplay = {{ file = \"bad.csv\" }}\n"),
    )
    .unwrap();
    let e = load_scenario(&dir.join("b.toml")).unwrap_err();
    assert_eq!(e.field(), Some("channel.sc.replay"));
    assert!(e.to_string().contains("bad.csv:2: column `delay`"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
