//! Every bad model file gets one precise error naming the file, the field and the reason
//! (issue 2, "Bad input"). One fixture per error class under `tests/fixtures/models/`,
//! then inline variants of each class, then a fuzz test: the parser never panics.
use netmpc_design::model::{IncrementModel, InputSet, Model};
use netmpc_design::model_file::{load_model, parse_model, ModelError, ModelErrorKind as K};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/models")
        .join(name)
}

/// Assert the error kind, the exact field, and that the message names file and field.
fn check(e: &ModelError, kind: K, field: &str, file: &str) {
    let msg = e.to_string();
    assert_eq!(e.kind(), kind, "wrong kind for: {msg}");
    assert_eq!(e.field(), Some(field), "wrong field for: {msg}");
    assert!(
        msg.contains(file),
        "message does not name the file {file}: {msg}"
    );
    assert!(
        msg.contains(&format!("`{field}`")),
        "message does not name `{field}`: {msg}"
    );
    assert_eq!(e.file(), file);
}

// ---------------------------------------------------------------- fixtures, one per class

#[test]
fn one_fixture_per_error_class() {
    let cases = [
        (
            "bad_missing_field.toml",
            K::MissingField,
            "network.tau_c_max",
        ),
        ("bad_unknown_field.toml", K::UnknownField, "vertex[1].phii"),
        ("bad_wrong_type.toml", K::WrongType, "network.mati"),
        ("bad_invalid_value.toml", K::InvalidValue, "discretization"),
        ("bad_dimension.toml", K::Dimension, "vertex[1].phi"),
        ("bad_non_finite.toml", K::NonFinite, "vertex[0].phi[1][0]"),
        ("bad_non_positive.toml", K::NonPositive, "u_max[1]"),
        (
            "bad_network_23.toml",
            K::NetworkCondition,
            "network.tau_max",
        ),
        (
            "bad_network_24.toml",
            K::NetworkCondition,
            "network.tau_max",
        ),
        (
            "bad_network_no_tau_max.toml",
            K::NetworkCondition,
            "network.tau_c_max",
        ),
        ("bad_no_vertices.toml", K::NoVertices, "vertex"),
        ("bad_input_set_conflict.toml", K::InputSetConflict, "u_max"),
        ("bad_vertex_form.toml", K::VertexForm, "vertex[0]"),
        ("bad_robot.toml", K::Robot, "x_max[2]"),
    ];
    for (name, kind, field) in cases {
        let path = fixture(name);
        let e = load_model(&path).expect_err(name);
        check(&e, kind, field, &path.display().to_string());
    }
}

#[test]
fn network_messages_cite_the_paper_condition() {
    let e = load_model(&fixture("bad_network_23.toml")).unwrap_err();
    assert!(
        e.to_string().contains("(23)") && e.to_string().contains("3 > tau_max = 2"),
        "{e}"
    );
    let e = load_model(&fixture("bad_network_24.toml")).unwrap_err();
    assert!(
        e.to_string().contains("(24)") && e.to_string().contains("12 > mati = 10"),
        "{e}"
    );
    let e = load_model(&fixture("bad_network_no_tau_max.toml")).unwrap_err();
    assert!(e.to_string().contains("no tau_max"), "{e}");
}

#[test]
fn syntax_error_has_file_line_and_column() {
    let path = fixture("bad_syntax.toml");
    let e = load_model(&path).unwrap_err();
    let ModelError::Syntax {
        file, line, column, ..
    } = &e
    else {
        panic!("expected a syntax error, got {e}");
    };
    assert_eq!(file, &path.display().to_string());
    // `u_max = [1.0` is not closed; the parser stops at `x_max` on line 4.
    assert_eq!((*line, *column), (Some(4), Some(1)), "{e}");
    assert!(
        e.to_string()
            .starts_with(&format!("{}:4:1: TOML syntax error", path.display())),
        "{e}"
    );
}

#[test]
fn io_error_names_the_file() {
    let path = fixture("does_not_exist.toml");
    let e = load_model(&path).unwrap_err();
    assert_eq!(e.kind(), K::Io);
    assert!(e.to_string().contains("does_not_exist.toml"), "{e}");
}

#[test]
fn valid_full_fixture_reads_every_field() {
    let m = load_model(&fixture("valid_full.toml")).unwrap();
    assert_eq!(m.name, "full");
    assert_eq!(m.sampling_time, 0.05);
    assert_eq!((m.l(), m.n(), m.m()), (2, 2, 1));
    assert_eq!(m.vertices[1].phi[(1, 0)], -0.1);
    assert_eq!(m.vertices[1].g[(0, 0)], 0.001);
    assert_eq!(m.input, InputSet::Box { u_max: vec![1.5] });
    assert_eq!(m.x_max, vec![2.0, 3.0]);
    assert_eq!(
        (m.network.mati, m.network.tau_c_max, m.network.tau_max),
        (12, 2, Some(6))
    );
    let o = &m.options;
    assert_eq!(o.horizon, 7);
    assert_eq!(o.state_scaling, vec![1.0, 2.0]);
    assert_eq!(o.dd.increment_model, IncrementModel::Free);
    assert_eq!(o.dd.delay_budget, Some(5));
    assert_eq!(o.iod.increment_model, IncrementModel::Global);
    assert_eq!(o.iod.delay_budget, Some(11));
    assert_eq!(o.cost.qc, vec![2.0, 0.5]);
    assert_eq!(o.cost.rc, vec![0.0]);
    assert_eq!(
        (
            o.solver.tol_gap_abs,
            o.solver.tol_gap_rel,
            o.solver.tol_feas,
            o.solver.max_iter
        ),
        (1e-7, 2e-7, 3e-7, 150)
    );
}

// ------------------------------------------------------------- inline variants per class

/// A valid 2-state, 1-input, 2-vertex model; the cases below edit one thing in it.
const BASE: &str = r#"
sampling_time = 0.1
u_max = [1.0]
x_max = [1.0, 2.0]

[[vertex]]
phi = [[1.0, 0.1], [0.0, 1.0]]
g = [[0.0], [0.1]]

[[vertex]]
phi = [[1.0, 0.1], [0.0, 0.9]]
g = [[0.0], [0.12]]

[network]
mati = 10
tau_c_max = 1

[design]
horizon = 10
"#;

const FILE: &str = "plant.toml";

/// `BASE` with `from` replaced by `to` (which must occur).
fn edit(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "test bug: {from:?} not in BASE");
    BASE.replacen(from, to, 1)
}

fn expect(text: &str, kind: K, field: &str) -> ModelError {
    let e = parse_model(text, FILE).expect_err(&format!("should be rejected: {kind:?} {field}"));
    check(&e, kind, field, FILE);
    e
}

#[test]
fn base_is_valid_and_defaults_apply() {
    let m = parse_model(BASE, FILE).unwrap();
    assert_eq!(m.name, "plant", "default name is the file stem");
    assert_eq!(m.options.state_scaling, m.x_max);
    assert_eq!(m.options.cost.qc, vec![1.0, 1.0]);
    assert_eq!(m.options.cost.rc, vec![1.0]);
    assert_eq!(m.options.dd.increment_model, IncrementModel::Global);
    assert_eq!(m.options.iod.delay_budget, None);
    assert_eq!(m.options.solver, Default::default());
    assert_eq!(m.network.tau_max, None);
    // Without [design], horizon defaults to 50.
    let m = parse_model(&edit("[design]\nhorizon = 10\n", ""), FILE).unwrap();
    assert_eq!(m.options.horizon, 50);
}

#[test]
fn missing_fields() {
    expect(
        &edit("sampling_time = 0.1\n", ""),
        K::MissingField,
        "sampling_time",
    );
    expect(&edit("x_max = [1.0, 2.0]\n", ""), K::MissingField, "x_max");
    expect(&edit("mati = 10\n", ""), K::MissingField, "network.mati");
    expect(
        &edit("[network]\nmati = 10\ntau_c_max = 1\n", ""),
        K::MissingField,
        "network",
    );
    expect(
        &edit("g = [[0.0], [0.12]]\n", ""),
        K::MissingField,
        "vertex[1].g",
    );
    expect(
        &edit("phi = [[1.0, 0.1], [0.0, 1.0]]\n", ""),
        K::MissingField,
        "vertex[0].phi",
    );
    let robot = std::fs::read_to_string(fixture("bad_robot.toml")).unwrap();
    expect(
        &robot.replace("b_w = 0.05\n", ""),
        K::MissingField,
        "robot.b_w",
    );
}

#[test]
fn unknown_fields_with_suggestion() {
    let e = expect(
        &edit("sampling_time", "sampling_tim"),
        K::UnknownField,
        "sampling_tim",
    );
    assert!(
        e.to_string().contains("did you mean `sampling_time`"),
        "{e}"
    );
    expect(
        &edit("mati = 10", "mati = 10\nmtai = 3"),
        K::UnknownField,
        "network.mtai",
    );
    expect(
        &edit("horizon = 10", "horizon = 10\n[design.dd]\nbudget = 3"),
        K::UnknownField,
        "design.dd.budget",
    );
    expect(
        &edit("horizon = 10", "horizon = 10\n[design.solver]\nmaxiter = 3"),
        K::UnknownField,
        "design.solver.maxiter",
    );
    expect(
        &edit(
            "horizon = 10",
            "horizon = 10\n[design.cost]\nq = [1.0, 1.0]",
        ),
        K::UnknownField,
        "design.cost.q",
    );
    let robot = std::fs::read_to_string(fixture("bad_robot.toml")).unwrap();
    expect(
        &robot.replace("mass = 5.0", "masss = 5.0"),
        K::UnknownField,
        "robot.masss",
    );
}

#[test]
fn top_level_key_after_a_table_header_is_explained() {
    // In TOML, `x_max` after [network] belongs to the network table.
    let text = edit("x_max = [1.0, 2.0]\n", "") + "x_max = [1.0, 2.0]\n";
    let e = expect(&text, K::UnknownField, "design.x_max");
    assert!(e.to_string().contains("top-level key"), "{e}");
    let text = edit("u_max = [1.0]\n", "").replacen(
        "g = [[0.0], [0.1]]\n",
        "g = [[0.0], [0.1]]\nu_max = [1.0]\n",
        1,
    );
    expect(&text, K::UnknownField, "vertex[0].u_max");
}

#[test]
fn wrong_types() {
    expect(
        &edit("sampling_time = 0.1", "sampling_time = \"fast\""),
        K::WrongType,
        "sampling_time",
    );
    expect(
        &edit("mati = 10", "mati = 10.0"),
        K::WrongType,
        "network.mati",
    );
    expect(&edit("u_max = [1.0]", "u_max = 1.0"), K::WrongType, "u_max");
    expect(
        &edit("u_max = [1.0]", "u_max = [\"one\"]"),
        K::WrongType,
        "u_max[0]",
    );
    expect(
        &edit("g = [[0.0], [0.1]]", "g = [0.0, 0.1]"),
        K::WrongType,
        "vertex[0].g[0]",
    );
    expect(
        &edit("g = [[0.0], [0.1]]", "g = 3"),
        K::WrongType,
        "vertex[0].g",
    );
    let no_net = edit("[network]\nmati = 10\ntau_c_max = 1\n", "");
    expect(&format!("network = 3\n{no_net}"), K::WrongType, "network");
    expect(
        &edit("horizon = 10", "horizon = true"),
        K::WrongType,
        "design.horizon",
    );
    expect(&format!("name = 3\n{BASE}"), K::WrongType, "name");
    let no_vertex = BASE.split("[[vertex]]").next().unwrap().to_string();
    let text = format!("vertex = 3\n{no_vertex}[network]\nmati = 10\ntau_c_max = 1\n");
    expect(&text, K::WrongType, "vertex");
    let text = format!("vertex = [3]\n{no_vertex}[network]\nmati = 10\ntau_c_max = 1\n");
    expect(&text, K::WrongType, "vertex[0]");
}

#[test]
fn invalid_values() {
    expect(&format!("name = \"  \"\n{BASE}"), K::InvalidValue, "name");
    expect(
        &edit("mati = 10", "mati = 99999999999"),
        K::InvalidValue,
        "network.mati",
    );
    expect(
        &edit("horizon = 10", "horizon = 20000"),
        K::InvalidValue,
        "design.horizon",
    );
    let text = edit(
        "horizon = 10",
        "horizon = 10\n[design.dd]\nincrement_model = \"loose\"",
    );
    let e = expect(&text, K::InvalidValue, "design.dd.increment_model");
    assert!(e.to_string().contains("\"global\""), "{e}");
    // A delay budget must be below mati: ages >= mati count as lost.
    let text = edit(
        "horizon = 10",
        "horizon = 10\n[design.iod]\ndelay_budget = 10",
    );
    expect(&text, K::InvalidValue, "design.iod.delay_budget");
    let text = edit(
        "horizon = 10",
        "horizon = 10\n[design.solver]\ntol_feas = 1.5",
    );
    expect(&text, K::InvalidValue, "design.solver.tol_feas");
}

/// `[design] sequence = "lk"` and its keys (docs/model-format.md, `[design]`).
#[test]
fn lk_window_sequence_keys() {
    let m = parse_model(BASE, FILE).unwrap();
    assert_eq!(m.options.window, None, "default: no window sequence");
    let m = parse_model(
        &edit("horizon = 10", "horizon = 10\nsequence = \"lk\""),
        FILE,
    )
    .unwrap();
    let w = m.options.window.unwrap();
    assert_eq!((w.delay, w.steps), (None, 10));
    let m = parse_model(
        &edit(
            "horizon = 10",
            "horizon = 4\nsequence = \"lk\"\nlk_delay = 2\nlk_steps = 3",
        ),
        FILE,
    )
    .unwrap();
    let w = m.options.window.unwrap();
    assert_eq!((w.delay, w.steps), (Some(2), 3));
    let e = expect(
        &edit("horizon = 10", "horizon = 10\nsequence = \"window\""),
        K::InvalidValue,
        "design.sequence",
    );
    assert!(e.to_string().contains("\"lk\""), "{e}");
    // Ages of mati samples count as lost: lk_delay < mati.
    expect(
        &edit(
            "horizon = 10",
            "horizon = 10\nsequence = \"lk\"\nlk_delay = 10",
        ),
        K::InvalidValue,
        "design.lk_delay",
    );
    // The window keys without the window sequence are a mistake, not silently ignored.
    expect(
        &edit("horizon = 10", "horizon = 10\nlk_steps = 3"),
        K::InvalidValue,
        "design.lk_steps",
    );
}

#[test]
fn dimension_errors() {
    // phi not square.
    expect(
        &edit("phi = [[1.0, 0.1], [0.0, 1.0]]", "phi = [[1.0, 0.1]]"),
        K::Dimension,
        "vertex[0].phi",
    );
    // g with the wrong number of rows.
    expect(
        &edit("g = [[0.0], [0.1]]", "g = [[0.0]]"),
        K::Dimension,
        "vertex[0].g",
    );
    // second vertex with another input dimension.
    expect(
        &edit("g = [[0.0], [0.12]]", "g = [[0.0, 1.0], [0.12, 1.0]]"),
        K::Dimension,
        "vertex[1].g",
    );
    // ragged rows.
    let e = expect(
        &edit(
            "phi = [[1.0, 0.1], [0.0, 0.9]]",
            "phi = [[1.0, 0.1], [0.0]]",
        ),
        K::Dimension,
        "vertex[1].phi",
    );
    assert!(e.to_string().contains("ragged"), "{e}");
    // empty matrix and empty row.
    expect(
        &edit("g = [[0.0], [0.1]]", "g = []"),
        K::Dimension,
        "vertex[0].g",
    );
    expect(
        &edit("g = [[0.0], [0.1]]", "g = [[], []]"),
        K::Dimension,
        "vertex[0].g[0]",
    );
    // vector lengths.
    expect(
        &edit("x_max = [1.0, 2.0]", "x_max = [1.0]"),
        K::Dimension,
        "x_max",
    );
    expect(
        &edit("u_max = [1.0]", "u_max = [1.0, 1.0]"),
        K::Dimension,
        "u_max",
    );
    let scaled = edit(
        "horizon = 10",
        "horizon = 10\nstate_scaling = [1.0, 2.0, 3.0]",
    );
    expect(&scaled, K::Dimension, "design.state_scaling");
    let cost = edit("horizon = 10", "horizon = 10\n[design.cost]\nqc = [1.0]");
    expect(&cost, K::Dimension, "design.cost.qc");
    let cost = edit(
        "horizon = 10",
        "horizon = 10\n[design.cost]\nrc = [1.0, 2.0]",
    );
    expect(&cost, K::Dimension, "design.cost.rc");
    // The robot has 5 states.
    let robot = std::fs::read_to_string(fixture("bad_robot.toml")).unwrap();
    let robot = robot.replace("v_ref = 0.2", "v_ref = 0.5");
    expect(
        &robot.replace(
            "x_max = [1.0, 1.0, 0.3, 1.2, 3.0]",
            "x_max = [1.0, 1.0, 0.3, 1.2]",
        ),
        K::Dimension,
        "x_max",
    );
    expect(
        &robot.replace("u_max = [0.5, 0.5]", "u_max = [0.5]"),
        K::Dimension,
        "u_max",
    );
}

/// Positive but absurd sampling times are refused when the model is read (the structural
/// check of a design refuses them too): `duration / T_c` would overflow a run's step count.
#[test]
fn absurd_sampling_times() {
    for bad in ["1e-300", "5e-10", "2e6"] {
        expect(
            &edit("sampling_time = 0.1", &format!("sampling_time = {bad}")),
            K::InvalidValue,
            "sampling_time",
        );
    }
}

#[test]
fn non_finite_numbers() {
    expect(
        &edit("sampling_time = 0.1", "sampling_time = nan"),
        K::NonFinite,
        "sampling_time",
    );
    expect(
        &edit("u_max = [1.0]", "u_max = [inf]"),
        K::NonFinite,
        "u_max[0]",
    );
    expect(
        &edit("x_max = [1.0, 2.0]", "x_max = [1.0, -inf]"),
        K::NonFinite,
        "x_max[1]",
    );
    expect(
        &edit("g = [[0.0], [0.12]]", "g = [[0.0], [+nan]]"),
        K::NonFinite,
        "vertex[1].g[1][0]",
    );
    let scaled = edit(
        "horizon = 10",
        "horizon = 10\n[design.solver]\ntol_feas = inf",
    );
    expect(&scaled, K::NonFinite, "design.solver.tol_feas");
    let robot = std::fs::read_to_string(fixture("bad_robot.toml")).unwrap();
    expect(
        &robot.replace("mass = 5.0", "mass = nan"),
        K::NonFinite,
        "robot.mass",
    );
    // A continuous vertex whose exponential overflows.
    let cont = edit(
        "phi = [[1.0, 0.1], [0.0, 1.0]]\ng = [[0.0], [0.1]]",
        "a = [[1e6, 0.0], [0.0, 1.0]]\nb = [[0.0], [1.0]]",
    )
    .replacen(
        "phi = [[1.0, 0.1], [0.0, 0.9]]\ng = [[0.0], [0.12]]",
        "a = [[0.0, 1.0], [0.0, 0.0]]\nb = [[0.0], [1.0]]",
        1,
    );
    expect(&cont, K::NonFinite, "vertex[0].a");
}

#[test]
fn non_positive_bounds() {
    expect(
        &edit("sampling_time = 0.1", "sampling_time = 0.0"),
        K::NonPositive,
        "sampling_time",
    );
    expect(
        &edit("sampling_time = 0.1", "sampling_time = -0.1"),
        K::NonPositive,
        "sampling_time",
    );
    expect(
        &edit("x_max = [1.0, 2.0]", "x_max = [1.0, -2.0]"),
        K::NonPositive,
        "x_max[1]",
    );
    let ball = edit("u_max = [1.0]", "u_radius = 0");
    expect(&ball, K::NonPositive, "u_radius");
    expect(
        &edit("mati = 10", "mati = 0"),
        K::NonPositive,
        "network.mati",
    );
    expect(
        &edit("tau_c_max = 1", "tau_c_max = -1"),
        K::NonPositive,
        "network.tau_c_max",
    );
    expect(
        &edit("tau_c_max = 1", "tau_c_max = 1\ntau_max = -2"),
        K::NonPositive,
        "network.tau_max",
    );
    expect(
        &edit("horizon = 10", "horizon = 0"),
        K::NonPositive,
        "design.horizon",
    );
    let scaled = edit("horizon = 10", "horizon = 10\nstate_scaling = [1.0, 0.0]");
    expect(&scaled, K::NonPositive, "design.state_scaling[1]");
    let cost = edit(
        "horizon = 10",
        "horizon = 10\n[design.cost]\nqc = [1.0, 0.0]",
    );
    expect(&cost, K::NonPositive, "design.cost.qc[1]");
    let cost = edit("horizon = 10", "horizon = 10\n[design.cost]\nrc = [-1.0]");
    expect(&cost, K::NonPositive, "design.cost.rc[0]");
    let solver = edit(
        "horizon = 10",
        "horizon = 10\n[design.solver]\ntol_gap_abs = 0.0",
    );
    expect(&solver, K::NonPositive, "design.solver.tol_gap_abs");
    let solver = edit(
        "horizon = 10",
        "horizon = 10\n[design.solver]\nmax_iter = 0",
    );
    expect(&solver, K::NonPositive, "design.solver.max_iter");
    let budget = edit(
        "horizon = 10",
        "horizon = 10\n[design.dd]\ndelay_budget = -1",
    );
    expect(&budget, K::NonPositive, "design.dd.delay_budget");
}

#[test]
fn network_conditions() {
    // Boundary cases that hold: tau_c_max = tau_max (23), 2 tau_max = mati (24).
    let ok = edit("tau_c_max = 1", "tau_c_max = 5\ntau_max = 5");
    let m = parse_model(&ok, FILE).unwrap();
    assert_eq!(m.network.tau_max, Some(5));
    assert!(parse_model(&edit("tau_c_max = 1", "tau_c_max = 5"), FILE).is_ok());
    assert!(parse_model(&edit("tau_c_max = 1", "tau_c_max = 0\ntau_max = 0"), FILE).is_ok());
    // Just past each boundary.
    expect(
        &edit("tau_c_max = 1", "tau_c_max = 5\ntau_max = 4"),
        K::NetworkCondition,
        "network.tau_max",
    );
    expect(
        &edit("tau_c_max = 1", "tau_c_max = 1\ntau_max = 6"),
        K::NetworkCondition,
        "network.tau_max",
    );
    expect(
        &edit("tau_c_max = 1", "tau_c_max = 6"),
        K::NetworkCondition,
        "network.tau_c_max",
    );
    // mati = 1 leaves no tau_max >= 1 with 2 tau_max <= mati: the parser says so (the
    // design used to fail later with an SDP search over an empty range).
    let e = expect(
        &edit("mati = 10", "mati = 1").replacen("tau_c_max = 1", "tau_c_max = 0", 1),
        K::NetworkCondition,
        "network.mati",
    );
    assert!(e.to_string().contains("mati must be >= 2"), "{e}");
    // Large values do not overflow the checks.
    let big = edit("mati = 10", "mati = 4294967295").replacen(
        "tau_c_max = 1",
        "tau_c_max = 4294967295",
        1,
    );
    expect(&big, K::NetworkCondition, "network.tau_c_max");
}

#[test]
fn no_vertices() {
    let none = BASE.split("[[vertex]]").next().unwrap().to_string()
        + "[network]\nmati = 10\ntau_c_max = 1\n";
    expect(&none, K::NoVertices, "vertex");
    expect(&format!("vertex = []\n{}", none), K::NoVertices, "vertex");
}

#[test]
fn input_set_conflicts() {
    expect(
        &edit("u_max = [1.0]", "u_max = [1.0]\nu_radius = 2.0"),
        K::InputSetConflict,
        "u_max",
    );
    let e = expect(&edit("u_max = [1.0]\n", ""), K::InputSetConflict, "u_max");
    assert!(e.to_string().contains("u_radius"), "{e}");
    let m = parse_model(&edit("u_max = [1.0]", "u_radius = 2.0"), FILE).unwrap();
    assert_eq!(m.input, InputSet::Ball { u_radius: 2.0 });
}

#[test]
fn vertex_forms() {
    // Neither form.
    let empty = edit("phi = [[1.0, 0.1], [0.0, 0.9]]\ng = [[0.0], [0.12]]\n", "");
    expect(&empty, K::VertexForm, "vertex[1]");
    // Both forms.
    expect(
        &edit(
            "g = [[0.0], [0.12]]",
            "g = [[0.0], [0.12]]\nb = [[0.0], [1.0]]",
        ),
        K::VertexForm,
        "vertex[1]",
    );
    // Forms differ between vertices.
    let mixed = edit(
        "phi = [[1.0, 0.1], [0.0, 0.9]]\ng = [[0.0], [0.12]]",
        "a = [[0.0, 1.0], [0.0, 0.0]]\nb = [[0.0], [1.0]]",
    );
    expect(&mixed, K::VertexForm, "vertex[1]");
    // discretization with discrete vertices.
    expect(
        &edit(
            "sampling_time = 0.1",
            "sampling_time = 0.1\ndiscretization = \"zoh\"",
        ),
        K::VertexForm,
        "discretization",
    );
    // [robot] together with [[vertex]].
    let robot = std::fs::read_to_string(fixture("bad_robot.toml")).unwrap();
    let both = robot.replace(
        "[network]",
        "[[vertex]]\nphi = [[1.0]]\ng = [[1.0]]\n\n[network]",
    );
    expect(&both, K::VertexForm, "vertex");
    // [robot] with a discretization (the generator always uses Euler).
    let disc = robot.replace(
        "sampling_time = 0.01",
        "sampling_time = 0.01\ndiscretization = \"euler\"",
    );
    expect(&disc, K::VertexForm, "discretization");
}

#[test]
fn robot_parameters() {
    let robot = std::fs::read_to_string(fixture("bad_robot.toml")).unwrap();
    let good = robot.replace("v_ref = 0.2", "v_ref = 0.5");
    let m = parse_model(&good, "r.toml").unwrap();
    assert_eq!((m.l(), m.n(), m.m()), (16, 5, 2));
    expect(
        &good.replace("mass = 5.0", "mass = 0.0"),
        K::Robot,
        "robot.mass",
    );
    expect(
        &good.replace("b_w = 0.05", "b_w = -1.0"),
        K::Robot,
        "robot.b_w",
    );
    expect(
        &good.replace("0.3, 1.2, 3.0]", "0.3, 3.5, 3.0]"),
        K::Robot,
        "x_max[3]",
    );
    // Overflowing parameters give a non-finite error, not NaN vertices.
    let tiny = good
        .replace("mass = 5.0", "mass = 1e-300")
        .replace("wheel_radius = 0.05", "wheel_radius = 1e-300");
    expect(&tiny, K::NonFinite, "robot");
}

#[test]
fn continuous_vertices_use_the_requested_discretization() {
    let cont = edit(
        "phi = [[1.0, 0.1], [0.0, 1.0]]\ng = [[0.0], [0.1]]",
        "a = [[0.0, 1.0], [0.0, 0.0]]\nb = [[0.0], [1.0]]",
    )
    .replacen(
        "phi = [[1.0, 0.1], [0.0, 0.9]]\ng = [[0.0], [0.12]]",
        "a = [[0.0, 1.0], [0.0, -1.0]]\nb = [[0.0], [2.0]]",
        1,
    );
    let zoh = parse_model(&cont, FILE).unwrap();
    // Default zoh on the double integrator: G = [T^2/2, T].
    assert!((zoh.vertices[0].g[(0, 0)] - 0.005).abs() < 1e-15);
    // Second vertex: x2' = -x2 + 2u => phi22 = e^-0.1, g2 = 2(1 - e^-0.1).
    assert!((zoh.vertices[1].phi[(1, 1)] - (-0.1f64).exp()).abs() < 1e-15);
    assert!((zoh.vertices[1].g[(1, 0)] - 2.0 * (1.0 - (-0.1f64).exp())).abs() < 1e-15);
    let euler = parse_model(
        &cont.replacen(
            "sampling_time = 0.1",
            "sampling_time = 0.1\ndiscretization = \"euler\"",
            1,
        ),
        FILE,
    )
    .unwrap();
    assert_eq!(euler.vertices[0].g[(0, 0)], 0.0);
    assert!((euler.vertices[1].phi[(1, 1)] - 0.9).abs() < 1e-15);
    assert!((euler.vertices[1].g[(1, 0)] - 0.2).abs() < 1e-15);
}

// ----------------------------------------------------------------------------- no panics

/// The invariants documented in `model.rs` for any model the parser accepts.
fn assert_invariants(m: &Model) {
    let (n, mm) = (m.n(), m.m());
    assert!(m.l() >= 1 && n >= 1 && mm >= 1);
    for v in &m.vertices {
        assert_eq!(v.phi.shape(), (n, n));
        assert_eq!(v.g.shape(), (n, mm));
        assert!(v.phi.iter().chain(v.g.iter()).all(|x| x.is_finite()));
    }
    assert!(m.sampling_time.is_finite() && m.sampling_time > 0.0);
    assert_eq!(m.x_max.len(), n);
    assert!(m.x_max.iter().all(|x| x.is_finite() && *x > 0.0));
    match &m.input {
        InputSet::Box { u_max } => {
            assert_eq!(u_max.len(), mm);
            assert!(u_max.iter().all(|x| x.is_finite() && *x > 0.0));
        }
        InputSet::Ball { u_radius } => assert!(u_radius.is_finite() && *u_radius > 0.0),
    }
    let net = &m.network;
    assert!(net.mati >= 1 && 2 * u64::from(net.tau_c_max) <= u64::from(net.mati));
    if let Some(t) = net.tau_max {
        assert!(net.tau_c_max <= t && 2 * u64::from(t) <= u64::from(net.mati));
    }
    assert_eq!(m.options.state_scaling.len(), n);
    assert_eq!(m.options.cost.qc.len(), n);
    assert_eq!(m.options.cost.rc.len(), mm);
    assert!(m.options.horizon >= 1);
}

fn parse_no_panic(text: &str) {
    match parse_model(text, "fuzz.toml") {
        Ok(m) => assert_invariants(&m),
        Err(e) => assert!(e.to_string().contains("fuzz.toml"), "{e}"),
    }
}

/// Replacement values for the structured fuzz: every TOML type, bad numbers, edge sizes.
fn wild_value() -> impl Strategy<Value = toml::Value> {
    use toml::Value as V;
    prop_oneof![
        Just(V::Float(f64::NAN)),
        Just(V::Float(f64::INFINITY)),
        Just(V::Float(-1.0)),
        Just(V::Float(0.0)),
        Just(V::Float(1e308)),
        Just(V::Float(1e-308)),
        Just(V::Integer(0)),
        Just(V::Integer(-1)),
        Just(V::Integer(i64::MAX)),
        Just(V::Integer(3)),
        Just(V::String("zoh".into())),
        Just(V::String("".into())),
        Just(V::Boolean(true)),
        Just(V::Array(vec![])),
        Just(V::Array(vec![V::Array(vec![])])),
        Just(V::Array(vec![V::Float(1.0), V::Array(vec![V::Float(1.0)])])),
        Just(V::Table(toml::Table::new())),
        (-1e3f64..1e3).prop_map(V::Float),
        prop::collection::vec(-10.0f64..10.0, 0..4)
            .prop_map(|v| V::Array(v.into_iter().map(V::Float).collect())),
    ]
}

/// Replace the `k`-th leaf (in a depth-first walk) of `v` by `new`, or delete it.
fn mutate(v: &mut toml::Value, k: &mut usize, new: &toml::Value, delete: bool) -> bool {
    match v {
        toml::Value::Table(t) => {
            let keys: Vec<String> = t.keys().cloned().collect();
            for key in keys {
                if *k == 0 {
                    if delete {
                        t.remove(&key);
                    } else {
                        t.insert(key, new.clone());
                    }
                    return true;
                }
                *k -= 1;
                if mutate(t.get_mut(&key).unwrap(), k, new, delete) {
                    return true;
                }
            }
            false
        }
        toml::Value::Array(items) => {
            for i in 0..items.len() {
                if *k == 0 {
                    if delete {
                        items.remove(i);
                    } else {
                        items[i] = new.clone();
                    }
                    return true;
                }
                *k -= 1;
                if mutate(&mut items[i], k, new, delete) {
                    return true;
                }
            }
            false
        }
        _ => false,
    }
}

fn seeds() -> Vec<String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut s: Vec<String> = [
        "../../examples/robot/robot.toml",
        "../../examples/textbook/kothare_antenna.toml",
        "../../examples/textbook/double_integrator.toml",
        "tests/fixtures/models/valid_full.toml",
    ]
    .iter()
    .map(|p| std::fs::read_to_string(dir.join(p)).unwrap())
    .collect();
    s.push(BASE.to_string());
    s
}

proptest! {
    // 256 cases by default; set PROPTEST_CASES for a longer fuzz run.

    /// Arbitrary text never panics.
    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,300}") {
        parse_no_panic(&text);
    }

    /// TOML-ish garbage never panics.
    #[test]
    fn tomlish_garbage_never_panics(text in "[\\[\\]{}a-z_=0-9.,+\\- \n\"']{0,300}") {
        parse_no_panic(&text);
    }

    /// Byte-level edits of valid files never panic.
    #[test]
    fn garbled_valid_files_never_panic(
        seed in 0usize..5,
        edits in prop::collection::vec((any::<prop::sample::Index>(), 0usize..8, prop::sample::select(vec![
            "nan", "inf", "-1", "0", "[[", "]]", "[", "]", "=", "\"x\"", ",", "\n", "1e400",
            "99999999999999999999", "\n[[vertex]]\n", "phi = [[1.0]]\n", "\n[robot]\n", "#",
        ])), 1..6),
    ) {
        let mut text = seeds()[seed].clone();
        for (at, del, ins) in edits {
            let mut pos = at.index(text.len() + 1);
            while !text.is_char_boundary(pos) { pos -= 1; }
            let end = (pos + del).min(text.len());
            let mut end = end;
            while !text.is_char_boundary(end) { end += 1; }
            text.replace_range(pos..end, ins);
        }
        parse_no_panic(&text);
    }

    /// Structured edits (replace or delete any value) of valid files never panic, and
    /// whatever is accepted satisfies the Model invariants.
    #[test]
    fn structured_edits_never_panic(
        seed in 0usize..5,
        edits in prop::collection::vec((0usize..400, wild_value(), any::<bool>()), 1..4),
    ) {
        let mut v = toml::Value::Table(seeds()[seed].parse::<toml::Table>().unwrap());
        for (k, new, delete) in edits {
            let mut k = k;
            mutate(&mut v, &mut k, &new, delete);
        }
        if let toml::Value::Table(t) = &v {
            if let Ok(text) = toml::to_string(t) {
                parse_no_panic(&text);
            }
        }
    }
}

#[test]
fn deeply_nested_input_does_not_overflow_the_stack() {
    let deep = format!("a = {}1{}", "[".repeat(5000), "]".repeat(5000));
    parse_no_panic(&deep);
    let deep = format!(
        "sampling_time = 0.1\n[[vertex]]\nphi = {}",
        "[".repeat(100_000)
    );
    parse_no_panic(&deep);
}

/// `[design] cover`: points read as given; a wrong length or a zero point is refused,
/// naming the point.
#[test]
fn cover_points_are_read_and_checked() {
    let m = parse_model(
        &edit(
            "horizon = 10\n",
            "horizon = 10\ncover = [[0.5, -1.0], [1.0, 0.0]]\n",
        ),
        FILE,
    )
    .unwrap();
    assert_eq!(m.options.cover, vec![vec![0.5, -1.0], vec![1.0, 0.0]]);
    assert!(parse_model(BASE, FILE).unwrap().options.cover.is_empty());
    let e = expect(
        &edit(
            "horizon = 10\n",
            "horizon = 10\ncover = [[0.5, -1.0, 2.0]]\n",
        ),
        K::Dimension,
        "design.cover[0]",
    );
    assert!(
        e.to_string().contains("3 entries, the plant has 2 states"),
        "{e}"
    );
    let e = expect(
        &edit(
            "horizon = 10\n",
            "horizon = 10\ncover = [[1.0, 1.0], [0.0, 0.0]]\n",
        ),
        K::InvalidValue,
        "design.cover[1]",
    );
    assert!(e.to_string().contains("zero"), "{e}");
}
