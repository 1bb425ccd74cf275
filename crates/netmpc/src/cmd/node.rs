//! `netmpc node plant|controller`: one real-time UDP node (docs/network.md, "Nodes").
use crate::cmd::compensation::{scenario_ncs, CompensationArgs};
use anyhow::Context;
use netmpc_design::artifact::DesignArtifact;
use netmpc_design::load::LoadRecord;
use netmpc_net::node::merge::{merge, MergeConfig};
use netmpc_net::setup::{plant_node, PlantOptions};
use netmpc_net::{ready, shutdown};
use netmpc_sim::output::TraceWriter;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub role: Role,
}

#[derive(clap::Subcommand)]
pub enum Role {
    /// The simulated plant in real time, with the sensor and actuator logic.
    Plant(PlantArgs),
    /// The controller.
    Controller(ControllerArgs),
}

pub use netmpc_controller::cli::{AuthArgs, ControllerArgs};

#[derive(clap::Args)]
pub struct PlantArgs {
    #[command(flatten)]
    pub comp: CompensationArgs,
    #[arg(long)]
    pub design: PathBuf,
    #[arg(long)]
    pub scenario: PathBuf,
    /// Address to receive commands (and clock-sync requests) on.
    #[arg(long)]
    pub listen: SocketAddr,
    /// Where measurements go (a relay in front of the controller).
    #[arg(long)]
    pub controller: SocketAddr,
    #[command(flatten)]
    pub auth: AuthArgs,
    /// Speed-up over real time (tick = T_c / speed).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Plant seconds to run (at most the scenario's duration).
    #[arg(long)]
    pub duration: Option<f64>,
    /// UNIX time (ns) of tick 0; default now + --preroll.
    #[arg(long, conflicts_with = "epoch_file")]
    pub epoch_unix_ns: Option<i64>,
    /// Wait, once bound and announced, for the epoch (UNIX ns) in this file (`netmpc run`
    /// writes it when every node is up, so that start-up does not eat the preroll).
    #[arg(long)]
    pub epoch_file: Option<PathBuf>,
    /// Wall seconds before tick 0 (for the controller's clock sync).
    #[arg(long, default_value_t = 1.0)]
    pub preroll: f64,
    /// Samples without a command before the zero fallback (default: the MATI).
    #[arg(long)]
    pub hold_limit: Option<u64>,
    /// Override the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output directory: plant.jsonl, counters-plant.json, trace.csv, summary.json.
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
    #[arg(long)]
    pub ready_file: Option<PathBuf>,
    #[arg(long, help = super::UNVERIFIED_HELP)]
    pub unverified: bool,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    shutdown::install();
    match a.role {
        Role::Plant(p) => plant(p),
        Role::Controller(c) => netmpc_controller::cli::run(c),
    }
}

fn load_design(p: &Path, unverified: bool) -> anyhow::Result<(DesignArtifact, LoadRecord)> {
    let d = super::load_design(p, unverified)?;
    Ok((d.artifact, d.record))
}

fn write_json(path: &Path, v: &serde_json::Value) -> anyhow::Result<()> {
    ready::write_atomic(path, (serde_json::to_string_pretty(v)? + "\n").as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// How long the plant waits for its `--epoch-file`.
const EPOCH_WAIT: std::time::Duration = std::time::Duration::from_secs(60);

/// The epoch written to `f` (polled every millisecond, at most [`EPOCH_WAIT`]).
fn wait_epoch(f: &Path) -> anyhow::Result<i64> {
    let t0 = std::time::Instant::now();
    loop {
        if let Some(v) = ready::read_value::<i64>(f) {
            return Ok(v);
        }
        anyhow::ensure!(
            !shutdown::requested(),
            "stopped while waiting for the epoch in {}",
            f.display()
        );
        anyhow::ensure!(
            t0.elapsed() < EPOCH_WAIT,
            "no epoch (UNIX ns) in {} after {} s",
            f.display(),
            EPOCH_WAIT.as_secs()
        );
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}

fn plant(a: PlantArgs) -> anyhow::Result<ExitCode> {
    let auth = a.auth.mode()?;
    let (design, design_check) = load_design(&a.design, a.unverified)?;
    let sc = netmpc_sim::scenario::load_scenario(&a.scenario)?;
    // Removed again if this command fails before writing into it.
    let out_dir = netmpc_design::fsio::DirGuard::create(&a.out)
        .with_context(|| format!("creating {}", a.out.display()))?;
    let log = a.out.join("plant.jsonl");
    let _ = std::fs::remove_file(&log);
    let opts = PlantOptions {
        speed: a.speed,
        epoch_ns: a.epoch_unix_ns,
        preroll_ns: (a.preroll.max(0.0) * 1e9) as i64,
        duration: a.duration,
        hold_limit: a.hold_limit,
        seed: a.seed,
        log: Some(log),
        ncs: a.comp.resolve_over(scenario_ncs(&sc)),
    };
    let mut node = plant_node(&design, &sc, a.listen, a.controller, &auth, &opts)?;
    anyhow::ensure!(
        node.cfg.steps <= netmpc_sim::limits::MAX_STEPS,
        "{}: {} samples, more than the limit of {} per run (docs/guarantees.md)",
        a.scenario.display(),
        node.cfg.steps,
        netmpc_sim::limits::MAX_STEPS
    );
    let addr = node.io.local_addr()?;
    // With an epoch file the epoch is not known yet: `time_base` would fix it.
    let epoch = match &a.epoch_file {
        Some(_) => None,
        None => Some(node.time_base().epoch_ns),
    };
    ready::announce(
        "plant",
        addr,
        serde_json::json!({"epoch_unix_ns": epoch, "tick_ns": node.cfg.tick_ns,
                           "steps": node.cfg.steps}),
        a.ready_file.as_deref(),
    )?;
    if let Some(f) = &a.epoch_file {
        node.cfg.epoch_ns = Some(wait_epoch(f)?);
    }
    let run = node.run(&shutdown::requested)?;
    write_json(
        &a.out.join("counters-plant.json"),
        &serde_json::to_value(&run.counters)?,
    )?;
    let n = design.model.vertices[0].phi.nrows();
    let m = design.model.vertices[0].g.ncols();
    let net = &design.model.network;
    let cfg = MergeConfig {
        scheme: "ncs-mpc".into(),
        seed: a.seed.unwrap_or(sc.seed),
        sampling_time: design.model.sampling_time,
        data_loss_age: net.mati.saturating_sub(net.tau_c_max),
        n,
        m,
        // The plant alone has no controller reports: escapes on the outer sets (`netmpc
        // run` checks the countdown's claims when it merges both logs).
        window: None,
    };
    let mut w = TraceWriter::create(&a.out.join("trace.csv"), n, m, design.model.sampling_time)?;
    let mut summary = merge(&cfg, &run.rows, &[], Some(&mut w))?;
    super::record_udp_run(
        &mut summary,
        &a.comp.resolve_over(scenario_ncs(&sc)),
        design_check,
        &sc,
        &design,
    )?;
    w.commit()?;
    summary.save(&a.out.join("summary.json"))?;
    out_dir.keep();
    Ok(ExitCode::SUCCESS)
}
