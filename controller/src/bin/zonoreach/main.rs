//! `zonoreach`: the project's user-facing command.
//!
//! ```text
//! zonoreach brt ...            solve one local BRT and report it (JSON with --json, .npy with --dump)
//! zonoreach simulate SCENARIO   the closed loop in-process, results in out/SCENARIO/
//! zonoreach run SCENARIO        the same as two processes over iceoryx2 (lockstep|realtime)
//! zonoreach compare SCENARIO    ZonoReach and every baseline of the scenario, one table
//! ```

mod brt;
mod compare;
mod run;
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
    /// Run a paper experiment as two processes (plant-sim and controller over iceoryx2) and
    /// write the same results as `simulate`.
    Run(run::RunArgs),
    /// Run ZonoReach and every baseline of a scenario in one process and compare them (table,
    /// compare.json, compare.svg).
    Compare(compare::CompareArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Brt(args) => brt::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Run(args) => run::run(args),
        Command::Compare(args) => compare::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("zonoreach: error: {e}");
            ExitCode::from(2)
        }
    }
}
