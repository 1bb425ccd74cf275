//! `netmpc bench-online DESIGN.json [--steps K] [--seed S]`: times the online controller
//! step (arrival selection, set lookup, selection rule, SOCP (25)-(27), certification and
//! buffer bookkeeping: `netmpc_core::controller::Controller::step`) over `K` states drawn
//! from the design's sets, in f64 and f32, and Clarabel on the same SOCPs. Prints one JSON
//! object (fields `p50_ns`, `p99_ns`, `max_ns`, `clarabel_p50_ns`, `clarabel_p99_ns`,
//! `max_objective_gap`, `controller_state_bytes`, and more; see
//! `netmpc_design::to_core::timing::OnlineBenchReport`).
use anyhow::Context;
use netmpc_design::to_core::timing;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The design artifact (`DESIGN.json`, schema netmpc.design.v1).
    pub design: PathBuf,
    /// Number of controller steps (states) to time.
    #[arg(long, default_value_t = 10_000)]
    pub steps: usize,
    /// Number of those SOCPs also solved by Clarabel (default: all).
    #[arg(long)]
    pub clarabel_steps: Option<usize>,
    /// Seed of the state sampler.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, help = super::UNVERIFIED_HELP)]
    pub unverified: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    if args.steps == 0 {
        anyhow::bail!("--steps must be at least 1");
    }
    let a = super::load_design(&args.design, args.unverified)?.artifact;
    let cl = args.clarabel_steps.unwrap_or(args.steps);
    let report = timing::run(&a, args.steps, cl, args.seed)
        .with_context(|| format!("{}: cannot run the online benchmark", args.design.display()))?;
    outln!("{}", serde_json::to_string_pretty(&report)?);
    Ok(ExitCode::SUCCESS)
}
