//! A path-aware reader over a parsed TOML table.
//!
//! It plays the role of `#[serde(deny_unknown_fields)]` raw structs, but every error it
//! returns carries the full TOML path of the field (`vertex[3].phi[1][0]`), which serde's
//! TOML errors do not: unknown keys are rejected when a table is opened (with the closest
//! known key as a suggestion), and every number is checked for type and finiteness.
use super::error::{At, ModelError};
use toml::{Table, Value};

/// One TOML table at a known path, with its set of allowed keys.
pub(crate) struct TableReader<'a> {
    at: At<'a>,
    path: String,
    table: &'a Table,
}

/// Join a table path and a key: `("", "x") -> "x"`, `("network", "mati") -> "network.mati"`.
pub(crate) fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

impl<'a> TableReader<'a> {
    /// Open `table` at `path`, rejecting any key not in `known` (the first, in file order).
    pub(crate) fn open(
        at: At<'a>,
        path: impl Into<String>,
        table: &'a Table,
        known: &[&str],
    ) -> Result<Self, ModelError> {
        let path = path.into();
        for key in table.keys() {
            if !known.contains(&key.as_str()) {
                let hint = match closest(key, known) {
                    Some(k) => format!("did you mean `{}`? ", join(&path, k)),
                    None => String::new(),
                };
                let place = if path.is_empty() {
                    "at the top level".to_string()
                } else {
                    format!("in `{path}`")
                };
                return Err(at.unknown(
                    join(&path, key),
                    format!(
                        "{hint}allowed {place}: {}",
                        known
                            .iter()
                            .map(|k| format!("`{k}`"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
        }
        Ok(Self { at, path, table })
    }

    pub(crate) fn at(&self) -> At<'a> {
        self.at
    }

    /// The TOML path of `key` in this table.
    pub(crate) fn field(&self, key: &str) -> String {
        join(&self.path, key)
    }

    pub(crate) fn has(&self, key: &str) -> bool {
        self.table.contains_key(key)
    }

    fn get(&self, key: &str) -> Option<&'a Value> {
        self.table.get(key)
    }

    /// An optional finite number (TOML integers are accepted as floats).
    pub(crate) fn opt_f64(&self, key: &str) -> Result<Option<f64>, ModelError> {
        self.get(key)
            .map(|v| number(self.at, &self.field(key), v))
            .transpose()
    }

    /// A required finite number.
    pub(crate) fn req_f64(&self, key: &str, what: &str) -> Result<f64, ModelError> {
        self.opt_f64(key)?
            .ok_or_else(|| self.at.missing(self.field(key), what))
    }

    /// An optional integer (a float such as `20.0` is a type error: delays are samples).
    pub(crate) fn opt_int(&self, key: &str) -> Result<Option<i64>, ModelError> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::Integer(i)) => Ok(Some(*i)),
            Some(v) => Err(self.at.wrong_type(
                self.field(key),
                format!("expected an integer, found {}", describe(v)),
            )),
        }
    }

    /// A required integer.
    pub(crate) fn req_int(&self, key: &str, what: &str) -> Result<i64, ModelError> {
        self.opt_int(key)?
            .ok_or_else(|| self.at.missing(self.field(key), what))
    }

    /// An optional string.
    pub(crate) fn opt_str(&self, key: &str) -> Result<Option<&'a str>, ModelError> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.as_str())),
            Some(v) => Err(self.at.wrong_type(
                self.field(key),
                format!("expected a string, found {}", describe(v)),
            )),
        }
    }

    /// An optional array of finite numbers.
    pub(crate) fn opt_vec(&self, key: &str) -> Result<Option<Vec<f64>>, ModelError> {
        match self.get(key) {
            None => Ok(None),
            Some(v) => vector(self.at, &self.field(key), v).map(Some),
        }
    }

    /// An optional matrix: a non-empty array of equally long, non-empty arrays of finite
    /// numbers (row-major, see [`crate::matrix`]).
    pub(crate) fn opt_matrix(&self, key: &str) -> Result<Option<Vec<Vec<f64>>>, ModelError> {
        let Some(v) = self.get(key) else {
            return Ok(None);
        };
        let field = self.field(key);
        let Value::Array(rows) = v else {
            return Err(self.at.wrong_type(
                &field,
                format!(
                    "expected a matrix (array of rows, e.g. [[1.0, 0.0], [0.0, 1.0]]), found {}",
                    describe(v)
                ),
            ));
        };
        if rows.is_empty() {
            return Err(self.at.dimension(&field, "the matrix has no rows"));
        }
        let mut out = Vec::with_capacity(rows.len());
        for (i, row) in rows.iter().enumerate() {
            let rf = format!("{field}[{i}]");
            if !matches!(row, Value::Array(_)) {
                return Err(self.at.wrong_type(
                    &rf,
                    format!(
                        "expected a row (array of numbers), found {}; write a matrix as [[..], [..]]",
                        describe(row)
                    ),
                ));
            }
            let r = vector(self.at, &rf, row)?;
            if r.is_empty() {
                return Err(self.at.dimension(&rf, "empty row"));
            }
            out.push(r);
        }
        let c = out[0].len();
        if let Some((i, r)) = out.iter().enumerate().find(|(_, r)| r.len() != c) {
            return Err(self.at.dimension(
                &field,
                format!(
                    "ragged rows: row 0 has {c} entries but row {i} has {}",
                    r.len()
                ),
            ));
        }
        Ok(Some(out))
    }

    /// An optional sub-table, opened with its own set of allowed keys.
    pub(crate) fn opt_table(
        &self,
        key: &str,
        known: &[&str],
    ) -> Result<Option<TableReader<'a>>, ModelError> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::Table(t)) => {
                TableReader::open(self.at, self.field(key), t, known).map(Some)
            }
            Some(v) => Err(self.at.wrong_type(
                self.field(key),
                format!(
                    "expected a table `[{}]`, found {}",
                    self.field(key),
                    describe(v)
                ),
            )),
        }
    }

    /// An optional array of tables (`[[key]]`), each opened with `known`.
    pub(crate) fn opt_tables(
        &self,
        key: &str,
        known: &[&str],
    ) -> Result<Option<Vec<TableReader<'a>>>, ModelError> {
        let Some(v) = self.get(key) else {
            return Ok(None);
        };
        let field = self.field(key);
        let Value::Array(items) = v else {
            return Err(self.at.wrong_type(
                &field,
                format!(
                    "expected an array of tables `[[{field}]]`, found {}",
                    describe(v)
                ),
            ));
        };
        items
            .iter()
            .enumerate()
            .map(|(i, item)| match item {
                Value::Table(t) => TableReader::open(self.at, format!("{field}[{i}]"), t, known),
                other => Err(self.at.wrong_type(
                    format!("{field}[{i}]"),
                    format!("expected a table, found {}", describe(other)),
                )),
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }
}

/// A finite number at `field`.
fn number(at: At<'_>, field: &str, v: &Value) -> Result<f64, ModelError> {
    let x = match v {
        Value::Float(f) => *f,
        // Integers above 2^53 lose precision; they are still finite.
        Value::Integer(i) => *i as f64,
        other => {
            return Err(at.wrong_type(
                field,
                format!("expected a number, found {}", describe(other)),
            ))
        }
    };
    if !x.is_finite() {
        return Err(at.non_finite(field, format!("got {x}; NaN and infinity are not allowed")));
    }
    Ok(x)
}

/// An array of finite numbers at `field`.
fn vector(at: At<'_>, field: &str, v: &Value) -> Result<Vec<f64>, ModelError> {
    let Value::Array(items) = v else {
        return Err(at.wrong_type(
            field,
            format!("expected an array of numbers, found {}", describe(v)),
        ));
    };
    items
        .iter()
        .enumerate()
        .map(|(i, x)| number(at, &format!("{field}[{i}]"), x))
        .collect()
}

/// A short description of a TOML value for messages: `a string ("fast")`.
fn describe(v: &Value) -> String {
    match v {
        Value::String(s) => {
            let s: String = s.chars().take(40).collect();
            format!("a string ({s:?})")
        }
        Value::Integer(i) => format!("an integer ({i})"),
        Value::Float(f) => format!("a float ({f})"),
        Value::Boolean(b) => format!("a boolean ({b})"),
        Value::Datetime(_) => "a date-time".to_string(),
        Value::Array(_) => "an array".to_string(),
        Value::Table(_) => "a table".to_string(),
    }
}

/// The known key closest to `key` (edit distance <= 2), for "did you mean" hints.
fn closest<'k>(key: &str, known: &[&'k str]) -> Option<&'k str> {
    known
        .iter()
        .map(|k| (edit_distance(key, k), *k))
        .filter(|(d, _)| *d <= 2)
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k)
}

/// Levenshtein distance over characters (keys are short).
fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    if a.len() > 64 || b.len() > 64 {
        return usize::MAX;
    }
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_basics() {
        assert_eq!(edit_distance("mati", "mati"), 0);
        assert_eq!(edit_distance("mtai", "mati"), 2);
        assert_eq!(edit_distance("phii", "phi"), 1);
        assert_eq!(
            closest("sampling_tim", &["sampling_time", "name"]),
            Some("sampling_time")
        );
        assert_eq!(closest("zzzzzz", &["sampling_time", "name"]), None);
    }
}
