//! `netmpc-controller`: the NCS-MPC controller node as its own binary, the same node as
//! `netmpc node controller` (docs/network.md, "Nodes"; docs/deploy.md), built without the
//! simulator, the synthesis, Clarabel or BLAS.
use clap::Parser;
use netmpc_controller::cli::{render_error, run, ControllerArgs};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "netmpc-controller",
    version,
    about = "The NCS-MPC controller node over UDP (same as `netmpc node controller`)"
)]
struct Cli {
    #[command(flatten)]
    args: ControllerArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    netmpc_net::shutdown::install();
    match run(cli.args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", render_error(&e));
            ExitCode::FAILURE
        }
    }
}
