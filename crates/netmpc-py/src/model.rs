//! `Model`: a validated plant (`netmpc_design::model::Model`), read from a model file or
//! built from a Python table that goes through the same parser (`parse_model`), so a
//! model built in Python is checked exactly as a file is, with the same error fields.
use crate::convert::{dict_to_table, table_text, to_py, vertices, VertexArrays};
use crate::errors::model_error;
use netmpc_design::model::{InputSet, Model};
use netmpc_design::model_file::{load_model as load_model_file, parse_model};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// A validated plant model (docs/model-format.md).
#[pyclass(name = "NativeModel", module = "netmpc._native", frozen)]
pub struct PyModel {
    pub inner: Model,
    /// Where it came from (a path, or `<python>`), for messages.
    pub origin: String,
}

#[pymethods]
impl PyModel {
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }
    #[getter]
    fn origin(&self) -> &str {
        &self.origin
    }
    /// State dimension n.
    #[getter]
    fn n(&self) -> usize {
        self.inner.n()
    }
    /// Input dimension m.
    #[getter]
    fn m(&self) -> usize {
        self.inner.m()
    }
    #[getter]
    fn sampling_time(&self) -> f64 {
        self.inner.sampling_time
    }
    #[getter]
    fn x_max(&self) -> Vec<f64> {
        self.inner.x_max.clone()
    }
    /// `{"u_max": [...]}` or `{"u_radius": r}`.
    #[getter]
    fn input_set<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.input)
    }
    #[getter]
    fn network<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.network)
    }
    /// The discrete vertices `[(Phi_j, G_j), ...]` as numpy arrays.
    fn vertices<'py>(&self, py: Python<'py>) -> VertexArrays<'py> {
        vertices(py, &self.inner.vertices)
    }
    /// Names and units `{"states": [{"name", "unit"}], "inputs": [...]}` (defaults `x0..`,
    /// `u0..` when the model names none).
    fn signals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(
            py,
            &self.inner.signals.resolved(self.inner.n(), self.inner.m()),
        )
    }
    /// The validated model as JSON (`netmpc_design::model::Model`).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner)
            .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
    }
    /// Whether the input set is a ball.
    #[getter]
    fn is_ball(&self) -> bool {
        matches!(self.inner.input, InputSet::Ball { .. })
    }
}

/// Read and validate a model file.
#[pyfunction]
pub fn load_model(py: Python<'_>, path: PathBuf) -> PyResult<PyModel> {
    let origin = path.display().to_string();
    load_model_file(&path)
        .map(|inner| PyModel { inner, origin })
        .map_err(|e| model_error(py, &e))
}

/// Parse model-file text; `origin` names it in errors.
#[pyfunction]
pub fn parse_model_text(py: Python<'_>, text: &str, origin: &str) -> PyResult<PyModel> {
    parse_model(text, origin)
        .map(|inner| PyModel {
            inner,
            origin: origin.to_string(),
        })
        .map_err(|e| model_error(py, &e))
}

/// Build a model from a table with the keys of the model file (`vertex` a list of
/// `{phi, g}` or `{a, b}` dicts, `network` a dict, ...): the table is written as TOML and
/// parsed by `parse_model`, so every check and error field is the model file's.
#[pyfunction]
pub fn model_from_table(
    py: Python<'_>,
    table: &Bound<'_, PyDict>,
    origin: &str,
) -> PyResult<PyModel> {
    let t = dict_to_table(table, "")?;
    parse_model_text(py, &table_text(&t)?, origin)
}
