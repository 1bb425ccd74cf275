//! Run outputs: `trace.csv` ([`TraceWriter`], written with the `csv` crate), the in-memory
//! trace the figures are drawn from ([`TraceData`]) and `summary.json` ([`Summary`]).
//!
//! `trace.csv` has exactly the header
//! `k,t,x0..x{n-1},u0..u{m-1},tau_sc,tau_ca,data_loss,feedback_loss,family,set_index,branch,certified,solve_ns,tx_bits`
//! ([`trace_header`]); every column and its unit is documented in `docs/results.md`
//! ("trace.csv"). `k` is the integer sample, `t = k T_c` in seconds printed exactly
//! ([`decimal_time`]). No sentinels: a value that does not exist (an age before the first
//! packet, no selected set, no branch) is an empty field.
use crate::engine::StepRecord;
use netmpc_artifact::fsio::{fmt_f64, write_atomic, AtomicFile};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

/// The column names of `trace.csv` for `n` states and `m` inputs, in order.
pub fn trace_columns(n: usize, m: usize) -> Vec<String> {
    let mut h = vec!["k".to_string(), "t".to_string()];
    h.extend((0..n).map(|i| format!("x{i}")));
    h.extend((0..m).map(|i| format!("u{i}")));
    h.extend(
        [
            "tau_sc",
            "tau_ca",
            "data_loss",
            "feedback_loss",
            "family",
            "set_index",
            "branch",
            "certified",
            "solve_ns",
            "tx_bits",
        ]
        .map(String::from),
    );
    h
}

/// The exact `trace.csv` header line for `n` states and `m` inputs.
pub fn trace_header(n: usize, m: usize) -> String {
    trace_columns(n, m).join(",")
}

/// `k * tc` printed exactly from the shortest decimal of `tc`, without binary float
/// noise: `decimal_time(3, 0.05) == "0.15"` (not `0.15000000000000002`). Falls back to the
/// shortest round-trip form of the float product for a non-finite or negative `tc`.
pub fn decimal_time(k: u64, tc: f64) -> String {
    exact_product(k, tc).unwrap_or_else(|| fmt_f64(k as f64 * tc))
}

fn exact_product(k: u64, tc: f64) -> Option<String> {
    if !tc.is_finite() || tc < 0.0 {
        return None;
    }
    // `{:e}` is the shortest round-trip decimal: `d.ddd e x`.
    let s = format!("{tc:e}");
    let (mant, exp) = s.split_once('e')?;
    let exp: i32 = exp.parse().ok()?;
    let frac = mant.split_once('.').map_or(0, |(_, f)| f.len()) as i32;
    let digits: u128 = mant.replace('.', "").parse().ok()?;
    let v = digits.checked_mul(k as u128)?;
    let e = exp - frac; // value = v * 10^e
    if e >= 0 {
        return Some(v.checked_mul(10u128.checked_pow(e as u32)?)?.to_string());
    }
    let p = (-e) as usize;
    let mut d = format!("{v:0>width$}", width = p + 1);
    d.insert(d.len() - p, '.');
    Some(d.trim_end_matches('0').trim_end_matches('.').to_string())
}

enum TraceSink {
    Any(csv::Writer<Box<dyn Write + Send>>),
    /// `trace.csv` under a temporary name until [`TraceWriter::commit`]
    /// (`netmpc_artifact::fsio::AtomicFile`).
    File(csv::Writer<AtomicFile>),
}

/// Buffered writer of `trace.csv`, optionally decimated ([`TraceWriter::every`]).
pub struct TraceWriter {
    out: TraceSink,
    row: Vec<String>,
    tc: f64,
    every: u64,
    seen: u64,
}

fn csv_io(e: csv::Error) -> std::io::Error {
    match e.into_kind() {
        csv::ErrorKind::Io(e) => e,
        k => std::io::Error::other(format!("{k:?}")),
    }
}

impl TraceWriter {
    /// Start writing `path` atomically and write the header: nothing appears at `path`
    /// until [`commit`](Self::commit); dropped without commit (an error, an interrupt),
    /// the temporary file is removed. `tc` is the sampling time (the `t` column).
    pub fn create(path: &Path, n: usize, m: usize, tc: f64) -> std::io::Result<Self> {
        let f = AtomicFile::create(path)?;
        Self::with(TraceSink::File(csv::Writer::from_writer(f)), n, m, tc)
    }
    /// Write to any sink.
    pub fn new(sink: Box<dyn Write + Send>, n: usize, m: usize, tc: f64) -> std::io::Result<Self> {
        Self::with(TraceSink::Any(csv::Writer::from_writer(sink)), n, m, tc)
    }
    fn with(out: TraceSink, n: usize, m: usize, tc: f64) -> std::io::Result<Self> {
        let mut w = Self {
            out,
            row: Vec::with_capacity(n + m + 12),
            tc,
            every: 1,
            seen: 0,
        };
        let h = trace_columns(n, m);
        w.put(&h)?;
        Ok(w)
    }
    fn put(&mut self, rec: &[String]) -> std::io::Result<()> {
        match &mut self.out {
            TraceSink::Any(w) => w.write_record(rec),
            TraceSink::File(w) => w.write_record(rec),
        }
        .map_err(csv_io)
    }
    /// Keep one row in `k` (rows 0, k, 2k, ...; `k = 0` is taken as 1).
    pub fn every(mut self, k: u64) -> Self {
        self.every = k.max(1);
        self
    }
    /// Append one row (or skip it when decimating).
    pub fn write(&mut self, r: &StepRecord) -> std::io::Result<()> {
        // `seen` counts down the rows to skip before the next kept one.
        if self.seen > 0 {
            self.seen -= 1;
            return Ok(());
        }
        self.seen = self.every - 1;
        let mut row = std::mem::take(&mut self.row);
        row.clear();
        row.push(r.t.to_string());
        row.push(decimal_time(r.t, self.tc));
        row.extend(r.x.iter().chain(r.u).map(|v| fmt_f64(*v)));
        let age = |a: i64| if a < 0 { String::new() } else { a.to_string() };
        let c = r.controller;
        row.push(age(r.tau_sc));
        row.push(age(r.tau_ca));
        row.push((r.data_loss as u8).to_string());
        row.push((r.feedback_loss as u8).to_string());
        row.push(c.family.unwrap_or("none").to_string());
        row.push(c.index.map_or(String::new(), |i| i.to_string()));
        row.push(c.branch.to_string());
        row.push((c.certified as u8).to_string());
        row.push(c.solve_ns.to_string());
        row.push(r.tx_bits.to_string());
        let res = self.put(&row);
        self.row = row;
        res
    }
    pub fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.out {
            TraceSink::Any(w) => w.flush(),
            TraceSink::File(w) => w.flush(),
        }
    }
    /// Flush and, for [`create`](Self::create), `fsync` and rename into place.
    pub fn commit(self) -> std::io::Result<()> {
        match self.out {
            TraceSink::Any(mut w) => w.flush(),
            TraceSink::File(w) => w
                .into_inner()
                .map_err(|e| std::io::Error::other(e.to_string()))?
                .commit(),
        }
    }
}

/// The per-sample trace of a run kept in memory for the figures and the report (the same
/// quantities as `trace.csv`; one sample in [`TraceData::every`]).
#[derive(Clone, Debug, Default)]
pub struct TraceData {
    pub n: usize,
    pub m: usize,
    /// Sampling time `T_c` (s).
    pub sampling_time: f64,
    /// Kept one sample in `every`.
    pub every: u64,
    /// Sample index `k` of each kept row.
    pub k: Vec<u64>,
    /// States, `n` per row.
    pub x: Vec<f64>,
    /// Inputs, `m` per row.
    pub u: Vec<f64>,
    pub tau_sc: Vec<Option<u32>>,
    pub tau_ca: Vec<Option<u32>>,
    pub data_loss: Vec<bool>,
    pub feedback_loss: Vec<bool>,
    pub family: Vec<Option<&'static str>>,
    pub set_index: Vec<Option<u32>>,
    pub branch: Vec<&'static str>,
    pub certified: Vec<bool>,
}

impl TraceData {
    /// The most rows kept in memory: longer runs keep one sample in
    /// `ceil(steps / MAX_ROWS)`.
    pub const MAX_ROWS: u64 = 400_000;

    /// An empty trace for a run of `steps` samples.
    pub fn new(n: usize, m: usize, sampling_time: f64, steps: u64) -> Self {
        Self {
            n,
            m,
            sampling_time,
            every: steps.div_ceil(Self::MAX_ROWS).max(1),
            ..Default::default()
        }
    }
    /// Record one sample (or skip it when decimating).
    pub fn push(&mut self, r: &StepRecord) {
        if !r.t.is_multiple_of(self.every) {
            return;
        }
        let age = |a: i64| u32::try_from(a).ok();
        self.k.push(r.t);
        self.x.extend_from_slice(r.x);
        self.u.extend_from_slice(r.u);
        self.tau_sc.push(age(r.tau_sc));
        self.tau_ca.push(age(r.tau_ca));
        self.data_loss.push(r.data_loss);
        self.feedback_loss.push(r.feedback_loss);
        self.family.push(r.controller.family);
        self.set_index
            .push(r.controller.index.and_then(|i| u32::try_from(i).ok()));
        self.branch.push(r.controller.branch);
        self.certified.push(r.controller.certified);
    }
    pub fn len(&self) -> usize {
        self.k.len()
    }
    pub fn is_empty(&self) -> bool {
        self.k.is_empty()
    }
    /// Time (s) of row `i`.
    pub fn time(&self, i: usize) -> f64 {
        self.k[i] as f64 * self.sampling_time
    }
    /// Times of every row.
    pub fn times(&self) -> Vec<f64> {
        (0..self.len()).map(|i| self.time(i)).collect()
    }
    /// State `j` over the rows.
    pub fn state(&self, j: usize) -> Vec<f64> {
        self.x
            .iter()
            .skip(j)
            .step_by(self.n.max(1))
            .copied()
            .collect()
    }
    /// Input `j` over the rows.
    pub fn input(&self, j: usize) -> Vec<f64> {
        self.u
            .iter()
            .skip(j)
            .step_by(self.m.max(1))
            .copied()
            .collect()
    }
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
    /// [`crate::provenance::SUMMARY_SCHEMA`] and its version; set by the CLI.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub schema: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub schema_version: Option<u32>,
    /// What ran (design and scenario hashes, seed, version, machine); set by the CLI.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub provenance: Option<crate::provenance::Provenance>,
    pub scheme: String,
    pub seed: u64,
    pub steps: u64,
    /// Samples with `|u|` outside U (ratio > 1 + 1e-9).
    pub input_violations: u64,
    /// Max over samples of `max_k |u_k|/ubar_k` (box) or `||u||/r` (ball).
    pub max_input_ratio: f64,
    /// Samples whose **true** state lies outside `T_N^DD ∪ T_N^IOD`; with the countdown
    /// controller (`compensation = "window"`), certified claims that fail on the true
    /// window (`netmpc_sim::engine::Engine::with_window_escape`).
    pub escapes: u64,
    /// Countdown controller: certified claims checked on the true window.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub window_claim_checks: Option<u64>,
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
    /// Index of the set selected at the last sample (`null`: none).
    pub final_index: Option<u64>,
    /// Family of the set selected at the last sample (`dd`, `iod`, `none`).
    pub final_family: String,
    /// `min_F x0' P_N^F x0`: the initial state is inside the largest set of a family iff
    /// `<= 1` (`null` in summaries written before this field existed).
    #[serde(default)]
    pub start_level: Option<f64>,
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
                final_index: None,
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
        s.final_index = r.controller.index.map(|i| i as u64);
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
