//! `netmpc simulate DESIGN.json --scenario SCENARIO.toml --out DIR [--seed S]`: one
//! closed-loop networked simulation (netmpc-sim), writing `DIR/trace.csv`,
//! `DIR/summary.json`, the robot's `DIR/robot_path.csv`, and the figures (PNG and SVG).
use anyhow::Context;
use netmpc_core::codec::ScalarWidth;
use netmpc_core::predict::Compensation;
use netmpc_sim::ncs_roles::NcsOptions;
use netmpc_sim::output::Summary;
use netmpc_sim::scenario::{load_scenario, Precision, Scenario};
use std::path::PathBuf;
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
    /// Override the scenario's seed (e.g. to replay a failing campaign run).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Core arithmetic: f64 or f32 (default: the scenario's `scheme.precision`).
    #[arg(long, value_parser = ["f64", "f32"])]
    pub precision: Option<String>,
    /// Wire width of the packets: f32 (default, the paper's 32 bit per scalar) or f64.
    #[arg(long, value_parser = ["f32", "f64"], default_value = "f32")]
    pub wire: String,
    /// Delay compensation: `predict` (predict the state at the instant the command acts),
    /// `window` (the certified countdown on the design's LK window sequence, docs/online.md)
    /// or `none` (the paper's NCS-MPC-Algorithm as printed). Default: the scenario's
    /// `scheme.compensation`, else `predict`.
    #[arg(long, value_parser = ["none", "predict", "window"])]
    pub compensation: Option<String>,
    /// Skip the figures.
    #[arg(long)]
    pub no_plots: bool,
    /// Do not write `trace.csv` (and so no figures).
    #[arg(long)]
    pub no_trace: bool,
    /// Keep one `trace.csv` row in K samples.
    #[arg(long, value_name = "K", default_value_t = 1,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub trace_every: u64,
    /// Write a trace estimated beyond the size limit (docs/guarantees.md).
    #[arg(long)]
    pub force: bool,
    #[arg(long, help = super::UNVERIFIED_HELP)]
    pub unverified: bool,
}

/// The stale files of an earlier run in a run directory (removed before a new run).
pub const RUN_FILES: &[&str] = &[
    "trace.csv",
    "summary.json",
    "robot_path.csv",
    "states.png",
    "states.svg",
    "inputs.png",
    "inputs.svg",
    "network.png",
    "network.svg",
    "set_index.png",
    "set_index.svg",
    "sets.png",
    "sets.svg",
    "path.png",
    "path.svg",
    "report.html",
];

/// Refuse a `trace.csv` estimated beyond [`netmpc_sim::limits::MAX_TRACE_BYTES`].
pub fn check_trace_size(
    steps: u64,
    every: u64,
    n: usize,
    m: usize,
    force: bool,
) -> anyhow::Result<()> {
    use netmpc_design::budget::human_bytes;
    let est = netmpc_sim::limits::trace_bytes(steps, every, n, m);
    let max = netmpc_sim::limits::MAX_TRACE_BYTES;
    if est > max {
        if !force {
            anyhow::bail!(
                "trace.csv is estimated at {} for {steps} samples (limit {}): \
                 pass --trace-every K (e.g. {}), --no-trace or --force",
                human_bytes(est as f64),
                human_bytes(max as f64),
                est.div_ceil(max)
            );
        }
        eprintln!(
            "warning: trace.csv estimated at {} (--force)",
            human_bytes(est as f64)
        );
    } else if est > 100_000_000 {
        eprintln!("trace.csv estimated at {}", human_bytes(est as f64));
    }
    Ok(())
}

/// Options of the NCS-MPC roles from the command line and the scenario: the command
/// line wins, then the scenario's `[scheme]`, then [`NcsOptions::default`].
pub fn ncs_options(
    precision: Option<&str>,
    scenario: &Scenario,
    wire: &str,
    compensation: Option<&str>,
) -> NcsOptions {
    let mut o = NcsOptions {
        precision: match precision {
            Some("f32") => Precision::F32,
            Some(_) => Precision::F64,
            None => scenario.precision,
        },
        wire: if wire == "f64" {
            ScalarWidth::F64
        } else {
            ScalarWidth::F32
        },
        ..NcsOptions::default()
    };
    scenario.compensation.apply(&mut o);
    match compensation {
        Some("none") => o.compensation = Compensation::None,
        Some("predict") => o.compensation = Compensation::Predict,
        Some("window") => o.compensation = Compensation::Window,
        _ => {}
    }
    o
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let loaded = super::load_design(&args.design, args.unverified)?;
    let design = loaded.artifact;
    let scenario = load_scenario(&args.scenario)?;
    let tc = design.model.sampling_time;
    let steps = scenario.steps(tc);
    if !args.no_trace && steps <= netmpc_sim::limits::MAX_STEPS {
        let n = design.model.vertices[0].phi.nrows();
        let m = design.model.vertices[0].g.ncols();
        check_trace_size(steps, args.trace_every, n, m, args.force)?;
    }
    netmpc_net::shutdown::install();
    let mut dir =
        netmpc_design::fsio::RunDir::prepare(&args.out, RUN_FILES).with_context(|| {
            format!(
                "{}: cannot prepare the output directory",
                args.out.display()
            )
        })?;
    let seed = args.seed.unwrap_or(scenario.seed);
    let opts = ncs_options(
        args.precision.as_deref(),
        &scenario,
        &args.wire,
        args.compensation.as_deref(),
    );
    let plots = !args.no_plots && !args.no_trace;
    let output = netmpc_sim::run::OutputOptions {
        trace_every: if args.no_trace { 0 } else { args.trace_every },
        keep_trace: plots,
    };
    let start = std::time::Instant::now();
    let mut out = match netmpc_sim::run::run_ncs_with(
        &design,
        &scenario,
        seed,
        opts,
        Some(&args.out),
        output,
    ) {
        Ok(o) => o,
        Err(e @ netmpc_sim::run::RunError::Interrupted) => {
            dir.set_reason("interrupted by SIGINT/SIGTERM");
            eprintln!("netmpc simulate: {e}");
            return Ok(ExitCode::from(130));
        }
        Err(e) => return Err(e.into()),
    };
    out.summary.schema = Some(netmpc_sim::provenance::SUMMARY_SCHEMA.into());
    out.summary.schema_version = Some(netmpc_sim::provenance::SCHEMA_VERSION);
    out.summary.provenance = Some(crate::provenance::provenance(
        &crate::provenance::Inputs {
            command: "simulate",
            design: &args.design,
            design_content_hash: &loaded.record.content_hash,
            scenario: &args.scenario,
            scenario_name: &scenario.name,
        },
        vec![seed],
        None,
        1,
        (0, 1),
    )?);
    out.summary.design_check = Some(loaded.record);
    let wall = start.elapsed().as_secs_f64();
    let sp = args.out.join("summary.json");
    out.summary
        .save(&sp)
        .with_context(|| format!("{}: cannot write", sp.display()))?;
    print_summary(&out.summary, &scenario.name, wall);
    let mut figs = Vec::new();
    if let (true, Some(trace)) = (plots, &out.trace) {
        figs = crate::plots::sim::draw_run(&args.out, &design, trace, out.path.as_deref())
            .context("drawing the figures")?;
        let stems: Vec<&str> = figs.iter().map(|f| f.stem.as_str()).collect();
        outln!("figures: {}", stems.join(", "));
    }
    write_report(&args.out, &design, &out.summary, &figs)?;
    dir.finish()
        .with_context(|| format!("{}: cannot finish", args.out.display()))?;
    outln!("results in {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// `DIR/report.html`: what ran, the headline numbers, the figures and the design's claims.
fn write_report(
    dir: &std::path::Path,
    design: &netmpc_design::artifact::DesignArtifact,
    s: &Summary,
    figs: &[crate::plots::common::Figure],
) -> anyhow::Result<()> {
    use crate::report::{claims_section, pages, Report};
    let name = s
        .provenance
        .as_ref()
        .map_or(String::new(), |p| p.scenario_name.clone());
    let mut r = Report::new(&format!(
        "netmpc simulate: {} / {name}, seed {}",
        design.model.name, s.seed
    ));
    if let Some(p) = &s.provenance {
        r.provenance(p);
    }
    r.heading("Headline numbers").kv(
        "headline",
        &pages::summary_rows(s, design.model.sampling_time),
    );
    if figs.is_empty() {
        r.para("No figures (--no-plots or --no-trace).");
    } else {
        r.heading("Figures").figures(figs);
    }
    r.raw(&claims_section(design));
    r.save(&dir.join("report.html"))
}

/// A few lines for the terminal.
pub fn print_summary(s: &Summary, name: &str, wall: f64) {
    outln!(
        "scenario {name} (seed {}): {} steps in {:.2} s ({:.0} steps/s)",
        s.seed,
        s.steps,
        wall,
        s.steps as f64 / wall.max(1e-9)
    );
    outln!(
        "  input violations {} (max |u|/ubar {:.3}), escapes {}, uncertified steps {}",
        s.input_violations,
        s.max_input_ratio,
        s.escapes,
        s.uncertified_steps
    );
    outln!(
        "  data-loss steps {}, feedback-loss steps {}, solver fallbacks {}",
        s.data_loss_steps,
        s.feedback_loss_steps,
        s.infeasible_steps
    );
    if let Some(p) = s.pldi_validity_violations {
        outln!("  PLDI validity violations {p}");
    }
    outln!(
        "  IAE {:.4}, ISE {:.4}, final |x| {:.2e}, final set {} {}",
        s.iae,
        s.ise,
        s.final_state_norm,
        s.final_family,
        s.final_index
            .map_or_else(|| "-".to_string(), |i| i.to_string())
    );
    let payload = s
        .payload_bits_per_step
        .map(|p| format!(" ({p:.1} payload)"))
        .unwrap_or_default();
    outln!(
        "  controller step p50 {} ns, p99 {} ns, max {} ns; {:.1} bit/step to the actuator{payload}",
        s.controller_step_ns.p50,
        s.controller_step_ns.p99,
        s.controller_step_ns.max,
        s.bits_per_step
    );
}
