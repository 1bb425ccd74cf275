//! The shipped example model files parse and give the documented plants.
use netmpc_design::matrix::Mat;
use netmpc_design::model::{IncrementModel, InputSet, Model};
use netmpc_design::model_file::{load_model, parse_model};
use netmpc_design::robot::{self, RobotParams};
use std::path::{Path, PathBuf};

fn examples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

fn load(rel: &str) -> Model {
    let p = examples_dir().join(rel);
    load_model(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn toml_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            toml_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "toml") {
            out.push(p);
        }
    }
}

/// A model file is a TOML file with `sampling_time`, `[network]` and a plant
/// (`[[vertex]]` or `[robot]`) at the top level (docs/model-format.md); other TOML files
/// under `examples/` (scenarios, ...) are not model files.
fn is_model_file(text: &str) -> bool {
    match text.parse::<toml::Table>() {
        Ok(t) => {
            t.contains_key("sampling_time")
                && t.contains_key("network")
                && (t.contains_key("vertex") || t.contains_key("robot"))
        }
        Err(_) => false,
    }
}

fn max_abs_diff(a: &Mat, b: &Mat) -> f64 {
    assert_eq!(a.shape(), b.shape());
    (a - b).iter().map(|x| x.abs()).fold(0.0, f64::max)
}

#[test]
fn every_example_model_file_parses() {
    let mut files = Vec::new();
    toml_files(&examples_dir(), &mut files);
    files.sort();
    let mut models = 0;
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        if !is_model_file(&text) {
            continue;
        }
        let m = parse_model(&text, &f.display().to_string())
            .unwrap_or_else(|e| panic!("example does not parse: {e}"));
        assert!(m.l() >= 1 && m.n() >= 1 && m.m() >= 1, "{}", f.display());
        models += 1;
    }
    assert!(
        models >= 3,
        "expected the robot and two textbook models, found {models} model files in {files:?}"
    );
}

#[test]
fn robot_model_has_sixteen_vertices_from_the_generator() {
    let m = load("robot/robot.toml");
    assert_eq!(m.name, "robot");
    assert_eq!((m.l(), m.n(), m.m()), (16, 5, 2));
    assert_eq!(m.sampling_time, 0.01);
    assert_eq!(
        m.input,
        InputSet::Box {
            u_max: vec![0.5, 0.5]
        }
    );
    assert_eq!(m.x_max, vec![1.0, 1.0, 0.3, 1.2, 3.0]);
    assert_eq!(
        (m.network.mati, m.network.tau_c_max, m.network.tau_max),
        (20, 1, None)
    );
    assert_eq!(m.options.horizon, 50);
    assert_eq!(m.options.dd.increment_model, IncrementModel::Global);
    let p = m.robot.clone().expect("robot params are recorded");
    let want = RobotParams {
        mass: 5.0,
        inertia: 0.1,
        wheel_radius: 0.05,
        half_axle: 0.15,
        b_v: 1.0,
        b_w: 0.05,
        v_ref: 0.5,
        omega_ref_max: 0.5,
    };
    assert_eq!(p, want);
    // The vertices are the generator's, and the generator is independently spot-checked:
    // G = T_c B with B[2] = 1/(r M) = 4 and B[4] = L/(r J) = 30.
    assert_eq!(
        m.vertices,
        robot::pldi_vertices(&p, &m.x_max, 0.01).unwrap()
    );
    let g = &m.vertices[0].g;
    assert!((g[(2, 0)] - 0.04).abs() < 1e-15 && (g[(2, 1)] - 0.04).abs() < 1e-15);
    assert!((g[(4, 0)] + 0.30).abs() < 1e-15 && (g[(4, 1)] - 0.30).abs() < 1e-15);
    // The initial heading error pi/3 lies inside the PLDI box.
    assert!(std::f64::consts::FRAC_PI_3 < m.x_max[3]);
    // Defaults: state scaling = x_max, unit cost weights.
    assert_eq!(m.options.state_scaling, m.x_max);
    assert_eq!(m.options.cost.qc, vec![1.0; 5]);
    assert_eq!(m.options.cost.rc, vec![1.0; 2]);
}

#[test]
fn kothare_antenna_has_the_published_matrices() {
    let m = load("textbook/kothare_antenna.toml");
    assert_eq!((m.l(), m.n(), m.m()), (2, 2, 1));
    let kappa = 0.787;
    for (v, alpha) in m.vertices.iter().zip([0.1, 10.0]) {
        let phi = Mat::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0 - 0.1 * alpha]);
        let g = Mat::from_row_slice(2, 1, &[0.0, 0.1 * kappa]);
        assert!(max_abs_diff(&v.phi, &phi) < 1e-15, "alpha = {alpha}");
        assert!(max_abs_diff(&v.g, &g) < 1e-15, "alpha = {alpha}");
    }
    assert_eq!(m.input, InputSet::Box { u_max: vec![2.0] });
    assert_eq!(m.network.tau_max, Some(4));
    assert_eq!(m.options.horizon, 20);
    assert!(m.robot.is_none());
}

#[test]
fn double_integrator_is_discretised_by_zoh() {
    let m = load("textbook/double_integrator.toml");
    assert_eq!((m.l(), m.n(), m.m()), (2, 2, 1));
    let t = 0.1;
    for (v, k) in m.vertices.iter().zip([0.8, 1.2]) {
        let phi = Mat::from_row_slice(2, 2, &[1.0, t, 0.0, 1.0]);
        let g = Mat::from_row_slice(2, 1, &[k * t * t / 2.0, k * t]);
        assert!(max_abs_diff(&v.phi, &phi) < 1e-14, "k = {k}");
        assert!(max_abs_diff(&v.g, &g) < 1e-14, "k = {k}");
    }
    assert_eq!(m.input, InputSet::Ball { u_radius: 1.0 });
    assert_eq!(m.options.cost.qc, vec![1.0, 0.1]);
    assert_eq!(m.options.cost.rc, vec![0.1]);
    assert_eq!(m.options.iod.increment_model, IncrementModel::Free);
    assert_eq!(m.options.iod.delay_budget, None);
    assert_eq!(m.options.dd.delay_budget, None);
}

/// The model survives a JSON round trip (it is embedded in DESIGN.json).
#[test]
fn models_round_trip_through_json() {
    for rel in ["robot/robot.toml", "textbook/kothare_antenna.toml"] {
        let m = load(rel);
        let json = serde_json::to_string(&m).unwrap();
        let back: Model = serde_json::from_str(&json).unwrap();
        assert_eq!(back, m, "{rel}");
    }
}

/// The TOML blocks of `docs/model-format.md` are valid model files, and its "full
/// example" is the `valid_full.toml` fixture.
#[test]
fn documentation_examples_parse() {
    let doc_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/model-format.md");
    let doc = std::fs::read_to_string(&doc_path).unwrap();
    let blocks: Vec<&str> = doc
        .split("```toml\n")
        .skip(1)
        .map(|b| b.split("```").next().unwrap())
        .collect();
    assert!(
        blocks.len() >= 3,
        "expected at least 3 toml blocks in the docs"
    );
    let models: Vec<Model> = blocks
        .iter()
        .enumerate()
        .map(|(i, b)| {
            parse_model(b, &format!("doc-block-{i}.toml")).unwrap_or_else(|e| panic!("{e}"))
        })
        .collect();
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/models/valid_full.toml");
    let full = load_model(&fixture).unwrap();
    assert!(
        models.contains(&full),
        "the docs' full example differs from valid_full.toml"
    );
    // Every error class is documented.
    for kind in [
        "Io",
        "Syntax",
        "MissingField",
        "UnknownField",
        "WrongType",
        "InvalidValue",
        "Dimension",
        "NonFinite",
        "NonPositive",
        "NetworkCondition",
        "NoVertices",
        "InputSetConflict",
        "VertexForm",
        "Robot",
    ] {
        assert!(
            doc.contains(&format!("| `{kind}` |")),
            "error class {kind} is not documented"
        );
    }
}
