//! `netmpc relay`: the UDP impairment proxy (docs/network.md, "Relay").
use anyhow::Context;
use netmpc_net::relay::spec::{DelaySpec, LossSpec, Outage, ReorderSpec, WindowSpec};
use netmpc_net::relay::{Relay, RelayOptions};
use netmpc_net::{ready, shutdown};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
#[command(after_long_help = SYNTAX)]
pub struct Args {
    /// Address to receive on (e.g. 127.0.0.1:0 for an ephemeral port).
    #[arg(long)]
    pub from: SocketAddr,
    /// Destination of every forwarded datagram.
    #[arg(long, required_unless_present = "to_file", conflicts_with = "to_file")]
    pub to: Option<SocketAddr>,
    /// Read the destination address from this file once it exists (used by `netmpc run`).
    #[arg(long)]
    pub to_file: Option<PathBuf>,
    /// Delay distribution: none | fixed:V | uniform:A:B | normal:MEAN:SD | exp:MEAN.
    /// V with a unit (us, ms, s) or a bare number of samples (needs --period or --design).
    #[arg(long, default_value = "none")]
    pub delay: String,
    /// Loss model: none | bernoulli:P | ge:P_GB:P_BG[:LOSS_GOOD:LOSS_BAD].
    #[arg(long, default_value = "none")]
    pub loss: String,
    /// Probability of forwarding a second copy (with its own delay).
    #[arg(long, default_value_t = 0.0)]
    pub duplicate: f64,
    /// Reordering P:EXTRA: with probability P a datagram is held EXTRA longer.
    #[arg(long)]
    pub reorder: Option<String>,
    /// Outage window START:END (plant seconds from the epoch); repeatable.
    #[arg(long)]
    pub outage: Vec<String>,
    /// Time window START:END,delay=..,loss=..,duplicate=.. overriding the base; repeatable.
    #[arg(long)]
    pub window: Vec<String>,
    /// Sampling period (s) for delays given in samples.
    #[arg(long)]
    pub period: Option<f64>,
    /// Take the sampling period from a design artifact.
    #[arg(long)]
    pub design: Option<PathBuf>,
    /// With --design: use it even if its load checks fail.
    #[arg(long, requires = "design")]
    pub unverified: bool,
    /// Use the simulator's channel model of this scenario (with --link) instead of
    /// --delay/--loss/--duplicate/--reorder/--window; --outage still applies.
    #[arg(long, requires = "link")]
    pub scenario: Option<PathBuf>,
    /// Which direction of the scenario: sc (sensor to controller) or ca.
    #[arg(long, value_parser = ["sc", "ca"])]
    pub link: Option<String>,
    /// RNG seed (with --scenario: the run seed; the channel sub-seed is derived as in
    /// the simulator).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Plant time runs this many times faster than wall time.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// UNIX time (ns) of plant time 0; before it traffic passes unimpaired.
    #[arg(long, conflicts_with = "epoch_file")]
    pub epoch_unix_ns: Option<i64>,
    /// Read the epoch (UNIX ns) from this file once it exists (`netmpc run` writes it
    /// when every node is up); until then traffic passes unimpaired.
    #[arg(long)]
    pub epoch_file: Option<PathBuf>,
    /// Bound on queued datagrams (excess is dropped and counted).
    #[arg(long, default_value_t = 10_000)]
    pub max_pending: usize,
    /// Stop after this many wall seconds.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Write {"ready":"relay","addr":..} here once bound.
    #[arg(long)]
    pub ready_file: Option<PathBuf>,
    /// Write the counters (JSON) here at exit.
    #[arg(long)]
    pub counters: Option<PathBuf>,
}

const SYNTAX: &str = "\
Times are plant time; --speed X compresses them into wall time.
Examples:
  netmpc relay --from 127.0.0.1:0 --to 127.0.0.1:9000 --delay uniform:0ms:50ms --loss bernoulli:0.1
  netmpc relay --from 127.0.0.1:7000 --to 127.0.0.1:9000 --period 0.01 --delay uniform:0:20 \\
      --loss ge:0.01:0.3 --duplicate 0.05 --reorder 0.1:20ms --outage 40:45 \\
      --window 40:90,delay=uniform:0:30
Counters: received, sent, lost, outage, duplicated, reordered, rejected_overflow, rejected_oversize.";

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    shutdown::install();
    let mut period = a.period;
    let design = match &a.design {
        Some(p) => Some(super::load_design(p, a.unverified)?.artifact),
        None => None,
    };
    if let Some(d) = &design {
        period.get_or_insert(d.model.sampling_time);
    }
    let mut o = RelayOptions::new(a.from, a.to.unwrap_or(a.from));
    o.to_file = a.to_file.clone();
    o.impairments.delay = DelaySpec::parse(&a.delay)?;
    o.impairments.loss = LossSpec::parse(&a.loss)?;
    anyhow::ensure!(
        (0.0..=1.0).contains(&a.duplicate),
        "--duplicate must be a probability in [0, 1], got {}",
        a.duplicate
    );
    o.impairments.duplicate = a.duplicate;
    o.impairments.reorder = a.reorder.as_deref().map(ReorderSpec::parse).transpose()?;
    o.impairments.outages = a
        .outage
        .iter()
        .map(|s| Outage::parse(s))
        .collect::<Result<_, _>>()?;
    o.impairments.windows = a
        .window
        .iter()
        .map(|s| WindowSpec::parse(s))
        .collect::<Result<_, _>>()?;
    if let (Some(sp), Some(link)) = (&a.scenario, &a.link) {
        let sc = netmpc_sim::scenario::load_scenario(sp)?;
        let tc =
            period.context("--scenario needs the sampling period: give --design or --period")?;
        let (src, k) = if link == "sc" {
            (&sc.sc, 1)
        } else {
            (&sc.ca, 2)
        };
        let spec = src
            .to_spec(tc)
            .with_context(|| format!("scenario {}: channel.{link}", sp.display()))?;
        o.channel = Some((spec, netmpc_sim::run::sub_seed(a.seed, k)));
    }
    o.impairments.period = period;
    o.seed = a.seed;
    o.speed = a.speed;
    o.epoch_ns = a.epoch_unix_ns;
    o.epoch_file = a.epoch_file.clone();
    o.max_pending = a.max_pending;
    o.duration = a.duration;
    let relay = Relay::bind(o).with_context(|| format!("relay on {}", a.from))?;
    let addr = relay.local_addr()?;
    ready::announce(
        "relay",
        addr,
        serde_json::json!({}),
        a.ready_file.as_deref(),
    )?;
    let c = relay.run(&shutdown::requested)?;
    if let Some(p) = &a.counters {
        ready::write_atomic(p, serde_json::to_string_pretty(&c)?.as_bytes())
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}
