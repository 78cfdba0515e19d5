//! `zonoreach tune <scenario>`: the weight sweep of the scenario's MPC or NMPC baseline
//! (`zonoreach_baselines::tune`), a table ranked by time to reach, and tune.json.

use crate::DuringRun;
use crate::out_dir::OutArgs;
use crate::simulate::ScenarioSource;
use clap::Args;
use std::error::Error;
use zonoreach_lab::tune;

/// Arguments of `zonoreach tune`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  zonoreach tune double-integrator\n  zonoreach tune pendulum --json > tune.json"
)]
pub struct TuneArgs {
    #[command(flatten)]
    scenario: ScenarioSource,
    #[command(flatten)]
    out: OutArgs,
    /// Print tune.json to stdout in place of the table (the file is written either way).
    #[arg(long)]
    json: bool,
}

/// Runs `zonoreach tune`.
///
/// # Errors
/// Bad configuration, a system without a baseline, an unwritable output directory.
pub fn run(args: &TuneArgs) -> Result<(), Box<dyn Error>> {
    let config = args.scenario.load()?;
    if config.target_path.is_some() {
        return Err(
            "the MPC and NMPC baselines aim at a static target; this scenario's target \
                    moves ([target_path]): there is nothing to tune"
                .into(),
        );
    }
    let dir = args.out.prepare(&args.scenario.scenario, "tune")?;
    let rows = tune::sweep(&config).during_run()?;
    let best = tune::best(&rows).cloned();
    let doc = serde_json::json!({ "scenario": config.system.name(), "rows": rows, "best": best });
    let text = serde_json::to_string_pretty(&doc)?;
    dir.write_set(&[("tune.json", format!("{text}\n").as_bytes())])
        .during_run()?;
    if args.json {
        println!("{text}");
        return Ok(());
    }
    let mut ranked: Vec<&tune::TuneRow> = rows.iter().collect();
    ranked.sort_by(|a, b| {
        let key = |r: &tune::TuneRow| r.time_to_reach_s.unwrap_or(f64::INFINITY);
        key(a)
            .partial_cmp(&key(b))
            .unwrap_or(core::cmp::Ordering::Equal)
    });
    println!(
        "{:<6} {:>3} {:<18} {:>6} {:>7} {:<6} {:>10}",
        "policy", "N", "Q (diagonal)", "r", "r_rate", "term.", "reach (s)"
    );
    for r in ranked {
        println!(
            "{:<6} {:>3} {:<18} {:>6?} {:>7} {:<6} {:>10}",
            r.baseline,
            r.horizon,
            format!("{:?}", r.q),
            r.r,
            r.r_rate.map_or("-".into(), |v| format!("{v:?}")),
            r.terminal,
            r.time_to_reach_s
                .map_or_else(|| r.status.clone(), |t| format!("{t:.2}")),
        );
    }
    println!("results in {}", dir.describe());
    Ok(())
}
