//! The `[design]` section: horizon, per-sequence increment model and delay budget
//! (docs/theory.md §3, "One-step controllable sequences"), guaranteed-cost weights (section 2), state scaling and
//! solver tolerances. Every field is optional; defaults are in `docs/model-format.md`.
use super::checks::{length, nonnegative_entries, positive, positive_entries, to_u32};
use super::error::ModelError;
use super::reader::TableReader;
use crate::model::{
    CostWeights, DesignOptions, IncrementModel, Network, SequenceOptions, SolverTolerances,
    WindowOptions, DEFAULT_LK_STEPS,
};

/// Default number `N` of one-step controllable sets per family (paper section 5).
pub const DEFAULT_HORIZON: usize = 50;
/// Largest accepted horizon: a guard against typos that would start a days-long design.
pub const MAX_HORIZON: u32 = 10_000;

const DESIGN_KEYS: &[&str] = &[
    "horizon",
    "dd",
    "iod",
    "cost",
    "state_scaling",
    "solver",
    "cover",
    "sequence",
    "lk_delay",
    "lk_steps",
    "performance",
];
const SEQ_KEYS: &[&str] = &["increment_model", "delay_budget"];
const COST_KEYS: &[&str] = &["qc", "rc"];
const SOLVER_KEYS: &[&str] = &["tol_gap_abs", "tol_gap_rel", "tol_feas", "max_iter"];

/// Read `[design]` (absent means all defaults) for a plant with `n` states and `m`
/// inputs, operating region `x_max` and validated `network`.
pub(crate) fn read_design(
    root: &TableReader<'_>,
    n: usize,
    m: usize,
    x_max: &[f64],
    network: &Network,
) -> Result<DesignOptions, ModelError> {
    let at = root.at();
    let empty = toml::Table::new();
    let d = match root.opt_table("design", DESIGN_KEYS)? {
        Some(d) => d,
        None => TableReader::open(at, "design", &empty, DESIGN_KEYS)?,
    };
    let horizon = match d.opt_int("horizon")? {
        None => DEFAULT_HORIZON,
        Some(h) => {
            let f = d.field("horizon");
            let h = to_u32(at, &f, h, 1)?;
            if h > MAX_HORIZON {
                return Err(at.invalid(f, format!("{h} sets is more than the limit {MAX_HORIZON}")));
            }
            h as usize
        }
    };
    let dd = read_sequence(&d, "dd", network)?;
    let iod = read_sequence(&d, "iod", network)?;

    let (mut qc, mut rc) = (vec![1.0; n], vec![1.0; m]);
    if let Some(c) = d.opt_table("cost", COST_KEYS)? {
        if let Some(v) = c.opt_vec("qc")? {
            let f = c.field("qc");
            length(at, &f, &v, n, "one weight per state")?;
            positive_entries(at, &f, &v)?;
            qc = v;
        }
        if let Some(v) = c.opt_vec("rc")? {
            let f = c.field("rc");
            length(at, &f, &v, m, "one weight per input")?;
            nonnegative_entries(at, &f, &v)?;
            rc = v;
        }
    }

    // [design.performance]: the LQ weights must be positive (R > 0 for the DARE).
    let performance = match d.opt_table("performance", COST_KEYS)? {
        None => None,
        Some(c) => {
            let (mut qp, mut rp) = (vec![1.0; n], vec![1.0; m]);
            for (key, slot, len, what) in [
                ("qc", &mut qp, n, "one weight per state"),
                ("rc", &mut rp, m, "one weight per input"),
            ] {
                if let Some(v) = c.opt_vec(key)? {
                    let f = c.field(key);
                    length(at, &f, &v, len, what)?;
                    positive_entries(at, &f, &v)?;
                    *slot = v;
                }
            }
            Some(CostWeights { qc: qp, rc: rp })
        }
    };

    let state_scaling = match d.opt_vec("state_scaling")? {
        None => x_max.to_vec(),
        Some(v) => {
            let f = d.field("state_scaling");
            length(at, &f, &v, n, "one scale per state")?;
            positive_entries(at, &f, &v)?;
            v
        }
    };

    let mut solver = SolverTolerances::default();
    if let Some(s) = d.opt_table("solver", SOLVER_KEYS)? {
        for (key, slot) in [
            ("tol_gap_abs", &mut solver.tol_gap_abs),
            ("tol_gap_rel", &mut solver.tol_gap_rel),
            ("tol_feas", &mut solver.tol_feas),
        ] {
            if let Some(x) = s.opt_f64(key)? {
                let f = s.field(key);
                positive(at, &f, x)?;
                if x >= 1.0 {
                    return Err(at.invalid(f, format!("a tolerance must be < 1, got {x}")));
                }
                *slot = x;
            }
        }
        if let Some(k) = s.opt_int("max_iter")? {
            solver.max_iter = to_u32(at, &s.field("max_iter"), k, 1)?;
        }
    }

    let cover = read_cover(&d, n)?;
    let window = read_window(&d, network, horizon)?;

    Ok(DesignOptions {
        horizon,
        dd,
        iod,
        cost: CostWeights { qc, rc },
        state_scaling,
        solver,
        cover,
        window,
        performance,
    })
}

/// `sequence = "delay-free" | "lk"`, `lk_delay`, `lk_steps` (docs/model-format.md).
fn read_window(
    d: &TableReader<'_>,
    network: &Network,
    horizon: usize,
) -> Result<Option<WindowOptions>, ModelError> {
    let at = d.at();
    let lk = match d.opt_str("sequence")? {
        None | Some("delay-free") => false,
        Some("lk") => true,
        Some(other) => {
            return Err(at.invalid(
                d.field("sequence"),
                format!("unknown sequence {other:?}; use \"delay-free\" (default) or \"lk\" (also build the LK window sequence, docs/theory.md \"LK window sequences\")"),
            ))
        }
    };
    let delay = match d.opt_int("lk_delay")? {
        None => None,
        Some(h) => {
            let f = d.field("lk_delay");
            let h = to_u32(at, &f, h, 1)?;
            if h >= network.mati {
                return Err(at.invalid(
                    f,
                    format!(
                        "{h} samples is not below network.mati = {}: a measurement of age mati counts as lost",
                        network.mati
                    ),
                ));
            }
            Some(h)
        }
    };
    let steps = match d.opt_int("lk_steps")? {
        None => DEFAULT_LK_STEPS.min(horizon),
        Some(k) => {
            let f = d.field("lk_steps");
            let k = to_u32(at, &f, k, 1)?;
            if k > MAX_HORIZON {
                return Err(
                    at.invalid(f, format!("{k} steps is more than the limit {MAX_HORIZON}"))
                );
            }
            k as usize
        }
    };
    if !lk {
        for key in ["lk_delay", "lk_steps"] {
            if d.opt_int(key)?.is_some() {
                return Err(at.invalid(
                    d.field(key),
                    "only meaningful with sequence = \"lk\" (the default sequence has no window sequence)",
                ));
            }
        }
        return Ok(None);
    }
    Ok(Some(WindowOptions { delay, steps }))
}

/// `cover = [[x1, ..., xn], ...]`: points whose coverage the design reports; each has `n`
/// finite entries and is not zero.
fn read_cover(d: &TableReader<'_>, n: usize) -> Result<Vec<Vec<f64>>, ModelError> {
    let at = d.at();
    let Some(rows) = d.opt_matrix("cover")? else {
        return Ok(Vec::new());
    };
    let f = d.field("cover");
    for (i, row) in rows.iter().enumerate() {
        let rf = format!("{f}[{i}]");
        if row.len() != n {
            return Err(at.dimension(
                rf,
                format!(
                    "the point has {} entries, the plant has {n} states",
                    row.len()
                ),
            ));
        }
        if row.iter().all(|v| *v == 0.0) {
            return Err(at.invalid(rf, "the point is zero (every scale t covers it)"));
        }
    }
    Ok(rows)
}

/// `[design.dd]` or `[design.iod]`.
fn read_sequence(
    d: &TableReader<'_>,
    key: &str,
    network: &Network,
) -> Result<SequenceOptions, ModelError> {
    let at = d.at();
    let mut out = SequenceOptions {
        increment_model: IncrementModel::Global,
        delay_budget: None,
    };
    let Some(s) = d.opt_table(key, SEQ_KEYS)? else {
        return Ok(out);
    };
    if let Some(name) = s.opt_str("increment_model")? {
        out.increment_model = match name {
            "global" => IncrementModel::Global,
            "free" => IncrementModel::Free,
            other => {
                return Err(at.invalid(
                    s.field("increment_model"),
                    format!("unknown increment model {other:?}; use \"global\" (default, sound) or \"free\" (the paper's reading, heuristic)"),
                ))
            }
        };
    }
    if let Some(b) = s.opt_int("delay_budget")? {
        let f = s.field("delay_budget");
        let b = to_u32(at, &f, b, 0)?;
        if b >= network.mati {
            return Err(at.invalid(
                f,
                format!(
                    "{b} samples is not below network.mati = {}: a measurement of age mati counts as lost (paper step 1.1.2), so the largest meaningful budget is mati - 1 = {}",
                    network.mati,
                    network.mati - 1
                ),
            ));
        }
        out.delay_budget = Some(b);
    }
    Ok(out)
}
