//! `zonoreach`: the project's user-facing command.
//!
//! ```text
//! zonoreach brt ...            solve one local BRT and report it (JSON with --json, .npy with --dump)
//! zonoreach simulate SCENARIO   the closed loop in-process, results in out/SCENARIO/simulate/
//! zonoreach run SCENARIO        the same as two processes over iceoryx2 (lockstep|realtime)
//! zonoreach compare SCENARIO    ZonoReach and every baseline of the scenario, one table
//! zonoreach sweep SCENARIO      many runs (starts x seeds x policies) in parallel, with reports
//! zonoreach replay SCENARIO DIR this build's controller against a recording of a run
//! zonoreach tune SCENARIO       the baseline's weight sweep, ranked by time to reach
//! zonoreach latency             two-process ping-pong latency (iceoryx2, uds, udp)
//! zonoreach scenario SCENARIO   the scenario's complete TOML, every key with its value
//! ```
//!
//! Exit status ([`Exit`]): 0 when the command did its work (for `simulate` and `run`: the run
//! reached the target); 1 when a run completed, results written, without reaching the target
//! (`unreachable`, `gave_up`, `time_limit`); 2 for bad input or a usage error (nothing was run);
//! 3 for a failure during the run (a process died or left, a report is missing, the policy
//! failed, a result file could not be written, an interruption by a signal); 4 when a replay
//! diverged from its recording.

mod brt;
mod compare;
mod latency;
mod out_dir;
mod replay;
mod run;
mod scenario;
mod simulate;
mod sweep;
mod tune;

use clap::{Parser, Subcommand};
use std::process::ExitCode;
use zonoreach_runtime::alloc::PoolAlloc;

/// Counting allocator (with the small-block pool of the controller process), so that
/// `zonoreach latency` can report the allocations made while it measures.
#[global_allocator]
pub(crate) static ALLOC: PoolAlloc<64, 4> = PoolAlloc::new();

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
    /// trajectory.csv, summary.json and the figure (plot.svg, or .png/.pdf with --format).
    Simulate(simulate::SimulateArgs),
    /// Run a paper experiment as two processes (plant-sim and controller over iceoryx2) and
    /// write the same results as `simulate`.
    Run(run::RunArgs),
    /// Run ZonoReach and every baseline of a scenario in one process and compare them (table,
    /// compare.json, each policy's trajectory-<policy>.csv, compare.svg or .png/.pdf).
    Compare(compare::CompareArgs),
    /// Run many closed loops in parallel (starts x plant seeds x policies) and report them
    /// (table, sweep.csv, sweep.json, sweep.svg or .png/.pdf in out/SCENARIO/sweep/).
    Sweep(sweep::SweepArgs),
    /// Replay a recording (`run --record DIR`) against this build's controller and compare its
    /// commands with the recorded ones: "identical over N steps" or the first divergence.
    Replay(replay::ReplayArgs),
    /// Sweep the weights of the scenario's MPC or NMPC baseline and rank them by time to reach
    /// (the `mpc-tuned` and `nmpc-tuned` policies come from it).
    Tune(tune::TuneArgs),
    /// Measure the two-process round-trip latency of a transport (ping-pong, fixed-bucket
    /// histogram): p50, p90, p99, p99.9, max.
    Latency(latency::LatencyArgs),
    /// Print a scenario's complete TOML (every key with its value: the preset, the --config
    /// file and the --set values), the form --config reads.
    Scenario(scenario::ScenarioCmdArgs),
    /// The echo side of `zonoreach latency` (started by it).
    #[command(hide = true)]
    LatencyEcho(latency::EchoArgs),
}

/// The exit statuses of `zonoreach`, one per kind of ending (the book's command-line page has
/// the same table).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Exit {
    /// A run completed, results written, without reaching the target.
    NotReached = 1,
    /// Bad input or a usage error: nothing was run.
    Usage = 2,
    /// A failure during the run: a process died or left, a report is missing, the policy
    /// failed, a result file could not be written, or a signal interrupted it.
    RunFailed = 3,
    /// A replay diverged from its recording.
    Diverged = 4,
}

/// An ending with a non-zero status other than [`Exit::Usage`] (the default of any other
/// error): the message and its [`Exit`].
#[derive(Debug)]
pub(crate) struct Ending(pub(crate) Exit, pub(crate) String);

impl std::fmt::Display for Ending {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.1)
    }
}

impl std::error::Error for Ending {}

/// A `simulate` or `run` that completed without reaching the target: [`Exit::NotReached`].
pub(crate) fn not_reached_error(message: String) -> Box<dyn std::error::Error> {
    Box::new(Ending(Exit::NotReached, message))
}

/// A failure during a run: [`Exit::RunFailed`].
pub(crate) fn run_failed(message: impl Into<String>) -> Box<dyn std::error::Error> {
    Box::new(Ending(Exit::RunFailed, message.into()))
}

/// Tags the error of a step that runs or writes (after the input was checked) as
/// [`Exit::RunFailed`], unless it already has its ending.
pub(crate) trait DuringRun<T> {
    /// The result, its error (if any) an [`Ending`] with [`Exit::RunFailed`].
    fn during_run(self) -> Result<T, Box<dyn std::error::Error>>;
}

impl<T, E: Into<Box<dyn std::error::Error>>> DuringRun<T> for Result<T, E> {
    fn during_run(self) -> Result<T, Box<dyn std::error::Error>> {
        self.map_err(|e| {
            let e: Box<dyn std::error::Error> = e.into();
            if e.downcast_ref::<Ending>().is_some() {
                e
            } else {
                run_failed(e.to_string())
            }
        })
    }
}

fn main() -> ExitCode {
    // `zonoreach run ... --json | head -1`: a closed stdout ends the process quietly, as it
    // does any other producer of a pipe (the files are written before anything is printed).
    zonoreach_transport::rt::die_on_broken_pipe();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Brt(args) => brt::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Run(args) => run::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Tune(args) => tune::run(args),
        Command::Latency(args) => latency::run(args),
        Command::Scenario(args) => scenario::run(args),
        Command::LatencyEcho(args) => latency::echo(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => match e.downcast_ref::<Ending>() {
            Some(Ending(Exit::NotReached, m)) => {
                eprintln!("zonoreach: {m}");
                ExitCode::from(Exit::NotReached as u8)
            }
            Some(Ending(exit, m)) => {
                eprintln!("zonoreach: error: {m}");
                ExitCode::from(*exit as u8)
            }
            None => {
                eprintln!("zonoreach: error: {e}");
                ExitCode::from(Exit::Usage as u8)
            }
        },
    }
}

#[cfg(test)]
mod tests {
    use super::Cli;
    use clap::{CommandFactory, Parser};

    /// A shell line's words: spaces split, single quotes group (enough for the examples).
    fn words(line: &str) -> Vec<String> {
        let mut out = Vec::new();
        let mut word = String::new();
        let mut quoted = false;
        for c in line.chars() {
            match c {
                '\'' => quoted = !quoted,
                ' ' if !quoted => {
                    if !word.is_empty() {
                        out.push(std::mem::take(&mut word));
                    }
                }
                _ => word.push(c),
            }
        }
        if !word.is_empty() {
            out.push(word);
        }
        out
    }

    #[test]
    fn every_subcommand_has_examples_and_each_parses() {
        let cli = Cli::command();
        for sub in cli.get_subcommands().filter(|s| !s.is_hide_set()) {
            let help = sub
                .get_after_help()
                .map(ToString::to_string)
                .unwrap_or_default();
            let examples: Vec<&str> = help
                .lines()
                .map(str::trim)
                .filter(|l| l.starts_with("zonoreach "))
                .collect();
            assert!(!examples.is_empty(), "{} has no examples", sub.get_name());
            for line in examples {
                // A note in parentheses after three spaces, or a shell redirection, ends it.
                let line = line.split("   (").next().unwrap_or(line);
                let line = line.split(" >").next().unwrap_or(line);
                let argv = words(line);
                if let Err(e) = Cli::try_parse_from(&argv) {
                    panic!("{line}: {e}");
                }
            }
        }
    }
}
