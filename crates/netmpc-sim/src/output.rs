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
use netmpc_artifact::fsio::{fmt_f64, write_atomic, AtomicFile};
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

enum TraceSink {
    Any(std::io::BufWriter<Box<dyn Write + Send>>),
    /// `trace.csv` under a temporary name until [`TraceWriter::commit`]
    /// (`netmpc_artifact::fsio::AtomicFile`).
    File(AtomicFile),
}

/// Buffered writer of `trace.csv`, optionally decimated ([`TraceWriter::every`]).
pub struct TraceWriter {
    out: TraceSink,
    line: String,
    every: u64,
    seen: u64,
}

impl TraceWriter {
    /// Start writing `path` atomically and write the header: nothing appears at `path`
    /// until [`commit`](Self::commit); dropped without commit (an error, an interrupt),
    /// the temporary file is removed.
    pub fn create(path: &Path, n: usize, m: usize) -> std::io::Result<Self> {
        let mut f = AtomicFile::create(path)?;
        writeln!(f, "{}", trace_header(n, m))?;
        Ok(Self::with(TraceSink::File(f)))
    }
    /// Write to any sink.
    pub fn new(sink: Box<dyn Write + Send>, n: usize, m: usize) -> std::io::Result<Self> {
        let mut out = std::io::BufWriter::new(sink);
        writeln!(out, "{}", trace_header(n, m))?;
        Ok(Self::with(TraceSink::Any(out)))
    }
    fn with(out: TraceSink) -> Self {
        Self {
            out,
            line: String::with_capacity(256),
            every: 1,
            seen: 0,
        }
    }
    /// Keep one row in `k` (rows 0, k, 2k, ...; `k = 0` is taken as 1).
    pub fn every(mut self, k: u64) -> Self {
        self.every = k.max(1);
        self
    }
    fn sink(&mut self) -> &mut dyn Write {
        match &mut self.out {
            TraceSink::Any(w) => w,
            TraceSink::File(f) => f,
        }
    }
    /// Append one row (or skip it when decimating).
    pub fn write(&mut self, r: &StepRecord) -> std::io::Result<()> {
        use std::fmt::Write as _;
        // `seen` counts down the rows to skip before the next kept one.
        if self.seen > 0 {
            self.seen -= 1;
            return Ok(());
        }
        self.seen = self.every - 1;
        let mut l = std::mem::take(&mut self.line);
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
        let res = writeln!(self.sink(), "{l}");
        self.line = l;
        res
    }
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.sink().flush()
    }
    /// Flush and, for [`create`](Self::create), `fsync` and rename into place.
    pub fn commit(self) -> std::io::Result<()> {
        match self.out {
            TraceSink::Any(mut w) => w.flush(),
            TraceSink::File(f) => f.commit(),
        }
    }
}

/// Compact round-trip decimal (`netmpc_artifact::fsio::fmt_f64`).
fn fmt_f(v: f64) -> String {
    fmt_f64(v)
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
    /// NCS-MPC: `"none"` (the paper's scheme) or `"predict"` (delay compensation).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub compensation: Option<String>,
    /// Chattering: total variation of the applied input, `sum_t ||u(t) - u(t-1)||_1`,
    /// per second of simulated time.
    #[serde(default)]
    pub input_tv_per_s: f64,
    /// Chattering: share of samples with an input on the boundary of U (ratio >= 1 - 1e-6).
    #[serde(default)]
    pub saturated_fraction: f64,
    /// How the design was checked at load (`netmpc_artifact::load`); set by the CLI.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub design_check: Option<netmpc_artifact::load::LoadRecord>,
    /// The physical input limits `input_violations` counts against, and their source.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub input_limits: Option<crate::scenario::InputLimits>,
}

impl Summary {
    /// Whether the run respected the guarantees: no input violation and no escape.
    pub fn failed(&self) -> bool {
        self.input_violations > 0 || self.escapes > 0
    }
    /// Write as pretty JSON, atomically.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        write_atomic(path, (text + "\n").as_bytes())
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
    u_prev: Option<Vec<f64>>,
    tv: f64,
    saturated: u64,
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
            u_prev: None,
            tv: 0.0,
            saturated: 0,
        }
    }

    pub fn add(&mut self, r: &StepRecord) {
        let s = &mut self.s;
        s.steps += 1;
        if r.input_ratio > 1.0 + 1e-9 || !r.input_ratio.is_finite() {
            s.input_violations += 1;
        }
        s.max_input_ratio = s.max_input_ratio.max(r.input_ratio);
        self.saturated += (r.input_ratio >= 1.0 - 1e-6) as u64;
        if let Some(p) = &self.u_prev {
            self.tv += p.iter().zip(r.u).map(|(a, b)| (a - b).abs()).sum::<f64>();
        }
        match &mut self.u_prev {
            Some(p) => p.copy_from_slice(r.u),
            None => self.u_prev = Some(r.u.to_vec()),
        }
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
            s.input_tv_per_s = self.tv / (s.steps as f64 * self.tc);
            s.saturated_fraction = self.saturated as f64 / s.steps as f64;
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
