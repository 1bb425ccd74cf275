//! Per-sample logs of the nodes (JSON Lines), merged by `netmpc run` into the
//! simulator's `trace.csv` / `summary.json` ([`super::merge`]).
//!
//! The plant node knows `x`, `u`, the actuator's branch and the command ages; the
//! controller node knows its branch, set, certificate, timings and the measurement ages.
//! The plant's rows are flushed to the kernel at every sample ([`PLANT_FLUSH_EVERY`]), so
//! a `kill -9` of the plant loses at most the row being written; the controller's every
//! few samples ([`CONTROLLER_FLUSH_EVERY`]), so a controller that is killed leaves its log
//! behind; a restarted controller appends to the same file.
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// One sample at the plant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantRow {
    pub t: u64,
    pub x: Vec<f64>,
    pub u: Vec<f64>,
    /// `t - t_u` of the newest command accepted so far (-1 before the first).
    pub tau_ca: i64,
    /// No command datagram accepted in this sample (paper Definition 3).
    pub feedback_loss: bool,
    /// Actuator branch (`"1.1"`, `"1.2"`, ..., or `"fallback.zero"`).
    pub branch: String,
    pub rejected: Vec<(String, u32)>,
    pub input_ratio: f64,
    pub escaped: bool,
    pub pldi_valid: Option<bool>,
    pub sc_bits: u64,
    /// Wall lateness of the measurement send against its deadline (ns).
    pub jitter_ns: i64,
    /// Issue time of the command applied in this sample (`None`: none, or zero after the
    /// hold limit); what the countdown claims' condition is checked against
    /// (`netmpc_sim::window_check`). Absent in logs written before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub applied: Option<u64>,
}

/// One sample at the controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerRow {
    pub t: u64,
    /// `t - t_x` of the newest measurement accepted so far (-1 before the first).
    pub tau_sc: i64,
    pub branch: String,
    pub family: Option<String>,
    pub index: Option<usize>,
    pub certified: bool,
    pub solve_ns: u64,
    /// Wall time of the whole `step` call (ns).
    pub step_ns: u64,
    pub infeasible: bool,
    pub tx_bits: u64,
    pub rejected: Vec<(String, u32)>,
    /// The countdown controller's report of this sample (`--compensation window`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window: Option<netmpc_roles::roles::WindowClaim>,
}

/// The plant node flushes its log at every row (durable against `kill -9` per sample).
pub const PLANT_FLUSH_EVERY: usize = 1;
/// The controller node flushes its log every 10 rows.
pub const CONTROLLER_FLUSH_EVERY: usize = 10;

/// Appending JSON Lines writer, flushed every `flush_every` rows.
pub struct RowWriter {
    out: std::io::BufWriter<std::fs::File>,
    since_flush: usize,
    flush_every: usize,
}

impl RowWriter {
    /// Open `path` for appending (created if absent).
    pub fn append(path: &Path, flush_every: usize) -> std::io::Result<Self> {
        let f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)?;
        Ok(RowWriter {
            out: std::io::BufWriter::new(f),
            since_flush: 0,
            flush_every: flush_every.max(1),
        })
    }

    pub fn write<R: Serialize>(&mut self, row: &R) -> std::io::Result<()> {
        serde_json::to_writer(&mut self.out, row).map_err(std::io::Error::other)?;
        self.out.write_all(b"\n")?;
        self.since_flush += 1;
        if self.since_flush >= self.flush_every {
            self.flush()?;
        }
        Ok(())
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.since_flush = 0;
        self.out.flush()
    }
}

/// Read a JSON Lines log; a torn last line (a killed writer) is skipped.
pub fn read_rows<R: for<'de> Deserialize<'de>>(path: &Path) -> std::io::Result<Vec<R>> {
    let text = std::fs::read_to_string(path)?;
    Ok(text
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plant_rows_survive_a_kill() {
        let p = std::env::temp_dir().join(format!("netmpc-log-kill-{}.jsonl", std::process::id()));
        let _ = std::fs::remove_file(&p);
        let mut w = RowWriter::append(&p, PLANT_FLUSH_EVERY).unwrap();
        for t in 0..3u64 {
            w.write(&serde_json::json!({ "t": t })).unwrap();
        }
        // A kill: no drop, no final flush.
        std::mem::forget(w);
        let rows: Vec<serde_json::Value> = read_rows(&p).unwrap();
        assert_eq!(rows.len(), 3);
        let _ = std::fs::remove_file(&p);
    }
}
