//! `netmpc design MODEL.toml -o DESIGN.json`: the offline phase (paper Section 3).
//!
//! Loads and validates the model, runs the synthesis pipeline
//! (`netmpc_design::synth::design`) with a progress bar on stderr, and writes the artifact
//! **only on success** (atomically); on failure it prints the step and the reason and
//! exits non-zero. Ends with a readable summary per family.
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use netmpc_design::artifact::FamilyId;
use netmpc_design::model_file::load_model;
use netmpc_design::synth::{design, DesignSettings, Progress};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Mutex;

#[derive(clap::Args)]
pub struct Args {
    /// Plant model file (TOML, see docs/model-format.md).
    pub model: PathBuf,
    /// Where to write the design artifact (DESIGN.json); written only on success.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write an HTML report (self-contained: the summary, the figures of the sets'
    /// volumes and extents, the claims table).
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Also write the summary as JSON.
    #[arg(long)]
    pub summary_json: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar (stage messages and the summary are still printed).
    #[arg(long)]
    pub quiet: bool,
    /// A point `x1,x2,...` whose coverage (the largest t with t x in T_N, per family) the
    /// summary reports, in addition to the model file's `[design] cover` (repeatable).
    #[arg(long, value_name = "X1,X2,...", allow_hyphen_values = true)]
    pub cover: Vec<String>,
    /// The form of the volume objective of the sequence steps: `geomean` (default,
    /// `det(W)^(1/n)` through second-order cones) or `logdet` (`log det W` through
    /// exponential cones, as in the designs made before 2026-12-25, e.g. the shipped robot
    /// fixture). The maximiser is the same (docs/theory.md §3, "One-step controllable
    /// sequences", paragraph "The volume objective").
    #[arg(long, value_name = "FORM", default_value = "geomean")]
    pub volume_objective: netmpc_design::synth::logdet::VolumeObjective,
    /// Run even when the SDPs are estimated beyond the memory/time limits
    /// (docs/guarantees.md, "Which limits apply").
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let mut model = load_model(&args.model).map_err(|e| anyhow::anyhow!("{e}"))?;
    for c in &args.cover {
        let x = parse_point(c, model.n())?;
        // A point the model file already names is reported once.
        if !model.options.cover.contains(&x) {
            model.options.cover.push(x);
        }
    }
    let mut settings = DesignSettings::default().volume(args.volume_objective);
    if let Some(t) = args.threads {
        settings = settings.threads(t);
    }
    let est = netmpc_design::budget::Estimate::for_model(&model);
    eprintln!("== SDP size: {}", est.describe());
    if let Err(why) = est.check() {
        if !args.force {
            anyhow::bail!(
                "{}: the design's SDPs are too large ({why}; {}); \
                 reduce the state dimension or the number of vertices, or pass --force",
                args.model.display(),
                est.describe()
            );
        }
        eprintln!("warning: {why}; running anyway (--force)");
    }
    let n = model.options.horizon as u64;
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(2 * n)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} sequence steps  {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let steps = Mutex::new([0u64; 2]);
    let progress = |p: Progress| match p {
        Progress::Stage { name } => {
            // Always on stderr (a hidden or non-terminal bar prints nothing).
            bar.suspend(|| eprintln!("== {name}"));
            bar.set_message(name);
        }
        Progress::Step { family, index, .. } => {
            let mut s = steps.lock().unwrap();
            let i = match family {
                FamilyId::Dd => 0,
                FamilyId::Iod => 1,
            };
            s[i] = index as u64;
            bar.set_position(s[0] + s[1]);
        }
        Progress::Solve(_) => {}
        Progress::Note(t) => bar.suspend(|| eprintln!("   {t}")),
    };
    let res = design(&model, &settings, &progress);
    bar.finish_and_clear();
    let out = match res {
        Ok(o) => o,
        Err(e) => {
            eprintln!("design failed: {e}");
            eprintln!("no design written ({} untouched)", args.output.display());
            return Ok(ExitCode::FAILURE);
        }
    };
    out.artifact
        .save(&args.output)
        .with_context(|| format!("writing {}", args.output.display()))?;
    if let Some(p) = &args.summary_json {
        let text = serde_json::to_string_pretty(&out.summary)?;
        netmpc_design::fsio::write_atomic(p, text.as_bytes())
            .with_context(|| format!("writing {}", p.display()))?;
    }
    outln!("{}", out.summary.to_text());
    outln!("wrote {}", args.output.display());
    if let Some(p) = &args.report {
        write_report(p, &args, &out.artifact, &out.summary.to_text())?;
        outln!("wrote {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// `--cover x1,x2,...`: `n` finite numbers, not all zero (`pi` and `pi/k` accepted).
fn parse_point(s: &str, n: usize) -> anyhow::Result<Vec<f64>> {
    let mut out = Vec::with_capacity(n);
    for (i, part) in s.split(',').enumerate() {
        let t = part.trim();
        let (sign, body) = match t.strip_prefix('-') {
            Some(r) if r.starts_with("pi") => (-1.0, r),
            _ => (1.0, t),
        };
        let v = sign
            * match body.strip_prefix("pi") {
                Some("") => std::f64::consts::PI,
                Some(rest) => match rest.strip_prefix('/').map(str::parse::<f64>) {
                    Some(Ok(d)) => std::f64::consts::PI / d,
                    _ => anyhow::bail!("--cover {s:?}: entry {i} ({t:?}) is not a number"),
                },
                None => t.parse::<f64>().map_err(|_| {
                    anyhow::anyhow!("--cover {s:?}: entry {i} ({t:?}) is not a number")
                })?,
            };
        if !v.is_finite() {
            anyhow::bail!("--cover {s:?}: entry {i} ({t:?}) is not finite");
        }
        out.push(v);
    }
    if out.len() != n {
        anyhow::bail!(
            "--cover {s:?}: {} entries, the plant has {n} states",
            out.len()
        );
    }
    if out.iter().all(|v| *v == 0.0) {
        anyhow::bail!("--cover {s:?}: the point is zero (every scale t covers it)");
    }
    Ok(out)
}

/// The design's `report.html` (`--report`).
fn write_report(
    path: &std::path::Path,
    args: &Args,
    d: &netmpc_design::artifact::DesignArtifact,
    summary: &str,
) -> anyhow::Result<()> {
    use crate::report::{claims_section, Report};
    let saved = std::fs::read(&args.output)
        .with_context(|| format!("{}: cannot read back", args.output.display()))?;
    let hash = serde_json::from_slice::<serde_json::Value>(&saved)
        .ok()
        .and_then(|v| {
            v.get("content_hash")
                .and_then(|h| h.as_str())
                .map(String::from)
        })
        .unwrap_or_default();
    let m = netmpc_sim::provenance::Machine::this();
    let fam = |f: &netmpc_design::artifact::FamilyRecord| {
        format!(
            "{} sets, certified delay margin {}, certified predictive margin {}",
            f.sets.len(),
            f.certified_delay_margin,
            f.certified_predictive_margin
        )
    };
    let mut r = Report::new(&format!("netmpc design: {}", d.model.name));
    r.heading("What ran").kv(
        "provenance",
        &[
            ("command".into(), "netmpc design".into()),
            ("netmpc version".into(), env!("CARGO_PKG_VERSION").into()),
            ("model file".into(), args.model.display().to_string()),
            (
                "model sha256".into(),
                crate::provenance::sha256_file(&args.model)?,
            ),
            ("design file".into(), args.output.display().to_string()),
            (
                "design sha256".into(),
                crate::provenance::sha256_bytes(&saved),
            ),
            ("design content hash".into(), hash),
            (
                "machine".into(),
                format!(
                    "{} ({} {}, {} CPUs, {})",
                    m.hostname, m.os, m.arch, m.cpus, m.cpu
                ),
            ),
        ],
    );
    r.heading("Headline numbers").kv(
        "headline",
        &[
            ("tau_max (samples)".into(), d.tau_max.to_string()),
            ("DD family".into(), fam(&d.dd)),
            ("IOD family".into(), fam(&d.iod)),
            (
                "T_sup".into(),
                format!("{:?} T_{}", d.t_sup.family, d.t_sup.index),
            ),
            (
                "sampling time T_c (s)".into(),
                d.model.sampling_time.to_string(),
            ),
        ],
    );
    r.heading("Design summary").pre(summary);
    r.heading("Figures")
        .figures(&crate::plots::design::draw_design(d)?);
    r.raw(&claims_section(d));
    r.save(path)
}
