//! One module per subcommand. Each exposes `Args` (clap) and
//! `run(Args) -> anyhow::Result<std::process::ExitCode>`.
pub mod bench_online;
pub mod campaign;
pub mod compare;
pub mod compensation;
pub mod design;
pub mod node;
pub mod relay;
pub mod run;
pub mod simulate;
pub mod verify;

use netmpc_design::load::{load_verified, LoadPolicy, LoadedDesign};

/// Help text of the `--unverified` flag of every command that uses a design.
pub const UNVERIFIED_HELP: &str = "Use the design even if its load checks fail (content hash, \
certificates; docs/guarantees.md \"What is checked at load\"). The failures are recorded as \
`design_check` in the results";

/// Load a design for use: content hash and the fast certificate checks
/// (`netmpc_design::load::load_verified`). Refused on failure unless `unverified`, which
/// prints a warning; the outcome is in `LoadedDesign::record` for the results.
pub fn load_design(path: &std::path::Path, unverified: bool) -> anyhow::Result<LoadedDesign> {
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

/// What a UDP run's merged `summary.json` records about how it ran: the compensation mode,
/// the design's load check, the input limits violations were counted against, and the
/// schema and provenance (the simulator's `summary.json` carries the same fields).
pub fn record_udp_run(
    summary: &mut netmpc_sim::output::Summary,
    ncs: &netmpc_sim::ncs_roles::NcsOptions,
    design_check: netmpc_design::load::LoadRecord,
    sc: &netmpc_sim::scenario::Scenario,
    design: &netmpc_design::artifact::DesignArtifact,
) -> anyhow::Result<()> {
    summary.schema = Some(netmpc_sim::provenance::SUMMARY_SCHEMA.into());
    summary.schema_version = Some(netmpc_sim::provenance::SCHEMA_VERSION);
    summary.provenance = Some(crate::provenance::provenance(
        &crate::provenance::Inputs {
            command: "run",
            design: std::path::Path::new(&design_check.path),
            design_content_hash: &design_check.content_hash,
            scenario: std::path::Path::new(&sc.file),
            scenario_name: &sc.name,
        },
        vec![summary.seed],
        None,
        1,
        (0, 1),
    )?);
    summary.compensation = Some(ncs.compensation_label().to_string());
    summary.design_check = Some(design_check);
    summary.input_limits = Some(netmpc_sim::scenario::InputLimits::resolve(
        sc.input_limits.as_ref(),
        &design.model.input,
    ));
    Ok(())
}
