//! `zonoreach replay <scenario> <recording> [--controller-only]`: the recorded run descriptions
//! judged as the live handshake judges them, this build's controller against the recording's
//! states (each checked as the live controller checks it), every command it would publish
//! compared with the recorded one in every field, and (unless `--controller-only`) every
//! recorded state compared with the plant's (`zonoreach_lab::replay`).

use crate::DuringRun;
use crate::out_dir::OutArgs;
use crate::simulate::ScenarioArgs;
use clap::Args;
use std::error::Error;
use std::path::PathBuf;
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
    /// Replay only the controller's side. Without it, the plant's side is replayed too: every
    /// recorded state compared, in every byte, with the plant's (lockstep: re-simulated under
    /// the recorded commands; realtime: its step under a command it could have applied).
    #[arg(long)]
    controller_only: bool,
    /// The plant's safe command in the recorded run (`plant-sim --safe-u`; realtime: what it
    /// applies after --max-missed silent periods, and holds before the first command).
    #[arg(long, default_value_t = 0.0, value_name = "U")]
    safe_u: f64,
}

/// Runs `zonoreach replay`: prints "identical over N steps" or the first divergence and writes
/// replay.json.
///
/// # Errors
/// A recording that cannot be read (the file, record and byte offset named), a recorded run
/// description that this scenario's handshake refuses (the file, record, field and both values
/// named), or a divergence (after the report is written: the command exits non-zero).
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
        if !args.controller_only {
            let plant = replay::replay_plant(d, &rec, &config, mode, args.safe_u)?;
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
