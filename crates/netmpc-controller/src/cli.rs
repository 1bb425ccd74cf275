//! The controller node's command line, shared by the `netmpc-controller` binary and
//! `netmpc node controller` (docs/network.md, "Nodes"): design loading with the load
//! checks, the authentication flags, and the run.
use crate::compensation::CompensationArgs;
use anyhow::Context;
use netmpc_artifact::fsio::DirGuard;
use netmpc_artifact::load::{load_verified, LoadPolicy, LoadedDesign};
use netmpc_net::node::controller::ControllerNodeConfig;
use netmpc_net::setup::{controller_node, AuthMode};
use netmpc_net::{ready, Key};
use netmpc_roles::ncs_roles::{NcsOptions, Precision};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Help of every `--unverified` flag.
pub const UNVERIFIED_HELP: &str = "Use the design even if its load checks fail (content hash, \
certificates; docs/guarantees.md \"What is checked at load\"). The failures are recorded as \
`design_check` in the results";

/// Load `path` with the load checks (docs/guarantees.md, "What is checked at load"); with
/// `unverified`, a design failing them is used with a warning on stderr.
pub fn load_design(path: &Path, unverified: bool) -> anyhow::Result<LoadedDesign> {
    let policy = if unverified {
        LoadPolicy::Unverified
    } else {
        LoadPolicy::Verified
    };
    let d = load_verified(path, policy)?;
    if !d.record.verified {
        eprintln!(
            "warning: {}: --unverified: using a design that fails its load checks ({}); recorded as design_check in the results",
            path.display(),
            d.record.failed.join(", ")
        );
    }
    Ok(d)
}

/// The error and its causes, `a: b: c`, each reason once: a cause whose text the message
/// already contains (a `thiserror` `"{path}: {source}"` that also marks `#[source]`) is
/// not repeated.
pub fn render_error(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let t = cause.to_string();
        if t.is_empty() || out.contains(&t) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&t);
    }
    out
}

/// Authentication flags (exactly one).
#[derive(clap::Args, Clone)]
#[group(required = true, multiple = false)]
pub struct AuthArgs {
    /// 32-byte key file (raw or 64 hex characters), mode 0600.
    #[arg(long)]
    pub key: Option<PathBuf>,
    /// Send and accept unauthenticated packets (explicit opt-out of the MAC).
    #[arg(long)]
    pub insecure_no_auth: bool,
}

impl AuthArgs {
    pub fn mode(&self) -> anyhow::Result<AuthMode> {
        match (&self.key, self.insecure_no_auth) {
            (Some(p), false) => Ok(AuthMode::Key(Key::load(p)?)),
            (None, true) => Ok(AuthMode::Insecure),
            _ => anyhow::bail!("give exactly one of --key FILE or --insecure-no-auth"),
        }
    }
}

#[derive(clap::Args)]
pub struct ControllerArgs {
    #[arg(long)]
    pub design: PathBuf,
    #[command(flatten)]
    pub comp: CompensationArgs,
    /// Address to receive measurements (and clock-sync responses) on.
    #[arg(long)]
    pub listen: SocketAddr,
    /// Where commands go (a relay in front of the plant).
    #[arg(long)]
    pub plant: SocketAddr,
    #[command(flatten)]
    pub auth: AuthArgs,
    /// Wall seconds to run (default: until SIGINT/SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Core arithmetic.
    #[arg(long, default_value = "f64", value_parser = ["f64", "f32"])]
    pub precision: String,
    /// Answered clock-sync rounds wanted.
    #[arg(long, default_value_t = 8)]
    pub sync_rounds: u32,
    /// Rehearse each step on a copy of the state this many microseconds before its
    /// deadline, to warm the caches for the real step (0: never, the default;
    /// BENCHMARKS.md, "Controller step over UDP").
    #[arg(long, default_value_t = 0)]
    pub rehearse_us: u32,
    /// Output directory: controller.jsonl (appended), counters-controller.json.
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
    #[arg(long)]
    pub ready_file: Option<PathBuf>,
    #[arg(long, help = UNVERIFIED_HELP)]
    pub unverified: bool,
}

/// Run the controller node until its duration or a stop request (the caller installs
/// the signal handlers, `netmpc_net::shutdown::install`). Exit code 3 when the clock sync
/// with the plant did not complete.
pub fn run(a: ControllerArgs) -> anyhow::Result<ExitCode> {
    let auth = a.auth.mode()?;
    let design = load_design(&a.design, a.unverified)?.artifact;
    // Removed again if this command fails before writing into it.
    let out_dir =
        DirGuard::create(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mut ncs = a.comp.resolve_over(NcsOptions::default());
    ncs.precision = if a.precision == "f32" {
        Precision::F32
    } else {
        Precision::F64
    };
    // Several controller lifetimes (restarts) write their own counters file.
    let counters = a
        .out
        .join(format!("counters-controller-{}.json", std::process::id()));
    let cfg = ControllerNodeConfig {
        sync_rounds: a.sync_rounds.max(1),
        duration_ns: a.duration.map(|d| (d * 1e9) as i64),
        log: Some(a.out.join("controller.jsonl")),
        counters: Some(counters),
        rehearse_lead_ns: i64::from(a.rehearse_us) * 1000,
        ..Default::default()
    };
    let mut node = controller_node(&design, ncs, a.listen, a.plant, &auth, cfg)?;
    let addr = node.io.local_addr()?;
    ready::announce(
        "controller",
        addr,
        serde_json::json!({}),
        a.ready_file.as_deref(),
    )?;
    let run = node.run(&netmpc_net::shutdown::requested)?;
    out_dir.keep();
    if run.sync.is_none() {
        eprintln!("netmpc node controller: clock sync with the plant did not complete");
        return Ok(ExitCode::from(3));
    }
    Ok(ExitCode::SUCCESS)
}
