//! `netmpc verify DESIGN.json`: re-check every claim of a design without an optimizer
//! (issue 2 §5). Loads the artifact, runs `netmpc_design::certify::certify`, prints the
//! checks and compares them with the claims stored in the file.
//!
//! Exit status 0 only if no check is violated and every stored `certified` claim is
//! re-certified (a stored claim the re-check does not produce also fails). Empirical
//! checks without a counterexample never fail verification: they are measurements,
//! not guarantees. A counterexample found by sampling does fail it.
use netmpc_design::artifact::{ClaimStatus, DesignArtifact};
use netmpc_design::certify::{certify, CertReport, CertifySettings, ClaimMismatch};
use netmpc_design::load::HashCheck;
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The design artifact (`DESIGN.json`, schema netmpc.design.v1).
    pub design: PathBuf,
    /// Boundary samples per set for the sampled checks.
    #[arg(long, default_value_t = CertifySettings::default().boundary_samples)]
    pub samples: usize,
    /// Seed of the sampled checks.
    #[arg(long, default_value_t = CertifySettings::default().seed)]
    pub seed: u64,
    /// Print the report as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Print only violated checks and the verdict (table mode).
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Serialize)]
struct JsonOut<'a> {
    file: String,
    verified: bool,
    /// Substantive claims (all but the vacuous ones): the headline count.
    substantive: usize,
    certified: usize,
    marginal: usize,
    empirical: usize,
    vacuous: usize,
    violated: usize,
    report: &'a CertReport,
    stored_claim_mismatches: &'a [ClaimMismatch],
    content_hash: &'a str,
    hash_check: HashCheck,
}

fn status_str(s: ClaimStatus) -> &'static str {
    match s {
        ClaimStatus::Violated => "VIOLATED",
        other => other.as_str(),
    }
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    // The error names the file and the problem (ArtifactError).
    let art = DesignArtifact::load(&args.design)?;
    // The content hash (docs/design-format.md): a mismatch fails verification; a
    // missing hash (a file from an older netmpc) is reported, and refused at load.
    let text = std::fs::read_to_string(&args.design)?;
    let (hash_check, computed, _) = netmpc_design::load::check_hash(&text)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.design.display()))?;
    let settings = CertifySettings::default()
        .with_samples(args.samples)
        .with_seed(args.seed);
    let report = certify(&art, &settings);
    let mismatches = report.compare_with_stored(&art.claims);
    let verified = report.all_hold() && mismatches.is_empty() && hash_check != HashCheck::Mismatch;
    let counts = report.counts();
    let (nc, ne, nv) = (counts.certified, counts.empirical, counts.violated);
    if args.json {
        let out = JsonOut {
            file: args.design.display().to_string(),
            verified,
            substantive: counts.substantive(),
            certified: nc,
            marginal: counts.marginal,
            empirical: ne,
            vacuous: counts.vacuous,
            violated: nv,
            report: &report,
            stored_claim_mismatches: &mismatches,
            content_hash: &computed,
            hash_check,
        };
        outln!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        let w = report
            .checks
            .iter()
            .map(|c| c.name.len())
            .max()
            .unwrap_or(5)
            .max(5);
        outln!("{:<w$}  {:<9}  {:>13}", "check", "status", "margin");
        for c in &report.checks {
            if args.quiet && c.holds() {
                continue;
            }
            outln!(
                "{:<w$}  {:<9}  {:>13.6e}",
                c.name,
                status_str(c.status),
                c.margin
            );
            if !c.holds() {
                outln!("{:<w$}    {}", "", c.detail);
            }
        }
        for m in &mismatches {
            outln!(
                "stored claim {:?} ({}): {}",
                m.name,
                status_str(m.stored),
                m.problem
            );
        }
        outln!(
            "content hash {computed}: {}",
            match hash_check {
                HashCheck::Ok => "matches the stored content_hash",
                HashCheck::Missing =>
                    "the file has no content_hash (commands that use the design refuse it without --unverified)",
                HashCheck::Mismatch =>
                    "MISMATCH: the stored content_hash differs, the file was edited after `netmpc design`",
            }
        );
        outln!(
            "note: certified = proved with a rounding-error bound; marginal = holds only within the tolerance; empirical = measured (sampling, simulation), failing only on a counterexample; vacuous = nothing is claimed (not counted)"
        );
        outln!(
            "{}: {} — {counts}; {} stored claims ({} unsupported)",
            if verified { "VERIFIED" } else { "FAILED" },
            args.design.display(),
            art.claims.len(),
            mismatches.len()
        );
    }
    Ok(if verified {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
