//! Names and units of the plant's states and inputs (`[[state]]`, `[[input]]` in the model
//! file, `docs/model-format.md`, "Named states and inputs"). They label results only:
//! the design and the controller never read them.
use serde::{Deserialize, Serialize};

/// One named signal (a state or an input).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Signal {
    pub name: String,
    /// Physical unit, free text (`"m"`, `"rad/s"`); empty when not given.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub unit: String,
}

/// The names of the `n` states and `m` inputs. An empty list means "not named".
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Signals {
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub states: Vec<Signal>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<Signal>,
}

/// Column names of `trace.csv` besides the states and inputs: a signal may not take one.
pub const RESERVED_NAMES: &[&str] = &[
    "t",
    "tau_sc",
    "tau_ca",
    "data_loss",
    "feedback_loss",
    "family",
    "index",
    "branch",
    "certified",
    "solve_ns",
    "tx_bits",
];

impl Signals {
    /// The names for `n` states and `m` inputs: the given ones, or the defaults `x0..`
    /// and `u0..` (the `trace.csv` column names) for a list that is absent or of another
    /// length.
    pub fn resolved(&self, n: usize, m: usize) -> Signals {
        fn fill(given: &[Signal], len: usize, prefix: &str) -> Vec<Signal> {
            if given.len() == len {
                given.to_vec()
            } else {
                (0..len)
                    .map(|i| Signal {
                        name: format!("{prefix}{i}"),
                        unit: String::new(),
                    })
                    .collect()
            }
        }
        Signals {
            states: fill(&self.states, n, "x"),
            inputs: fill(&self.inputs, m, "u"),
        }
    }

    /// Whether neither list is given.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty() && self.inputs.is_empty()
    }
}

/// Why a signal name is not allowed (`None`: it is). Names label CSV columns and
/// DataFrame columns, so they must be non-empty, printable, without commas or quotes, and
/// not one of [`RESERVED_NAMES`] or a default name of another position.
pub fn name_problem(name: &str) -> Option<String> {
    if name.trim().is_empty() {
        return Some("the name must not be empty".into());
    }
    if name.trim() != name {
        return Some(format!("{name:?} has leading or trailing spaces"));
    }
    if let Some(c) = name
        .chars()
        .find(|c| c.is_control() || matches!(c, ',' | '"'))
    {
        return Some(format!(
            "{name:?} contains {c:?}; names label CSV columns, so commas, quotes and control characters are not allowed"
        ));
    }
    if RESERVED_NAMES.contains(&name) {
        return Some(format!(
            "{name:?} is a column of trace.csv ({})",
            RESERVED_NAMES.join(", ")
        ));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_fill_absent_lists() {
        let s = Signals::default().resolved(2, 1);
        let names: Vec<_> = s.states.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["x0", "x1"]);
        assert_eq!(s.inputs[0].name, "u0");
    }

    #[test]
    fn bad_names() {
        assert!(name_problem("e_x").is_none());
        assert!(name_problem("").is_some());
        assert!(name_problem("a,b").is_some());
        assert!(name_problem("t").is_some());
        assert!(name_problem(" x").is_some());
    }
}
