//! `netmpc compare DESIGN.json --scenario S.toml --out DIR [--runs K] [--seed S]`:
//! NCS-MPC against the MPC-NDC baseline (Pin & Parisini 2011, docs/theory.md §9, "MPC-NDC baseline") on
//! identical seeds: same initial state, same `alpha(t)` draws, and the same delay, loss
//! and duplicate of every packet sent at a given tick ([`netmpc_sim::ndc::compare`]).
//!
//! Three schemes run on identical tapes: NCS-MPC as printed (`ncs_mpc`), NCS-MPC with
//! delay compensation (`ncs_mpc_predictive`) and MPC-NDC (`mpc_ndc`).
//!
//! Writes, for the first seed: `DIR/comparison.json` (top-level `ncs_mpc`,
//! `ncs_mpc_predictive` and `mpc_ndc` objects), `DIR/comparison.md` (a table, one column
//! per scheme), the per-sample traces `DIR/ncs_mpc_trace.csv`,
//! `DIR/ncs_mpc_predictive_trace.csv` and `DIR/mpc_ndc_trace.csv`, and the overlay figures
//! `compare_states` and `compare_inputs` (PNG and SVG; paper Figs. 4 and 5). With
//! `--runs K > 1` it repeats the comparison over K seeds (`campaign::run_seed(S, r)`) and
//! writes `DIR/compare_runs.csv` (one row per run and scheme) and
//! `DIR/compare_aggregate.json` (mean and worst per scheme, IAE wins), also appended to
//! the Markdown. Runs are sequential so that the CPU timings are not disturbed by
//! parallel work.
use crate::cmd::simulate::ncs_options;
use anyhow::Context;
use netmpc_design::fsio::fmt_f64;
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
    /// MPC-NDC QP solver: active-set (default, chosen by measuring), fista, clarabel
    /// (built once, `update_q`), clarabel-rebuild.
    #[arg(long, value_parser = ["active-set", "fista", "clarabel", "clarabel-rebuild"], default_value = "active-set")]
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

/// Files of a comparison directory (an earlier run's are removed first).
const COMPARE_FILES: &[&str] = &[
    "comparison.json",
    "comparison.md",
    "ncs_mpc_trace.csv",
    "ncs_mpc_predictive_trace.csv",
    "mpc_ndc_trace.csv",
    "compare_runs.csv",
    "compare_aggregate.json",
    "report.html",
];

fn write_text(p: &Path, text: &str) -> anyhow::Result<()> {
    netmpc_design::fsio::write_atomic(p, text.as_bytes())
        .with_context(|| format!("{}: cannot write", p.display()))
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
    let dir =
        netmpc_design::fsio::RunDir::prepare(&args.out, COMPARE_FILES).with_context(|| {
            format!(
                "{}: cannot prepare the output directory",
                args.out.display()
            )
        })?;
    let base = args.seed.unwrap_or(scenario.seed);
    let ncs_opts = ncs_options(args.precision.as_deref(), &scenario, &args.wire, None);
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
    let mut rows: Vec<Row> = Vec::new();
    let mut first: Option<PairRun> = None;
    // ||x(t)|| of every seed, per scheme (the multi-seed band figure).
    let mut norms: [Vec<Vec<f64>>; 3] = Default::default();
    for (r, &seed) in seeds.iter().enumerate() {
        let pair = run_pair(&design, &scenario, seed, &settings, ncs_opts)
            .with_context(|| format!("comparison run {r} (seed {seed})"))?;
        rows.push((
            r as u64,
            seed,
            [
                pair.ncs.metrics.clone(),
                pair.ncs_pred.metrics.clone(),
                pair.ndc.metrics.clone(),
            ],
        ));
        for (k, tr) in [&pair.ncs.trace, &pair.ncs_pred.trace, &pair.ndc.trace]
            .into_iter()
            .enumerate()
        {
            if !args.no_plots {
                norms[k].push(
                    tr.x.iter()
                        .map(|x| x.iter().map(|v| v * v).sum::<f64>().sqrt())
                        .collect(),
                );
            }
        }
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
    write_text(&jp, &(serde_json::to_string_pretty(&cmp_json)? + "\n"))?;
    let (n, m) = (
        design.model.vertices[0].phi.nrows(),
        design.model.vertices[0].g.ncols(),
    );
    for (name, tr) in [
        ("ncs_mpc", &pair.ncs.trace),
        ("ncs_mpc_predictive", &pair.ncs_pred.trace),
        ("mpc_ndc", &pair.ndc.trace),
    ] {
        let p = args.out.join(format!("{name}_trace.csv"));
        write_trace(&p, tr, n, m, tc).with_context(|| format!("{}: cannot write", p.display()))?;
    }
    let mut md = markdown(&cmp, &scenario.name);
    let mut agg = None;
    if args.runs > 1 {
        let g = aggregate(&rows);
        let agg = agg.insert(g);
        let cp = args.out.join("compare_runs.csv");
        write_runs(&cp, &rows).with_context(|| format!("{}: cannot write", cp.display()))?;
        let ap = args.out.join("compare_aggregate.json");
        write_text(&ap, &(serde_json::to_string_pretty(&agg)? + "\n"))?;
        md.push_str(&aggregate_markdown(agg));
    }
    let mp = args.out.join("comparison.md");
    write_text(&mp, &md)?;
    out!("{md}");
    let mut figs = Vec::new();
    if !args.no_plots {
        let lab = crate::plots::common::labels(&design);
        let runs = [
            (SCHEMES[0].1, &pair.ncs.trace),
            (SCHEMES[1].1, &pair.ncs_pred.trace),
            (SCHEMES[2].1, &pair.ndc.trace),
        ];
        let net = &design.model.network;
        let spec = crate::plots::compare::CompareSpec {
            state_names: &lab.states,
            input_names: &lab.inputs,
            input: &design.model.input,
            data_loss_age: net.mati.saturating_sub(net.tau_c_max) as i64,
            sampling_time: tc,
            norms: &norms,
        };
        figs = crate::plots::compare::draw_compare(&args.out, &runs, &spec)?;
        let stems: Vec<&str> = figs.iter().map(|f| f.stem.as_str()).collect();
        outln!("figures: {}", stems.join(", "));
    }
    let prov = crate::provenance::provenance(
        &crate::provenance::Inputs {
            command: "compare",
            design: &args.design,
            design_content_hash: &design_check.content_hash,
            scenario: &args.scenario,
            scenario_name: &scenario.name,
        },
        seeds.clone(),
        (args.runs > 1).then_some(base),
        args.runs,
        (0, 1),
    )?;
    {
        use crate::report::{claims_section, Report};
        let mut r = Report::new(&format!(
            "netmpc compare: {} / {}, {} seed(s)",
            design.model.name, scenario.name, args.runs
        ));
        r.provenance(&prov);
        let (head, rows) = metric_table(&cmp);
        r.heading(&format!("Headline numbers (seed {})", cmp.seed))
            .table("headline", &head, &rows)
            .para(&ndc_note(&cmp.mpc_ndc_settings));
        if let Some(g) = &agg {
            let (head, rows) = aggregate_table(g);
            r.heading(&format!("Over {} seeds", g.runs))
                .table("aggregate", &head, &rows);
        }
        if !figs.is_empty() {
            r.heading("Figures").figures(&figs);
        }
        r.raw(&claims_section(&design));
        r.save(&args.out.join("report.html"))?;
    }
    dir.finish()?;
    outln!("results in {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// One scheme's `*_trace.csv`: `k,t,tau_sc,tau_ca,sent,x0..,u0..` (`t = k T_c` exactly,
/// an age before the first packet empty; docs/results.md).
fn write_trace(path: &Path, tr: &Trace, n: usize, m: usize, tc: f64) -> std::io::Result<()> {
    let io = |e: csv::Error| std::io::Error::other(e.to_string());
    let f = netmpc_design::fsio::AtomicFile::create(path)?;
    let mut w = csv::Writer::from_writer(f);
    let mut h: Vec<String> = ["k", "t", "tau_sc", "tau_ca", "sent"]
        .map(String::from)
        .to_vec();
    h.extend((0..n).map(|i| format!("x{i}")));
    h.extend((0..m).map(|i| format!("u{i}")));
    w.write_record(&h).map_err(io)?;
    let age = |a: i64| if a < 0 { String::new() } else { a.to_string() };
    for k in 0..tr.time.len() {
        let mut r = vec![
            k.to_string(),
            netmpc_sim::output::decimal_time(k as u64, tc),
            age(tr.tau_sc[k]),
            age(tr.tau_ca[k]),
            (tr.sent[k] as u8).to_string(),
        ];
        r.extend(tr.x[k].iter().chain(&tr.u[k]).map(|v| fmt_f64(*v)));
        w.write_record(&r).map_err(io)?;
    }
    w.into_inner()
        .map_err(|e| std::io::Error::other(e.to_string()))?
        .commit()
}

fn opt(v: Option<f64>) -> String {
    v.map_or("never".into(), |s| format!("{s:.2}"))
}

fn ratio(a: f64, b: f64) -> String {
    if a > 0.0 && b.is_finite() {
        format!("{:.2}x", b / a)
    } else {
        "-".into()
    }
}

/// The schemes of a comparison, in column order: (JSON key, label).
pub const SCHEMES: [(&str, &str); 3] = [
    ("ncs_mpc", "NCS-MPC (paper)"),
    ("ncs_mpc_predictive", "NCS-MPC (predictive)"),
    ("mpc_ndc", "MPC-NDC"),
];

/// The three columns of a comparison, in [`SCHEMES`] order.
pub fn columns(c: &Comparison) -> [&SchemeMetrics; 3] {
    [&c.ncs_mpc, &c.ncs_mpc_predictive, &c.mpc_ndc]
}

/// The Markdown table of one comparison (one column per scheme, and the ratio of MPC-NDC
/// to the predictive NCS-MPC).
pub fn markdown(c: &Comparison, scenario: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# NCS-MPC vs MPC-NDC: scenario `{scenario}`, seed {}, {} steps\n",
        c.seed, c.steps
    );
    let (head, rows) = metric_table(c);
    let _ = writeln!(s, "| {} |", head.join(" | "));
    let _ = writeln!(s, "|---|---:|---:|---:|---:|");
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    let st = &c.mpc_ndc_settings;
    let _ = writeln!(s, "\n{}\n", ndc_note(st));
    s
}

/// The MPC-NDC settings sentence under the table.
fn ndc_note(st: &netmpc_sim::ndc::compare::NdcSettingsRecord) -> String {
    format!(
        "MPC-NDC: N_c = {}, Q = {} I, R = {} I, delta_ca = {}, QP solver {} (tol {:e}), nominal model: {}, terminal cost: {}, actuator fallback: {}. MPC-NDC certifies nothing, so every one of its commands counts as uncertified.",
        st.horizon, st.q_weight, st.r_weight, st.delta_ca, st.qp_solver, st.qp_tol, st.nominal_model, st.terminal_cost, st.actuator_fallback
    )
}

/// The metrics of one comparison: the header and one row per metric (one column per
/// scheme, and the ratio of MPC-NDC to the predictive NCS-MPC).
pub fn metric_table(c: &Comparison) -> (Vec<String>, Vec<Vec<String>>) {
    let cols = columns(c);
    let head = vec![
        "metric".to_string(),
        SCHEMES[0].1.to_string(),
        SCHEMES[1].1.to_string(),
        SCHEMES[2].1.to_string(),
        "MPC-NDC / predictive".to_string(),
    ];
    let mut rows: Vec<Vec<String>> = Vec::new();
    let mut row = |name: &str,
                   f: &dyn Fn(&SchemeMetrics) -> String,
                   r: Option<&dyn Fn(&SchemeMetrics) -> f64>| {
        let ratio_s = match r {
            Some(g) => ratio(g(cols[1]), g(cols[2])),
            None => "-".into(),
        };
        rows.push(vec![
            name.to_string(),
            f(cols[0]),
            f(cols[1]),
            f(cols[2]),
            ratio_s,
        ]);
    };
    row(
        "controller step p50 (ns)",
        &|m| m.cpu_step_ns.p50.to_string(),
        Some(&|m| m.cpu_step_ns.p50 as f64),
    );
    row(
        "controller step p99 (ns)",
        &|m| m.cpu_step_ns.p99.to_string(),
        Some(&|m| m.cpu_step_ns.p99 as f64),
    );
    row(
        "controller step mean (ns)",
        &|m| format!("{:.0}", m.cpu_step_mean_ns),
        Some(&|m| m.cpu_step_mean_ns),
    );
    row(
        "payload bits per step",
        &|m| format!("{:.1}", m.bits_per_step),
        Some(&|m| m.bits_per_step),
    );
    row(
        "bits per step with header",
        &|m| format!("{:.1}", m.bits_per_step_with_header),
        Some(&|m| m.bits_per_step_with_header),
    );
    row(
        "payload bits per packet",
        &|m| m.packet_payload_bits.to_string(),
        Some(&|m| m.packet_payload_bits as f64),
    );
    row(
        "actuator memory (bytes)",
        &|m| m.actuator_memory_bytes.to_string(),
        Some(&|m| m.actuator_memory_bytes as f64),
    );
    row(
        "controller memory (bytes)",
        &|m| m.controller_memory_bytes.to_string(),
        Some(&|m| m.controller_memory_bytes as f64),
    );
    row("IAE", &|m| format!("{:.4}", m.iae), Some(&|m| m.iae));
    row("ISE", &|m| format!("{:.4}", m.ise), Some(&|m| m.ise));
    row(
        "settling time, 5 % band (s)",
        &|m| opt(m.settling_time_s),
        None,
    );
    row(
        "input violations",
        &|m| m.input_violations.to_string(),
        None,
    );
    row(
        "escapes (outside T_N^DD ∪ T_N^IOD)",
        &|m| m.escapes.to_string(),
        None,
    );
    row(
        "infeasible / fallback solves",
        &|m| m.infeasible_solves.to_string(),
        None,
    );
    row(
        "uncertified commands",
        &|m| m.uncertified_steps.to_string(),
        None,
    );
    row(
        "input total variation per s",
        &|m| format!("{:.3}", m.input_tv_per_s),
        None,
    );
    row(
        "saturated samples",
        &|m| format!("{:.1} %", 100.0 * m.saturated_fraction),
        None,
    );
    row(
        "final ||x||",
        &|m| format!("{:.2e}", m.final_state_norm),
        None,
    );
    row(
        "data-loss / feedback-loss steps",
        &|m| format!("{} / {}", m.data_loss_steps, m.feedback_loss_steps),
        None,
    );
    (head, rows)
}

/// Mean, median and worst of one scheme over the runs.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SchemeAggregate {
    pub mean_iae: f64,
    pub median_iae: f64,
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
    pub uncertified_steps: u64,
    /// Runs in which this scheme had the strictly smallest IAE of the three.
    pub iae_wins: u64,
}

/// `compare_aggregate.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Aggregate {
    pub runs: u64,
    pub ncs_mpc: SchemeAggregate,
    pub ncs_mpc_predictive: SchemeAggregate,
    pub mpc_ndc: SchemeAggregate,
    /// Median over the runs of IAE(predictive NCS-MPC) / IAE(MPC-NDC).
    pub median_iae_ratio_predictive_to_ndc: f64,
    /// Median over the runs of IAE(paper NCS-MPC) / IAE(MPC-NDC).
    pub median_iae_ratio_paper_to_ndc: f64,
    pub iae_ties: u64,
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

fn agg_one(ms: &[&SchemeMetrics], wins: u64) -> SchemeAggregate {
    let k = ms.len().max(1) as f64;
    let settled: Vec<f64> = ms.iter().filter_map(|m| m.settling_time_s).collect();
    SchemeAggregate {
        mean_iae: ms.iter().map(|m| m.iae).sum::<f64>() / k,
        median_iae: median(ms.iter().map(|m| m.iae).collect()),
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
        uncertified_steps: ms.iter().map(|m| m.uncertified_steps).sum(),
        iae_wins: wins,
    }
}

/// One run of a multi-seed comparison: `(run, seed, metrics in SCHEMES order)`.
pub type Row = (u64, u64, [SchemeMetrics; 3]);

/// Aggregate per-run rows.
pub fn aggregate(rows: &[Row]) -> Aggregate {
    let col = |k: usize| -> Vec<&SchemeMetrics> { rows.iter().map(|r| &r.2[k]).collect() };
    let mut wins = [0u64; 3];
    let mut ties = 0;
    for r in rows {
        let iae: Vec<f64> = r.2.iter().map(|m| m.iae).collect();
        let best = iae.iter().cloned().fold(f64::INFINITY, f64::min);
        let at: Vec<usize> = (0..3).filter(|&k| iae[k] == best).collect();
        if at.len() == 1 {
            wins[at[0]] += 1;
        } else {
            ties += 1;
        }
    }
    let ratio_to_ndc = |k: usize| median(rows.iter().map(|r| r.2[k].iae / r.2[2].iae).collect());
    Aggregate {
        runs: rows.len() as u64,
        ncs_mpc: agg_one(&col(0), wins[0]),
        ncs_mpc_predictive: agg_one(&col(1), wins[1]),
        mpc_ndc: agg_one(&col(2), wins[2]),
        median_iae_ratio_predictive_to_ndc: ratio_to_ndc(1),
        median_iae_ratio_paper_to_ndc: ratio_to_ndc(0),
        iae_ties: ties,
    }
}

/// The multi-seed aggregate: header and one row per aggregate.
fn aggregate_table(g: &Aggregate) -> (Vec<String>, Vec<Vec<String>>) {
    let cols = [&g.ncs_mpc, &g.ncs_mpc_predictive, &g.mpc_ndc];
    let head = vec![
        "aggregate".to_string(),
        SCHEMES[0].1.to_string(),
        SCHEMES[1].1.to_string(),
        SCHEMES[2].1.to_string(),
    ];
    let mut rows: Vec<Vec<String>> = Vec::new();
    let mut row = |name: &str, f: &dyn Fn(&SchemeAggregate) -> String| {
        rows.push(vec![name.to_string(), f(cols[0]), f(cols[1]), f(cols[2])]);
    };
    row("median / mean / worst IAE", &|a| {
        format!(
            "{:.4} / {:.4} / {:.4}",
            a.median_iae, a.mean_iae, a.worst_iae
        )
    });
    row("mean / worst ISE", &|a| {
        format!("{:.4} / {:.4}", a.mean_ise, a.worst_ise)
    });
    row("runs won on IAE", &|a| a.iae_wins.to_string());
    row("mean step p50 / worst p99 (ns)", &|a| {
        format!(
            "{:.0} / {}",
            a.mean_cpu_step_p50_ns, a.worst_cpu_step_p99_ns
        )
    });
    row("mean payload bits per step", &|a| {
        format!("{:.1}", a.mean_bits_per_step)
    });
    row("mean settling time (s) / not settled", &|a| {
        format!("{} / {}", opt(a.mean_settling_time_s), a.not_settled)
    });
    row("input violations / escapes / fallbacks (total)", &|a| {
        format!(
            "{} / {} / {}",
            a.input_violations, a.escapes, a.infeasible_solves
        )
    });
    row("uncertified commands (total)", &|a| {
        a.uncertified_steps.to_string()
    });
    (head, rows)
}

fn aggregate_markdown(g: &Aggregate) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "## Campaign: {} seeds\n", g.runs);
    let (head, rows) = aggregate_table(g);
    let _ = writeln!(s, "| {} |", head.join(" | "));
    let _ = writeln!(s, "|---|---:|---:|---:|");
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    let _ = writeln!(
        s,
        "\nMedian IAE ratio to MPC-NDC: predictive {:.3}, paper {:.3} (ties on IAE: {}).",
        g.median_iae_ratio_predictive_to_ndc, g.median_iae_ratio_paper_to_ndc, g.iae_ties
    );
    s
}

fn write_runs(path: &Path, rows: &[Row]) -> std::io::Result<()> {
    let mut w = netmpc_design::fsio::AtomicFile::create(path)?;
    writeln!(w, "run,seed,scheme,iae,ise,settling_time_s,cpu_step_p50_ns,cpu_step_p99_ns,bits_per_step,bits_per_step_with_header,input_violations,escapes,infeasible_solves,uncertified_steps,final_state_norm")?;
    for (r, seed, ms) in rows {
        for ((name, _), m) in SCHEMES.iter().zip(ms) {
            writeln!(
                w,
                "{r},{seed},{name},{},{},{},{},{},{},{},{},{},{},{},{}",
                fmt_f64(m.iae),
                fmt_f64(m.ise),
                m.settling_time_s.map_or(String::new(), fmt_f64),
                m.cpu_step_ns.p50,
                m.cpu_step_ns.p99,
                fmt_f64(m.bits_per_step),
                fmt_f64(m.bits_per_step_with_header),
                m.input_violations,
                m.escapes,
                m.infeasible_solves,
                m.uncertified_steps,
                fmt_f64(m.final_state_norm)
            )?;
        }
    }
    w.commit()
}
