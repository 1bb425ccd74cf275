//! Run outputs: `trace.csv` ([`TraceWriter`]) and `summary.json` ([`Summary`]).
//!
//! `trace.csv` has exactly the header
//! `t,x0..x{n-1},u0..u{m-1},tau_sc,tau_ca,data_loss,feedback_loss,family,index,branch,certified,solve_ns,tx_bits`
//! ([`trace_header`]): `t` in seconds, `x` the true controlled state, `u` the applied
//! input, `tau_sc`/`tau_ca` the ages `tau_m(t)`/`tau_c(t)` in samples (-1 before the first
//! packet; see [`crate::engine`]), `data_loss`/`feedback_loss` 0/1, `family` `dd`|`iod`|`none`,
//! `index` -1 when no set was selected, `branch` the controller's branch, `certified` 0/1,
//! `solve_ns` the controller's own reported computation time, `tx_bits` the bits of the
//! command datagram sent controller -> actuator in that sample.
use crate::engine::StepRecord;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

/// The exact `trace.csv` header for `n` states and `m` inputs.
pub fn trace_header(n: usize, m: usize) -> String {
    let mut h = String::from("t");
    for i in 0..n {
        h.push_str(&format!(",x{i}"));
    }
    for i in 0..m {
        h.push_str(&format!(",u{i}"));
    }
    h.push_str(
        ",tau_sc,tau_ca,data_loss,feedback_loss,family,index,branch,certified,solve_ns,tx_bits",
    );
    h
}

/// Buffered writer of `trace.csv`.
pub struct TraceWriter {
    out: std::io::BufWriter<Box<dyn Write + Send>>,
    line: String,
}

impl TraceWriter {
    /// Create `path` and write the header.
    pub fn create(path: &Path, n: usize, m: usize) -> std::io::Result<Self> {
        let f = std::fs::File::create(path)?;
        Self::new(Box::new(f), n, m)
    }
    /// Write to any sink.
    pub fn new(sink: Box<dyn Write + Send>, n: usize, m: usize) -> std::io::Result<Self> {
        let mut out = std::io::BufWriter::new(sink);
        writeln!(out, "{}", trace_header(n, m))?;
        Ok(Self {
            out,
            line: String::with_capacity(256),
        })
    }
    /// Append one row.
    pub fn write(&mut self, r: &StepRecord) -> std::io::Result<()> {
        use std::fmt::Write as _;
        let l = &mut self.line;
        l.clear();
        let _ = write!(l, "{}", fmt_f(r.time));
        for v in r.x.iter().chain(r.u) {
            let _ = write!(l, ",{}", fmt_f(*v));
        }
        let c = r.controller;
        let _ = write!(
            l,
            ",{},{},{},{},{},{},{},{},{},{}",
            r.tau_sc,
            r.tau_ca,
            r.data_loss as u8,
            r.feedback_loss as u8,
            c.family.unwrap_or("none"),
            c.index.map_or(-1, |i| i as i64),
            if c.branch.is_empty() { "-" } else { c.branch },
            c.certified as u8,
            c.solve_ns,
            r.tx_bits
        );
        writeln!(self.out, "{l}")
    }
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// Shortest round-trip decimal (Rust's `{}` for f64 is exact and round-trips).
fn fmt_f(v: f64) -> String {
    format!("{v}")
}

/// Percentiles of a timing (ns).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    pub p50: u64,
    pub p99: u64,
    pub max: u64,
    pub mean: f64,
}

impl Percentiles {
    pub fn of(v: &mut [u64]) -> Self {
        if v.is_empty() {
            return Self::default();
        }
        v.sort_unstable();
        let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
        Self {
            p50: q(0.5),
            p99: q(0.99),
            max: *v.last().expect("non-empty"),
            mean: v.iter().map(|x| *x as f64).sum::<f64>() / v.len() as f64,
        }
    }
}

/// `summary.json` of one run. See `docs/scenario-format.md` for every field.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub scheme: String,
    pub seed: u64,
    pub steps: u64,
    /// Samples with `|u|` outside U (ratio > 1 + 1e-9).
    pub input_violations: u64,
    /// Max over samples of `max_k |u_k|/ubar_k` (box) or `||u||/r` (ball).
    pub max_input_ratio: f64,
    /// Samples whose **true** state lies outside `T_N^DD ∪ T_N^IOD`.
    pub escapes: u64,
    /// Samples whose command the controller reported as not certified.
    pub uncertified_steps: u64,
    pub data_loss_steps: u64,
    pub feedback_loss_steps: u64,
    /// Samples in which the controller's optimisation ended without an admissible optimum.
    pub infeasible_steps: u64,
    /// `sum_t T_c ||x(t)||_2` (Euclidean norm of the true state).
    pub iae: f64,
    /// `sum_t T_c x(t)'x(t)`.
    pub ise: f64,
    /// Index of the set selected at the last sample (-1: none).
    pub final_index: i64,
    /// Family of the set selected at the last sample (`dd`, `iod`, `none`).
    pub final_family: String,
    /// `||x||_2` at the last sample and its maximum over the run.
    pub final_state_norm: f64,
    pub max_state_norm: f64,
    /// First time (s) after which `||x(t)||_2 <= 0.05 ||x(0)||_2` for the rest of the run.
    pub settling_time: Option<f64>,
    /// Engine-measured wall time of `controller.step` (ns).
    pub controller_step_ns: Percentiles,
    /// Controller-reported computation time (ns).
    pub solve_ns: Percentiles,
    /// Mean bits per sample sent controller -> actuator (whole datagrams).
    pub bits_per_step: f64,
    /// Of `bits_per_step`, the payload bits (stamp + values; the paper's 96 bit/step for
    /// NCS-MPC with m = 2 and 32-bit scalars) and the header/tag bits, when the scheme's
    /// codec tells them (NCS-MPC: `netmpc_core::codec::Header`).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub payload_bits_per_step: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub header_bits_per_step: Option<f64>,
    /// Mean bits per sample sent sensor -> controller.
    pub sc_bits_per_step: f64,
    /// Largest command datagram (bits).
    pub max_datagram_bits: u64,
    /// Samples where the PLDI of the robot was not valid (robot only).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub pldi_validity_violations: Option<u64>,
    pub controller_branches: BTreeMap<String, u64>,
    pub actuator_branches: BTreeMap<String, u64>,
    pub family_steps: BTreeMap<String, u64>,
    /// Rejected packets by role and reason (`controller.<reason>`, `actuator.<reason>`).
    pub rejected: BTreeMap<String, u64>,
    pub controller_state_bytes: u64,
    pub actuator_state_bytes: u64,
    /// How the design was checked at load (`netmpc_design::load`); set by the CLI.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub design_check: Option<netmpc_design::load::LoadRecord>,
    /// The physical input limits `input_violations` counts against, and their source.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub input_limits: Option<crate::scenario::InputLimits>,
}

impl Summary {
    /// Whether the run respected the guarantees: no input violation and no escape.
    pub fn failed(&self) -> bool {
        self.input_violations > 0 || self.escapes > 0
    }
    /// Write as pretty JSON.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        std::fs::write(path, text + "\n")
    }
}

/// Accumulates a [`Summary`] from step records.
pub struct SummaryBuilder {
    s: Summary,
    tc: f64,
    ctrl_ns: Vec<u64>,
    solve_ns: Vec<u64>,
    norms: Vec<f64>,
    tx_bits: u64,
    sc_bits: u64,
    pldi: Option<u64>,
}

impl SummaryBuilder {
    pub fn new(scheme: &str, seed: u64, tc: f64, _n: usize, _m: usize) -> Self {
        Self {
            s: Summary {
                scheme: scheme.to_string(),
                seed,
                final_index: -1,
                final_family: "none".into(),
                ..Default::default()
            },
            tc,
            ctrl_ns: Vec::new(),
            solve_ns: Vec::new(),
            norms: Vec::new(),
            tx_bits: 0,
            sc_bits: 0,
            pldi: None,
        }
    }

    pub fn add(&mut self, r: &StepRecord) {
        let s = &mut self.s;
        s.steps += 1;
        if r.input_ratio > 1.0 + 1e-9 || !r.input_ratio.is_finite() {
            s.input_violations += 1;
        }
        s.max_input_ratio = s.max_input_ratio.max(r.input_ratio);
        s.escapes += r.escaped as u64;
        s.uncertified_steps += (!r.controller.certified) as u64;
        s.data_loss_steps += r.data_loss as u64;
        s.feedback_loss_steps += r.feedback_loss as u64;
        s.infeasible_steps += r.controller.infeasible as u64;
        let sq: f64 = r.x.iter().map(|v| v * v).sum();
        s.iae += self.tc * sq.sqrt();
        s.ise += self.tc * sq;
        self.norms.push(sq.sqrt());
        s.final_index = r.controller.index.map_or(-1, |i| i as i64);
        s.final_family = r.controller.family.unwrap_or("none").to_string();
        self.ctrl_ns.push(r.controller_ns);
        self.solve_ns.push(r.controller.solve_ns);
        self.tx_bits += r.tx_bits;
        self.sc_bits += r.sc_bits;
        s.max_datagram_bits = s.max_datagram_bits.max(r.tx_bits);
        if let Some(ok) = r.pldi_valid {
            *self.pldi.get_or_insert(0) += (!ok) as u64;
        }
        let b = if r.controller.branch.is_empty() {
            "-"
        } else {
            r.controller.branch
        };
        *s.controller_branches.entry(b.to_string()).or_default() += 1;
        let b = if r.actuator.branch.is_empty() {
            "-"
        } else {
            r.actuator.branch
        };
        *s.actuator_branches.entry(b.to_string()).or_default() += 1;
        *s.family_steps
            .entry(r.controller.family.unwrap_or("none").to_string())
            .or_default() += 1;
        for (why, k) in &r.controller.rejected {
            *s.rejected.entry(format!("controller.{why}")).or_default() += *k as u64;
        }
        for (why, k) in &r.actuator.rejected {
            *s.rejected.entry(format!("actuator.{why}")).or_default() += *k as u64;
        }
    }

    pub fn finish(mut self) -> Summary {
        let s = &mut self.s;
        s.controller_step_ns = Percentiles::of(&mut self.ctrl_ns);
        s.solve_ns = Percentiles::of(&mut self.solve_ns);
        if s.steps > 0 {
            s.bits_per_step = self.tx_bits as f64 / s.steps as f64;
            s.sc_bits_per_step = self.sc_bits as f64 / s.steps as f64;
        }
        s.pldi_validity_violations = self.pldi;
        if let (Some(first), Some(last)) = (self.norms.first(), self.norms.last()) {
            s.final_state_norm = *last;
            s.max_state_norm = self.norms.iter().cloned().fold(0.0, f64::max);
            let thr = 0.05 * first;
            // Last sample above the threshold; settled from the next one.
            s.settling_time = match self.norms.iter().rposition(|v| *v > thr) {
                None => Some(0.0),
                Some(k) if k + 1 < self.norms.len() => Some((k + 1) as f64 * self.tc),
                Some(_) => None,
            };
        }
        self.s
    }
}
