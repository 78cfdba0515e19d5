//! `zonoreach replay <scenario> <recording> [--controller-only]`: this build's controller
//! against a recording's states, its commands compared with the recorded ones, and (lockstep,
//! unless `--controller-only`) the plant re-simulated under the recorded commands, its states
//! compared with the recorded ones (`zonoreach_lab::replay`).

use crate::DuringRun;
use crate::out_dir::OutArgs;
use crate::simulate::ScenarioArgs;
use clap::Args;
use std::error::Error;
use std::path::PathBuf;
use zonoreach_contract::ipc::Mode;
use zonoreach_contract::with_model;
use zonoreach_lab::replay;
use zonoreach_runtime::harness::{self, PolicyChoice};

/// Arguments of `zonoreach replay`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  zonoreach run pendulum --record rec/   (record a run first)\n  zonoreach replay pendulum rec/\n  zonoreach replay pendulum rec/ --controller-only --json"
)]
pub struct ReplayArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// The recording: the directory `zonoreach run --record` or `plant-sim --record` wrote.
    recording: PathBuf,
    /// The policy (as in `run`).
    #[arg(long, default_value = "zonoreach")]
    policy: String,
    #[command(flatten)]
    out: OutArgs,
    /// Print replay.json to stdout in place of the line (the file is written either way).
    #[arg(long)]
    json: bool,
    /// Replay only the controller's side. Without it, the plant's side of a lockstep recording
    /// is replayed too: the plant re-simulated under the recorded commands, every recorded state
    /// compared with it by its bits.
    #[arg(long)]
    controller_only: bool,
}

/// Runs `zonoreach replay`: prints "identical over N steps" or the first divergence and writes
/// replay.json.
///
/// # Errors
/// A recording that cannot be read (the file, record and byte offset named), a scenario that
/// describes another run (the field and both values named), or a divergence (after the report
/// is written: the command exits non-zero).
pub fn run(args: &ReplayArgs) -> Result<(), Box<dyn Error>> {
    let (_, config) = args.scenario.load()?;
    let policy = PolicyChoice::parse(&args.policy)?;
    policy.check(config.system)?;
    let dir = args.out.prepare(&args.scenario.scenario, "replay")?;
    let rec = zonoreach_contract::record::read(&args.recording)?;
    let mode = replay::check_scenario(&rec, &config)?;
    let model = config.model().map_err(|e| e.to_string())?;
    let report = with_model!(model, d => {
        let mut p = harness::build(d, &config, policy)?;
        let mut r = replay::replay(p.as_mut(), &rec, &config, mode)?;
        if mode == Mode::Lockstep && !args.controller_only {
            let plant = replay::replay_plant(d, &rec, &config)?;
            r.identical &= plant.identical;
            r.plant = Some(plant);
        }
        r
    });
    let text = serde_json::to_string_pretty(&report)?;
    dir.write_set(&[("replay.json", format!("{text}\n").as_bytes())])
        .during_run()?;
    if args.json {
        println!("{text}");
    } else {
        println!("{}", report.summary());
    }
    if report.identical {
        Ok(())
    } else {
        Err(Box::new(crate::Ending(
            crate::Exit::Diverged,
            format!(
                "the replay diverged from the recording ({}); replay.json in {}",
                report.summary(),
                dir.path().display()
            ),
        )))
    }
}
