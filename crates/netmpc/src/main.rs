//! `netmpc`: the command-line front end of the NCS-MPC toolkit.
//!
//! Each subcommand lives in `cmd/<name>.rs` with its own `Args` and `run`.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// `println!` to stdout that ignores a failed write instead of panicking: stdout may be a
/// pipe closed early (`netmpc verify D.json | head -1`). Every command writes its stdout
/// through this macro or [`out!`] (never `println!`/`print!`, which panic on a closed pipe);
/// the exit status still reports the command's own result.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

/// `print!` to stdout that ignores a failed write, like [`outln!`].
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut lock = std::io::stdout().lock();
        let _ = write!(lock, $($arg)*).and_then(|()| lock.flush());
    }};
}

mod cmd;
#[allow(dead_code)]
mod plots;
mod provenance;
mod report;

#[derive(Parser)]
#[command(
    name = "netmpc",
    version,
    about = "Robust MPC for networked control systems (NCS-MPC)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Offline phase: compute a verified NCS-MPC design from a plant model file.
    Design(cmd::design::Args),
    /// Re-check every certified claim of a design without calling an optimizer.
    Verify(cmd::verify::Args),
    /// Time the online controller step (lookup + SOCP + bookkeeping) against Clarabel.
    BenchOnline(cmd::bench_online::Args),
    /// Closed-loop networked simulation of a design under a scenario.
    Simulate(cmd::simulate::Args),
    /// Monte-Carlo campaign: many seeded simulations in parallel.
    Campaign(cmd::campaign::Args),
    /// NCS-MPC against MPC-NDC (Pin & Parisini 2011) on identical seeds.
    Compare(cmd::compare::Args),
    /// Run one real-time UDP node (plant or controller).
    Node(cmd::node::Args),
    /// UDP impairment relay (delay, loss, duplication, reordering, outages).
    Relay(cmd::relay::Args),
    /// Run plant, controller and two relays on loopback for a bounded time.
    Run(cmd::run::Args),
    /// Write a design as constants for the no_std core (docs/deploy.md).
    Export(cmd::export::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Design(a) => cmd::design::run(a),
        Command::Verify(a) => cmd::verify::run(a),
        Command::BenchOnline(a) => cmd::bench_online::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Campaign(a) => cmd::campaign::run(a),
        Command::Compare(a) => cmd::compare::run(a),
        Command::Node(a) => cmd::node::run(a),
        Command::Relay(a) => cmd::relay::run(a),
        Command::Run(a) => cmd::run::run(a),
        Command::Export(a) => cmd::export::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", render_error(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes, `a: b: c`, each reason once: a cause whose text the message
/// already contains (a `thiserror` `"{path}: {source}"` that also marks `#[source]`) is
/// not repeated.
fn render_error(e: &anyhow::Error) -> String {
    netmpc_controller::cli::render_error(e)
}

#[cfg(test)]
mod tests {
    #[derive(Debug, thiserror::Error)]
    #[error("{path}: cannot read: {source}")]
    struct ReadError {
        path: String,
        #[source]
        source: std::io::Error,
    }

    #[test]
    fn the_reason_appears_once() {
        let io = std::io::Error::other("Is a directory (os error 21)");
        let e = anyhow::Error::new(ReadError {
            path: "x".into(),
            source: io,
        })
        .context("loading");
        let s = super::render_error(&e);
        assert_eq!(s, "loading: x: cannot read: Is a directory (os error 21)");
        assert_eq!(s.matches("os error 21").count(), 1);
    }
}
