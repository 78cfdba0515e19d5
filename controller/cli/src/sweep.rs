//! `zonoreach sweep <scenario>`: many closed-loop runs (starts x seeds x policies) in parallel,
//! with `sweep.csv`, `sweep.json`, `sweep.svg` and a table.

use crate::DuringRun;
use crate::out_dir::OutArgs;
use crate::simulate::ScenarioArgs;
use clap::Args;
use indicatif::{ProgressBar, ProgressState, ProgressStyle};
use std::error::Error;
use std::io::IsTerminal;
use zonoreach_lab::plot::FigureArgs;

use zonoreach_lab::sweep::study::{self, Study};
use zonoreach_lab::sweep::{
    self, SweepError, SweepInput, SweepPlan, SweepReport, SweepResult, counted, figure,
};

/// Arguments of `zonoreach sweep`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  zonoreach sweep double-integrator --starts 'grid:-1,1,5;-1,1,5'\n  zonoreach sweep dubins --study horizon --threads 2\n  zonoreach sweep pendulum --policy zonoreach --policy nmpc --no-min-time"
)]
pub struct SweepArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    out: OutArgs,
    /// Print sweep.json to stdout in place of the table (the file is written either way).
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    figure: FigureArgs,
    /// The starts: x0 (the scenario's), grid:LO,HI,N;LO,HI,N (N values from LO to HI per axis,
    /// the product, first axis slowest), values:a,b,c;d,e (lists per axis, the product), or
    /// random:N:LO,HI;LO,HI (N uniform draws in the box, seeded by --start-seed). Default x0,
    /// or the study's grid with --study.
    #[arg(long, value_name = "SPEC", allow_hyphen_values = true)]
    starts: Option<String>,
    /// The seed of the random starts (ChaCha8).
    #[arg(long, default_value_t = 0, value_name = "S")]
    start_seed: u64,
    /// The plant seeds (plant.seed): N (0..N-1), A..B (A to B-1) or a list 3,7,11.
    #[arg(
        long,
        default_value = "1",
        value_name = "SPEC",
        allow_hyphen_values = true
    )]
    seeds: String,
    /// A policy, optionally with its own overrides and a label: [LABEL:]NAME[@key=value]...,
    /// e.g. exact:zonoreach@zonoreach.brt.backend=exact (repeatable; the label, or else the whole
    /// value, names the policy in every output).
    #[arg(long = "policy", value_name = "SPEC", default_value = "zonoreach")]
    policies: Vec<String>,
    /// Do not find each start's minimum time (reference_min_time_s, the excess figures stay empty): the
    /// pendulum's and the Dubins car's direct search costs about a second per start.
    #[arg(long)]
    no_min_time: bool,
    /// Threads of the pool (default: every core).
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// After the sweep, run it again on one thread, check that every row is identical (bit for
    /// bit) and report both throughputs and the speed-up.
    #[arg(long)]
    compare_one_thread: bool,
    /// A built-in study instead of --policy: `horizon`, one policy per horizon setting changed
    /// alone, then the adaptive plan's (a subset with the grid backend); the starts default to
    /// the study's grid of the scenario, and --excess-floor to 0.2 s.
    #[arg(long, value_enum, conflicts_with = "policies")]
    study: Option<Study>,
    /// Leave the starts whose minimum time is below S seconds out of the excess figures
    /// (default 0, every start with a minimum time; 0.2 with --study).
    #[arg(long, value_name = "S")]
    excess_floor: Option<f64>,
}

/// The rate and the time left, from the whole elapsed time (the tasks differ in cost, so a
/// recent-rate estimate swings): `2.4 tasks/s, about 12 s left`.
fn rate_and_left(state: &ProgressState, w: &mut dyn std::fmt::Write) {
    let done = state.pos();
    let elapsed = state.elapsed().as_secs_f64();
    if done == 0 || elapsed <= 0.0 {
        let _ = write!(w, "starting");
        return;
    }
    let rate = done as f64 / elapsed;
    let left = state.len().unwrap_or(done).saturating_sub(done) as f64 / rate;
    let _ = write!(w, "{rate:.1} tasks/s, about {left:.0} s left");
}

/// A progress bar on stderr when it is a terminal, hidden otherwise. Its tasks are the
/// sweep's runs and its minimum-time searches (one per start), as the message says.
fn progress(plan: &SweepPlan, what: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(plan.steps() as u64);
    if let Ok(style) = ProgressStyle::with_template(
        "{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} tasks ({rate_and_left})",
    ) {
        bar.set_style(style.with_key("rate_and_left", rate_and_left));
    }
    let searches = plan.reference_count();
    let mut message = format!("{what}: {}", counted(plan.runs(), "run"));
    if searches > 0 {
        message.push_str(&format!(" + {}", counted(searches, "minimum-time search")));
    }
    bar.set_message(message);
    bar
}

fn run_on(plan: &SweepPlan, threads: Option<usize>, what: &str) -> Result<SweepResult, SweepError> {
    let pool = sweep::pool(threads)?;
    let bar = progress(plan, what);
    let result = plan.run(&pool, &|| bar.inc(1));
    bar.finish_and_clear();
    Ok(result)
}

/// Runs `zonoreach sweep`.
///
/// # Errors
/// A bad flag (naming it), an unwritable output directory, before any run; with
/// `--compare-one-thread`, rows that differ (after the files are written).
pub fn run(args: &SweepArgs) -> Result<(), Box<dyn Error>> {
    let (set, config) = args.scenario.load()?;
    // A study's policies, and its starts unless --starts is given.
    let (policies, starts) = match args.study {
        Some(s) => (
            study::policies(
                s,
                config.zonoreach.k,
                config.zonoreach.brt.backend,
                config.model()?.has_time_to_go(),
            ),
            match (&args.starts, study::starts(config.system)) {
                (Some(given), _) => given.clone(),
                (None, Some(grid)) => grid.to_owned(),
                (None, None) => "x0".to_owned(),
            },
        ),
        None => (
            args.policies.clone(),
            args.starts.clone().unwrap_or_else(|| "x0".to_owned()),
        ),
    };
    let floor = args.excess_floor.unwrap_or(if args.study.is_some() {
        study::EXCESS_FLOOR_S
    } else {
        0.0
    });
    if !(floor.is_finite() && floor >= 0.0) {
        return Err(format!("--excess-floor {floor:?}: a time of at least 0 s").into());
    }
    let file = match &args.scenario.config {
        Some(p) => Some(zonoreach_contract::scenario::read_scenario_file(p)?),
        None => None,
    };
    let mut plan = SweepPlan::new(&SweepInput {
        scenario: &args.scenario.scenario,
        file: file.as_deref(),
        set: &set,
        starts: &starts,
        start_seed: args.start_seed,
        seeds: &args.seeds,
        policies: &policies,
        min_time: !args.no_min_time,
    })?;
    plan.excess_floor_s = floor;
    // Checked before any run: 0 threads is a flag error, not a failed sweep.
    sweep::pool(args.threads)?;
    let dir = args.out.prepare(&args.scenario.scenario, "sweep")?;
    let result = run_on(&plan, args.threads, "sweep").during_run()?;
    let config_file = args
        .scenario
        .config
        .as_ref()
        .map(|p| p.display().to_string());
    let mut report = SweepReport::new(&plan, &result, config_file);
    if args.compare_one_thread {
        let one = run_on(&plan, Some(1), "one thread").during_run()?;
        report.set_one_thread(&result, &one);
    }
    let json = serde_json::to_string_pretty(&report)?;
    let csv = sweep::csv(&plan, &result.rows);
    let fig = figure::figure(&plan, &result.rows, &report.per_policy, &args.figure)?;
    let fig_name = format!("sweep.{}", fig.extension);
    let json_file = format!("{json}\n");
    let files: Vec<(&str, &[u8])> = vec![
        ("sweep.csv", csv.as_bytes()),
        ("sweep.json", json_file.as_bytes()),
        (fig_name.as_str(), fig.bytes.as_slice()),
    ];
    dir.write_set(&files).during_run()?;
    if args.json {
        println!("{json}");
    } else {
        print!("{}", report.table());
        println!("results in {}", dir.describe());
    }
    if let Some(o) = &report.one_thread
        && let Some(d) = &o.first_difference
    {
        // The files are written; the rows that differ are a failure of the run (exit 3).
        return Err(crate::run_failed(
            SweepError::NotIdentical(d.clone()).to_string(),
        ));
    }
    Ok(())
}
