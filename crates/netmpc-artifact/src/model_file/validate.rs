//! The top level of a model file: name, sampling time, operating region, input set and
//! network bounds, then the plant ([`super::plant`]) and design ([`super::design`])
//! sections. Produces a [`Model`] that upholds the invariants documented in
//! [`crate::model`].
use super::checks::{length, positive, positive_entries, to_u32};
use super::design::read_design;
use super::error::{At, ModelError};
use super::plant::read_plant;
use super::reader::TableReader;
use crate::model::{InputSet, Model, Network};

/// Keys allowed at the top level.
pub(crate) const ROOT_KEYS: &[&str] = &[
    "name",
    "sampling_time",
    "discretization",
    "vertex",
    "robot",
    "u_max",
    "u_radius",
    "x_max",
    "network",
    "design",
    "state",
    "input",
];
const NETWORK_KEYS: &[&str] = &["mati", "tau_c_max", "tau_max"];

/// Parse and validate model-file text. `origin` names the file in every error message
/// (and gives the default `name`: its file stem).
pub fn parse_model(text: &str, origin: &str) -> Result<Model, ModelError> {
    let at = At { file: origin };
    let table: toml::Table = text.parse().map_err(|e| syntax(origin, text, &e))?;
    let root = TableReader::open(at, "", &table, ROOT_KEYS)?;
    misplaced_top_level_key(at, "", &table)?;

    let name = match root.opt_str("name")? {
        Some(s) if s.trim().is_empty() => {
            return Err(at.invalid(
                "name",
                "the name must not be empty (omit it to use the file stem)",
            ))
        }
        Some(s) => s.to_string(),
        None => default_name(origin),
    };
    let tc = root.req_f64(
        "sampling_time",
        "the sampling time T_c in seconds, e.g. `sampling_time = 0.01`",
    )?;
    positive(at, "sampling_time", tc)?;
    crate::model::check_sampling_time(tc).map_err(|e| at.invalid("sampling_time", e))?;
    let x_max = root.opt_vec("x_max")?.ok_or_else(|| {
        at.missing(
            "x_max",
            "the operating region box |x_k| <= x_max[k], one positive bound per state",
        )
    })?;

    let plant = read_plant(&root, tc, &x_max)?;
    let n = plant.vertices[0].phi.nrows();
    let m = plant.vertices[0].g.ncols();
    length(
        at,
        "x_max",
        &x_max,
        n,
        &format!("one bound per state; n = {n} from {}", plant.n_source),
    )?;
    positive_entries(at, "x_max", &x_max)?;

    let input = read_input(&root, m, plant.n_source)?;
    let network = read_network(&root)?;
    let options = read_design(&root, n, m, &x_max, &network)?;
    let signals = super::signals::read_signals(&root, n, m)?;

    Ok(Model {
        name,
        sampling_time: tc,
        vertices: plant.vertices,
        input,
        x_max,
        network,
        options,
        robot: plant.robot,
        signals,
        continuous: plant.continuous,
    })
}

/// A top-level key found inside a table: in TOML every key after a `[table]` or
/// `[[table]]` header belongs to that table, a common slip that would otherwise show up
/// as a confusing "missing field". No sub-table of the format uses a top-level key name,
/// except `name` in the `[[state]]` and `[[input]]` entries.
fn misplaced_top_level_key(at: At<'_>, path: &str, table: &toml::Table) -> Result<(), ModelError> {
    let signal_entry = path.starts_with("state[") || path.starts_with("input[");
    for (key, value) in table {
        let here = super::reader::join(path, key);
        if !path.is_empty() && ROOT_KEYS.contains(&key.as_str()) && !(signal_entry && key == "name")
        {
            return Err(at.unknown(
                here,
                format!(
                    "`{key}` is a top-level key, but it was read inside `{path}`: in TOML every key after a `[table]` or `[[table]]` header belongs to that table, so write the top-level keys before the first header"
                ),
            ));
        }
        match value {
            toml::Value::Table(t) => misplaced_top_level_key(at, &here, t)?,
            toml::Value::Array(items) => {
                for (i, item) in items.iter().enumerate() {
                    if let toml::Value::Table(t) = item {
                        misplaced_top_level_key(at, &format!("{here}[{i}]"), t)?;
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// The file stem of `origin`, or `"model"`.
fn default_name(origin: &str) -> String {
    std::path::Path::new(origin)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.trim().is_empty())
        .unwrap_or_else(|| "model".to_string())
}

/// Input set U (paper (4)): exactly one of `u_max` (box) and `u_radius` (ball).
fn read_input(root: &TableReader<'_>, m: usize, n_source: &str) -> Result<InputSet, ModelError> {
    let at = root.at();
    let u_max = root.opt_vec("u_max")?;
    let u_radius = root.opt_f64("u_radius")?;
    match (u_max, u_radius) {
        (Some(_), Some(_)) => Err(at.input_set(
            "u_max",
            "give either a box `u_max = [...]` or a ball `u_radius = r`, not both",
        )),
        (None, None) => Err(at.input_set(
            "u_max",
            "the input set is missing: give a box `u_max = [...]` or a ball `u_radius = r`",
        )),
        (Some(v), None) => {
            let src = if n_source == "robot" {
                "robot"
            } else {
                "vertex[0]"
            };
            length(
                at,
                "u_max",
                &v,
                m,
                &format!("one bound per input; m = {m} from {src}"),
            )?;
            positive_entries(at, "u_max", &v)?;
            Ok(InputSet::Box { u_max: v })
        }
        (None, Some(r)) => {
            positive(at, "u_radius", r)?;
            Ok(InputSet::Ball { u_radius: r })
        }
    }
}

/// `[network]`: `mati` (taubar), `tau_c_max` (taubar_c), optional `tau_max`, all in
/// samples; checks paper (23) `tau_c_max <= tau_max` and (24) `2 tau_max <= mati`.
fn read_network(root: &TableReader<'_>) -> Result<Network, ModelError> {
    let at = root.at();
    let net = root.opt_table("network", NETWORK_KEYS)?.ok_or_else(|| {
        at.missing(
            "network",
            "the `[network]` table with `mati` and `tau_c_max` (samples)",
        )
    })?;
    let mati = net.req_int("mati", "the MATI taubar in samples (paper step 1.1.2)")?;
    let mati = to_u32(at, &net.field("mati"), mati, 1)?;
    if mati < 2 {
        return Err(at.network(
            net.field("mati"),
            format!("mati = {mati} is too small: the DD bound tau_max is at least 1 sample and paper (24) needs 2 tau_max <= mati, so mati must be >= 2"),
        ));
    }
    let tcm = net.req_int(
        "tau_c_max",
        "the bound taubar_c on the controller-to-actuator delay, in samples",
    )?;
    let tau_c_max = to_u32(at, &net.field("tau_c_max"), tcm, 0)?;
    let tau_max = match net.opt_int("tau_max")? {
        None => None,
        Some(t) => Some(to_u32(at, &net.field("tau_max"), t, 0)?),
    };
    match tau_max {
        Some(t) => {
            if tau_c_max > t {
                return Err(at.network(
                    net.field("tau_max"),
                    format!("paper (23) needs tau_c_max <= tau_max, but tau_c_max = {tau_c_max} > tau_max = {t}"),
                ));
            }
            if 2 * u64::from(t) > u64::from(mati) {
                return Err(at.network(
                    net.field("tau_max"),
                    format!(
                        "paper (24) needs 2 tau_max <= mati, but 2 * {t} = {} > mati = {mati}",
                        2 * u64::from(t)
                    ),
                ));
            }
        }
        None => {
            if 2 * u64::from(tau_c_max) > u64::from(mati) {
                return Err(at.network(
                    net.field("tau_c_max"),
                    format!(
                        "no tau_max can satisfy both paper (23) tau_c_max <= tau_max and (24) 2 tau_max <= mati: 2 * tau_c_max = {} > mati = {mati}",
                        2 * u64::from(tau_c_max)
                    ),
                ));
            }
        }
    }
    Ok(Network {
        mati,
        tau_c_max,
        tau_max,
    })
}

/// A TOML syntax error with its 1-based line and column.
fn syntax(origin: &str, text: &str, e: &toml::de::Error) -> ModelError {
    let (line, column) = match e.span().and_then(|s| text.get(..s.start)) {
        Some(before) => {
            let line = before.matches('\n').count() + 1;
            let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            (Some(line), Some(col))
        }
        None => (None, None),
    };
    ModelError::Syntax {
        file: origin.to_string(),
        line,
        column,
        reason: e
            .message()
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect::<Vec<_>>()
            .join("; "),
    }
}
