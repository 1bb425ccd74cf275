//! Monte-Carlo campaigns: `K` seeded runs of one scenario, in parallel (rayon).
//!
//! - The seed of run `r` is [`run_seed`]`(S, r)`, a hash of the base seed `S` and `r`;
//!   any run can be replayed alone with `netmpc simulate DESIGN --scenario S.toml --seed
//!   <seed>`.
//! - Sharding: shard `i/n` runs the runs `r` with `r % n == i`. Every shard writes a
//!   complete `runs.csv` (with its header) and a `manifest.json`
//!   ([`crate::manifest::Manifest`]); `netmpc campaign --merge s0 s1 ... --out DIR` checks
//!   the manifests and the runs ([`crate::manifest::merge_shards`]) and recomputes the
//!   aggregates ([`parse_runs_csv`] + [`aggregate`]).
use crate::ncs_roles::NcsOptions;
use crate::output::Summary;
use crate::run::{run_ncs, splitmix64, RunError};
use crate::scenario::Scenario;
use netmpc_artifact::artifact::DesignArtifact;
use netmpc_artifact::fsio::fmt_f64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Seed of run `r` of a campaign with base seed `base`.
pub fn run_seed(base: u64, r: u64) -> u64 {
    splitmix64(splitmix64(base) ^ r.wrapping_mul(0xD1B5_4A32_D192_ED03))
}

/// One row of `runs.csv`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    pub run: u64,
    pub seed: u64,
    pub steps: u64,
    pub input_violations: u64,
    pub max_input_ratio: f64,
    pub escapes: u64,
    pub uncertified_steps: u64,
    pub data_loss_steps: u64,
    pub feedback_loss_steps: u64,
    pub infeasible_steps: u64,
    pub iae: f64,
    pub ise: f64,
    /// Empty when no set was selected at the last sample.
    pub final_index: Option<u64>,
    pub final_family: String,
    /// Empty when the run did not settle.
    pub settling_time: Option<f64>,
    pub max_state_norm: f64,
    pub controller_step_ns_p50: u64,
    pub controller_step_ns_p99: u64,
    pub controller_step_ns_max: u64,
    pub bits_per_step: f64,
    /// Empty when not applicable (polytopic plant).
    pub pldi_validity_violations: Option<u64>,
    /// `input_violations > 0 || escapes > 0`.
    pub failed: bool,
    /// `min_F x0' P_N^F x0` ([`crate::run::start_level`]); the run starts inside the
    /// largest set of a family iff `<= 1`. Empty when unknown.
    #[serde(default)]
    pub start_level: Option<f64>,
}

/// Column names of `runs.csv`, in order.
pub const RUNS_COLUMNS: [&str; 23] = [
    "run",
    "seed",
    "steps",
    "input_violations",
    "max_input_ratio",
    "escapes",
    "uncertified_steps",
    "data_loss_steps",
    "feedback_loss_steps",
    "infeasible_steps",
    "iae",
    "ise",
    "final_index",
    "final_family",
    "settling_time",
    "max_state_norm",
    "controller_step_ns_p50",
    "controller_step_ns_p99",
    "controller_step_ns_max",
    "bits_per_step",
    "pldi_validity_violations",
    "failed",
    "start_level",
];

impl RunRow {
    pub fn new(run: u64, s: &Summary) -> Self {
        Self {
            run,
            seed: s.seed,
            steps: s.steps,
            input_violations: s.input_violations,
            max_input_ratio: s.max_input_ratio,
            escapes: s.escapes,
            uncertified_steps: s.uncertified_steps,
            data_loss_steps: s.data_loss_steps,
            feedback_loss_steps: s.feedback_loss_steps,
            infeasible_steps: s.infeasible_steps,
            iae: s.iae,
            ise: s.ise,
            final_index: s.final_index,
            final_family: s.final_family.clone(),
            settling_time: s.settling_time,
            max_state_norm: s.max_state_norm,
            controller_step_ns_p50: s.controller_step_ns.p50,
            controller_step_ns_p99: s.controller_step_ns.p99,
            controller_step_ns_max: s.controller_step_ns.max,
            bits_per_step: s.bits_per_step,
            pldi_validity_violations: s.pldi_validity_violations,
            failed: s.failed(),
            start_level: s.start_level,
        }
    }

    /// The fields of the CSV record, in [`RUNS_COLUMNS`] order: shortest round-trip
    /// decimals, `true`/`false`, and an empty field for a value that does not exist.
    pub fn record(&self) -> Vec<String> {
        let opt = |v: Option<String>| v.unwrap_or_default();
        vec![
            self.run.to_string(),
            self.seed.to_string(),
            self.steps.to_string(),
            self.input_violations.to_string(),
            fmt_f64(self.max_input_ratio),
            self.escapes.to_string(),
            self.uncertified_steps.to_string(),
            self.data_loss_steps.to_string(),
            self.feedback_loss_steps.to_string(),
            self.infeasible_steps.to_string(),
            fmt_f64(self.iae),
            fmt_f64(self.ise),
            opt(self.final_index.map(|v| v.to_string())),
            self.final_family.clone(),
            opt(self.settling_time.map(fmt_f64)),
            fmt_f64(self.max_state_norm),
            self.controller_step_ns_p50.to_string(),
            self.controller_step_ns_p99.to_string(),
            self.controller_step_ns_max.to_string(),
            fmt_f64(self.bits_per_step),
            opt(self.pldi_validity_violations.map(|v| v.to_string())),
            self.failed.to_string(),
            opt(self.start_level.map(fmt_f64)),
        ]
    }
}

/// The `runs.csv` header line.
pub fn runs_header() -> String {
    RUNS_COLUMNS.join(",")
}

/// Write `runs.csv` (header and one record per row) with the `csv` crate.
pub fn write_runs_csv<W: std::io::Write>(w: W, rows: &[RunRow]) -> csv::Result<W> {
    let mut w = csv::Writer::from_writer(w);
    w.write_record(RUNS_COLUMNS)?;
    for r in rows {
        w.write_record(r.record())?;
    }
    w.into_inner()
        .map_err(|e| csv::Error::from(std::io::Error::other(e.to_string())))
}

/// Parse a (possibly concatenated) `runs.csv`: header lines may repeat and are skipped.
pub fn parse_runs_csv(text: &str, file: &str) -> Result<Vec<RunRow>, String> {
    let header = csv::StringRecord::from(RUNS_COLUMNS.to_vec());
    // Files written before `start_level` existed have one column fewer; they still load.
    let old = csv::StringRecord::from(RUNS_COLUMNS[..RUNS_COLUMNS.len() - 1].to_vec());
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for rec in rd.records() {
        let rec = rec.map_err(|e| format!("{file}: {e}"))?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.len() == 1 && rec[0].trim().is_empty() || rec == header || rec == old {
            continue;
        }
        let columns = if rec.len() == old.len() {
            &old
        } else {
            &header
        };
        if rec.len() != RUNS_COLUMNS.len() && rec.len() != old.len() {
            return Err(format!(
                "{file}:{line}: {} fields, expected {}",
                rec.len(),
                RUNS_COLUMNS.len()
            ));
        }
        let row: RunRow = rec.deserialize(Some(columns)).map_err(|e| {
            let col = match e.kind() {
                csv::ErrorKind::Deserialize { err, .. } => err
                    .field()
                    .map(|k| format!(" column `{}`:", RUNS_COLUMNS[k as usize]))
                    .unwrap_or_default(),
                _ => String::new(),
            };
            format!("{file}:{line}:{col} {e}")
        })?;
        rows.push(row);
    }
    Ok(rows)
}

/// A worst case: the value and the seed of the run that reached it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Worst<T> {
    pub value: T,
    pub seed: u64,
}

/// `campaign.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Aggregate {
    pub runs: u64,
    pub steps: u64,
    /// Sums over all runs.
    pub input_violations: u64,
    pub escapes: u64,
    pub uncertified_steps: u64,
    pub data_loss_steps: u64,
    pub feedback_loss_steps: u64,
    pub infeasible_steps: u64,
    /// Sum over robot runs (absent for polytopic plants).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub pldi_validity_violations: Option<u64>,
    /// Runs with at least one input violation or escape.
    pub failed_runs: u64,
    /// Runs whose initial state is inside `T_N` of a family (`start_level <= 1`), and
    /// how many of those failed: the Monte-Carlo evidence for the certified region.
    #[serde(default)]
    pub runs_started_inside: u64,
    #[serde(default)]
    pub failed_runs_started_inside: u64,
    pub runs_with_uncertified_steps: u64,
    pub runs_with_data_loss: u64,
    pub runs_settled: u64,
    pub mean_iae: f64,
    pub mean_ise: f64,
    pub worst_max_input_ratio: Worst<f64>,
    pub worst_escapes: Worst<u64>,
    pub worst_uncertified_steps: Worst<u64>,
    pub worst_iae: Worst<f64>,
    pub worst_max_state_norm: Worst<f64>,
    pub worst_controller_step_ns: Worst<u64>,
    /// Largest per-run p99 of the controller step.
    pub max_controller_step_ns_p99: u64,
    pub mean_bits_per_step: f64,
    /// Seed of every failing run (replay with `netmpc simulate --seed`).
    pub failing_seeds: Vec<u64>,
}

/// Aggregate rows (order-independent except for the order of `failing_seeds`, which
/// follows the rows).
pub fn aggregate(rows: &[RunRow]) -> Aggregate {
    let mut a = Aggregate {
        runs: rows.len() as u64,
        ..Default::default()
    };
    let mut first = true;
    for r in rows {
        a.steps += r.steps;
        a.input_violations += r.input_violations;
        a.escapes += r.escapes;
        a.uncertified_steps += r.uncertified_steps;
        a.data_loss_steps += r.data_loss_steps;
        a.feedback_loss_steps += r.feedback_loss_steps;
        a.infeasible_steps += r.infeasible_steps;
        if let Some(v) = r.pldi_validity_violations {
            *a.pldi_validity_violations.get_or_insert(0) += v;
        }
        a.failed_runs += r.failed as u64;
        if r.start_level.is_some_and(|l| l <= 1.0) {
            a.runs_started_inside += 1;
            a.failed_runs_started_inside += r.failed as u64;
        }
        a.runs_with_uncertified_steps += (r.uncertified_steps > 0) as u64;
        a.runs_with_data_loss += (r.data_loss_steps > 0) as u64;
        a.runs_settled += r.settling_time.is_some() as u64;
        a.mean_iae += r.iae;
        a.mean_ise += r.ise;
        a.mean_bits_per_step += r.bits_per_step;
        a.max_controller_step_ns_p99 = a.max_controller_step_ns_p99.max(r.controller_step_ns_p99);
        macro_rules! worst {
            ($f:ident, $v:expr) => {
                if first || $v > a.$f.value {
                    a.$f = Worst {
                        value: $v,
                        seed: r.seed,
                    };
                }
            };
        }
        worst!(worst_max_input_ratio, r.max_input_ratio);
        worst!(worst_escapes, r.escapes);
        worst!(worst_uncertified_steps, r.uncertified_steps);
        worst!(worst_iae, r.iae);
        worst!(worst_max_state_norm, r.max_state_norm);
        worst!(worst_controller_step_ns, r.controller_step_ns_max);
        first = false;
        if r.failed {
            a.failing_seeds.push(r.seed);
        }
    }
    if !rows.is_empty() {
        let k = rows.len() as f64;
        a.mean_iae /= k;
        a.mean_ise /= k;
        a.mean_bits_per_step /= k;
    }
    a
}

/// The runs of shard `index/count` among `runs`.
pub fn shard_runs(runs: u64, index: u64, count: u64) -> Vec<u64> {
    (0..runs).filter(|r| r % count.max(1) == index).collect()
}

/// Run the given run indices in parallel; `progress` is called after each run. The
/// first run is executed alone first so that a bad setup fails fast with one error.
/// Results are returned in run order.
pub fn run_campaign(
    a: &DesignArtifact,
    sc: &Scenario,
    base_seed: u64,
    runs: &[u64],
    opts: NcsOptions,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<RunRow>, RunError> {
    let Some((&r0, rest)) = runs.split_first() else {
        return Ok(Vec::new());
    };
    let one = |r: u64| -> Result<RunRow, RunError> {
        let out = run_ncs(a, sc, run_seed(base_seed, r), opts, None)?;
        progress();
        Ok(RunRow::new(r, &out.summary))
    };
    let first = one(r0)?;
    let mut rows: Vec<RunRow> = rest.par_iter().map(|&r| one(r)).collect::<Result<_, _>>()?;
    rows.insert(0, first);
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_distinct_and_deterministic() {
        let s: std::collections::BTreeSet<u64> = (0..10_000).map(|r| run_seed(7, r)).collect();
        assert_eq!(s.len(), 10_000);
        assert_eq!(run_seed(7, 3), run_seed(7, 3));
        assert_ne!(run_seed(7, 3), run_seed(8, 3));
    }

    #[test]
    fn runs_started_inside_are_counted_with_their_failures() {
        let row = |level: Option<f64>, escapes: u64| RunRow {
            escapes,
            failed: escapes > 0,
            start_level: level,
            ..Default::default()
        };
        let rows = [
            row(Some(0.2), 0),
            row(Some(1.0), 3),
            row(Some(1.0 + 1e-12), 1),
            row(None, 0),
        ];
        let a = aggregate(&rows);
        assert_eq!(
            (a.runs_started_inside, a.failed_runs_started_inside),
            (2, 1)
        );
        // A `runs.csv` written before `start_level` existed (one column fewer) loads.
        let t = String::from_utf8(write_runs_csv(Vec::new(), &rows[..1]).unwrap()).unwrap();
        let cut: String = t
            .lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n")
            .collect();
        let back = parse_runs_csv(&cut, "old.csv").unwrap();
        assert_eq!(back[0].start_level, None);
        assert_eq!(back[0].escapes, 0);
        assert_eq!(
            parse_runs_csv(&t, "new.csv").unwrap()[0].start_level,
            Some(0.2)
        );
    }

    #[test]
    fn shards_partition_the_runs() {
        let mut all: Vec<u64> = (0..3).flat_map(|i| shard_runs(10, i, 3)).collect();
        all.sort();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
    }

    #[test]
    fn csv_round_trip_and_concatenation() {
        let mut s = Summary {
            seed: 99,
            steps: 10,
            escapes: 2,
            max_input_ratio: 0.5,
            final_family: "dd".into(),
            settling_time: Some(0.3),
            pldi_validity_violations: Some(1),
            ..Default::default()
        };
        let r0 = RunRow::new(0, &s);
        s.seed = 100;
        s.escapes = 0;
        let r1 = RunRow::new(1, &s);
        // A concatenation (one header, or repeated headers) parses.
        let one = String::from_utf8(write_runs_csv(Vec::new(), std::slice::from_ref(&r0)).unwrap())
            .unwrap();
        let two = String::from_utf8(write_runs_csv(Vec::new(), std::slice::from_ref(&r1)).unwrap())
            .unwrap();
        let text = format!("{one}{two}");
        let rows = parse_runs_csv(&text, "runs.csv").unwrap();
        assert_eq!(rows, vec![r0.clone(), r1.clone()]);
        let a = aggregate(&rows);
        assert_eq!(a.runs, 2);
        assert_eq!(a.escapes, 2);
        assert_eq!(a.failing_seeds, vec![99]);
        assert_eq!(a.worst_escapes, Worst { value: 2, seed: 99 });
        assert_eq!(a.pldi_validity_violations, Some(2));
        assert_eq!(
            (a.runs_started_inside, a.failed_runs_started_inside),
            (0, 0)
        );
        assert!(parse_runs_csv("1,2\n", "x").is_err());
        // No sentinel: a missing value is an empty field and reads back as None.
        s.settling_time = None;
        s.pldi_validity_violations = None;
        s.final_index = None;
        let r2 = RunRow::new(2, &s);
        let t = String::from_utf8(write_runs_csv(Vec::new(), std::slice::from_ref(&r2)).unwrap())
            .unwrap();
        let line = t.lines().nth(1).unwrap();
        assert!(!line.contains("-1"), "{line}");
        assert_eq!(parse_runs_csv(&t, "runs.csv").unwrap(), vec![r2]);
        let bad = t.replace(",true", ",maybe").replace(",false", ",maybe");
        let e = parse_runs_csv(&bad, "runs.csv").unwrap_err();
        assert!(e.contains("runs.csv:2:") && e.contains("failed"), "{e}");
    }
}
