//! Simulation, Monte-Carlo campaigns and comparisons (netmpc-sim), with the GIL released:
//! the same functions `netmpc simulate`, `netmpc campaign` and `netmpc compare` call, with
//! the same seeds (`netmpc_sim::campaign::run_seed`, shards `r % n == i`) and the same
//! `runs.csv` text, so that results are identical to the CLI's.
use crate::convert::{dict_to_table, json, table_text, to_py};
use crate::design::PyDesign;
use crate::errors::{other, scenario_error};
use netmpc_core::codec::ScalarWidth;
use netmpc_core::predict::Compensation;
use netmpc_sim::campaign::{
    aggregate, parse_runs_csv, run_campaign, run_seed, shard_runs, write_runs_csv, RunRow,
};
use netmpc_sim::manifest::{merge_shards, Manifest, Shard};
use netmpc_sim::ncs_roles::NcsOptions;
use netmpc_sim::ndc::compare::{run_pair, Trace};
use netmpc_sim::ndc::{NdcSettings, QpMethod};
use netmpc_sim::scenario::{load_scenario, parse_scenario, Precision, Scenario};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;

/// A scenario from a path or a dict in the scenario format, and the text it was read
/// from (hashed into campaign manifests as the CLI hashes the file).
pub fn scenario(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<(Scenario, String)> {
    if let Ok(d) = obj.cast::<PyDict>() {
        let text = table_text(&dict_to_table(d, "")?)?;
        let dir = std::env::current_dir().unwrap_or_default();
        let sc =
            parse_scenario(&text, "<scenario dict>", &dir).map_err(|e| scenario_error(py, &e))?;
        return Ok((sc, text));
    }
    let path: PathBuf = obj.extract()?;
    let sc = load_scenario(&path).map_err(|e| scenario_error(py, &e))?;
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    Ok((sc, text))
}

/// The NCS-MPC options: the explicit argument wins, then the scenario's `[scheme]`,
/// then the defaults (the precedence of the CLI's `--precision`, `--wire`,
/// `--compensation`).
pub fn ncs_options(
    precision: Option<&str>,
    sc: &Scenario,
    wire: &str,
    compensation: Option<&str>,
) -> PyResult<NcsOptions> {
    let mut o = NcsOptions {
        precision: match precision {
            None => sc.precision,
            Some("f64") => Precision::F64,
            Some("f32") => Precision::F32,
            Some(p) => {
                return Err(PyValueError::new_err(format!(
                    "precision {p:?}: use \"f64\" or \"f32\""
                )))
            }
        },
        wire: match wire {
            "f32" => ScalarWidth::F32,
            "f64" => ScalarWidth::F64,
            w => {
                return Err(PyValueError::new_err(format!(
                    "wire {w:?}: use \"f32\" or \"f64\""
                )))
            }
        },
        ..NcsOptions::default()
    };
    sc.compensation.apply(&mut o);
    match compensation {
        None => {}
        Some("none") => o.compensation = Compensation::None,
        Some("predict") => o.compensation = Compensation::Predict,
        Some("window") => o.compensation = Compensation::Window,
        Some(c) => {
            return Err(PyValueError::new_err(format!(
                "compensation {c:?}: use \"none\", \"predict\" or \"window\""
            )))
        }
    }
    Ok(o)
}

fn run_error(py: Python<'_>, sc: &Scenario, e: impl std::fmt::Display) -> PyErr {
    other(py, "RunError", Some(&sc.file), e)
}

/// One closed-loop run (`netmpc simulate`): writes `trace.csv` (one row in
/// `trace_every`; 0: none) and the robot's `robot_path.csv` into `out_dir`, returns the
/// summary dict. `seed` overrides the scenario's.
#[pyfunction]
#[pyo3(signature = (design, scenario_obj, out_dir, seed=None, precision=None, wire="f32", compensation=None, trace_every=1))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    design: &PyDesign,
    scenario_obj: &Bound<'py, PyAny>,
    out_dir: PathBuf,
    seed: Option<u64>,
    precision: Option<&str>,
    wire: &str,
    compensation: Option<&str>,
    trace_every: u64,
) -> PyResult<Bound<'py, PyAny>> {
    let (sc, _) = scenario(py, scenario_obj)?;
    let opts = ncs_options(precision, &sc, wire, compensation)?;
    let seed = seed.unwrap_or(sc.seed);
    let a = &design.inner;
    let output = netmpc_sim::run::OutputOptions {
        trace_every,
        keep_trace: false,
    };
    let res = py.detach(|| {
        netmpc_sim::run::run_ncs_with(a, &sc, seed, opts, Some(out_dir.as_path()), output)
    });
    let mut out = res.map_err(|e| run_error(py, &sc, e))?;
    out.summary.design_check = design.record.clone();
    let v = to_py(py, &out.summary)?;
    let d = PyDict::new(py);
    d.set_item("summary", v)?;
    d.set_item("initial_state", out.initial_state)?;
    Ok(d.into_any())
}

/// The runs `runs` (indices) of a campaign with base seed `base_seed`, in parallel
/// (`netmpc_sim::campaign::run_campaign`, `threads` workers, default one per core);
/// `progress(done, total)` after each run. Returns the `runs.csv` text (header
/// included), as a shard of `netmpc campaign --shard` writes it.
#[pyfunction]
#[pyo3(signature = (design, scenario_obj, base_seed, runs, precision=None, wire="f32", compensation=None, threads=None, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn campaign_runs(
    py: Python<'_>,
    design: &PyDesign,
    scenario_obj: &Bound<'_, PyAny>,
    base_seed: u64,
    runs: Vec<u64>,
    precision: Option<&str>,
    wire: &str,
    compensation: Option<&str>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    let (sc, _) = scenario(py, scenario_obj)?;
    let opts = ncs_options(precision, &sc, wire, compensation)?;
    let a = &design.inner;
    let total = runs.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = || {
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if let Some(f) = &progress {
            Python::attach(|py| {
                if let Err(e) = f.call1(py, (k, total)) {
                    e.print(py);
                }
            });
        }
    };
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        b = b.num_threads(t);
    }
    let pool = b
        .build()
        .map_err(|e| PyValueError::new_err(format!("thread pool: {e}")))?;
    let res = py.detach(|| pool.install(|| run_campaign(a, &sc, base_seed, &runs, opts, &tick)));
    let rows = res.map_err(|e| run_error(py, &sc, e))?;
    Ok(runs_text(&rows))
}

fn runs_text(rows: &[RunRow]) -> String {
    // The CLI's writer, so that the text is byte-identical to `runs.csv`.
    let bytes = write_runs_csv(Vec::new(), rows).unwrap_or_default();
    String::from_utf8(bytes).unwrap_or_default()
}

/// Merge shard results as `netmpc campaign --merge` does (`merge_shards`: every shard
/// once, each with exactly its runs), for the campaign `(runs, base_seed)` of one design
/// and scenario. `shards` are `(index, count, runs.csv text)`. Returns the merged
/// `runs.csv` text and the aggregate (`campaign.json`'s fields) as a dict.
#[pyfunction]
#[pyo3(signature = (shards, runs, base_seed, design_hash, scenario_hash, options))]
pub fn merge_runs<'py>(
    py: Python<'py>,
    shards: Vec<(u64, u64, String)>,
    runs: u64,
    base_seed: u64,
    design_hash: String,
    scenario_hash: String,
    options: (String, String, String),
) -> PyResult<(String, Bound<'py, PyAny>)> {
    let mut parsed = Vec::with_capacity(shards.len());
    for (i, n, text) in &shards {
        let source = format!("shard {i}/{n}");
        let rows = parse_runs_csv(text, &source).map_err(|e| other(py, "RunError", None, e))?;
        parsed.push(Shard {
            source,
            manifest: Manifest {
                netmpc_version: env!("CARGO_PKG_VERSION").into(),
                runs,
                shard_index: *i,
                shard_count: *n,
                base_seed,
                design_hash: design_hash.clone(),
                scenario_hash: scenario_hash.clone(),
                precision: options.0.clone(),
                wire: options.1.clone(),
                compensation: options.2.clone(),
            },
            rows,
        });
    }
    let rows =
        merge_shards(&parsed).map_err(|e| other(py, "RunError", None, format!("merge: {e}")))?;
    Ok((runs_text(&rows), to_py(py, &aggregate(&rows))?))
}

/// The aggregate (`campaign.json` fields) of a `runs.csv` text.
#[pyfunction]
pub fn aggregate_runs<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    let rows = parse_runs_csv(text, "runs.csv").map_err(|e| other(py, "RunError", None, e))?;
    to_py(py, &aggregate(&rows))
}

/// The run indices of shard `index/count` of a campaign of `runs` runs, and their seeds.
#[pyfunction]
pub fn shard_seeds(runs: u64, index: u64, count: u64, base_seed: u64) -> PyResult<Vec<(u64, u64)>> {
    if count == 0 || index >= count {
        return Err(PyValueError::new_err(format!(
            "shard {index}/{count}: need 0 <= index < count"
        )));
    }
    Ok(shard_runs(runs, index, count)
        .into_iter()
        .map(|r| (r, run_seed(base_seed, r)))
        .collect())
}

/// Manifest labels `(precision, wire, compensation)` of the options, as the CLI writes them.
#[pyfunction]
#[pyo3(signature = (scenario_obj, precision=None, wire="f32", compensation=None))]
pub fn option_labels(
    py: Python<'_>,
    scenario_obj: &Bound<'_, PyAny>,
    precision: Option<&str>,
    wire: &str,
    compensation: Option<&str>,
) -> PyResult<(String, String, String, String)> {
    let (sc, text) = scenario(py, scenario_obj)?;
    let o = ncs_options(precision, &sc, wire, compensation)?;
    Ok((
        precision
            .map(str::to_string)
            .unwrap_or_else(|| format!("{:?}", sc.precision).to_lowercase()),
        wire.to_string(),
        o.compensation_label().to_string(),
        format!("blake3:{}", blake3::hash(text.as_bytes()).to_hex()),
    ))
}

fn trace_dict<'py>(py: Python<'py>, t: &Trace) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", &t.time)?;
    d.set_item("x", PyList::new(py, &t.x)?)?;
    d.set_item("u", PyList::new(py, &t.u)?)?;
    d.set_item("tau_sc", &t.tau_sc)?;
    d.set_item("tau_ca", &t.tau_ca)?;
    d.set_item("sent", &t.sent)?;
    Ok(d)
}

/// NCS-MPC as printed, predictive NCS-MPC and MPC-NDC on identical channel tapes
/// (`netmpc compare`): `runs` seeds (`seed` itself when `runs == 1`, else
/// `run_seed(seed, r)`), sequential. Returns `{"comparison", "rows", "traces"}`:
/// `comparison.json` of the first seed, one metrics dict per run and scheme, and the
/// first seed's traces.
#[pyfunction]
#[pyo3(signature = (design, scenario_obj, runs=1, seed=None, ndc_solver="active-set", ndc_horizon=33, delta_ca=0, precision=None, wire="f32"))]
#[allow(clippy::too_many_arguments)]
pub fn compare<'py>(
    py: Python<'py>,
    design: &PyDesign,
    scenario_obj: &Bound<'py, PyAny>,
    runs: u64,
    seed: Option<u64>,
    ndc_solver: &str,
    ndc_horizon: usize,
    delta_ca: u32,
    precision: Option<&str>,
    wire: &str,
) -> PyResult<Bound<'py, PyAny>> {
    if runs == 0 {
        return Err(PyValueError::new_err("runs must be at least 1"));
    }
    let (sc, _) = scenario(py, scenario_obj)?;
    let opts = ncs_options(precision, &sc, wire, None)?;
    let method = QpMethod::from_name(ndc_solver).ok_or_else(|| {
        PyValueError::new_err(format!(
            "ndc_solver {ndc_solver:?}: use active-set, fista, clarabel or clarabel-rebuild"
        ))
    })?;
    let settings = NdcSettings::default()
        .horizon(ndc_horizon)
        .delta_ca(delta_ca)
        .qp_method(method);
    let base = seed.unwrap_or(sc.seed);
    let seeds: Vec<u64> = if runs == 1 {
        vec![base]
    } else {
        (0..runs).map(|r| run_seed(base, r)).collect()
    };
    let a = &design.inner;
    let res = py.detach(|| {
        let mut rows = Vec::new();
        let mut first = None;
        for (r, &s) in seeds.iter().enumerate() {
            let pair = run_pair(a, &sc, s, &settings, opts)
                .map_err(|e| format!("comparison run {r} (seed {s}): {e}"))?;
            for (name, m) in [
                ("ncs_mpc", &pair.ncs.metrics),
                ("ncs_mpc_predictive", &pair.ncs_pred.metrics),
                ("mpc_ndc", &pair.ndc.metrics),
            ] {
                let mut v = serde_json::to_value(m).map_err(|e| e.to_string())?;
                if let serde_json::Value::Object(o) = &mut v {
                    o.insert("run".into(), (r as u64).into());
                    o.insert("seed".into(), s.into());
                    o.insert("scheme".into(), name.into());
                }
                rows.push(v);
            }
            if first.is_none() {
                first = Some(pair);
            }
        }
        Ok::<_, String>((rows, first.expect("runs >= 1")))
    });
    let (rows, pair) = res.map_err(|e| run_error(py, &sc, e))?;
    let cmp = pair.comparison(&settings, a.model.sampling_time);
    let d = PyDict::new(py);
    d.set_item("comparison", to_py(py, &cmp)?)?;
    d.set_item(
        "rows",
        json(py, &serde_json::Value::Array(rows).to_string())?,
    )?;
    let traces = PyDict::new(py);
    traces.set_item("ncs_mpc", trace_dict(py, &pair.ncs.trace)?)?;
    traces.set_item("ncs_mpc_predictive", trace_dict(py, &pair.ncs_pred.trace)?)?;
    traces.set_item("mpc_ndc", trace_dict(py, &pair.ndc.trace)?)?;
    d.set_item("traces", traces)?;
    Ok(d.into_any())
}
