//! One module per subcommand. Each exposes `Args` (clap) and
//! `run(Args) -> anyhow::Result<std::process::ExitCode>`.
pub mod bench_online;
pub mod campaign;
pub mod compare;
pub mod compensation;
pub mod design;
pub mod export;
pub mod node;
pub mod relay;
pub mod run;
pub mod simulate;
pub mod verify;

/// The `--unverified` help and design loading with the load checks, shared with the
/// controller node binary.
pub use netmpc_controller::cli::{load_design, UNVERIFIED_HELP};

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
    if ncs.compensation == netmpc_core::predict::Compensation::Window {
        // The countdown controller (`netmpc run` counts its claims failing on the true
        // window, as the simulator does; the plant node alone, the outer sets).
        summary.scheme = netmpc_sim::ncs_roles::WINDOW_SCHEME.into();
    }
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
