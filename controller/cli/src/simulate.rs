//! `zonoreach simulate <scenario>`: the closed loop in one process, results written out.

use crate::DuringRun;
use crate::out_dir::{OutArgs, OutDir};
use clap::{Args, ValueEnum};
use std::error::Error;
use std::path::{Path, PathBuf};
use zonoreach_contract::scenario::{ScenarioConfig, SystemKind};
use zonoreach_lab::experiment::{self, Experiment};
use zonoreach_lab::plot;
use zonoreach_lab::plot::FigureArgs;
use zonoreach_runtime::closed_loop;
use zonoreach_runtime::harness::PolicyChoice;
use zonoreach_runtime::report::{
    ReplanTimes, SUMMARY_SCHEMA_VERSION, Summary, TRAJECTORY_HASH_ORDER,
};

/// Arguments of `zonoreach simulate`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  zonoreach simulate double-integrator\n  zonoreach simulate dubins --set 'x0=[-1.0,0.5,0.0]' --format pdf\n  zonoreach simulate pendulum --policy nmpc --json\n  zonoreach simulate double-integrator --config my.toml   (zonoreach scenario double-integrator > my.toml)"
)]
pub struct SimulateArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    out: OutArgs,
    /// Print summary.json to stdout in place of the headline (the file is written either way).
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    figure: FigureArgs,
    /// The policy: zonoreach, or a baseline (time-optimal, mpc, mpc-q-diag, mpc-no-terminal,
    /// mpc-tuned for the double integrator; nmpc, nmpc-tuned for the pendulum and Dubins car;
    /// nmpc-100 for the pendulum).
    #[arg(long, default_value = "zonoreach")]
    policy: String,
}

/// The scenario, a `--config` file and `--set` values: what every command that runs a scenario
/// takes.
#[derive(Debug, Args)]
pub struct ScenarioSource {
    /// double-integrator, pendulum (gravity at the centre of mass), pendulum-as-printed, dubins,
    /// quad-integrator (exact backend only), double-integrator-chase and dubins-chase (moving
    /// targets).
    pub scenario: String,
    /// A TOML scenario file merged over the scenario's defaults (unknown keys are errors;
    /// `zonoreach scenario NAME` prints a complete one).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one value, e.g. --set zonoreach.k=60 --set x0=[0.4,0.2] (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl ScenarioSource {
    /// The validated configuration.
    ///
    /// # Errors
    /// As [`ScenarioConfig::load_from`].
    pub fn load(&self) -> Result<ScenarioConfig, Box<dyn Error>> {
        Ok(ScenarioConfig::load_from(
            &self.scenario,
            self.config.as_deref(),
            &self.set,
        )?)
    }
}

/// The scenario arguments of the commands that run ZonoReach (`simulate`, `run`, `compare`,
/// `sweep`, `replay`, `scenario`): [`ScenarioSource`] and the `--brt` and `--replan` shorthands.
#[derive(Debug, Args)]
pub struct ScenarioArgs {
    #[command(flatten)]
    pub source: ScenarioSource,
    /// The BRT backend of ZonoReach: shorthand for --set zonoreach.brt.backend=grid|exact (applied
    /// after the --set values; `run` passes it to the controller process as that --set).
    #[arg(long, value_enum)]
    pub brt: Option<BrtArg>,
    /// When ZonoReach replans: shorthand for --set zonoreach.schedule.replan=inline|planner (applied
    /// like --brt).
    #[arg(long, value_enum)]
    pub replan: Option<ReplanArg>,
}

impl std::ops::Deref for ScenarioArgs {
    type Target = ScenarioSource;
    fn deref(&self) -> &ScenarioSource {
        &self.source
    }
}

/// The `--replan` flag of `simulate`, `run` and `compare`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReplanArg {
    /// Algorithm 1 as written: the replanning step waits for the replan.
    Inline,
    /// Plans off the control path, adopted `zonoreach.schedule.plan_delay` steps after each request.
    Planner,
}

impl ScenarioArgs {
    /// The `--set` list with `--brt` and `--replan` appended, and the validated configuration.
    ///
    /// # Errors
    /// As [`ScenarioConfig::load_from`].
    pub fn load(&self) -> Result<(Vec<String>, ScenarioConfig), Box<dyn Error>> {
        let mut set = with_brt(&self.set, self.brt);
        if let Some(r) = self.replan {
            let name = match r {
                ReplanArg::Inline => "inline",
                ReplanArg::Planner => "planner",
            };
            set.push(format!("zonoreach.schedule.replan={name}"));
        }
        let config = ScenarioConfig::load_from(&self.scenario, self.config.as_deref(), &set)?;
        Ok((set, config))
    }
}

/// The `--brt` flag of `simulate`, `run` and `compare`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BrtArg {
    /// The HJ grid solver (the paper; the default of the paper's scenarios).
    Grid,
    /// The grid-free exact value of the linear model at the current state.
    Exact,
}

/// The `--set` list with `--brt` appended as `zonoreach.brt.backend=...` (so the flag wins).
fn with_brt(set: &[String], brt: Option<BrtArg>) -> Vec<String> {
    let mut out = set.to_vec();
    if let Some(b) = brt {
        let name = match b {
            BrtArg::Grid => "grid",
            BrtArg::Exact => "exact",
        };
        out.push(format!("zonoreach.brt.backend={name}"));
    }
    out
}

/// Writes an experiment's result set (trajectory.csv, the figure as plot.svg, plot.png or
/// plot.pdf, summary.json) with [`OutDir::write_set`]; returns the summary's JSON text.
pub fn write_result(
    dir: &OutDir,
    e: &Experiment,
    s: &Summary,
    figure: &FigureArgs,
) -> Result<String, Box<dyn Error>> {
    let text = serde_json::to_string_pretty(s)?;
    let csv = trajectory_csv(e);
    let fig = plot::figure(e, figure)?;
    let name = format!("plot.{}", fig.extension);
    let summary = format!("{text}\n");
    let files: Vec<(&str, &[u8])> = vec![
        ("trajectory.csv", csv.as_bytes()),
        (name.as_str(), fig.bytes.as_slice()),
        ("summary.json", summary.as_bytes()),
    ];
    dir.write_set(&files)?;
    Ok(text)
}

/// The trajectory as CSV: t, state, command, x_int, V, replan.
pub fn trajectory_csv(e: &Experiment) -> String {
    let n = e.dim;
    let mut s = String::from("t");
    for i in 0..n {
        s.push_str(&format!(",x{i}"));
    }
    s.push_str(",u");
    for i in 0..n {
        s.push_str(&format!(",x_int{i}"));
    }
    s.push_str(",value,replan\n");
    for r in &e.rows {
        s.push_str(&format!("{}", r.t));
        for i in 0..n {
            s.push_str(&format!(",{}", r.x[i]));
        }
        s.push_str(&format!(",{}", r.u));
        for i in 0..n {
            s.push_str(&format!(",{}", r.x_int[i]));
        }
        s.push_str(&format!(",{},{}\n", r.value, u8::from(r.replan)));
    }
    s
}

/// The minimum time into the target set from x0 and how it was found: the closed forms of the
/// double integrator (eq. 23) and the Dubins car (shortest Dubins paths), the pendulum's direct
/// search at dt (`zonoreach_baselines::reference_min_time`); none for the other systems, or if the search
/// fails.
fn reference(c: &ScenarioConfig) -> (Option<f64>, Option<String>) {
    // A moving target: the minimum intercept time (`zonoreach_baselines::intercept`).
    if c.target_path.is_some() {
        return match zonoreach_baselines::intercept::reference(c) {
            Ok(Some((t, how))) => (Some(t), Some(how)),
            _ => (None, None),
        };
    }
    if c.system.spec().closed_form_min_time {
        return match zonoreach_baselines::closed_form_reference(c) {
            Some((t, how)) => (Some(t), Some(how.into())),
            None => (None, None),
        };
    }
    match zonoreach_baselines::reference_min_time(c) {
        Ok(Some(m)) => (
            Some(m.time_s),
            Some(format!(
                "direct search at dt: the smallest number of periods ({}) after which some \
                 admissible input sequence puts the state in the target set",
                m.steps
            )),
        ),
        _ => (None, None),
    }
}

/// summary.json of a run.
pub fn summary(e: &Experiment) -> Summary {
    let o = &e.outcome;
    let (p50, p99, max) = closed_loop::percentiles(&o.replan_us);
    let (switches, effort) = e.control_figures();
    let c = &e.config;
    // The reference of every double-integrator run: the minimum time into the target ball from
    // x0 (time-optimal control, eq. 23).
    let (reference_min_time_s, reference_min_time_method) = reference(c);
    let pendulum_model = match c.system {
        SystemKind::Pendulum => Some("centre-of-mass".to_string()),
        SystemKind::PendulumAsPrinted => Some("as-printed".to_string()),
        _ => None,
    };
    Summary {
        schema_version: SUMMARY_SCHEMA_VERSION,
        zonoreach_version: env!("CARGO_PKG_VERSION").to_string(),
        git_commit: option_env!("ZONOREACH_GIT_COMMIT").map(str::to_string),
        scenario: c.system.name().to_string(),
        policy: e.policy.to_string(),
        status: o.status,
        reached: o.status == closed_loop::Status::Reached,
        time_to_reach_s: o.time_to_reach,
        steps: o.steps,
        replans: o.replans,
        switches,
        control_effort: effort,
        replan_us: ReplanTimes { p50, p99, max },
        trajectory_sha256: e.trajectory_sha256.clone(),
        trajectory_hash_order: TRAJECTORY_HASH_ORDER.to_string(),
        grid_nodes_per_axis: e.grid_nodes,
        message: o.message.clone(),
        solver: e.solver.clone(),
        planner: e.planner,
        identify: e.identify.clone(),
        step_allocates: e.step_allocates,
        settings: c.clone(),
        reference_min_time_s,
        reference_min_time_method,
        excess_over_min_time_s: o
            .time_to_reach
            .zip(reference_min_time_s)
            .map(|(t, r)| t - r),
        pendulum_model,
        plant_seed: (!c.plant.is_nominal()).then_some(c.plant.seed),
        true_final_distance: (!c.plant.is_nominal()).then(|| {
            // A moving target: the distance from the ball where it is at the end.
            let end = e.rows.last().map_or(0.0, |r| r.t);
            let mut at_end = c.clone();
            at_end.target = c.target_at(end).unwrap_or_else(|| c.target.clone());
            experiment::target_distance(&at_end, &e.true_final_state)
        }),
        run: None,
    }
}

/// Runs `zonoreach simulate`.
///
/// # Errors
/// Bad configuration or an unwritable output directory, before any work.
pub fn run(args: &SimulateArgs) -> Result<(), Box<dyn Error>> {
    let (_, config) = args.scenario.load()?;
    let dir = args.out.prepare(&args.scenario.scenario, "simulate")?;
    let policy = PolicyChoice::parse(&args.policy)?;
    policy.check(config.system)?;
    let e = experiment::simulate_policy(&config, policy).during_run()?;
    let s = summary(&e);
    let text = write_result(&dir, &e, &s, &args.figure).during_run()?;
    if args.json {
        println!("{text}");
    } else {
        println!(
            "{}: {} in {} steps, {} replans, {}; results in {}",
            config.system.name(),
            match e.outcome.time_to_reach {
                Some(t) => format!("reached the target at {t:.2} s"),
                None => e.outcome.status.name().to_string(),
            },
            e.outcome.steps,
            e.outcome.replans,
            replan_text(&s),
            dir.describe()
        );
        if let Some(m) = &e.outcome.message {
            println!("  {m}");
        }
    }
    if e.outcome.status == closed_loop::Status::Error {
        return Err(crate::run_failed(
            e.outcome.message.unwrap_or_else(|| "the run failed".into()),
        ));
    }
    not_reached(e.outcome.status, dir.path())
}

/// The headline's replan figure: the time to make a plan, where it is made (inline, in the
/// control step, or on the planning thread, whose plans the control step only adopts).
pub fn replan_text(s: &Summary) -> String {
    match &s.planner {
        Some(p) => format!(
            "a plan takes {} (p50, planning thread; {} of {} adopted late)",
            duration(p.replan_us_p50),
            p.plans_late,
            p.plans_adopted
        ),
        None => format!("a replan takes {} (p50)", duration(s.replan_us.p50)),
    }
}

/// A duration given in µs, in the unit that reads best (µs below 1 ms, else ms).
pub fn duration(us: f64) -> String {
    if us < 1000.0 {
        format!("{us:.0} µs")
    } else {
        format!("{:.1} ms", us / 1000.0)
    }
}

/// `Err` with [`Exit::NotReached`](crate::Exit) (exit status 1) unless `status` is `reached`.
///
/// # Errors
/// The ending naming the status and where the results are.
pub fn not_reached(status: closed_loop::Status, dir: &Path) -> Result<(), Box<dyn Error>> {
    if status == closed_loop::Status::Reached {
        return Ok(());
    }
    Err(crate::not_reached_error(format!(
        "the run did not reach the target ({}); the results are in {}",
        status.name(),
        dir.display()
    )))
}
