//! `zonoreach run <scenario>`: the two-process rig. Starts `plant-sim` and `controller` (found
//! next to this binary) as children that talk over iceoryx2, supervises them, and writes the same
//! trajectory.csv, summary.json and plot.svg as `zonoreach simulate`, plus the IPC figures.
//!
//! The launcher owns its children: when one fails it stops the other; on SIGINT, SIGTERM or SIGHUP it
//! stops both (SIGINT, then SIGTERM, then SIGKILL, each after a grace period), writes what the
//! controller reported so far (complete files, written atomically) and exits non-zero. After
//! every run it removes whatever the run left in `/dev/shm` and iceoryx2's directory (a killed
//! child leaves its shared memory behind) and reports what remains (`shm_files_left`).

use crate::DuringRun;
use crate::out_dir::{OutArgs, OutDir};
use crate::simulate::{ScenarioArgs, summary, write_result};
use clap::Args;
use iceoryx2::prelude::Config;
use std::collections::HashMap;
use std::error::Error;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use zonoreach_contract::report::{PlantFigures, PlantReport, read_json};
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_contract::stats::Percentiles;
use zonoreach_lab::experiment::{self, Experiment};
use zonoreach_lab::plot::FigureArgs;
use zonoreach_runtime::closed_loop::{Outcome, Status};
use zonoreach_runtime::harness::PolicyChoice;
use zonoreach_runtime::report::{
    ControllerReport, ControllerRow, LatencyFigures, RunFigures, Summary,
};
use zonoreach_runtime::trajectory;
use zonoreach_runtime::trajectory::Row;
use zonoreach_transport::endpoint;
use zonoreach_transport::rt::RtOptions;

/// Pacing of the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// The plant waits for the command that answers each state: deterministic, bit-identical to
    /// `zonoreach simulate`.
    Lockstep,
    /// The plant advances every dt on the wall clock with absolute deadlines, holds the last
    /// command, and applies the safe command after `--max-missed` silent periods.
    Realtime,
}

/// Arguments of `zonoreach run`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  zonoreach run double-integrator\n  zonoreach run pendulum --mode realtime --replan planner\n  zonoreach run dubins --set 'x0=[-1.0,0.5,0.0]' --format png --out out/dubins-left\n  zonoreach run double-integrator --record rec/ --run-id bench1"
)]
pub struct RunArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Pacing of the plant.
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    mode: Mode,
    #[command(flatten)]
    out: OutArgs,
    /// Print summary.json to stdout in place of the headline (the file is written either way).
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    figure: FigureArgs,
    /// Run id: names the iceoryx2 services, so two rigs on one host never collide
    /// (default run-<pid>).
    #[arg(long)]
    run_id: Option<String>,
    /// How long either process waits for a silent peer once the run is under way before giving
    /// up (ms).
    #[arg(long, default_value_t = 2000,
          value_parser = clap::value_parser!(u64).range(1..=zonoreach_contract::ipc::MAX_TIMEOUT_MS))]
    timeout_ms: u64,
    /// How long either process waits to hear from its peer (ms): the plant for the controller's
    /// description, then in lockstep for its first command; the controller for the plant's
    /// description.
    #[arg(long, default_value_t = zonoreach_contract::ipc::STARTUP_TIMEOUT_MS,
          value_parser = clap::value_parser!(u64).range(1..=zonoreach_contract::ipc::MAX_TIMEOUT_MS))]
    startup_timeout_ms: u64,
    /// The policy: zonoreach, or a baseline (time-optimal, mpc, mpc-q-diag, mpc-no-terminal,
    /// mpc-tuned for the double integrator; nmpc, nmpc-tuned for the pendulum and Dubins car;
    /// nmpc-100 for the pendulum).
    #[arg(long, default_value = "zonoreach")]
    policy: String,
    /// Realtime: consecutive periods without a command after which the plant applies the safe
    /// command.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..))]
    max_missed: u32,
    /// Pin the controller to this CPU and the plant to the next one (if it exists).
    #[arg(long)]
    cpu: Option<usize>,
    /// Run both children under SCHED_FIFO at this priority (1..=99; needs privilege, else a
    /// warning). Do not combine with busy-polling on a 2-core machine (RT throttling, the book).
    #[arg(long)]
    rt_priority: Option<i32>,
    /// Lock both children's memory (mlockall).
    #[arg(long)]
    lock_memory: bool,
    /// With `--replan planner`: pin the controller's planning thread to this CPU (`--cpu` then
    /// means its control thread).
    #[arg(long)]
    planner_cpu: Option<usize>,
    /// With `--replan planner`: run the planning thread under SCHED_FIFO at this priority.
    #[arg(long)]
    planner_rt_priority: Option<i32>,
    /// Realtime: the safe command (within the input box).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    safe_u: f64,
    /// Record every message of the run (states, commands, both run descriptions) into this new
    /// directory, in iceoryx2's record format, from the plant's side (`zonoreach replay`
    /// replays it against a controller).
    #[arg(long)]
    record: Option<PathBuf>,
}

fn sibling(name: &str) -> Result<PathBuf, Box<dyn Error>> {
    let exe = std::env::current_exe()?;
    let dir = exe
        .parent()
        .ok_or("cannot locate the directory of zonoreach")?;
    let p = dir.join(name);
    if !p.is_file() {
        return Err(format!(
            "the {name} binary was not found next to the launcher (looked for {}); build the workspace with `cargo build --release`",
            p.display()
        )
        .into());
    }
    Ok(p)
}

fn signal(child: &Child, sig: i32) {
    // Our own child's pid: it is not reaped before try_wait says so.
    zonoreach_transport::rt::signal(child.id(), sig);
}

fn wait_for(child: &mut Child, grace: Duration) -> bool {
    let deadline = Instant::now() + grace;
    loop {
        if matches!(child.try_wait(), Ok(Some(_))) {
            return true;
        }
        if Instant::now() >= deadline {
            return false;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Stops a child: SIGINT, then SIGTERM, then SIGKILL, each after `grace`.
fn stop(child: &mut Child, grace: Duration) {
    if matches!(child.try_wait(), Ok(Some(_))) {
        return;
    }
    for sig in [libc::SIGINT, libc::SIGTERM] {
        signal(child, sig);
        if wait_for(child, grace) {
            return;
        }
    }
    let _ = child.kill();
    let _ = child.wait();
}

/// How a child ended, in words.
fn ended(s: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match s.signal() {
        Some(9) => "was killed (SIGKILL)".into(),
        Some(sig) => format!("was stopped by signal {sig}"),
        None => format!("exited with {s}"),
    }
}

/// ": what the child said", or nothing if it said nothing.
fn detail(stderr: String) -> String {
    if stderr.is_empty() {
        String::new()
    } else {
        format!(": {stderr}")
    }
}

/// The child's stderr as "; controller: ..." if it has exited, else "".
fn stderr_of_if_done(child: &mut Child) -> String {
    if matches!(child.try_wait(), Ok(Some(_))) {
        let e = stderr_of(child);
        if !e.is_empty() {
            return format!("; {e}");
        }
    }
    String::new()
}

fn stderr_of(child: &mut Child) -> String {
    use std::io::Read;
    let mut s = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut s);
    }
    s.trim().to_string()
}

fn experiment_from_report(
    config: &ScenarioConfig,
    policy: PolicyChoice,
    r: &ControllerReport,
) -> Experiment {
    Experiment {
        config: config.clone(),
        dim: config.system.dim(),
        outcome: Outcome {
            status: r.status,
            time_to_reach: r.time_to_reach_s,
            steps: r.steps,
            replans: r.replans,
            replan_us: r.replan_us.clone(),
            message: r.message.clone(),
        },
        rows: r.rows.iter().map(ControllerRow::row).collect(),
        frs: r.frs.clone(),
        grid_nodes: experiment::grid_nodes_for(config, policy),
        trajectory_sha256: r.trajectory_sha256.clone(),
        policy: policy.name(),
        solver: r.solver.clone(),
        planner: r.planner,
        identify: r.identify.clone(),
        true_final_state: r
            .rows
            .last()
            .map(|row| row.x[..config.system.dim()].to_vec())
            .unwrap_or_default(),
        step_allocates: r.step_allocates,
    }
}

/// Realtime: the trajectory is what the plant did (states and the commands it applied, held or
/// safe); the intermediate target, value and replan marks come from the controller's rows of
/// the same sequence number (the previous ones are carried over where the controller skipped a
/// state). Its hash is over the same byte layout as lockstep's.
fn merge_realtime(e: &mut Experiment, controller: &ControllerReport, plant: &PlantReport) {
    let by_seq: HashMap<u64, &ControllerRow> = controller.rows.iter().map(|r| (r.seq, r)).collect();
    // Before the controller's first row: the first state.
    let mut last_x_int = plant.rows.first().map_or([f64::NAN; 4], |p| p.x);
    let mut rows = Vec::with_capacity(plant.rows.len());
    for p in &plant.rows {
        let c = by_seq.get(&p.seq);
        if let Some(c) = c {
            last_x_int = c.x_int;
        }
        rows.push(Row {
            t: p.t,
            x: p.x,
            u: p.u,
            x_int: last_x_int,
            value: c.and_then(|c| c.value).unwrap_or(f64::NAN),
            replan: c.is_some_and(|c| c.replan),
            // The final row applies nothing.
            commanded: p.seq != plant.steps,
        });
    }
    e.rows = rows;
    e.outcome.steps = plant.steps;
    e.trajectory_sha256 = trajectory::sha256_hex(&trajectory::trajectory_bytes(&e.rows, e.dim));
}

/// The checked settings of a run: the scenario, the policy and the real-time options of the
/// three threads that have them.
struct Checked {
    set: Vec<String>,
    config: ScenarioConfig,
    policy: PolicyChoice,
    rt: RtOptions,
    planner_rt: RtOptions,
    plant_rt: RtOptions,
}

/// Where a run goes: the binaries, the run id and its iceoryx2 domain, the output directory and
/// the reports the children write, and the arguments both children get.
struct Rig {
    /// The run id, held exclusively until the run ends.
    _lock: zonoreach_transport::run_lock::RunLock,
    dir: OutDir,
    plant_bin: PathBuf,
    controller_bin: PathBuf,
    run_id: String,
    icfg: Config,
    mode: &'static str,
    report_path: PathBuf,
    plant_report_path: PathBuf,
    common: Vec<String>,
    /// Files of the run's domain there before it started.
    stale: Vec<PathBuf>,
}

/// What the children left: the controller's report, the plant's (if any) and the iceoryx2
/// files that remain.
struct Collected {
    report: ControllerReport,
    plant_report: Option<PlantReport>,
    left: Vec<PathBuf>,
    /// Why a child failed, when the controller reported all the same (a failed run's report:
    /// status `error`, the cause): the results so far are written, then the run fails with it.
    failure: Option<String>,
}

/// Catches SIGINT/SIGTERM/SIGHUP: the flag holds the last signal's number (0: none).
fn catch_signals() -> Result<Arc<AtomicUsize>, Box<dyn Error>> {
    let term = Arc::new(AtomicUsize::new(0));
    for sig in [
        signal_hook::consts::SIGINT,
        signal_hook::consts::SIGTERM,
        signal_hook::consts::SIGHUP,
    ] {
        signal_hook::flag::register_usize(sig, Arc::clone(&term), sig as usize)?;
    }
    Ok(term)
}

/// Loads the scenario and checks the policy and every option, before anything starts.
fn check(args: &RunArgs) -> Result<Checked, Box<dyn Error>> {
    let (set, config) = args.scenario.load()?;
    if args.mode == Mode::Realtime {
        config.check_realtime_timeout(args.timeout_ms)?;
    }
    let policy = PolicyChoice::parse(&args.policy)?;
    policy.check(config.system)?;
    if !args.safe_u.is_finite() || args.safe_u.abs() > config.model.u_max {
        return Err(format!(
            "--safe-u {:?} must be finite and within the input box [-{u:?}, {u:?}]",
            args.safe_u,
            u = config.model.u_max
        )
        .into());
    }
    let rt = RtOptions {
        cpu: args.cpu,
        priority: args.rt_priority,
        lock_memory: args.lock_memory,
    };
    rt.check()?;
    let planner_rt = RtOptions {
        cpu: args.planner_cpu,
        priority: args.planner_rt_priority,
        lock_memory: false,
    };
    planner_rt.check()?;
    let plant_cpu = args.cpu.map(|c| {
        if zonoreach_transport::rt::check_cpu(c + 1).is_ok() {
            c + 1
        } else {
            c
        }
    });
    let plant_rt = RtOptions {
        cpu: plant_cpu,
        ..rt
    };
    if args.max_missed == 0 {
        return Err("--max-missed must be at least 1".into());
    }
    if let Some(d) = &args.record {
        zonoreach_transport::recorder::check_new_dir(d)?;
    }
    Ok(Checked {
        set,
        config,
        policy,
        rt,
        planner_rt,
        plant_rt,
    })
}

/// Finds the binaries, checks that the run id is free and the output directory writable, and
/// makes the arguments both children get.
fn prepare(args: &RunArgs, set: &[String]) -> Result<Rig, Box<dyn Error>> {
    let plant_bin = sibling("plant-sim")?;
    let controller_bin = sibling("controller")?;
    let run_id = args
        .run_id
        .clone()
        .unwrap_or_else(|| format!("run-{}", std::process::id()));
    let icfg = endpoint::config(&run_id)?;
    // Taken before anything of the run is looked at: a second launcher of this id, even one
    // started at the same instant, is refused here.
    let lock = zonoreach_transport::run_lock::RunLock::take(&run_id)?;
    endpoint::cleanup_dead_nodes(&icfg);
    for role in ["plant", "controller"] {
        let state = endpoint::peer(&icfg, &format!("{role}-{run_id}"))
            .map_err(|e| format!("cannot list the iceoryx2 nodes of run '{run_id}': {e:?}"))?;
        if state == endpoint::Peer::Alive {
            return Err(format!(
                "run id '{run_id}' is in use: a live {role} of that run exists on this host; \
                 choose another --run-id or stop the other rig"
            )
            .into());
        }
    }
    // Files of the run's domain already there (a child of an earlier run of this id, killed
    // as it started, leaves some iceoryx2 does not know): not this run's to count; removed at
    // its end if no node of the domain is left then.
    let stale = endpoint::leftover_files(&icfg);
    let dir = args.out.prepare(&args.scenario.scenario, "run")?;
    let mode = match args.mode {
        Mode::Lockstep => "lockstep",
        Mode::Realtime => "realtime",
    };
    let report_path = dir.path().join(format!(".controller-report-{run_id}.json"));
    let plant_report_path = dir.path().join(format!(".plant-report-{run_id}.json"));
    // A report left by an earlier run of this id (a launcher that died) is never read as this
    // run's.
    let temporaries = [&report_path, &plant_report_path].map(|p| {
        let mut t = p.clone().into_os_string();
        t.push(".tmp");
        PathBuf::from(t)
    });
    for stale in [&report_path, &plant_report_path]
        .into_iter()
        .chain(temporaries.iter())
    {
        match std::fs::remove_file(stale) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                return Err(format!(
                    "cannot remove {}, a report left by an earlier run of '{run_id}': {e}",
                    stale.display()
                )
                .into());
            }
        }
    }
    let common = common_args(args, set, &run_id, mode);
    Ok(Rig {
        _lock: lock,
        dir,
        plant_bin,
        controller_bin,
        run_id,
        icfg,
        mode,
        report_path,
        plant_report_path,
        common,
        stale,
    })
}

/// The arguments of both children: the scenario, the run, the configuration and the timeouts.
fn common_args(args: &RunArgs, set: &[String], run_id: &str, mode: &str) -> Vec<String> {
    let mut common: Vec<String> = vec![
        args.scenario.scenario.clone(),
        "--run-id".into(),
        run_id.to_string(),
        "--mode".into(),
        mode.into(),
    ];
    if let Some(c) = &args.scenario.config {
        common.push("--config".into());
        common.push(c.display().to_string());
    }
    for s in set {
        common.push("--set".into());
        common.push(s.clone());
    }
    common.push("--timeout-ms".into());
    common.push(args.timeout_ms.to_string());
    common.push("--startup-timeout-ms".into());
    common.push(args.startup_timeout_ms.to_string());
    common
}

/// Starts a child: `bin` with the common arguments and `extra`, its stderr kept.
fn spawn(bin: &Path, common: &[String], extra: &[String]) -> Result<Child, String> {
    let mut cmd = Command::new(bin);
    // A launcher that dies at any moment, even right after the fork, takes the child with it.
    zonoreach_transport::rt::tie_to_this_process(&mut cmd);
    cmd.args(common)
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", bin.display()))
}

/// Starts the controller, then the plant (if the plant cannot start, the controller is stopped
/// and the run's domain released): (controller, plant).
fn spawn_children(
    args: &RunArgs,
    checked: &Checked,
    rig: &Rig,
) -> Result<(Child, Child), Box<dyn Error>> {
    let mut controller = spawn(
        &rig.controller_bin,
        &rig.common,
        &[
            "--report".into(),
            rig.report_path.display().to_string(),
            "--policy".into(),
            checked.policy.name().into(),
            "--quiet".into(),
        ]
        .into_iter()
        .chain(checked.rt.to_args())
        .chain(checked.planner_rt.to_planner_args())
        .collect::<Vec<_>>(),
    )?;
    let plant = match spawn(
        &rig.plant_bin,
        &rig.common,
        &[
            "--report".into(),
            rig.plant_report_path.display().to_string(),
            "--max-missed".into(),
            args.max_missed.to_string(),
            "--safe-u".into(),
            args.safe_u.to_string(),
            "--quiet".into(),
        ]
        .into_iter()
        .chain(
            args.record
                .iter()
                .flat_map(|d| ["--record".to_string(), d.display().to_string()]),
        )
        .chain(checked.plant_rt.to_args())
        .collect::<Vec<_>>(),
    ) {
        Ok(p) => p,
        Err(e) => {
            stop(&mut controller, Duration::from_millis(200));
            endpoint::release_domain(&rig.icfg);
            return Err(e.into());
        }
    };
    eprintln!(
        "zonoreach: run {} ({}): plant-sim pid {}, controller pid {}",
        rig.run_id,
        rig.mode,
        plant.id(),
        controller.id()
    );
    Ok((controller, plant))
}

/// How the supervision ended.
struct Supervised {
    /// Why a child failed, with what it said.
    failure: Option<String>,
    /// The signal that stopped both children (its name).
    interrupted: Option<&'static str>,
}

/// Supervises the children until both have ended: both must end with success; the first
/// failure stops the other, a signal stops both.
fn supervise(
    term: &AtomicUsize,
    controller: &mut Child,
    plant: &mut Child,
) -> Result<Supervised, Box<dyn Error>> {
    let grace = Duration::from_millis(500);
    let mut interrupted = None;
    let failure = loop {
        let sig = term.load(Ordering::Relaxed);
        if sig != 0 {
            interrupted = Some(match sig as i32 {
                libc::SIGINT => "SIGINT",
                libc::SIGHUP => "SIGHUP",
                _ => "SIGTERM",
            });
            stop(plant, grace);
            stop(controller, grace);
            break None;
        }
        let c = controller.try_wait()?;
        let p = plant.try_wait()?;
        match (c, p) {
            (Some(cs), Some(ps)) => {
                if cs.success() && ps.success() {
                    break None;
                }
                break Some(format!(
                    "controller {}{}; plant-sim {}{}",
                    ended(cs),
                    detail(stderr_of(controller)),
                    ended(ps),
                    detail(stderr_of(plant))
                ));
            }
            (Some(cs), None) if !cs.success() => {
                stop(plant, grace);
                break Some(format!(
                    "controller {}{}",
                    ended(cs),
                    detail(stderr_of(controller))
                ));
            }
            (None, Some(ps)) if !ps.success() => {
                // Give the controller a moment to notice and say why, then stop it (it notices
                // a dead plant within about 100 ms; 1 s leaves room on a loaded machine).
                wait_for(controller, Duration::from_millis(1000));
                let c_msg = stderr_of_if_done(controller);
                stop(controller, grace);
                break Some(format!(
                    "plant-sim {}{}{c_msg}",
                    ended(ps),
                    detail(stderr_of(plant))
                ));
            }
            _ => std::thread::sleep(Duration::from_millis(2)),
        }
    };
    Ok(Supervised {
        failure,
        interrupted,
    })
}

/// A report that is absent is a fact to report; one that is malformed is an error.
fn read<T: for<'de> serde::Deserialize<'de>>(p: &Path) -> Result<Option<T>, String> {
    if !p.exists() {
        return Ok(None);
    }
    let r = read_json(p).map_err(|e| e.to_string());
    let _ = std::fs::remove_file(p);
    r.map(Some)
}

/// After both children are gone: removes what the run left in shared memory, reads the
/// reports, passes on what the children said, and fails with the supervision's failure or
/// without a controller report.
fn collect(
    rig: &Rig,
    controller: &mut Child,
    plant: &mut Child,
    failure: Option<String>,
    interrupted: Option<&'static str>,
) -> Result<Collected, Box<dyn Error>> {
    // Both children are gone: remove whatever the run left (a killed child leaves its shared
    // memory), then look.
    endpoint::release_domain(&rig.icfg);
    if !rig.stale.is_empty() && endpoint::any_node(&rig.icfg) == Ok(false) {
        for f in &rig.stale {
            let _ = std::fs::remove_file(f);
        }
    }
    let left: Vec<PathBuf> = endpoint::leftover_files(&rig.icfg)
        .into_iter()
        .filter(|f| !rig.stale.contains(f))
        .collect();
    let report: Option<ControllerReport> = read(&rig.report_path)?;
    let plant_report: Option<PlantReport> = read(&rig.plant_report_path)?;
    // What the children said on stderr (warnings, safe-command notices), passed on.
    if failure.is_none() {
        for (who, c) in [("controller", controller), ("plant-sim", plant)] {
            let e = stderr_of(c);
            for line in e.lines() {
                // The children prefix their own messages ("plant-sim: note: ..."): once.
                if line.starts_with(&format!("{who}:")) {
                    eprintln!("{line}");
                } else {
                    eprintln!("{who}: {line}");
                }
            }
        }
    }
    if let Some(f) = failure {
        let remain = if left.is_empty() {
            String::new()
        } else {
            format!(
                "; {} iceoryx2 files of the run remain: {left:?}",
                left.len()
            )
        };
        let f = format!("{f}{remain}");
        // A failed run's controller reports what happened until the failure: its results.
        let Some(report) = report else {
            return Err(crate::run_failed(f));
        };
        return Ok(Collected {
            report,
            plant_report,
            left,
            failure: Some(f),
        });
    }
    let Some(report) = report else {
        return match interrupted {
            Some(sig) => Err(crate::run_failed(format!(
                "interrupted by {sig} before the controller reported; both processes stopped, \
                 nothing written"
            ))),
            None => Err(crate::run_failed(format!(
                "the controller wrote no report at {}",
                rig.report_path.display()
            ))),
        };
    };
    Ok(Collected {
        report,
        plant_report,
        left,
        failure: None,
    })
}

/// The run as an experiment: the controller's report, the plant's true final state and, in
/// realtime, the plant's trajectory; an interrupted run's status says so.
fn experiment_of(
    args: &RunArgs,
    checked: &Checked,
    got: &Collected,
    interrupted: Option<&'static str>,
) -> Experiment {
    let mut e = experiment_from_report(&checked.config, checked.policy, &got.report);
    if let Some(p) = got
        .plant_report
        .as_ref()
        .filter(|p| !p.true_final_state.is_empty())
    {
        e.true_final_state.clone_from(&p.true_final_state);
    }
    if args.mode == Mode::Realtime
        && let Some(p) = &got.plant_report
    {
        merge_realtime(&mut e, &got.report, p);
    }
    if let Some(f) = &got.failure
        && e.outcome.status != Status::Error
    {
        // A child failed after the controller's run ended otherwise (e.g. the plant could not
        // write its report): the run failed.
        e.outcome.status = Status::Error;
        e.outcome.message = Some(f.clone());
    }
    if interrupted.is_some() {
        e.outcome.status = Status::Interrupted;
        e.outcome.message = Some(format!(
            "interrupted by {} at t = {:.2} s",
            interrupted.unwrap_or_default(),
            e.rows.last().map_or(0.0, |r| r.t)
        ));
    }
    e
}

/// The percentiles of a sample; none of an empty one.
fn pct(xs: &[f64]) -> Option<Percentiles> {
    (!xs.is_empty()).then(|| Percentiles::of(&mut xs.to_vec()))
}

/// What the two processes add to the summary.
fn run_figures(run_id: &str, got: &Collected) -> RunFigures {
    let report = &got.report;
    let plant_report = &got.plant_report;
    RunFigures {
        mode: report.mode,
        processes: 2,
        run_id: run_id.to_string(),
        shm_files_left: got.left.len(),
        alloc: report.alloc,
        rejected_messages: report.rejected_messages,
        rejected_by_reason: report.rejected_by_reason.clone(),
        states_lost: report.states_lost,
        ipc: plant_report.as_ref().map(|p| p.ipc.clone()),
        // Tail latency of the run: replan time, non-replan step time (controller), IPC round
        // trip (plant: state publish to command receipt), and the deadlines the plant missed.
        latency_us: LatencyFigures {
            replan: pct(&report.replan_us),
            step: pct(&report.step_us),
            cycle: pct(&report.cycle_us),
        },
    }
}

/// The line `zonoreach run` prints without `--json` (and the run's message, if any).
fn print_line(
    checked: &Checked,
    rig: &Rig,
    e: &Experiment,
    s: &Summary,
    report: &ControllerReport,
) {
    use crate::simulate::{duration, replan_text};
    let ipc = s.run.as_ref().and_then(|r| r.ipc.as_ref());
    let rtt = ipc.map(|i| i.rtt_us);
    let pacing = match ipc {
        Some(i) if rig.mode == "realtime" => format!("; {}", realtime_verdict(checked, s, i)),
        _ => String::new(),
    };
    println!(
        "{} with {} (two processes, {}, run id {}): {} in {} steps, {} replans, {}; state to \
         command p50 {} p99 {} max {} (the controller's step included: replans are the \
         tail){pacing}; controller heap allocations after init: {} in {} cycles ({} from the \
         fixed pool); results in {}",
        checked.config.system.name(),
        checked.policy.name(),
        rig.mode,
        rig.run_id,
        e.outcome
            .time_to_reach
            .map_or(e.outcome.status.name().to_string(), |t| format!(
                "reached the target at {t:.2} s"
            )),
        e.outcome.steps,
        e.outcome.replans,
        replan_text(s),
        duration(rtt.map_or(f64::NAN, |r| r.p50)),
        duration(rtt.map_or(f64::NAN, |r| r.p99)),
        duration(rtt.map_or(f64::NAN, |r| r.max)),
        report.alloc.allocations_after_init,
        report.alloc.cycles_after_init,
        report.alloc.pool_allocations_after_init,
        rig.dir.describe()
    );
    if let Some(m) = &e.outcome.message {
        println!("  {m}");
    }
}

/// A realtime run's pacing in words: its late, missed and safe periods (and late plans), and
/// whether it kept time, with the likely cause and the fix when it did not.
fn realtime_verdict(checked: &Checked, s: &Summary, i: &PlantFigures) -> String {
    use crate::simulate::duration;
    let plans_late = s
        .planner
        .as_ref()
        .map_or(String::new(), |p| format!(", {} plans late", p.plans_late));
    let counts = format!(
        "{} commands late, {} periods missed, {} safe steps{plans_late}",
        i.commands_late, i.periods_missed, i.safe_steps
    );
    if i.commands_late == 0 && i.periods_missed == 0 {
        return format!("on time every period ({counts})");
    }
    let dt_us = checked.config.dt * 1e6;
    let hint = if s.planner.is_none() && s.replan_us.p99 > dt_us {
        format!(
            "a replan takes up to {} (p99) against a period of {}: use --replan planner",
            duration(s.replan_us.p99),
            duration(dt_us)
        )
    } else {
        "the machine was busy: pin the processes (--cpu, --rt-priority) or lengthen dt".into()
    };
    format!("not on time: {counts}; {hint}")
}

/// How the run ends, after its files are written: interrupted, an error, or not reached.
fn finish(
    e: &Experiment,
    dir: &Path,
    interrupted: Option<&'static str>,
    failure: Option<&str>,
) -> Result<(), Box<dyn Error>> {
    if let Some(f) = failure {
        return Err(crate::run_failed(format!(
            "{f}; the results so far are in {}",
            dir.display()
        )));
    }
    if let Some(sig) = interrupted {
        return Err(crate::run_failed(format!(
            "interrupted by {sig}: both processes stopped; the results so far are in {}",
            dir.display()
        )));
    }
    if e.outcome.status == Status::Error {
        // As `simulate`: a run that ended in an error fails, with the cause, after its files.
        return Err(crate::run_failed(format!(
            "{}; the results so far are in {}",
            e.outcome
                .message
                .as_deref()
                .unwrap_or("the run ended with an error"),
            dir.display()
        )));
    }
    crate::simulate::not_reached(e.outcome.status, dir)
}

/// Runs `zonoreach run`.
///
/// # Errors
/// Bad configuration, missing binaries, a run id in use, an unwritable output directory (all
/// before anything starts), a child process that failed (with its message), or an interruption
/// by SIGINT/SIGTERM/SIGHUP (after the children are stopped and the results so far written).
pub fn run(args: &RunArgs) -> Result<(), Box<dyn Error>> {
    // iceoryx2 warns when no config file exists; the defaults are what we want.
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    // Catch SIGINT/SIGTERM/SIGHUP from the start, so that no child is ever left behind.
    let term = catch_signals()?;
    let checked = check(args)?;
    let rig = prepare(args, &checked.set)?;
    let (mut controller, mut plant) = spawn_children(args, &checked, &rig).during_run()?;
    let Supervised {
        failure,
        interrupted,
    } = supervise(&term, &mut controller, &mut plant).during_run()?;
    let got = collect(&rig, &mut controller, &mut plant, failure, interrupted).during_run()?;
    let e = experiment_of(args, &checked, &got, interrupted);
    let mut s = summary(&e);
    s.run = Some(run_figures(&rig.run_id, &got));
    let text = write_result(&rig.dir, &e, &s, &args.figure).during_run()?;
    if args.json {
        println!("{text}");
    } else {
        print_line(&checked, &rig, &e, &s, &got.report);
    }
    finish(&e, rig.dir.path(), interrupted, got.failure.as_deref())
}
