//! `zonoreach compare <scenario>`: ZonoReach and every baseline of the scenario, in-process,
//! through the same harness; one table, `compare.json` (every run's summary) and `compare.svg`
//! (all trajectories and control signals).

use crate::simulate::{ScenarioArgs, prepare_out_dir, summary, write_atomic};
use clap::Args;
use serde_json::{Value, json};
use std::error::Error;
use std::path::PathBuf;
use zonoreach_controller::experiment;
use zonoreach_controller::harness::PolicyChoice;
use zonoreach_controller::plot;

/// Arguments of `zonoreach compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Output directory (default out/<scenario>/compare/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print compare.json to stdout instead of the table.
    #[arg(long)]
    json: bool,
}

fn ms(v: &Value) -> String {
    v.as_f64()
        .map_or("-".into(), |us| format!("{:.2}", us / 1000.0))
}

/// Runs `zonoreach compare`.
///
/// # Errors
/// Bad configuration or an unwritable output directory (before anything runs), or a policy that
/// cannot be built.
pub fn run(args: &CompareArgs) -> Result<(), Box<dyn Error>> {
    let (_, config) = args.scenario.load()?;
    config.validate()?;
    let dir = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("out")
            .join(&args.scenario.scenario)
            .join("compare")
    });
    prepare_out_dir(&dir)?;
    let mut runs = Vec::new();
    for choice in PolicyChoice::for_system(config.system) {
        runs.push(experiment::simulate_policy(&config, choice)?);
    }
    let summaries: Vec<Value> = runs.iter().map(summary).collect();
    let table: Vec<Value> = summaries
        .iter()
        .map(|s| {
            json!({
                "policy": s["policy"],
                "status": s["status"],
                "time_to_reach_s": s["time_to_reach_s"],
                "switches": s["switches"],
                "control_effort": s["control_effort"],
                "replan_us_p50": s["replan_us"]["p50"],
                "replan_us_p99": s["replan_us"]["p99"],
                "replans": s["replans"],
            })
        })
        .collect();
    let mut doc = json!({
        "scenario": config.system.name(),
        "table": table,
        "runs": summaries,
    });
    if let Some(t) = summaries
        .first()
        .and_then(|s| s.get("reference_min_time_s"))
    {
        doc["reference_min_time_s"] = t.clone();
    }
    let refs: Vec<_> = runs.iter().collect();
    write_atomic(&dir, "compare.svg", plot::render_compare(&refs).as_bytes())?;
    let text = serde_json::to_string_pretty(&doc)?;
    write_atomic(&dir, "compare.json", format!("{text}\n").as_bytes())?;
    if args.json {
        println!("{text}");
        return Ok(());
    }
    println!(
        "{:<16} {:<12} {:>10} {:>9} {:>8} {:>12} {:>12}",
        "policy", "status", "reach (s)", "switches", "effort", "replan p50", "replan p99"
    );
    for row in &table {
        println!(
            "{:<16} {:<12} {:>10} {:>9} {:>8.3} {:>9} ms {:>9} ms",
            row["policy"].as_str().unwrap_or("?"),
            row["status"].as_str().unwrap_or("?"),
            row["time_to_reach_s"]
                .as_f64()
                .map_or("-".into(), |t| format!("{t:.2}")),
            row["switches"].as_u64().unwrap_or(0),
            row["control_effort"].as_f64().unwrap_or(f64::NAN),
            ms(&row["replan_us_p50"]),
            ms(&row["replan_us_p99"]),
        );
    }
    if let Some(t) = doc["reference_min_time_s"].as_f64() {
        println!("minimum time into the target ball (time-optimal, analytic): {t:.4} s");
    }
    println!("results in {}", dir.display());
    Ok(())
}
