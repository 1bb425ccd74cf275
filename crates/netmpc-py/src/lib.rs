//! # netmpc-py
//!
//! The native half of the `netmpc` Python package (`netmpc._native`, built with maturin
//! from `crates/netmpc-py/pyproject.toml`). It only adapts: models go through
//! `netmpc_design::model_file`, designs through `netmpc_design::synth`/`load`/`certify`,
//! runs through `netmpc_sim::run`/`campaign`/`ndc::compare`; the Python layer
//! (`python/netmpc/`) builds numpy arrays, pandas DataFrames and Dask campaigns on top.
//! Long work runs with the GIL released (`Python::detach`).
use pyo3::prelude::*;

mod convert;
mod design;
mod errors;
mod model;
mod sim;

#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<model::PyModel>()?;
    m.add_class::<design::PyDesign>()?;
    m.add_function(wrap_pyfunction!(model::load_model, m)?)?;
    m.add_function(wrap_pyfunction!(model::parse_model_text, m)?)?;
    m.add_function(wrap_pyfunction!(model::model_from_table, m)?)?;
    m.add_function(wrap_pyfunction!(design::design, m)?)?;
    m.add_function(wrap_pyfunction!(design::load_design, m)?)?;
    m.add_function(wrap_pyfunction!(design::design_from_json, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::campaign_runs, m)?)?;
    m.add_function(wrap_pyfunction!(sim::merge_runs, m)?)?;
    m.add_function(wrap_pyfunction!(sim::aggregate_runs, m)?)?;
    m.add_function(wrap_pyfunction!(sim::shard_seeds, m)?)?;
    m.add_function(wrap_pyfunction!(sim::option_labels, m)?)?;
    m.add_function(wrap_pyfunction!(sim::compare, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
