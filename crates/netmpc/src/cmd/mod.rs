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
