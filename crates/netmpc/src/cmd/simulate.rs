//! `netmpc simulate DESIGN.json --scenario SCENARIO.toml --out DIR [--seed S]`: one
//! closed-loop networked simulation (netmpc-sim), writing `DIR/trace.csv`,
//! `DIR/summary.json`, the robot's `DIR/robot_path.csv`, and the figures (PNG and SVG).
use anyhow::Context;
use netmpc_core::codec::ScalarWidth;
use netmpc_sim::ncs_roles::NcsOptions;
use netmpc_sim::output::Summary;
use netmpc_sim::scenario::{load_scenario, Precision};
use std::path::PathBuf;
use std::process::ExitCode;

/// `println!` that ignores a closed stdout (e.g. piped into `head`) instead of panicking.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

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
    /// Skip the figures.
    #[arg(long)]
    pub no_plots: bool,
    #[arg(long, help = super::UNVERIFIED_HELP)]
    pub unverified: bool,
}

/// Options of the NCS-MPC roles from the command line and the scenario.
pub fn ncs_options(precision: Option<&str>, scenario: Precision, wire: &str) -> NcsOptions {
    NcsOptions {
        precision: match precision {
            Some("f32") => Precision::F32,
            Some(_) => Precision::F64,
            None => scenario,
        },
        wire: if wire == "f64" {
            ScalarWidth::F64
        } else {
            ScalarWidth::F32
        },
    }
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let loaded = super::load_design(&args.design, args.unverified)?;
    let design = loaded.artifact;
    let scenario = load_scenario(&args.scenario)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create the output directory", args.out.display()))?;
    let seed = args.seed.unwrap_or(scenario.seed);
    let opts = ncs_options(args.precision.as_deref(), scenario.precision, &args.wire);
    let start = std::time::Instant::now();
    let mut out = netmpc_sim::run::run_ncs(&design, &scenario, seed, opts, Some(&args.out))?;
    out.summary.design_check = Some(loaded.record);
    let wall = start.elapsed().as_secs_f64();
    let sp = args.out.join("summary.json");
    out.summary
        .save(&sp)
        .with_context(|| format!("{}: cannot write", sp.display()))?;
    print_summary(&out.summary, &scenario.name, wall);
    if !args.no_plots {
        let figs =
            crate::plots::sim::draw_run(&args.out, &design).context("drawing the figures")?;
        outln!("figures: {}", figs.join(", "));
    }
    outln!("results in {}", args.out.display());
    Ok(ExitCode::SUCCESS)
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
