//! The error returned for a bad model file: one variant per kind of mistake, each naming
//! the file, the field (a TOML path such as `vertex[3].phi` or `network.mati`) and the
//! reason.

/// Why a model file was rejected. Every variant names the file; every variant except
/// [`ModelError::Io`] and [`ModelError::Syntax`] also names the offending field as a TOML
/// path (`vertex[3].phi[1][0]`, `network.mati`, `design.cost.qc`).
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("{file}: cannot read the model file: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid TOML (including duplicate keys).
    #[error("{file}:{}: TOML syntax error: {reason}", location(*.line, *.column))]
    Syntax {
        file: String,
        /// 1-based line of the error, when the TOML parser reports a position.
        line: Option<usize>,
        /// 1-based column (in characters) of the error.
        column: Option<usize>,
        reason: String,
    },
    /// A required field is absent.
    #[error("{file}: missing field `{field}`: {reason}")]
    MissingField {
        file: String,
        field: String,
        reason: String,
    },
    /// A field the format does not know (usually a typo).
    #[error("{file}: unknown field `{field}`: {reason}")]
    UnknownField {
        file: String,
        field: String,
        reason: String,
    },
    /// A value of the wrong TOML type (a string where a number is expected, a float
    /// where an integer number of samples is expected, ...).
    #[error("{file}: field `{field}` has the wrong type: {reason}")]
    WrongType {
        file: String,
        field: String,
        reason: String,
    },
    /// A value of the right type that is not allowed (an unknown option name, an integer
    /// out of range, an empty name, ...).
    #[error("{file}: field `{field}` has an invalid value: {reason}")]
    InvalidValue {
        file: String,
        field: String,
        reason: String,
    },
    /// Wrong dimensions: `phi` not n-by-n, `g` not n-by-m, ragged rows, vertices of
    /// different sizes, a vector of the wrong length.
    #[error("{file}: field `{field}` has wrong dimensions: {reason}")]
    Dimension {
        file: String,
        field: String,
        reason: String,
    },
    /// NaN or infinity (TOML allows the literals `nan` and `inf`), or a computed matrix
    /// that overflowed.
    #[error("{file}: field `{field}` is not finite: {reason}")]
    NonFinite {
        file: String,
        field: String,
        reason: String,
    },
    /// A bound or count that must be positive (or non-negative) is not.
    #[error("{file}: field `{field}` is too small: {reason}")]
    NonPositive {
        file: String,
        field: String,
        reason: String,
    },
    /// The network bounds violate paper (23) `tau_c_max <= tau_max` or (24)
    /// `2 tau_max <= mati`, or no `tau_max` can satisfy both (`2 tau_c_max > mati`).
    #[error("{file}: field `{field}` violates the network conditions: {reason}")]
    NetworkCondition {
        file: String,
        field: String,
        reason: String,
    },
    /// Neither `[[vertex]]` entries nor a `[robot]` generator, or an empty vertex list.
    #[error("{file}: field `{field}`: the model has no vertices: {reason}")]
    NoVertices {
        file: String,
        field: String,
        reason: String,
    },
    /// Both or neither of `u_max` (box) and `u_radius` (ball).
    #[error("{file}: field `{field}`: input set conflict: {reason}")]
    InputSetConflict {
        file: String,
        field: String,
        reason: String,
    },
    /// A vertex that mixes or lacks the discrete (`phi`, `g`) and continuous (`a`, `b`)
    /// forms, vertices in different forms, `[[vertex]]` together with `[robot]`, or a
    /// `discretization` without continuous vertices.
    #[error("{file}: field `{field}`: bad vertex form: {reason}")]
    VertexForm {
        file: String,
        field: String,
        reason: String,
    },
    /// The `[robot]` parameters are invalid for the PLDI construction
    /// ([`crate::robot::RobotParams::validate`]).
    #[error("{file}: field `{field}`: invalid robot parameters: {reason}")]
    Robot {
        file: String,
        field: String,
        reason: String,
    },
}

fn location(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!("{l}:{c}"),
        (Some(l), None) => format!("{l}"),
        _ => "?".to_string(),
    }
}

/// The error kind without its payload, for matching in callers and tests.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelErrorKind {
    Io,
    Syntax,
    MissingField,
    UnknownField,
    WrongType,
    InvalidValue,
    Dimension,
    NonFinite,
    NonPositive,
    NetworkCondition,
    NoVertices,
    InputSetConflict,
    VertexForm,
    Robot,
}

impl ModelError {
    /// The file (origin) the error is about.
    pub fn file(&self) -> &str {
        match self {
            ModelError::Io { file, .. } | ModelError::Syntax { file, .. } => file,
            ModelError::MissingField { file, .. }
            | ModelError::UnknownField { file, .. }
            | ModelError::WrongType { file, .. }
            | ModelError::InvalidValue { file, .. }
            | ModelError::Dimension { file, .. }
            | ModelError::NonFinite { file, .. }
            | ModelError::NonPositive { file, .. }
            | ModelError::NetworkCondition { file, .. }
            | ModelError::NoVertices { file, .. }
            | ModelError::InputSetConflict { file, .. }
            | ModelError::VertexForm { file, .. }
            | ModelError::Robot { file, .. } => file,
        }
    }

    /// The TOML path of the offending field (`None` for I/O and syntax errors).
    pub fn field(&self) -> Option<&str> {
        match self {
            ModelError::Io { .. } | ModelError::Syntax { .. } => None,
            ModelError::MissingField { field, .. }
            | ModelError::UnknownField { field, .. }
            | ModelError::WrongType { field, .. }
            | ModelError::InvalidValue { field, .. }
            | ModelError::Dimension { field, .. }
            | ModelError::NonFinite { field, .. }
            | ModelError::NonPositive { field, .. }
            | ModelError::NetworkCondition { field, .. }
            | ModelError::NoVertices { field, .. }
            | ModelError::InputSetConflict { field, .. }
            | ModelError::VertexForm { field, .. }
            | ModelError::Robot { field, .. } => Some(field),
        }
    }

    /// The reason, without the file and field (for callers that present them apart,
    /// such as the Python package's `ModelError.reason`).
    pub fn reason(&self) -> String {
        match self {
            ModelError::Io { source, .. } => format!("cannot read the model file: {source}"),
            ModelError::Syntax { reason, .. } => format!("TOML syntax error: {reason}"),
            ModelError::MissingField { reason, .. }
            | ModelError::UnknownField { reason, .. }
            | ModelError::WrongType { reason, .. }
            | ModelError::InvalidValue { reason, .. }
            | ModelError::Dimension { reason, .. }
            | ModelError::NonFinite { reason, .. }
            | ModelError::NonPositive { reason, .. }
            | ModelError::NetworkCondition { reason, .. }
            | ModelError::NoVertices { reason, .. }
            | ModelError::InputSetConflict { reason, .. }
            | ModelError::VertexForm { reason, .. }
            | ModelError::Robot { reason, .. } => reason.clone(),
        }
    }

    /// The kind of error.
    pub fn kind(&self) -> ModelErrorKind {
        match self {
            ModelError::Io { .. } => ModelErrorKind::Io,
            ModelError::Syntax { .. } => ModelErrorKind::Syntax,
            ModelError::MissingField { .. } => ModelErrorKind::MissingField,
            ModelError::UnknownField { .. } => ModelErrorKind::UnknownField,
            ModelError::WrongType { .. } => ModelErrorKind::WrongType,
            ModelError::InvalidValue { .. } => ModelErrorKind::InvalidValue,
            ModelError::Dimension { .. } => ModelErrorKind::Dimension,
            ModelError::NonFinite { .. } => ModelErrorKind::NonFinite,
            ModelError::NonPositive { .. } => ModelErrorKind::NonPositive,
            ModelError::NetworkCondition { .. } => ModelErrorKind::NetworkCondition,
            ModelError::NoVertices { .. } => ModelErrorKind::NoVertices,
            ModelError::InputSetConflict { .. } => ModelErrorKind::InputSetConflict,
            ModelError::VertexForm { .. } => ModelErrorKind::VertexForm,
            ModelError::Robot { .. } => ModelErrorKind::Robot,
        }
    }
}

/// Builds errors for one file: `at.missing("network.mati", "...")`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct At<'f> {
    pub file: &'f str,
}

macro_rules! ctor {
    ($name:ident, $variant:ident) => {
        pub(crate) fn $name(
            &self,
            field: impl Into<String>,
            reason: impl Into<String>,
        ) -> ModelError {
            ModelError::$variant {
                file: self.file.to_string(),
                field: field.into(),
                reason: reason.into(),
            }
        }
    };
}

impl At<'_> {
    ctor!(missing, MissingField);
    ctor!(unknown, UnknownField);
    ctor!(wrong_type, WrongType);
    ctor!(invalid, InvalidValue);
    ctor!(dimension, Dimension);
    ctor!(non_finite, NonFinite);
    ctor!(non_positive, NonPositive);
    ctor!(network, NetworkCondition);
    ctor!(no_vertices, NoVertices);
    ctor!(input_set, InputSetConflict);
    ctor!(vertex_form, VertexForm);
    ctor!(robot, Robot);
}
