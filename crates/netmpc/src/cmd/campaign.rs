//! `netmpc campaign DESIGN.json --scenario S.toml --runs K --seed S --out DIR [--shard i/n]`:
//! K seeded NCS-MPC runs in parallel (rayon) with a progress bar.
//!
//! Writes `DIR/runs.csv` (one row per run: run index, seed, summary fields) and
//! `DIR/campaign.json` (totals, worst cases with their seeds, the seed of every failing
//! run). Run `r` uses the seed `run_seed(S, r)`; shard `i/n` runs `r % n == i`. Only shard
//! 0 writes the CSV header, so `cat` of the shards' `runs.csv` (in shard order) is the
//! merged file; `netmpc campaign --merge runs.csv --out DIR` recomputes `campaign.json`
//! from it.
use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use netmpc_sim::campaign::{aggregate, parse_runs_csv, run_campaign, runs_header, shard_runs};
use netmpc_sim::scenario::load_scenario;
use std::io::Write;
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
    /// Design artifact (DESIGN.json).
    #[arg(required_unless_present = "merge")]
    pub design: Option<PathBuf>,
    /// Scenario file (TOML).
    #[arg(long, required_unless_present = "merge")]
    pub scenario: Option<PathBuf>,
    /// Number of runs K (over all shards).
    #[arg(long, default_value_t = 100)]
    pub runs: u64,
    /// Base seed S.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Run only shard i of n (`i/n`, 0-based).
    #[arg(long)]
    pub shard: Option<String>,
    /// Instead of running: recompute campaign.json from a (concatenated) runs.csv.
    #[arg(long)]
    pub merge: Option<PathBuf>,
    /// Core arithmetic f64 or f32 (default: the scenario's).
    #[arg(long, value_parser = ["f64", "f32"])]
    pub precision: Option<String>,
    /// Wire width f32 (default) or f64.
    #[arg(long, value_parser = ["f32", "f64"], default_value = "f32")]
    pub wire: String,
    /// Worker threads (default: rayon's, one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    #[arg(long, help = super::UNVERIFIED_HELP)]
    pub unverified: bool,
}

fn parse_shard(s: &str) -> anyhow::Result<(u64, u64)> {
    let (i, n) = s
        .split_once('/')
        .with_context(|| format!("--shard {s:?}: expected i/n, e.g. 0/4"))?;
    let i: u64 = i
        .trim()
        .parse()
        .with_context(|| format!("--shard {s:?}: bad index"))?;
    let n: u64 = n
        .trim()
        .parse()
        .with_context(|| format!("--shard {s:?}: bad count"))?;
    if n == 0 || i >= n {
        bail!("--shard {s:?}: need 0 <= i < n");
    }
    Ok((i, n))
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create the output directory", args.out.display()))?;
    let cj = args.out.join("campaign.json");
    if let Some(m) = &args.merge {
        let text =
            std::fs::read_to_string(m).with_context(|| format!("{}: cannot read", m.display()))?;
        let rows = parse_runs_csv(&text, &m.display().to_string()).map_err(anyhow::Error::msg)?;
        let agg = aggregate(&rows);
        std::fs::write(&cj, serde_json::to_string_pretty(&agg)? + "\n")
            .with_context(|| format!("{}: cannot write", cj.display()))?;
        outln!(
            "merged {} runs: {} failing, {} escapes, {} input violations -> {}",
            agg.runs,
            agg.failed_runs,
            agg.escapes,
            agg.input_violations,
            cj.display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let (Some(dp), Some(sp)) = (&args.design, &args.scenario) else {
        bail!("DESIGN and --scenario are required");
    };
    let netmpc_design::load::LoadedDesign {
        artifact: design,
        record: design_check,
    } = super::load_design(dp, args.unverified)?;
    let scenario = load_scenario(sp)?;
    let (si, sn) = match &args.shard {
        Some(s) => parse_shard(s)?,
        None => (0, 1),
    };
    let runs = shard_runs(args.runs, si, sn);
    let opts =
        super::simulate::ncs_options(args.precision.as_deref(), scenario.precision, &args.wire);
    let bar = ProgressBar::new(runs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs [{elapsed_precise} < {eta_precise}]",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(t) = args.threads {
            b = b.num_threads(t);
        }
        b.build().context("building the thread pool")?
    };
    let start = std::time::Instant::now();
    let rows =
        pool.install(|| run_campaign(&design, &scenario, args.seed, &runs, opts, &|| bar.inc(1)))?;
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let rp = args.out.join("runs.csv");
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(&rp).with_context(|| format!("{}: cannot create", rp.display()))?,
    );
    if si == 0 {
        writeln!(w, "{}", runs_header())?;
    }
    for r in &rows {
        writeln!(w, "{}", r.csv())?;
    }
    w.flush()?;
    let agg = aggregate(&rows);
    let mut json = serde_json::to_value(&agg)?;
    if let serde_json::Value::Object(o) = &mut json {
        o.insert("base_seed".into(), args.seed.into());
        o.insert("shard".into(), format!("{si}/{sn}").into());
        o.insert("scenario".into(), sp.display().to_string().into());
        o.insert("design".into(), dp.display().to_string().into());
        o.insert("design_check".into(), serde_json::to_value(&design_check)?);
        o.insert("wall_seconds".into(), wall.into());
        o.insert(
            "replay".into(),
            format!(
                "netmpc simulate {} --scenario {} --seed <SEED> --out <DIR>",
                dp.display(),
                sp.display()
            )
            .into(),
        );
    }
    std::fs::write(&cj, serde_json::to_string_pretty(&json)? + "\n")
        .with_context(|| format!("{}: cannot write", cj.display()))?;
    outln!(
        "{} runs ({} steps) in {:.1} s: {} failing runs, {} input violations, {} escapes, {} uncertified steps, {} data-loss steps",
        agg.runs, agg.steps, wall, agg.failed_runs, agg.input_violations, agg.escapes, agg.uncertified_steps, agg.data_loss_steps
    );
    if let Some(p) = agg.pldi_validity_violations {
        outln!("  PLDI validity violations: {p}");
    }
    if !agg.failing_seeds.is_empty() {
        let shown: Vec<String> = agg
            .failing_seeds
            .iter()
            .take(10)
            .map(u64::to_string)
            .collect();
        outln!("  failing seeds (replay with --seed): {}", shown.join(", "));
    }
    outln!("results in {} and {}", rp.display(), cj.display());
    Ok(ExitCode::SUCCESS)
}
