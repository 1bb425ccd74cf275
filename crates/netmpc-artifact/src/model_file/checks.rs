//! Small value checks shared by the model-file sections.
use super::error::{At, ModelError};

/// `x > 0` (x is already known to be finite).
pub(crate) fn positive(at: At<'_>, field: &str, x: f64) -> Result<f64, ModelError> {
    if x > 0.0 {
        Ok(x)
    } else {
        Err(at.non_positive(field, format!("must be > 0, got {x}")))
    }
}

/// Every entry `> 0`; the error names the entry (`x_max[2]`).
pub(crate) fn positive_entries(at: At<'_>, field: &str, v: &[f64]) -> Result<(), ModelError> {
    for (i, x) in v.iter().enumerate() {
        positive(at, &format!("{field}[{i}]"), *x)?;
    }
    Ok(())
}

/// Every entry `>= 0`.
pub(crate) fn nonnegative_entries(at: At<'_>, field: &str, v: &[f64]) -> Result<(), ModelError> {
    for (i, x) in v.iter().enumerate() {
        if *x < 0.0 {
            return Err(at.non_positive(format!("{field}[{i}]"), format!("must be >= 0, got {x}")));
        }
    }
    Ok(())
}

/// A vector of length `len`, where `what` explains where `len` comes from.
pub(crate) fn length(
    at: At<'_>,
    field: &str,
    v: &[f64],
    len: usize,
    what: &str,
) -> Result<(), ModelError> {
    if v.len() == len {
        Ok(())
    } else {
        Err(at.dimension(
            field,
            format!("has {} entries but must have {len} ({what})", v.len()),
        ))
    }
}

/// An integer in `[min, u32::MAX]`: below `min` is a non-positive bound, above is out
/// of range.
pub(crate) fn to_u32(at: At<'_>, field: &str, v: i64, min: u32) -> Result<u32, ModelError> {
    if v < i64::from(min) {
        let rule = if min == 0 {
            "must be >= 0".to_string()
        } else if min == 1 {
            "must be > 0".to_string()
        } else {
            format!("must be >= {min}")
        };
        return Err(at.non_positive(field, format!("{rule}, got {v}")));
    }
    u32::try_from(v).map_err(|_| at.invalid(field, format!("{v} is too large (max {})", u32::MAX)))
}
