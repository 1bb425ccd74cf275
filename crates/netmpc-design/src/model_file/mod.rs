//! Reading and validating plant model files (TOML), documented in `docs/model-format.md`.
