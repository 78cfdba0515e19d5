//! `zonoreach sweep <scenario>`: many closed-loop runs (starts x seeds x policies) in parallel,
//! with `sweep.csv`, `sweep.json`, `sweep.svg` and a table.

use crate::simulate::{ScenarioArgs, prepare_out_dir, write_set};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::error::Error;
use std::io::IsTerminal;
use std::path::PathBuf;
use zonoreach_lab::sweep::study::{self, Study};
use zonoreach_lab::sweep::{
    self, SweepError, SweepInput, SweepPlan, SweepReport, SweepResult, figure,
};

/// Arguments of `zonoreach sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Output directory (default out/<scenario>/sweep/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print sweep.json to stdout instead of the table.
    #[arg(long)]
    json: bool,
    /// Also write the figure as PNG (sweep.png).
    #[arg(long)]
    png: bool,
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
    /// Do not find each start's minimum time (min_time_s, the excess figures stay empty): the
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

/// A progress bar on stderr when it is a terminal, hidden otherwise.
fn progress(runs: usize, what: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(runs as u64);
    if let Ok(style) = ProgressStyle::with_template(
        "{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} ({per_sec}, eta {eta})",
    ) {
        bar.set_style(style);
    }
    bar.set_message(what.to_string());
    bar
}

fn run_on(plan: &SweepPlan, threads: Option<usize>, what: &str) -> Result<SweepResult, SweepError> {
    let pool = sweep::pool(threads)?;
    let bar = progress(plan.steps(), what);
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
        return Err(format!("--excess-floor {floor}: a time of at least 0 s").into());
    }
    let file = match &args.scenario.config {
        Some(p) => Some(
            std::fs::read_to_string(p)
                .map_err(|e| format!("cannot read --config {}: {e}", p.display()))?,
        ),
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
    let dir = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("out")
            .join(&args.scenario.scenario)
            .join("sweep")
    });
    prepare_out_dir(&dir)?;
    let result = run_on(&plan, args.threads, "sweep")?;
    let config_file = args
        .scenario
        .config
        .as_ref()
        .map(|p| p.display().to_string());
    let mut report = SweepReport::new(&plan, &result, config_file);
    if args.compare_one_thread {
        let one = run_on(&plan, Some(1), "one thread")?;
        report.set_one_thread(&result, &one);
    }
    let json = serde_json::to_string_pretty(&report)?;
    let csv = sweep::csv(&plan, &result.rows);
    let svg = figure::render(&plan, &result.rows, &report.per_policy)?;
    let json_file = format!("{json}\n");
    let png = if args.png {
        Some(figure::render_png(&plan, &result.rows, &report.per_policy)?)
    } else {
        None
    };
    let mut files: Vec<(&str, &[u8])> = vec![
        ("sweep.csv", csv.as_bytes()),
        ("sweep.json", json_file.as_bytes()),
        ("sweep.svg", svg.as_bytes()),
    ];
    if let Some(p) = &png {
        files.push(("sweep.png", p));
    }
    write_set(&dir, &files)?;
    if args.json {
        println!("{json}");
    } else {
        print!("{}", report.table());
        println!("results in {}", dir.display());
    }
    if let Some(o) = &report.one_thread
        && let Some(d) = &o.first_difference
    {
        return Err(SweepError::NotIdentical(d.clone()).into());
    }
    Ok(())
}
