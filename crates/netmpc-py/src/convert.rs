//! Conversions between Python values and the Rust types: nested dicts and lists to TOML
//! (so that models and scenarios given as Python objects go through the file parsers and
//! their checks), and matrices to numpy arrays.
use netmpc_design::matrix::Mat;
use numpy::PyArray2;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// A Python value as TOML: dict -> table (`None` values are left out), list/tuple ->
/// array, bool, int, float (NaN and infinity pass through, for the parser to reject with
/// its field name), str. `path` names the value in a type error.
pub fn to_toml(v: &Bound<'_, PyAny>, path: &str) -> PyResult<toml::Value> {
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(toml::Value::Table(dict_to_table(d, path)?));
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract::<bool>()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract::<i64>()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract::<f64>()?));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_str()?.to_string()));
    }
    let items: Option<Vec<Bound<'_, PyAny>>> = if let Ok(l) = v.cast::<PyList>() {
        Some(l.iter().collect())
    } else if let Ok(t) = v.cast::<PyTuple>() {
        Some(t.iter().collect())
    } else {
        None
    };
    if let Some(items) = items {
        return items
            .iter()
            .enumerate()
            .map(|(i, x)| to_toml(x, &format!("{path}[{i}]")))
            .collect::<PyResult<Vec<_>>>()
            .map(toml::Value::Array);
    }
    Err(PyTypeError::new_err(format!(
        "{}: cannot be written as TOML: {} (use numbers, strings, lists and dicts; numpy arrays through .tolist())",
        if path.is_empty() { "value" } else { path },
        v.get_type().name()?
    )))
}

/// A dict as a TOML table (keys must be strings).
pub fn dict_to_table(d: &Bound<'_, PyDict>, path: &str) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, val) in d.iter() {
        let key: String = k
            .extract()
            .map_err(|_| PyTypeError::new_err(format!("{path}: dict keys must be strings")))?;
        if val.is_none() {
            continue;
        }
        let here = if path.is_empty() {
            key.clone()
        } else {
            format!("{path}.{key}")
        };
        t.insert(key, to_toml(&val, &here)?);
    }
    Ok(t)
}

/// TOML text of a table.
pub fn table_text(t: &toml::Table) -> PyResult<String> {
    toml::to_string(t).map_err(|e| PyTypeError::new_err(format!("cannot write TOML: {e}")))
}

/// A matrix as a 2-D numpy array (a copy).
pub fn mat<'py>(py: Python<'py>, m: &Mat) -> Bound<'py, PyArray2<f64>> {
    let rows: Vec<Vec<f64>> = (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect();
    if rows.is_empty() || m.ncols() == 0 {
        return PyArray2::zeros(py, [m.nrows(), m.ncols()], false);
    }
    PyArray2::from_vec2(py, &rows).expect("rows of a matrix have one length")
}

/// The vertices `[(Phi_j, G_j)]` as numpy arrays.
pub type VertexArrays<'py> = Vec<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)>;

/// The vertices as [`VertexArrays`].
pub fn vertices<'py>(py: Python<'py>, v: &[netmpc_design::model::Vertex]) -> VertexArrays<'py> {
    v.iter().map(|v| (mat(py, &v.phi), mat(py, &v.g))).collect()
}

/// `json.loads(text)`.
pub fn json<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// A serializable value as a Python object (through JSON).
pub fn to_py<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| PyTypeError::new_err(format!("cannot serialize: {e}")))?;
    json(py, &text)
}
