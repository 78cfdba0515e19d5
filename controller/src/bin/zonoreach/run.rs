//! `zonoreach run <scenario>`: the two-process rig. Starts `plant-sim` and `controller` (found
//! next to this binary) as children that talk over iceoryx2, supervises them, and writes the same
//! trajectory.csv, summary.json and plot.svg as `zonoreach simulate`, plus the IPC figures.
//!
//! The launcher owns its children: when one fails it stops the other; on SIGINT or SIGTERM it
//! stops both (SIGINT, then SIGTERM, then SIGKILL, each after a grace period), writes what the
//! controller reported so far (complete files, written atomically) and exits non-zero. After
//! every run it removes whatever the run left in `/dev/shm` and iceoryx2's directory (a killed
//! child leaves its shared memory behind) and reports what remains (`shm_files_left`).

use crate::simulate::{ScenarioArgs, prepare_out_dir, summary, trajectory_csv, write_atomic};
use clap::Args;
use serde_json::Value;
use std::error::Error;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use zonoreach_controller::experiment::{self, Experiment, FrsSnapshot, Row};
use zonoreach_controller::harness::PolicyChoice;
use zonoreach_controller::plot;
use zonoreach_controller::sim::{Outcome, Status};
use zonoreach_shared::scenario::ScenarioConfig;
use zonoreach_shared::stats::Percentiles;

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
pub struct RunArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Pacing of the plant.
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    mode: Mode,
    /// Output directory (default out/<scenario>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also print summary.json to stdout.
    #[arg(long)]
    json: bool,
    /// Run id: names the iceoryx2 services, so two rigs on one host never collide
    /// (default run-<pid>).
    #[arg(long)]
    run_id: Option<String>,
    /// How long either process waits for its peer before giving up (ms).
    #[arg(long, default_value_t = 2000)]
    timeout_ms: u64,
    /// The policy: zonoreach, or a baseline (time-optimal, mpc, mpc-q-diag, mpc-no-terminal for
    /// the double integrator; nmpc for the pendulum and Dubins car; nmpc-100 for the pendulum).
    #[arg(long, default_value = "zonoreach")]
    policy: String,
    /// Realtime: consecutive periods without a command after which the plant applies the safe
    /// command.
    #[arg(long, default_value_t = 10)]
    max_missed: u32,
    /// Pin the controller to this CPU and the plant to the next one (if it exists).
    #[arg(long)]
    cpu: Option<usize>,
    /// Run both children under SCHED_FIFO at this priority (1..=99; needs privilege, else a
    /// warning). Do not combine with busy-polling on a 2-core machine (RT throttling, README).
    #[arg(long)]
    rt_priority: Option<i32>,
    /// Lock both children's memory (mlockall).
    #[arg(long)]
    lock_memory: bool,
    /// Realtime: the safe command (within the input box).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    safe_u: f64,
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
    if let Ok(pid) = libc::pid_t::try_from(child.id()) {
        // SAFETY: kill(2) on our own child's pid; it is not reaped before try_wait says so.
        unsafe { libc::kill(pid, sig) };
    }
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
    r: &Value,
) -> Result<Experiment, Box<dyn Error>> {
    let dim = config.system.dim();
    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let arr = |v: &Value| {
        let mut a = [0.0; 4];
        if let Some(xs) = v.as_array() {
            for (slot, x) in a.iter_mut().zip(xs) {
                *slot = f(x);
            }
        }
        a
    };
    let rows = r["rows"]
        .as_array()
        .ok_or("controller report has no rows")?
        .iter()
        .map(|row| Row {
            t: f(&row["t"]),
            x: arr(&row["x"]),
            u: f(&row["u"]),
            x_int: arr(&row["x_int"]),
            value: f(&row["value"]),
            replan: row["replan"].as_bool().unwrap_or(false),
            commanded: row["commanded"].as_bool().unwrap_or(false),
        })
        .collect();
    let frs = r["frs"]
        .as_array()
        .map(|v| {
            v.iter()
                .map(|s| FrsSnapshot {
                    t: f(&s["t"]),
                    polygon: s["polygon"]
                        .as_array()
                        .map(|p| p.iter().map(|q| [f(&q[0]), f(&q[1])]).collect())
                        .unwrap_or_default(),
                })
                .collect()
        })
        .unwrap_or_default();
    let status = match r["status"].as_str() {
        Some("reached") => Status::Reached,
        Some("unreachable") => Status::Unreachable,
        Some("time_limit") => Status::TimeLimit,
        _ => Status::Error,
    };
    let outcome = Outcome {
        status,
        time_to_reach: r["time_to_reach_s"].as_f64(),
        steps: r["steps"].as_u64().unwrap_or(0),
        replans: r["replans"].as_u64().unwrap_or(0) as usize,
        replan_us: r["replan_us"]
            .as_array()
            .map(|v| v.iter().map(f).collect())
            .unwrap_or_default(),
        message: r["message"].as_str().map(str::to_string),
    };
    let grid_nodes = experiment::grid_nodes(config.system);
    Ok(Experiment {
        config: config.clone(),
        dim,
        outcome,
        rows,
        frs,
        grid_nodes,
        trajectory_sha256: r["trajectory_sha256"]
            .as_str()
            .unwrap_or_default()
            .to_string(),
        policy: policy.name(),
        solver_stats: None,
        solves: Vec::new(),
        step_allocates: r["step_allocates"].as_bool().unwrap_or(false),
    })
}

/// Realtime: the trajectory is what the plant did (states and the commands it applied, held or
/// safe); the intermediate target, value and replan marks come from the controller's rows of
/// the same sequence number (the previous ones are carried over where the controller skipped a
/// state).
fn merge_realtime(e: &mut Experiment, controller: &Value, plant: &Value) {
    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let mut by_seq = std::collections::HashMap::new();
    if let Some(rows) = controller["rows"].as_array() {
        for r in rows {
            if let Some(k) = r["seq"].as_u64() {
                by_seq.insert(k, r);
            }
        }
    }
    let Some(prows) = plant["rows"].as_array() else {
        return;
    };
    let mut last_x_int = [f64::NAN; 4];
    let mut rows = Vec::with_capacity(prows.len());
    for p in prows {
        let mut x = [0.0; 4];
        if let Some(xs) = p["x"].as_array() {
            for (slot, v) in x.iter_mut().zip(xs) {
                *slot = f(v);
            }
        }
        if last_x_int[0].is_nan() {
            last_x_int = x;
        }
        let c = p["seq"].as_u64().and_then(|k| by_seq.get(&k));
        if let Some(xi) = c.and_then(|c| c["x_int"].as_array()) {
            for (slot, v) in last_x_int.iter_mut().zip(xi) {
                *slot = f(v);
            }
        }
        rows.push(Row {
            t: f(&p["t"]),
            x,
            u: f(&p["u"]),
            x_int: last_x_int,
            value: c.map_or(f64::NAN, |c| f(&c["value"])),
            replan: c.is_some_and(|c| c["replan"].as_bool().unwrap_or(false)),
            // The final row applies nothing.
            commanded: p["seq"].as_u64() != plant["steps"].as_u64(),
        });
    }
    e.rows = rows;
    e.outcome.steps = plant["steps"].as_u64().unwrap_or(e.outcome.steps);
    use sha2::{Digest, Sha256};
    e.trajectory_sha256 = Sha256::digest(trajectory_csv(e).as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
}

/// Runs `zonoreach run`.
///
/// # Errors
/// Bad configuration, missing binaries, a run id in use, an unwritable output directory (all
/// before anything starts), a child process that failed (with its message), or an interruption
/// by SIGINT/SIGTERM (after the children are stopped and the results so far written).
#[allow(clippy::too_many_lines)]
pub fn run(args: &RunArgs) -> Result<(), Box<dyn Error>> {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use zonoreach_shared::ipc::endpoint;

    // iceoryx2 warns when no config file exists; the defaults are what we want.
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    // Catch SIGINT/SIGTERM from the start, so that no child is ever left behind.
    let term = Arc::new(AtomicUsize::new(0));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_usize(sig, Arc::clone(&term), sig as usize)?;
    }
    let (set, config) = args.scenario.load()?;
    let policy = PolicyChoice::parse(&args.policy)?;
    policy.check(config.system)?;
    if !args.safe_u.is_finite() || args.safe_u.abs() > config.model.u_max {
        return Err(format!(
            "--safe-u {} must be finite and within the input box [-{u}, {u}]",
            args.safe_u,
            u = config.model.u_max
        )
        .into());
    }
    let rt = zonoreach_shared::rt::RtOptions {
        cpu: args.cpu,
        priority: args.rt_priority,
        lock_memory: args.lock_memory,
    };
    rt.check()?;
    let plant_cpu = args.cpu.map(|c| {
        if zonoreach_shared::rt::check_cpu(c + 1).is_ok() {
            c + 1
        } else {
            c
        }
    });
    let plant_rt = zonoreach_shared::rt::RtOptions {
        cpu: plant_cpu,
        ..rt
    };
    if args.max_missed == 0 {
        return Err("--max-missed must be at least 1".into());
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&args.scenario.scenario));
    let plant_bin = sibling("plant-sim")?;
    let controller_bin = sibling("controller")?;
    let run_id = args
        .run_id
        .clone()
        .unwrap_or_else(|| format!("run-{}", std::process::id()));
    let icfg = endpoint::config(&run_id)?;
    endpoint::cleanup_dead_nodes(&icfg);
    for role in ["plant", "controller"] {
        if endpoint::peer(&icfg, &format!("{role}-{run_id}")) == endpoint::Peer::Alive {
            return Err(format!(
                "run id '{run_id}' is in use: a live {role} of that run exists on this host; \
                 choose another --run-id or stop the other rig"
            )
            .into());
        }
    }
    prepare_out_dir(&dir)?;
    let mode = match args.mode {
        Mode::Lockstep => "lockstep",
        Mode::Realtime => "realtime",
    };
    let report_path = dir.join(format!(".controller-report-{run_id}.json"));
    let plant_report_path = dir.join(format!(".plant-report-{run_id}.json"));
    let mut common: Vec<String> = vec![
        args.scenario.scenario.clone(),
        "--run-id".into(),
        run_id.clone(),
        "--mode".into(),
        mode.into(),
    ];
    if let Some(c) = &args.scenario.config {
        common.push("--config".into());
        common.push(c.display().to_string());
    }
    for s in &set {
        common.push("--set".into());
        common.push(s.clone());
    }
    common.push("--timeout-ms".into());
    common.push(args.timeout_ms.to_string());

    let spawn = |bin: &Path, extra: &[String]| {
        Command::new(bin)
            .args(&common)
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", bin.display()))
    };
    let mut controller = spawn(
        &controller_bin,
        &[
            "--report".into(),
            report_path.display().to_string(),
            "--policy".into(),
            policy.name().into(),
        ]
        .into_iter()
        .chain(rt.to_args())
        .collect::<Vec<_>>(),
    )?;
    let mut plant = match spawn(
        &plant_bin,
        &[
            "--report".into(),
            plant_report_path.display().to_string(),
            "--max-missed".into(),
            args.max_missed.to_string(),
            "--safe-u".into(),
            args.safe_u.to_string(),
        ]
        .into_iter()
        .chain(plant_rt.to_args())
        .collect::<Vec<_>>(),
    ) {
        Ok(p) => p,
        Err(e) => {
            stop(&mut controller, Duration::from_millis(200));
            endpoint::release_domain(&icfg);
            return Err(e.into());
        }
    };
    eprintln!(
        "zonoreach: run {run_id} ({mode}): plant-sim pid {}, controller pid {}",
        plant.id(),
        controller.id()
    );
    // Supervise: both must end with success; the first failure stops the other.
    let grace = Duration::from_millis(500);
    let mut interrupted = None;
    let failure = loop {
        let sig = term.load(Ordering::Relaxed);
        if sig != 0 {
            interrupted = Some(if sig == libc::SIGINT as usize {
                "SIGINT"
            } else {
                "SIGTERM"
            });
            stop(&mut plant, grace);
            stop(&mut controller, grace);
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
                    "controller {}: {}; plant-sim {}: {}",
                    ended(cs),
                    stderr_of(&mut controller),
                    ended(ps),
                    stderr_of(&mut plant)
                ));
            }
            (Some(cs), None) if !cs.success() => {
                stop(&mut plant, grace);
                break Some(format!(
                    "controller {}: {}",
                    ended(cs),
                    stderr_of(&mut controller)
                ));
            }
            (None, Some(ps)) if !ps.success() => {
                // Give the controller a moment to notice and say why, then stop it.
                wait_for(&mut controller, Duration::from_millis(300));
                let c_msg = stderr_of_if_done(&mut controller);
                stop(&mut controller, grace);
                break Some(format!(
                    "plant-sim {}: {}{c_msg}",
                    ended(ps),
                    stderr_of(&mut plant)
                ));
            }
            _ => std::thread::sleep(Duration::from_millis(2)),
        }
    };
    // Both children are gone: remove whatever the run left (a killed child leaves its shared
    // memory), then look.
    endpoint::release_domain(&icfg);
    let left = endpoint::leftover_files(&icfg);
    let read = |p: &Path| -> Option<Value> {
        let text = std::fs::read_to_string(p).ok()?;
        let _ = std::fs::remove_file(p);
        serde_json::from_str(&text).ok()
    };
    let report = read(&report_path);
    let plant_report = read(&plant_report_path);
    // What the children said on stderr (warnings, safe-command notices), passed on.
    if failure.is_none() {
        for (who, c) in [("controller", &mut controller), ("plant-sim", &mut plant)] {
            let e = stderr_of(c);
            if !e.is_empty() {
                eprintln!("{who}: {e}");
            }
        }
    }
    if let Some(f) = failure {
        let left = if left.is_empty() {
            String::new()
        } else {
            format!(
                "; {} iceoryx2 files of the run remain: {left:?}",
                left.len()
            )
        };
        return Err(format!("{f}{left}").into());
    }
    let Some(report) = report else {
        return match interrupted {
            Some(sig) => Err(format!(
                "interrupted by {sig} before the controller reported; both processes stopped, \
                 nothing written"
            )
            .into()),
            None => Err(format!(
                "the controller wrote no report at {}",
                report_path.display()
            )
            .into()),
        };
    };
    let mut e = experiment_from_report(&config, policy, &report)?;
    if args.mode == Mode::Realtime
        && let Some(p) = &plant_report
    {
        merge_realtime(&mut e, &report, p);
    }
    if interrupted.is_some() {
        e.outcome.message = Some(format!(
            "interrupted by {} at t = {:.2} s",
            interrupted.unwrap_or_default(),
            e.rows.last().map_or(0.0, |r| r.t)
        ));
    }
    let mut s = summary(&e);
    s["solver"] = report["solver"].clone();
    if interrupted.is_some() {
        s["status"] = "interrupted".into();
    }
    s["mode"] = mode.into();
    s["processes"] = 2.into();
    s["run_id"] = run_id.clone().into();
    s["shm_files_left"] = left.len().into();
    if args.mode == Mode::Realtime {
        s["trajectory_hash_order"] =
            "sha256 of trajectory.csv (realtime runs depend on timing)".into();
    }
    for k in [
        "allocations_after_init",
        "pool_allocations_after_init",
        "pool_fallbacks_after_init",
        "pool_high_water",
        "pool_capacity",
        "liveness_checks_after_init",
        "liveness_check_allocations",
        "cycles_after_init",
        "rejected_messages",
        "rejected_by_reason",
    ] {
        s[k] = report[k].clone();
    }
    if let Some(p) = &plant_report {
        let mut ipc = serde_json::Map::new();
        for k in [
            "rtt_us",
            "commands_on_time",
            "commands_late",
            "periods_missed",
            "holds_received",
            "safe_command",
            "max_missed",
            "safe_steps",
            "first_safe_t",
            "safe_episodes",
            "deadline_overruns",
            "rejected_commands",
        ] {
            ipc.insert(k.into(), p[k].clone());
        }
        s["ipc"] = Value::Object(ipc);
    }
    // Tail latency of the run: replan time, non-replan step time (controller), IPC round trip
    // (plant: state publish to command receipt), and the deadlines the plant missed.
    let pct = |v: &Value| -> Value {
        let mut xs: Vec<f64> = v
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default();
        if xs.is_empty() {
            return Value::Null;
        }
        serde_json::to_value(Percentiles::of(&mut xs)).unwrap_or(Value::Null)
    };
    s["latency_us"] = serde_json::json!({
        "replan": pct(&report["replan_us"]),
        "step": pct(&report["step_us"]),
        "ipc_round_trip": plant_report.as_ref().map_or(Value::Null, |p| p["rtt_us"].clone()),
    });
    s["missed_deadlines"] = plant_report
        .as_ref()
        .map_or(Value::Null, |p| p["periods_missed"].clone());
    write_atomic(&dir, "trajectory.csv", trajectory_csv(&e).as_bytes())?;
    write_atomic(&dir, "plot.svg", plot::render(&e).as_bytes())?;
    let text = serde_json::to_string_pretty(&s)?;
    write_atomic(&dir, "summary.json", format!("{text}\n").as_bytes())?;
    if args.json {
        println!("{text}");
    } else {
        let rtt = &s["ipc"]["rtt_us"];
        println!(
            "{} with {} (two processes, {mode}, run id {run_id}): {} in {} steps, {} replans; \
             round trip p50 {:.0} us p99 {:.0} us max {:.0} us; late {} missed {} safe {}; \
             controller heap allocations after init: {} in {} cycles ({} from the fixed pool); \
             results in {}",
            config.system.name(),
            policy.name(),
            e.outcome
                .time_to_reach
                .map_or(e.outcome.status.name().to_string(), |t| format!(
                    "reached the target at {t:.2} s"
                )),
            e.outcome.steps,
            e.outcome.replans,
            rtt["p50"].as_f64().unwrap_or(f64::NAN),
            rtt["p99"].as_f64().unwrap_or(f64::NAN),
            rtt["max"].as_f64().unwrap_or(f64::NAN),
            s["ipc"]["commands_late"],
            s["ipc"]["periods_missed"],
            s["ipc"]["safe_steps"],
            s["allocations_after_init"],
            s["cycles_after_init"],
            s["pool_allocations_after_init"],
            dir.display()
        );
        if let Some(m) = &e.outcome.message {
            println!("  {m}");
        }
    }
    if let Some(sig) = interrupted {
        return Err(format!(
            "interrupted by {sig}: both processes stopped; the results so far are in {}",
            dir.display()
        )
        .into());
    }
    Ok(())
}
