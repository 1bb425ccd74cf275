//! `netmpc campaign DESIGN.json --scenario S.toml --runs K --seed S --out DIR [--shard i/n]`:
//! K seeded NCS-MPC runs in parallel (rayon) with a progress bar.
//!
//! Writes `DIR/runs.csv` (one row per run: run index, seed, summary fields) and
//! `DIR/campaign.json` (totals, worst cases with their seeds, the seed of every failing
//! run) and `DIR/manifest.json` (`netmpc_sim::manifest::Manifest`). Run `r` uses the seed
//! `run_seed(S, r)`; shard `i/n` runs `r % n == i`. Every shard writes its `runs.csv` with
//! the header; `netmpc campaign --merge s0 s1 ... --out DIR` checks the shards' manifests
//! and runs (no duplicate, no missing shard or run, one campaign) and writes the merged
//! `runs.csv`, `campaign.json` and `manifest.json`. The output directory is written
//! completely or marked `INCOMPLETE` (`netmpc_design::fsio::RunDir`).
use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use netmpc_design::fsio::{write_atomic, AtomicFile, RunDir};
use netmpc_sim::campaign::{aggregate, parse_runs_csv, run_campaign, shard_runs, RunRow};
use netmpc_sim::manifest::{merge_shards, Manifest, Shard};
use netmpc_sim::provenance::{Provenance, CAMPAIGN_SCHEMA, SCHEMA_VERSION};
use netmpc_sim::scenario::load_scenario;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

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
    /// Instead of running: merge the output directories of every shard of one campaign
    /// (each with `runs.csv` and `manifest.json`) into `--out`.
    #[arg(long, num_args = 1..)]
    pub merge: Option<Vec<PathBuf>>,
    /// Core arithmetic f64 or f32 (default: the scenario's).
    #[arg(long, value_parser = ["f64", "f32"])]
    pub precision: Option<String>,
    /// Wire width f32 (default) or f64.
    #[arg(long, value_parser = ["f32", "f64"], default_value = "f32")]
    pub wire: String,
    /// Delay compensation `predict`, `window` (the certified countdown on the design's LK
    /// window sequence) or `none` (the paper); default: the scenario's, else `predict`.
    #[arg(long, value_parser = ["none", "predict", "window"])]
    pub compensation: Option<String>,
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

/// Files of a campaign directory (an earlier run's are removed first).
const CAMPAIGN_FILES: &[&str] = &[
    "runs.csv",
    "campaign.json",
    "manifest.json",
    "campaign.png",
    "campaign.svg",
    "report.html",
];

/// `campaign.png`/`.svg` and `report.html` of a campaign (the claims when the design is
/// at hand; a merge has only the shards).
fn figures_and_report(
    dir: &Path,
    rows: &[RunRow],
    agg: &netmpc_sim::campaign::Aggregate,
    prov: Option<&Provenance>,
    design: Option<&netmpc_design::artifact::DesignArtifact>,
) -> anyhow::Result<()> {
    use crate::report::{claims_section, pages, Report};
    let figs = crate::plots::campaign::draw_campaign(dir, rows).context("campaign figure")?;
    let mut r = Report::new(&format!(
        "netmpc campaign: {} runs{}",
        agg.runs,
        prov.map_or(String::new(), |p| format!(" of {}", p.scenario_name))
    ));
    if let Some(p) = prov {
        r.provenance(p);
    }
    r.heading("Headline numbers")
        .kv("headline", &pages::campaign_rows(agg))
        .heading("Figures")
        .figures(&figs);
    match design {
        Some(d) => r.raw(&claims_section(d)),
        None => r.para("Merged from shards: the design's claims are in each shard's report."),
    };
    r.save(&dir.join("report.html"))
}

/// `blake3:<hex>` of a file's bytes.
fn file_hash(p: &Path) -> anyhow::Result<(Vec<u8>, String)> {
    let bytes = std::fs::read(p).with_context(|| format!("{}: cannot read", p.display()))?;
    let h = format!("blake3:{}", blake3::hash(&bytes).to_hex());
    Ok((bytes, h))
}

/// The design's `content_hash` field when it has one, else the BLAKE3 of its bytes.
fn design_hash(p: &Path) -> anyhow::Result<String> {
    let (bytes, h) = file_hash(p)?;
    let v: Option<serde_json::Value> = serde_json::from_slice(&bytes).ok();
    Ok(v.as_ref()
        .and_then(|v| v.get("content_hash"))
        .and_then(|c| c.as_str())
        .map(|c| {
            if c.starts_with("blake3:") {
                c.to_string()
            } else {
                format!("blake3:{c}")
            }
        })
        .unwrap_or(h))
}

fn write_runs_csv(p: &Path, rows: &[RunRow]) -> anyhow::Result<()> {
    let ctx = || format!("{}: cannot write", p.display());
    let w = AtomicFile::create(p).with_context(ctx)?;
    let w = netmpc_sim::campaign::write_runs_csv(w, rows).with_context(ctx)?;
    w.commit().with_context(ctx)
}

/// `campaign.json`: the aggregate with the schema, the provenance and `extra` fields.
fn campaign_json(
    agg: &netmpc_sim::campaign::Aggregate,
    prov: Option<&Provenance>,
    extra: Vec<(&str, serde_json::Value)>,
) -> anyhow::Result<serde_json::Value> {
    let mut o = serde_json::Map::new();
    o.insert("schema".into(), CAMPAIGN_SCHEMA.into());
    o.insert("schema_version".into(), SCHEMA_VERSION.into());
    if let Some(p) = prov {
        o.insert("provenance".into(), serde_json::to_value(p)?);
    }
    if let serde_json::Value::Object(a) = serde_json::to_value(agg)? {
        o.extend(a);
    }
    for (k, v) in extra {
        o.insert(k.into(), v);
    }
    Ok(serde_json::Value::Object(o))
}

/// The provenance recorded in a shard's `campaign.json`, if readable.
fn shard_provenance(dir: &Path) -> Option<Provenance> {
    let d = if dir.is_dir() { dir } else { dir.parent()? };
    let text = std::fs::read_to_string(d.join("campaign.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    serde_json::from_value(v.get("provenance")?.clone()).ok()
}

fn write_json(p: &Path, v: &impl serde::Serialize) -> anyhow::Result<()> {
    write_atomic(p, (serde_json::to_string_pretty(v)? + "\n").as_bytes())
        .with_context(|| format!("{}: cannot write", p.display()))
}

/// Read one shard directory (or its `runs.csv`, with `manifest.json` beside it).
fn read_shard(p: &Path) -> anyhow::Result<Shard> {
    let dir = if p.is_dir() {
        p.to_path_buf()
    } else {
        p.parent().map(Path::to_path_buf).unwrap_or_default()
    };
    let mp = dir.join("manifest.json");
    let text = std::fs::read_to_string(&mp).with_context(|| {
        format!(
            "{}: cannot read the shard manifest (--merge takes the output directories of \
             the shards, each written by `netmpc campaign --shard i/n`)",
            mp.display()
        )
    })?;
    let manifest: Manifest = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a campaign manifest", mp.display()))?;
    if dir.join(netmpc_design::fsio::INCOMPLETE).exists() {
        bail!(
            "{}: the shard did not complete (INCOMPLETE marker)",
            dir.display()
        );
    }
    let rp = dir.join("runs.csv");
    let text =
        std::fs::read_to_string(&rp).with_context(|| format!("{}: cannot read", rp.display()))?;
    let rows = parse_runs_csv(&text, &rp.display().to_string()).map_err(anyhow::Error::msg)?;
    Ok(Shard {
        source: dir.display().to_string(),
        manifest,
        rows,
    })
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let cj = args.out.join("campaign.json");
    if let Some(ms) = &args.merge {
        let shards = ms
            .iter()
            .map(|m| read_shard(m))
            .collect::<Result<Vec<_>, _>>()?;
        let rows = merge_shards(&shards).map_err(|e| anyhow::anyhow!("--merge: {e}"))?;
        let agg = aggregate(&rows);
        let mut manifest = shards[0].manifest.clone();
        manifest.shard_index = 0;
        manifest.shard_count = 1;
        let dir = RunDir::prepare(&args.out, CAMPAIGN_FILES).with_context(|| {
            format!(
                "{}: cannot prepare the output directory",
                args.out.display()
            )
        })?;
        write_runs_csv(&dir.join("runs.csv"), &rows)?;
        // The shards' provenance, with every seed and no shard.
        let prov = shard_provenance(&ms[0]).map(|mut p| {
            p.seeds = rows.iter().map(|r| r.seed).collect();
            p.shard = "0/1".into();
            p
        });
        write_json(&cj, &campaign_json(&agg, prov.as_ref(), vec![])?)?;
        write_json(&dir.join("manifest.json"), &manifest)?;
        figures_and_report(&args.out, &rows, &agg, prov.as_ref(), None)?;
        dir.finish()?;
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
    if args.runs == 0 {
        bail!("--runs 0: a campaign needs at least one run");
    }
    let netmpc_design::load::LoadedDesign {
        artifact: design,
        record: design_check,
    } = super::load_design(dp, args.unverified)?;
    let scenario = load_scenario(sp)?;
    let (si, sn) = match &args.shard {
        Some(s) => parse_shard(s)?,
        None => (0, 1),
    };
    if sn > args.runs {
        bail!(
            "--shard {si}/{sn}: more shards than runs ({}); some shards would be empty",
            args.runs
        );
    }
    let opts = super::simulate::ncs_options(
        args.precision.as_deref(),
        &scenario,
        &args.wire,
        args.compensation.as_deref(),
    );
    let manifest = Manifest {
        netmpc_version: env!("CARGO_PKG_VERSION").into(),
        runs: args.runs,
        shard_index: si,
        shard_count: sn,
        base_seed: args.seed,
        design_hash: design_hash(dp)?,
        scenario_hash: file_hash(sp)?.1,
        precision: args
            .precision
            .clone()
            .unwrap_or_else(|| format!("{:?}", scenario.precision).to_lowercase()),
        wire: args.wire.clone(),
        compensation: opts.compensation_label().into(),
    };
    let runs = shard_runs(args.runs, si, sn);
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
    netmpc_net::shutdown::install();
    let mut dir = RunDir::prepare(&args.out, CAMPAIGN_FILES).with_context(|| {
        format!(
            "{}: cannot prepare the output directory",
            args.out.display()
        )
    })?;
    let start = std::time::Instant::now();
    let res =
        pool.install(|| run_campaign(&design, &scenario, args.seed, &runs, opts, &|| bar.inc(1)));
    bar.finish_and_clear();
    let rows = match res {
        Ok(r) => r,
        Err(e @ netmpc_sim::run::RunError::Interrupted) => {
            dir.set_reason("interrupted by SIGINT/SIGTERM");
            eprintln!("netmpc campaign: {e}");
            return Ok(ExitCode::from(130));
        }
        Err(e) => return Err(e.into()),
    };
    let wall = start.elapsed().as_secs_f64();
    let rp = args.out.join("runs.csv");
    write_runs_csv(&rp, &rows)?;
    let agg = aggregate(&rows);
    let prov = crate::provenance::provenance(
        &crate::provenance::Inputs {
            command: "campaign",
            design: dp,
            design_content_hash: &design_check.content_hash,
            scenario: sp,
            scenario_name: &scenario.name,
        },
        rows.iter().map(|r| r.seed).collect(),
        Some(args.seed),
        args.runs,
        (si, sn),
    )?;
    let json = campaign_json(
        &agg,
        Some(&prov),
        vec![
            ("base_seed", args.seed.into()),
            ("shard", format!("{si}/{sn}").into()),
            ("scenario", sp.display().to_string().into()),
            ("design", dp.display().to_string().into()),
            ("design_check", serde_json::to_value(&design_check)?),
            ("wall_seconds", wall.into()),
            (
                "replay",
                format!(
                    "netmpc simulate {} --scenario {} --seed <SEED> --out <DIR>",
                    dp.display(),
                    sp.display()
                )
                .into(),
            ),
        ],
    )?;
    write_json(&cj, &json)?;
    write_json(&args.out.join("manifest.json"), &manifest)?;
    figures_and_report(&args.out, &rows, &agg, Some(&prov), Some(&design))?;
    dir.finish()?;
    outln!(
        "{} runs ({} steps) in {:.1} s: {} failing runs, {} input violations, {} escapes, {} uncertified steps, {} data-loss steps",
        agg.runs, agg.steps, wall, agg.failed_runs, agg.input_violations, agg.escapes, agg.uncertified_steps, agg.data_loss_steps
    );
    outln!(
        "  {} of {} runs start inside T_N of a family (x0'P_N x0 <= 1); {} of those failed",
        agg.runs_started_inside,
        agg.runs,
        agg.failed_runs_started_inside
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
