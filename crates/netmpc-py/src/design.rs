//! `Design`: a design artifact (`DESIGN.json`, docs/design-format.md), from
//! `netmpc_design::synth::design` (the GIL is released while it runs) or from a file
//! through the load checks every CLI command runs (`netmpc_design::load::load_verified`).
use crate::convert::{json, mat, to_py, vertices, VertexArrays};
use crate::errors::{other, raise};
use crate::model::PyModel;
use netmpc_design::artifact::{ClaimStatus, DesignArtifact, FamilyId};
use netmpc_design::certify::{certify, CertifySettings};
use netmpc_design::load::{
    check_hash, load_verified, to_json_with_hash, HashCheck, LoadError, LoadPolicy, LoadRecord,
};
use netmpc_design::synth::{design as run_design, DesignSettings, Progress};
use numpy::PyArray2;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Mutex;

/// A design artifact with the JSON text it is stored as (content hash included).
#[pyclass(name = "NativeDesign", module = "netmpc._native", frozen)]
pub struct PyDesign {
    pub inner: DesignArtifact,
    /// The artifact's JSON (with `content_hash`): what `save` writes and what
    /// `verify` checks the hash of.
    pub text: String,
    /// How it was checked at load (`None`: made in this process by `design`).
    pub record: Option<LoadRecord>,
}

impl PyDesign {
    /// A design made in memory (its JSON gets the content hash).
    pub fn new(inner: DesignArtifact) -> PyResult<Self> {
        let text = to_json_with_hash(&inner).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self {
            inner,
            text,
            record: None,
        })
    }
    /// `blake3:<hex>` content hash, as in a campaign manifest.
    pub fn content_hash(&self) -> String {
        let c = check_hash(&self.text)
            .map(|(_, c, _)| c)
            .unwrap_or_default();
        if c.starts_with("blake3:") {
            c
        } else {
            format!("blake3:{c}")
        }
    }
}

fn family(name: &str) -> PyResult<FamilyId> {
    match name {
        "dd" => Ok(FamilyId::Dd),
        "iod" => Ok(FamilyId::Iod),
        _ => Err(PyValueError::new_err(format!(
            "family {name:?}: use \"dd\" or \"iod\""
        ))),
    }
}

#[pymethods]
impl PyDesign {
    #[getter]
    fn name(&self) -> &str {
        &self.inner.model.name
    }
    #[getter]
    fn n(&self) -> usize {
        self.inner.model.vertices[0].phi.nrows()
    }
    #[getter]
    fn m(&self) -> usize {
        self.inner.model.vertices[0].g.ncols()
    }
    #[getter]
    fn sampling_time(&self) -> f64 {
        self.inner.model.sampling_time
    }
    #[getter]
    fn tau_max(&self) -> u32 {
        self.inner.tau_max
    }
    #[getter]
    fn mati(&self) -> u32 {
        self.inner.model.network.mati
    }
    #[getter]
    fn tau_c_max(&self) -> u32 {
        self.inner.model.network.tau_c_max
    }
    #[getter]
    fn x_max(&self) -> Vec<f64> {
        self.inner.model.x_max.clone()
    }
    #[getter(content_hash)]
    fn content_hash_py(&self) -> String {
        self.content_hash()
    }
    /// `(family, index)` of `T_sup`.
    #[getter]
    fn t_sup(&self) -> (&'static str, usize) {
        (self.inner.t_sup.family.as_str(), self.inner.t_sup.index)
    }
    /// The load check record (a dict) of a design read from a file, else `None`.
    #[getter]
    fn load_record<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.record.as_ref().map(|r| to_py(py, r)).transpose()
    }
    /// Names and units of states and inputs (`ModelRecord::signals`).
    fn signals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.model.signals())
    }
    /// The sets `P_i` (`E(P) = {x : x'Px <= 1}`) of a family, index 0 terminal.
    fn sets<'py>(
        &self,
        py: Python<'py>,
        family_name: &str,
    ) -> PyResult<Vec<Bound<'py, PyArray2<f64>>>> {
        let f = self.inner.family(family(family_name)?);
        Ok(f.sets.iter().map(|p| mat(py, p)).collect())
    }
    /// The gains `K_i` (m by n) of a family, `K_0` the terminal law.
    fn gains<'py>(
        &self,
        py: Python<'py>,
        family_name: &str,
    ) -> PyResult<Vec<Bound<'py, PyArray2<f64>>>> {
        let f = self.inner.family(family(family_name)?);
        Ok(f.gains.iter().map(|k| mat(py, k)).collect())
    }
    /// Scalars of a family: delay bound, certified margins, increment model, terminal
    /// construction.
    fn family_info<'py>(&self, py: Python<'py>, family_name: &str) -> PyResult<Bound<'py, PyDict>> {
        let f = self.inner.family(family(family_name)?);
        let d = PyDict::new(py);
        d.set_item("sets", f.sets.len())?;
        d.set_item("delay_bound", f.delay_bound)?;
        d.set_item("certified_delay_margin", f.certified_delay_margin)?;
        d.set_item("certified_predictive_margin", f.certified_predictive_margin)?;
        d.set_item("increment_model", to_py(py, &f.increment_model)?)?;
        d.set_item("terminal_construction", &f.terminal.construction)?;
        d.set_item("terminal_delay", f.terminal.delay)?;
        Ok(d)
    }
    /// The discrete vertices `[(Phi_j, G_j)]`.
    fn vertices<'py>(&self, py: Python<'py>) -> VertexArrays<'py> {
        vertices(py, &self.inner.model.vertices)
    }
    /// The stored claims `[{"name", "status", "margin", "detail"}]`.
    fn claims<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.claims)
    }
    /// The JSON text (schema netmpc.design.v1, with its content hash).
    fn to_json(&self) -> &str {
        &self.text
    }
    /// Write `DESIGN.json` atomically (the same bytes as `netmpc design -o`).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        netmpc_design::fsio::write_atomic(&path, self.text.as_bytes()).map_err(|e| {
            other(
                py,
                "NetmpcError",
                Some(&path.display().to_string()),
                format!("{}: cannot write: {e}", path.display()),
            )
        })
    }
    /// Re-check every claim without an optimizer, as `netmpc verify` does (GIL
    /// released). Returns the report as a dict with `verified`.
    #[pyo3(signature = (samples=None, seed=None))]
    fn verify<'py>(
        &self,
        py: Python<'py>,
        samples: Option<usize>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut settings = CertifySettings::default();
        if let Some(s) = samples {
            settings = settings.with_samples(s);
        }
        if let Some(s) = seed {
            settings = settings.with_seed(s);
        }
        let art = &self.inner;
        let text = &self.text;
        let out = py.detach(|| {
            let report = certify(art, &settings);
            let mismatches = report.compare_with_stored(&art.claims);
            let (hash_check, computed, _) = check_hash(text)?;
            let verified =
                report.all_hold() && mismatches.is_empty() && hash_check != HashCheck::Mismatch;
            Ok::<_, String>(serde_json::json!({
                "verified": verified,
                "certified": report.count(ClaimStatus::Certified),
                "empirical": report.count(ClaimStatus::Empirical),
                "violated": report.count(ClaimStatus::Violated),
                "report": report,
                "stored_claim_mismatches": mismatches,
                "content_hash": computed,
                "hash_check": hash_check,
            }))
        });
        let v = out.map_err(|e| other(py, "DesignFileError", None, e))?;
        json(py, &v.to_string())
    }
    /// Pickling (Dask ships designs to workers): rebuilt from the JSON text.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let py = slf.py();
        let f = py.import("netmpc._native")?.getattr("design_from_json")?;
        Ok((f, (slf.get().text.clone(),)))
    }
}

/// A design from its JSON text (structure checked; no certificate re-check: use it for
/// text this process wrote, e.g. unpickling).
#[pyfunction]
pub fn design_from_json(py: Python<'_>, text: String) -> PyResult<PyDesign> {
    let inner =
        DesignArtifact::from_json(&text).map_err(|e| other(py, "DesignFileError", None, e))?;
    Ok(PyDesign {
        inner,
        text,
        record: None,
    })
}

/// Read a design with the load checks of every CLI command (content hash, fast
/// certificates); refused unless `unverified`, as `--unverified`.
#[pyfunction]
#[pyo3(signature = (path, unverified=false))]
pub fn load_design(py: Python<'_>, path: PathBuf, unverified: bool) -> PyResult<PyDesign> {
    let policy = if unverified {
        LoadPolicy::Unverified
    } else {
        LoadPolicy::Verified
    };
    let file = path.display().to_string();
    let loaded = py.detach(|| load_verified(&path, policy)).map_err(|e| {
        let (field, reason) = match &e {
            LoadError::Rejected { failed, .. } => (failed.first().cloned(), e.to_string()),
            _ => (None, e.to_string()),
        };
        raise(
            py,
            "DesignFileError",
            &e.to_string(),
            Some(&file),
            field.as_deref(),
            &reason,
            "Load",
        )
    })?;
    let text =
        std::fs::read_to_string(&path).map_err(|e| other(py, "DesignFileError", Some(&file), e))?;
    Ok(PyDesign {
        inner: loaded.artifact,
        text,
        record: Some(loaded.record),
    })
}

/// Run the offline design (`netmpc design`) with the GIL released. `progress(event)` is
/// called with a dict (`{"kind": "stage", "name"}`, `{"kind": "step", "family", "index",
/// "of"}`, `{"kind": "note", "text"}`). Returns `(design, summary dict)`.
#[pyfunction]
#[pyo3(signature = (model, threads=None, force=false, progress=None))]
pub fn design<'py>(
    py: Python<'py>,
    model: &PyModel,
    threads: Option<usize>,
    force: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<(PyDesign, Bound<'py, PyAny>)> {
    let m = &model.inner;
    let est = netmpc_design::budget::Estimate::for_model(m);
    if let Err(why) = est.check() {
        if !force {
            let msg = format!(
                "{}: the design's SDPs are too large ({why}; {}); reduce the state dimension or the number of vertices, or pass force=True",
                model.origin,
                est.describe()
            );
            return Err(raise(
                py,
                "DesignError",
                &msg,
                Some(&model.origin),
                None,
                &msg,
                "Budget",
            ));
        }
    }
    let mut settings = DesignSettings::default();
    if let Some(t) = threads {
        settings = settings.threads(t);
    }
    let cb_error: Mutex<Option<PyErr>> = Mutex::new(None);
    let cb = |p: Progress| {
        let Some(f) = &progress else { return };
        Python::attach(|py| {
            let d = PyDict::new(py);
            let filled = match &p {
                Progress::Stage { name } => {
                    d.set_item("kind", "stage").and(d.set_item("name", name))
                }
                Progress::Step { family, index, of } => d
                    .set_item("kind", "step")
                    .and(d.set_item("family", family.as_str()))
                    .and(d.set_item("index", *index))
                    .and(d.set_item("of", *of)),
                Progress::Note(t) => d.set_item("kind", "note").and(d.set_item("text", t)),
                Progress::Solve(_) => return,
            };
            if let Err(e) = filled.and_then(|_| f.call1(py, (d,)).map(|_| ())) {
                let mut slot = cb_error.lock().unwrap();
                if slot.is_none() {
                    *slot = Some(e);
                }
            }
        });
    };
    let res = py.detach(|| run_design(m, &settings, &cb));
    if let Some(e) = cb_error.into_inner().unwrap() {
        return Err(e);
    }
    let out = res.map_err(|e| {
        let msg = format!("{}: design failed: {e}", model.origin);
        let (field, reason) = match &e {
            netmpc_design::synth::DesignError::Step { step, reason, .. } => {
                (Some(step.clone()), reason.clone())
            }
            other => (None, other.to_string()),
        };
        raise(
            py,
            "DesignError",
            &msg,
            Some(&model.origin),
            field.as_deref(),
            &reason,
            "Design",
        )
    })?;
    let summary = to_py(py, &out.summary)?;
    Ok((PyDesign::new(out.artifact)?, summary))
}
