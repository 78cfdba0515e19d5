//! `zonoreach`: the project's user-facing command.
//!
//! ```text
//! zonoreach brt ...            solve one local BRT and report it (JSON with --json, .npy with --dump)
//! zonoreach simulate SCENARIO   the closed loop in-process, results in out/SCENARIO/
//! ```

mod brt;
mod simulate;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// ZonoReach: a reachability-guided controller (zonotope forward tubes, local HJ backward tubes).
#[derive(Debug, Parser)]
#[command(name = "zonoreach", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve one local Hamilton-Jacobi backward reachable tube and report it.
    Brt(Box<brt::BrtArgs>),
    /// Run a paper experiment in one process (the closed loop of Algorithm 1) and write
    /// trajectory.csv, summary.json and plot.svg.
    Simulate(simulate::SimulateArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Brt(args) => brt::run(args),
        Command::Simulate(args) => simulate::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("zonoreach: error: {e}");
            ExitCode::from(2)
        }
    }
}
