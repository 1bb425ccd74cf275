//! Rust errors as the Python exceptions of `netmpc.errors` (`netmpc/errors.py`): every
//! one carries `file`, `field` and `reason` as the CLI prints them (`str(e)` is the CLI's
//! message).
use netmpc_design::model_file::ModelError;
use netmpc_sim::scenario::ScenarioError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Raise `netmpc.errors.<class>(message, file=, field=, reason=, kind=)`.
pub fn raise(
    py: Python<'_>,
    class: &str,
    message: &str,
    file: Option<&str>,
    field: Option<&str>,
    reason: &str,
    kind: &str,
) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let cls = py.import("netmpc.errors")?.getattr(class)?;
        let kw = PyDict::new(py);
        kw.set_item("file", file)?;
        kw.set_item("field", field)?;
        kw.set_item("reason", reason)?;
        kw.set_item("kind", kind)?;
        Ok(PyErr::from_value(cls.call((message,), Some(&kw))?))
    };
    build().unwrap_or_else(|e| e)
}

/// A model-file error (`netmpc.ModelError`).
pub fn model_error(py: Python<'_>, e: &ModelError) -> PyErr {
    raise(
        py,
        "ModelError",
        &e.to_string(),
        Some(e.file()),
        e.field(),
        &e.reason(),
        &format!("{:?}", e.kind()),
    )
}

/// A scenario-file error (`netmpc.ScenarioError`).
pub fn scenario_error(py: Python<'_>, e: &ScenarioError) -> PyErr {
    let (file, kind, reason) = match e {
        ScenarioError::Io { file, source } => (
            file,
            "Io",
            format!("cannot read the scenario file: {source}"),
        ),
        ScenarioError::Syntax { file, reason } => {
            (file, "Syntax", format!("TOML syntax error: {reason}"))
        }
        ScenarioError::Missing { file, reason, .. } => (file, "Missing", reason.clone()),
        ScenarioError::Unknown { file, known, .. } => (
            file,
            "Unknown",
            format!("unknown field (known here: {known})"),
        ),
        ScenarioError::WrongType {
            file,
            expected,
            found,
            ..
        } => (
            file,
            "WrongType",
            format!("wrong type: expected {expected}, found {found}"),
        ),
        ScenarioError::Invalid { file, reason, .. } => (file, "Invalid", reason.clone()),
        ScenarioError::Replay { file, source, .. } => (file, "Replay", source.to_string()),
    };
    raise(
        py,
        "ScenarioError",
        &e.to_string(),
        Some(file),
        e.field(),
        &reason,
        kind,
    )
}

/// Any other error of a class, with an optional file.
pub fn other(py: Python<'_>, class: &str, file: Option<&str>, e: impl std::fmt::Display) -> PyErr {
    let msg = e.to_string();
    raise(py, class, &msg, file, None, &msg, class)
}
