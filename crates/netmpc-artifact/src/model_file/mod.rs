//! Reading and validating plant model files (TOML), documented in `docs/model-format.md`.
//!
//! ```text
//! text --toml--> Table --reader (paths, types, unknown keys)--> sections --checks--> Model
//! ```
//! - [`reader`]: path-aware access to TOML tables (unknown keys, types, finiteness);
//! - [`plant`]: `[[vertex]]` (discrete or continuous) or the `[robot]` PLDI generator;
//! - [`discretize`]: ZOH via the matrix exponential, or Euler;
//! - [`design`]: the `[design]` options and their defaults;
//! - [`validate`]: the top level, input set, operating region and network (paper (23)-(24));
//! - `signals`: the optional `[[state]]`/`[[input]]` names and units.
//!
//! Every bad file gives one [`ModelError`] naming the file, the field and the reason.
//! The parser never panics on any input.
mod checks;
pub mod design;
pub mod discretize;
pub mod error;
mod plant;
mod reader;
mod signals;
pub mod validate;

pub use discretize::{expm, Discretization};
pub use error::{ModelError, ModelErrorKind};
pub use validate::parse_model;

use crate::model::Model;
use std::path::Path;

/// Read, parse and validate the model file at `path`. Errors name the file as
/// `path.display()`.
pub fn load_model(path: &Path) -> Result<Model, ModelError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
        file: origin.clone(),
        source,
    })?;
    parse_model(&text, &origin)
}
