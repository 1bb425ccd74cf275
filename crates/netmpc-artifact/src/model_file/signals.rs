//! `[[state]]` and `[[input]]`: optional names and units of the states and inputs
//! (docs/model-format.md, "Named states and inputs").
use super::error::ModelError;
use super::reader::TableReader;
use crate::signals::{name_problem, Signal, Signals};

const SIGNAL_KEYS: &[&str] = &["name", "unit"];

/// Read both lists; each is absent or has exactly `n` (states) / `m` (inputs) entries, and
/// every name is allowed ([`name_problem`]) and unique over states and inputs.
pub(crate) fn read_signals(
    root: &TableReader<'_>,
    n: usize,
    m: usize,
) -> Result<Signals, ModelError> {
    let states = read_list(root, "state", n, "states")?;
    let inputs = read_list(root, "input", m, "inputs")?;
    let at = root.at();
    let all = states
        .iter()
        .enumerate()
        .map(|(i, s)| (format!("state[{i}].name"), s))
        .chain(
            inputs
                .iter()
                .enumerate()
                .map(|(i, s)| (format!("input[{i}].name"), s)),
        )
        .collect::<Vec<_>>();
    for (k, (field, s)) in all.iter().enumerate() {
        if let Some((other, _)) = all[..k].iter().find(|(_, o)| o.name == s.name) {
            return Err(at.invalid(
                field,
                format!(
                    "{:?} is already the name of `{other}`; names must be unique",
                    s.name
                ),
            ));
        }
    }
    Ok(Signals { states, inputs })
}

fn read_list(
    root: &TableReader<'_>,
    key: &str,
    len: usize,
    what: &str,
) -> Result<Vec<Signal>, ModelError> {
    let at = root.at();
    let Some(items) = root.opt_tables(key, SIGNAL_KEYS)? else {
        return Ok(Vec::new());
    };
    if items.len() != len {
        return Err(at.dimension(
            key,
            format!(
                "{} `[[{key}]]` entries, but the plant has {len} {what}: name all of them or none",
                items.len()
            ),
        ));
    }
    items
        .iter()
        .map(|t| {
            let name = t
                .opt_str("name")?
                .ok_or_else(|| at.missing(t.field("name"), format!("the name of this {key}")))?;
            if let Some(why) = name_problem(name) {
                return Err(at.invalid(t.field("name"), why));
            }
            let unit = t.opt_str("unit")?.unwrap_or("");
            if unit.chars().any(char::is_control) {
                return Err(at.invalid(t.field("unit"), "control characters are not allowed"));
            }
            Ok(Signal {
                name: name.to_string(),
                unit: unit.to_string(),
            })
        })
        .collect()
}
