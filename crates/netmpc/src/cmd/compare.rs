//! `netmpc compare DESIGN.json --scenario S.toml --out DIR [--runs K] [--seed S]`:
//! NCS-MPC against the MPC-NDC baseline (Pin & Parisini 2011, THEORY-NOTES §5) on
//! identical seeds: same initial state, same `alpha(t)` draws, and the same delay, loss
//! and duplicate of every packet sent at a given tick ([`netmpc_sim::ndc::compare`]).
//!
//! Writes, for the first seed: `DIR/comparison.json` (top-level `ncs_mpc` and `mpc_ndc`
//! objects), `DIR/comparison.md` (a table, one column per scheme), the per-sample traces
//! `DIR/ncs_mpc_trace.csv` and `DIR/mpc_ndc_trace.csv`, and the overlay figures
//! `compare_states` and `compare_inputs` (PNG and SVG; paper Figs. 4 and 5). With
//! `--runs K > 1` it repeats the comparison over K seeds (`campaign::run_seed(S, r)`) and
//! writes `DIR/compare_runs.csv` (one row per run and scheme) and
//! `DIR/compare_aggregate.json` (mean and worst per scheme, IAE wins), also appended to
//! the Markdown. Runs are sequential so that the CPU timings are not disturbed by
//! parallel work.
use crate::cmd::simulate::ncs_options;
use anyhow::Context;
use netmpc_sim::campaign::run_seed;
use netmpc_sim::ndc::compare::{run_pair, Comparison, PairRun, SchemeMetrics, Trace};
use netmpc_sim::ndc::{NdcSettings, QpMethod};
use netmpc_sim::scenario::load_scenario;
use serde::Serialize;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Design artifact (DESIGN.json) written by `netmpc design`.
    pub design: PathBuf,
    /// Scenario file (TOML, docs/scenario-format.md).
    #[arg(long)]
    pub scenario: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of seeds (campaign form when > 1).
    #[arg(long, default_value_t = 1)]
    pub runs: u64,
    /// Base seed (default: the scenario's seed). With `--runs 1` it is the run seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// MPC-NDC QP solver: fista (default, chosen by measuring), clarabel (built once,
    /// `update_q`), clarabel-rebuild.
    #[arg(long, value_parser = ["fista", "clarabel", "clarabel-rebuild"], default_value = "fista")]
    pub ndc_solver: String,
    /// MPC-NDC sequence length N_c (paper: 33).
    #[arg(long, default_value_t = 33)]
    pub ndc_horizon: usize,
    /// MPC-NDC delta_ca: samples between computing a sequence and its first element's
    /// time (default 0: the actuator picks the element by the packet's age).
    #[arg(long, default_value_t = 0)]
    pub delta_ca: u32,
    /// NCS-MPC core arithmetic: f64 or f32 (default: the scenario's `scheme.precision`).
    #[arg(long, value_parser = ["f64", "f32"])]
    pub precision: Option<String>,
    /// NCS-MPC wire width (f32: the paper's 32 bit per scalar).
    #[arg(long, value_parser = ["f32", "f64"], default_value = "f32")]
    pub wire: String,
    /// Skip the figures.
    #[arg(long)]
    pub no_plots: bool,
    #[arg(long, help = super::UNVERIFIED_HELP)]
    pub unverified: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    if args.runs == 0 {
        anyhow::bail!("--runs must be at least 1");
    }
    let netmpc_design::load::LoadedDesign {
        artifact: design,
        record: design_check,
    } = super::load_design(&args.design, args.unverified)?;
    let scenario = load_scenario(&args.scenario)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create the output directory", args.out.display()))?;
    let base = args.seed.unwrap_or(scenario.seed);
    let ncs_opts = ncs_options(args.precision.as_deref(), scenario.precision, &args.wire);
    let method = QpMethod::from_name(&args.ndc_solver).expect("clap checked the value");
    let settings = NdcSettings::default()
        .horizon(args.ndc_horizon)
        .delta_ca(args.delta_ca)
        .qp_method(method);
    let tc = design.model.sampling_time;
    let seeds: Vec<u64> = if args.runs == 1 {
        vec![base]
    } else {
        (0..args.runs).map(|r| run_seed(base, r)).collect()
    };
    let mut rows: Vec<(u64, u64, SchemeMetrics, SchemeMetrics)> = Vec::new();
    let mut first: Option<PairRun> = None;
    for (r, &seed) in seeds.iter().enumerate() {
        let pair = run_pair(&design, &scenario, seed, &settings, ncs_opts)
            .with_context(|| format!("comparison run {r} (seed {seed})"))?;
        rows.push((
            r as u64,
            seed,
            pair.ncs.metrics.clone(),
            pair.ndc.metrics.clone(),
        ));
        if first.is_none() {
            first = Some(pair);
        }
    }
    let pair = first.expect("runs >= 1");
    let cmp = pair.comparison(&settings, tc);
    let jp = args.out.join("comparison.json");
    let mut cmp_json = serde_json::to_value(&cmp)?;
    if let serde_json::Value::Object(o) = &mut cmp_json {
        o.insert("design_check".into(), serde_json::to_value(&design_check)?);
    }
    std::fs::write(&jp, serde_json::to_string_pretty(&cmp_json)? + "\n")
        .with_context(|| format!("{}: cannot write", jp.display()))?;
    let (n, m) = (
        design.model.vertices[0].phi.nrows(),
        design.model.vertices[0].g.ncols(),
    );
    for (name, tr) in [("ncs_mpc", &pair.ncs.trace), ("mpc_ndc", &pair.ndc.trace)] {
        let p = args.out.join(format!("{name}_trace.csv"));
        write_trace(&p, tr, n, m).with_context(|| format!("{}: cannot write", p.display()))?;
    }
    let mut md = markdown(&cmp, &scenario.name);
    if args.runs > 1 {
        let agg = aggregate(&rows);
        let cp = args.out.join("compare_runs.csv");
        write_runs(&cp, &rows).with_context(|| format!("{}: cannot write", cp.display()))?;
        let ap = args.out.join("compare_aggregate.json");
        std::fs::write(&ap, serde_json::to_string_pretty(&agg)? + "\n")
            .with_context(|| format!("{}: cannot write", ap.display()))?;
        md.push_str(&aggregate_markdown(&agg));
    }
    let mp = args.out.join("comparison.md");
    std::fs::write(&mp, &md).with_context(|| format!("{}: cannot write", mp.display()))?;
    print!("{md}");
    if !args.no_plots {
        let (names, unames) = crate::plots::common::axis_labels(&design);
        let figs = crate::plots::compare::draw_compare(
            &args.out,
            &pair.ncs.trace,
            &pair.ndc.trace,
            &names,
            &unames,
            &design.model.input,
        )?;
        println!("figures: {}", figs.join(", "));
    }
    println!("results in {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

fn write_trace(path: &Path, tr: &Trace, n: usize, m: usize) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut h = String::from("t,tau_sc,tau_ca,sent");
    for i in 0..n {
        let _ = write!(h, ",x{i}");
    }
    for i in 0..m {
        let _ = write!(h, ",u{i}");
    }
    writeln!(w, "{h}")?;
    for k in 0..tr.time.len() {
        write!(
            w,
            "{},{},{},{}",
            tr.time[k], tr.tau_sc[k], tr.tau_ca[k], tr.sent[k] as u8
        )?;
        for v in &tr.x[k] {
            write!(w, ",{v}")?;
        }
        for v in &tr.u[k] {
            write!(w, ",{v}")?;
        }
        writeln!(w)?;
    }
    w.flush()
}

fn opt(v: Option<f64>) -> String {
    v.map_or("never".into(), |s| format!("{s:.2}"))
}

fn ratio(a: f64, b: f64) -> String {
    if a > 0.0 && b.is_finite() {
        format!("{:.1}x", b / a)
    } else {
        "-".into()
    }
}

/// The Markdown table of one comparison (one column per scheme, and the ratio).
pub fn markdown(c: &Comparison, scenario: &str) -> String {
    let (a, b) = (&c.ncs_mpc, &c.mpc_ndc);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# NCS-MPC vs MPC-NDC: scenario `{scenario}`, seed {}, {} steps\n",
        c.seed, c.steps
    );
    let _ = writeln!(s, "| metric | NCS-MPC | MPC-NDC | MPC-NDC / NCS-MPC |");
    let _ = writeln!(s, "|---|---:|---:|---:|");
    let mut row = |name: &str, x: String, y: String, r: String| {
        let _ = writeln!(s, "| {name} | {x} | {y} | {r} |");
    };
    row(
        "controller step p50 (ns)",
        a.cpu_step_ns.p50.to_string(),
        b.cpu_step_ns.p50.to_string(),
        ratio(a.cpu_step_ns.p50 as f64, b.cpu_step_ns.p50 as f64),
    );
    row(
        "controller step p99 (ns)",
        a.cpu_step_ns.p99.to_string(),
        b.cpu_step_ns.p99.to_string(),
        ratio(a.cpu_step_ns.p99 as f64, b.cpu_step_ns.p99 as f64),
    );
    row(
        "controller step mean (ns)",
        format!("{:.0}", a.cpu_step_mean_ns),
        format!("{:.0}", b.cpu_step_mean_ns),
        ratio(a.cpu_step_mean_ns, b.cpu_step_mean_ns),
    );
    row(
        "payload bits per step",
        format!("{:.1}", a.bits_per_step),
        format!("{:.1}", b.bits_per_step),
        ratio(a.bits_per_step, b.bits_per_step),
    );
    row(
        "bits per step with header",
        format!("{:.1}", a.bits_per_step_with_header),
        format!("{:.1}", b.bits_per_step_with_header),
        ratio(a.bits_per_step_with_header, b.bits_per_step_with_header),
    );
    row(
        "payload bits per packet",
        a.packet_payload_bits.to_string(),
        b.packet_payload_bits.to_string(),
        ratio(a.packet_payload_bits as f64, b.packet_payload_bits as f64),
    );
    row(
        "actuator memory (bytes)",
        a.actuator_memory_bytes.to_string(),
        b.actuator_memory_bytes.to_string(),
        ratio(
            a.actuator_memory_bytes as f64,
            b.actuator_memory_bytes as f64,
        ),
    );
    row(
        "controller memory (bytes)",
        a.controller_memory_bytes.to_string(),
        b.controller_memory_bytes.to_string(),
        ratio(
            a.controller_memory_bytes as f64,
            b.controller_memory_bytes as f64,
        ),
    );
    row(
        "IAE",
        format!("{:.4}", a.iae),
        format!("{:.4}", b.iae),
        ratio(a.iae, b.iae),
    );
    row(
        "ISE",
        format!("{:.4}", a.ise),
        format!("{:.4}", b.ise),
        ratio(a.ise, b.ise),
    );
    row(
        "settling time, 5 % band (s)",
        opt(a.settling_time_s),
        opt(b.settling_time_s),
        "-".into(),
    );
    row(
        "input violations",
        a.input_violations.to_string(),
        b.input_violations.to_string(),
        "-".into(),
    );
    row(
        "escapes (outside T_N^DD ∪ T_N^IOD)",
        a.escapes.to_string(),
        b.escapes.to_string(),
        "-".into(),
    );
    row(
        "infeasible / fallback solves",
        a.infeasible_solves.to_string(),
        b.infeasible_solves.to_string(),
        "-".into(),
    );
    row(
        "final ||x||",
        format!("{:.2e}", a.final_state_norm),
        format!("{:.2e}", b.final_state_norm),
        "-".into(),
    );
    row(
        "data-loss / feedback-loss steps",
        format!("{} / {}", a.data_loss_steps, a.feedback_loss_steps),
        format!("{} / {}", b.data_loss_steps, b.feedback_loss_steps),
        "-".into(),
    );
    let st = &c.mpc_ndc_settings;
    let _ = writeln!(
        s,
        "\nMPC-NDC: N_c = {}, Q = {} I, R = {} I, delta_ca = {}, QP solver {} (tol {:e}), nominal model: {}, terminal cost: {}, actuator fallback: {}.\n",
        st.horizon, st.q_weight, st.r_weight, st.delta_ca, st.qp_solver, st.qp_tol, st.nominal_model, st.terminal_cost, st.actuator_fallback
    );
    s
}

/// Mean and worst of one scheme over the runs.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SchemeAggregate {
    pub mean_iae: f64,
    pub worst_iae: f64,
    pub mean_ise: f64,
    pub worst_ise: f64,
    pub mean_cpu_step_p50_ns: f64,
    pub worst_cpu_step_p99_ns: u64,
    pub mean_bits_per_step: f64,
    /// Mean settling time over the runs that settled, and how many did not.
    pub mean_settling_time_s: Option<f64>,
    pub not_settled: u64,
    pub input_violations: u64,
    pub escapes: u64,
    pub infeasible_solves: u64,
    /// Runs in which this scheme had the strictly smaller IAE.
    pub iae_wins: u64,
}

/// `compare_aggregate.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Aggregate {
    pub runs: u64,
    pub ncs_mpc: SchemeAggregate,
    pub mpc_ndc: SchemeAggregate,
    pub iae_ties: u64,
}

fn agg_one(ms: &[&SchemeMetrics], wins: u64) -> SchemeAggregate {
    let k = ms.len().max(1) as f64;
    let settled: Vec<f64> = ms.iter().filter_map(|m| m.settling_time_s).collect();
    SchemeAggregate {
        mean_iae: ms.iter().map(|m| m.iae).sum::<f64>() / k,
        worst_iae: ms.iter().map(|m| m.iae).fold(0.0, f64::max),
        mean_ise: ms.iter().map(|m| m.ise).sum::<f64>() / k,
        worst_ise: ms.iter().map(|m| m.ise).fold(0.0, f64::max),
        mean_cpu_step_p50_ns: ms.iter().map(|m| m.cpu_step_ns.p50 as f64).sum::<f64>() / k,
        worst_cpu_step_p99_ns: ms.iter().map(|m| m.cpu_step_ns.p99).max().unwrap_or(0),
        mean_bits_per_step: ms.iter().map(|m| m.bits_per_step).sum::<f64>() / k,
        mean_settling_time_s: if settled.is_empty() {
            None
        } else {
            Some(settled.iter().sum::<f64>() / settled.len() as f64)
        },
        not_settled: (ms.len() - settled.len()) as u64,
        input_violations: ms.iter().map(|m| m.input_violations).sum(),
        escapes: ms.iter().map(|m| m.escapes).sum(),
        infeasible_solves: ms.iter().map(|m| m.infeasible_solves).sum(),
        iae_wins: wins,
    }
}

/// Aggregate per-run rows `(run, seed, ncs, ndc)`.
pub fn aggregate(rows: &[(u64, u64, SchemeMetrics, SchemeMetrics)]) -> Aggregate {
    let a: Vec<&SchemeMetrics> = rows.iter().map(|r| &r.2).collect();
    let b: Vec<&SchemeMetrics> = rows.iter().map(|r| &r.3).collect();
    let wa = rows.iter().filter(|r| r.2.iae < r.3.iae).count() as u64;
    let wb = rows.iter().filter(|r| r.3.iae < r.2.iae).count() as u64;
    Aggregate {
        runs: rows.len() as u64,
        ncs_mpc: agg_one(&a, wa),
        mpc_ndc: agg_one(&b, wb),
        iae_ties: rows.len() as u64 - wa - wb,
    }
}

fn aggregate_markdown(g: &Aggregate) -> String {
    let (a, b) = (&g.ncs_mpc, &g.mpc_ndc);
    let mut s = String::new();
    let _ = writeln!(s, "## Campaign: {} seeds\n", g.runs);
    let _ = writeln!(s, "| aggregate | NCS-MPC | MPC-NDC |");
    let _ = writeln!(s, "|---|---:|---:|");
    let _ = writeln!(
        s,
        "| mean / worst IAE | {:.4} / {:.4} | {:.4} / {:.4} |",
        a.mean_iae, a.worst_iae, b.mean_iae, b.worst_iae
    );
    let _ = writeln!(
        s,
        "| mean / worst ISE | {:.4} / {:.4} | {:.4} / {:.4} |",
        a.mean_ise, a.worst_ise, b.mean_ise, b.worst_ise
    );
    let _ = writeln!(
        s,
        "| runs won on IAE (ties {}) | {} | {} |",
        g.iae_ties, a.iae_wins, b.iae_wins
    );
    let _ = writeln!(
        s,
        "| mean step p50 / worst p99 (ns) | {:.0} / {} | {:.0} / {} |",
        a.mean_cpu_step_p50_ns,
        a.worst_cpu_step_p99_ns,
        b.mean_cpu_step_p50_ns,
        b.worst_cpu_step_p99_ns
    );
    let _ = writeln!(
        s,
        "| mean payload bits per step | {:.1} | {:.1} |",
        a.mean_bits_per_step, b.mean_bits_per_step
    );
    let _ = writeln!(
        s,
        "| mean settling time (s) / not settled | {} / {} | {} / {} |",
        opt(a.mean_settling_time_s),
        a.not_settled,
        opt(b.mean_settling_time_s),
        b.not_settled
    );
    let _ = writeln!(
        s,
        "| input violations / escapes / fallbacks (total) | {} / {} / {} | {} / {} / {} |",
        a.input_violations,
        a.escapes,
        a.infeasible_solves,
        b.input_violations,
        b.escapes,
        b.infeasible_solves
    );
    s
}

fn write_runs(
    path: &Path,
    rows: &[(u64, u64, SchemeMetrics, SchemeMetrics)],
) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "run,seed,scheme,iae,ise,settling_time_s,cpu_step_p50_ns,cpu_step_p99_ns,bits_per_step,bits_per_step_with_header,input_violations,escapes,infeasible_solves,final_state_norm")?;
    for (r, seed, a, b) in rows {
        for (name, m) in [("ncs_mpc", a), ("mpc_ndc", b)] {
            writeln!(
                w,
                "{r},{seed},{name},{},{},{},{},{},{},{},{},{},{},{}",
                m.iae,
                m.ise,
                m.settling_time_s.map_or(String::new(), |v| v.to_string()),
                m.cpu_step_ns.p50,
                m.cpu_step_ns.p99,
                m.bits_per_step,
                m.bits_per_step_with_header,
                m.input_violations,
                m.escapes,
                m.infeasible_solves,
                m.final_state_norm
            )?;
        }
    }
    w.flush()
}
