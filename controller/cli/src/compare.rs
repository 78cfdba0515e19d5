//! `zonoreach compare <scenario>`: ZonoReach and every baseline of the scenario, in-process,
//! through the same harness; one table, `compare.json` (every run's summary) and `compare.svg`
//! (all trajectories and control signals).

use crate::DuringRun;
use crate::out_dir::OutArgs;
use crate::simulate::{ScenarioArgs, summary};
use clap::Args;
use serde::Serialize;
use std::error::Error;
use zonoreach_lab::experiment;
use zonoreach_lab::plot;
use zonoreach_lab::plot::FigureArgs;
use zonoreach_runtime::closed_loop::Status;
use zonoreach_runtime::harness::PolicyChoice;
use zonoreach_runtime::report::Summary;

/// Arguments of `zonoreach compare`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  zonoreach compare double-integrator\n  zonoreach compare pendulum --format png --json > compare.json"
)]
pub struct CompareArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    out: OutArgs,
    /// Print compare.json to stdout in place of the table (the file is written either way).
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    figure: FigureArgs,
}

/// One line of the comparison table.
#[derive(Debug, Serialize)]
struct CompareRow {
    policy: String,
    status: Status,
    time_to_reach_s: Option<f64>,
    switches: usize,
    control_effort: f64,
    replan_us_p50: f64,
    replan_us_p99: f64,
    replans: usize,
    /// time_to_reach_s - the reference minimum time (s), when both exist.
    excess_over_min_time_s: Option<f64>,
}

/// `compare.json`.
#[derive(Debug, Serialize)]
struct CompareDoc {
    scenario: String,
    table: Vec<CompareRow>,
    runs: Vec<Summary>,
    reference_min_time_s: Option<f64>,
}

/// The reference's method, as the first run's summary states it.
fn summaries_method(runs: &[Summary]) -> Option<&str> {
    runs.first()
        .and_then(|s| s.reference_min_time_method.as_deref())
}

fn ms(us: f64) -> String {
    format!("{:.2}", us / 1000.0)
}

/// Runs `zonoreach compare`.
///
/// # Errors
/// Bad configuration or an unwritable output directory (before anything runs), or a policy that
/// cannot be built.
pub fn run(args: &CompareArgs) -> Result<(), Box<dyn Error>> {
    let (_, config) = args.scenario.load()?;
    config.validate()?;
    let dir = args.out.prepare(&args.scenario.scenario, "compare")?;
    let mut runs = Vec::new();
    for choice in PolicyChoice::for_system(config.system) {
        // A moving target: ZonoReach only (the baselines aim at a static target).
        if config.target_path.is_some() && choice != PolicyChoice::ZonoReach {
            continue;
        }
        runs.push(experiment::simulate_policy(&config, choice).during_run()?);
    }
    let summaries: Vec<Summary> = runs.iter().map(summary).collect();
    let table: Vec<CompareRow> = summaries
        .iter()
        .map(|s| CompareRow {
            policy: s.policy.clone(),
            status: s.status,
            time_to_reach_s: s.time_to_reach_s,
            switches: s.switches,
            control_effort: s.control_effort,
            replan_us_p50: s.replan_us.p50,
            replan_us_p99: s.replan_us.p99,
            replans: s.replans,
            excess_over_min_time_s: s.excess_over_min_time_s,
        })
        .collect();
    let doc = CompareDoc {
        scenario: config.system.name().to_string(),
        reference_min_time_s: summaries.first().and_then(|s| s.reference_min_time_s),
        table,
        runs: summaries,
    };
    let refs: Vec<_> = runs.iter().collect();
    let text = serde_json::to_string_pretty(&doc)?;
    let fig = plot::compare_figure(&refs, &args.figure)?;
    let fig_name = format!("compare.{}", fig.extension);
    let json = format!("{text}\n");
    // Each policy's trajectory, so that the figure can be redrawn from the files.
    let csvs: Vec<(String, String)> = runs
        .iter()
        .map(|e| {
            (
                format!("trajectory-{}.csv", e.policy),
                crate::simulate::trajectory_csv(e),
            )
        })
        .collect();
    let mut files: Vec<(&str, &[u8])> = vec![
        (fig_name.as_str(), fig.bytes.as_slice()),
        ("compare.json", json.as_bytes()),
    ];
    files.extend(csvs.iter().map(|(n, c)| (n.as_str(), c.as_bytes())));
    dir.write_set(&files).during_run()?;
    if args.json {
        println!("{text}");
        return Ok(());
    }
    println!(
        "{:<16} {:<12} {:>10} {:>8} {:>9} {:>8} {:>12} {:>12}",
        "policy", "status", "reach (s)", "excess", "switches", "effort", "replan p50", "replan p99"
    );
    for row in &doc.table {
        println!(
            "{:<16} {:<12} {:>10} {:>8} {:>9} {:>8.3} {:>9} ms {:>9} ms",
            row.policy,
            row.status.name(),
            row.time_to_reach_s
                .map_or("-".into(), |t| format!("{t:.2}")),
            row.excess_over_min_time_s
                .map_or("-".into(), |t| format!("{t:+.2}")),
            row.switches,
            row.control_effort,
            ms(row.replan_us_p50),
            ms(row.replan_us_p99),
        );
    }
    if let (Some(t), Some(how)) = (doc.reference_min_time_s, summaries_method(&doc.runs)) {
        println!("minimum time into the target set: {t:.4} s ({how}); excess = reach - it");
    }
    println!("results in {}", dir.describe());
    Ok(())
}
