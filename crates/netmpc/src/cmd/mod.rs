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
/// the design's load check and the input limits violations were counted against (the
/// simulator's `summary.json` carries the same fields).
pub fn record_udp_run(
    summary: &mut netmpc_sim::output::Summary,
    ncs: &netmpc_sim::ncs_roles::NcsOptions,
    design_check: netmpc_design::load::LoadRecord,
    sc: &netmpc_sim::scenario::Scenario,
    design: &netmpc_design::artifact::DesignArtifact,
) {
    summary.compensation = Some(ncs.compensation_label().to_string());
    summary.design_check = Some(design_check);
    summary.input_limits = Some(netmpc_sim::scenario::InputLimits::resolve(
        sc.input_limits.as_ref(),
        &design.model.input,
    ));
}
