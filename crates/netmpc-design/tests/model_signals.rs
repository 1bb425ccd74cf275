//! `[[state]]` / `[[input]]` names and units (docs/model-format.md, "Named states and
//! inputs"): parsed, checked with the field named, carried into the artifact record.
use netmpc_design::artifact::ModelRecord;
use netmpc_design::model_file::{parse_model, ModelErrorKind};

const BASE: &str = r#"
sampling_time = 0.1
u_max = [1.0]
x_max = [1.0, 2.0]

[[vertex]]
phi = [[1.0, 0.1], [0.0, 1.0]]
g = [[0.0], [0.1]]

[network]
mati = 10
tau_c_max = 1
"#;

fn with(extra: &str) -> String {
    format!("{BASE}\n{extra}")
}

const NAMED: &str = r#"
[[state]]
name = "pos"
unit = "m"

[[state]]
name = "vel"

[[input]]
name = "force"
unit = "N"
"#;

#[test]
fn names_and_units_are_read() {
    let m = parse_model(&with(NAMED), "m.toml").unwrap();
    let s = &m.signals;
    assert_eq!(s.states.len(), 2);
    assert_eq!(
        (s.states[0].name.as_str(), s.states[0].unit.as_str()),
        ("pos", "m")
    );
    assert_eq!(
        (s.states[1].name.as_str(), s.states[1].unit.as_str()),
        ("vel", "")
    );
    assert_eq!(s.inputs[0].name, "force");
    // Without the lists: empty, and the resolved names are the trace.csv columns.
    let plain = parse_model(BASE, "m.toml").unwrap();
    assert!(plain.signals.is_empty());
    let r = plain.signals.resolved(2, 1);
    assert_eq!(r.states[1].name, "x1");
    assert_eq!(r.inputs[0].name, "u0");
}

#[test]
fn the_record_carries_them_and_absent_lists_are_not_serialized() {
    let m = parse_model(&with(NAMED), "m.toml").unwrap();
    let rec = ModelRecord {
        name: m.name.clone(),
        vertices: m.vertices.clone(),
        input: m.input.clone(),
        x_max: m.x_max.clone(),
        network: netmpc_design::artifact::NetworkRecord {
            mati: 10,
            tau_c_max: 1,
        },
        sampling_time: m.sampling_time,
        robot: None,
        state_scaling: vec![],
        signals: m.signals.clone(),
    };
    let text = serde_json::to_string(&rec).unwrap();
    let back: ModelRecord = serde_json::from_str(&text).unwrap();
    assert_eq!(back.signals(), m.signals);
    assert_eq!(back.signals().states[0].unit, "m");
    let unnamed = ModelRecord {
        signals: Default::default(),
        ..rec
    };
    let text = serde_json::to_string(&unnamed).unwrap();
    assert!(!text.contains("signals"), "{text}");
    assert_eq!(unnamed.signals().states[0].name, "x0");
}

#[test]
fn bad_names_name_the_field() {
    let cases: &[(&str, &str, ModelErrorKind)] = &[
        (
            "[[state]]\nname = \"a\"\n",
            "state",
            ModelErrorKind::Dimension,
        ),
        (
            "[[state]]\nname = \"a\"\n[[state]]\nname = \"a\"\n",
            "state[1].name",
            ModelErrorKind::InvalidValue,
        ),
        (
            "[[state]]\nname = \"a\"\n[[state]]\nname = \"b\"\n[[input]]\nname = \"a\"\n",
            "input[0].name",
            ModelErrorKind::InvalidValue,
        ),
        (
            "[[input]]\nname = \"tau_sc\"\n",
            "input[0].name",
            ModelErrorKind::InvalidValue,
        ),
        (
            "[[input]]\nname = \"a,b\"\n",
            "input[0].name",
            ModelErrorKind::InvalidValue,
        ),
        (
            "[[input]]\nunit = \"N\"\n",
            "input[0].name",
            ModelErrorKind::MissingField,
        ),
        (
            "[[input]]\nname = \"f\"\nunits = \"N\"\n",
            "input[0].units",
            ModelErrorKind::UnknownField,
        ),
        (
            "[[input]]\nname = 3\n",
            "input[0].name",
            ModelErrorKind::WrongType,
        ),
        ("state = 3\n", "state", ModelErrorKind::WrongType),
    ];
    for (extra, field, kind) in cases {
        let text = if extra.starts_with("state =") {
            format!("{extra}{BASE}")
        } else {
            with(extra)
        };
        let e = parse_model(&text, "m.toml").unwrap_err();
        assert_eq!(e.field(), Some(*field), "{extra}: {e}");
        assert_eq!(e.kind(), *kind, "{extra}: {e}");
        assert!(e.to_string().starts_with("m.toml: "), "{e}");
        assert!(e.to_string().contains(&e.reason()), "{e}");
    }
}

#[test]
fn the_robot_example_names_its_states() {
    let m = netmpc_design::model_file::load_model(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/robot/robot.toml"
    )))
    .unwrap();
    let names: Vec<&str> = m.signals.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["e_x", "e_y", "e_v", "e_theta", "e_omega"]);
    assert_eq!(m.signals.inputs.len(), 2);
}
