//! `zonoreach run <scenario>`: the two-process rig. Starts `plant-sim` and `controller` (found
//! next to this binary) as children that talk over iceoryx2, supervises them, and writes the same
//! trajectory.csv, summary.json and plot.svg as `zonoreach simulate`.

use crate::simulate::{load_config, prepare_out_dir, summary, trajectory_csv, write_atomic};
use clap::Args;
use serde_json::Value;
use std::error::Error;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use zonoreach_controller::experiment::{
    Experiment, FrsSnapshot, GRID_DOUBLE_INTEGRATOR, GRID_DUBINS, GRID_PENDULUM, Row,
};
use zonoreach_controller::plot;
use zonoreach_controller::sim::{Outcome, Status};
use zonoreach_shared::scenario::{ScenarioConfig, SystemKind};

/// Pacing of the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// The plant waits for the command that answers each state: deterministic, bit-identical to
    /// `zonoreach simulate`.
    Lockstep,
    /// The plant advances on the wall clock (not in this build).
    Realtime,
}

/// Arguments of `zonoreach run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// double-integrator, pendulum, pendulum-as-printed, dubins.
    scenario: String,
    /// Pacing of the plant.
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    mode: Mode,
    /// A TOML scenario file merged over the scenario's defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override one value (repeatable), as for `simulate`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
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

/// Stops a child: SIGTERM, then SIGKILL after `grace`.
fn stop(child: &mut Child, grace: Duration) {
    if matches!(child.try_wait(), Ok(Some(_))) {
        return;
    }
    let pid = child.id().to_string();
    let _ = Command::new("kill").args(["-TERM", &pid]).status();
    let deadline = Instant::now() + grace;
    while Instant::now() < deadline {
        if matches!(child.try_wait(), Ok(Some(_))) {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = child.kill();
    let _ = child.wait();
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
    let grid_nodes = match config.system {
        SystemKind::DoubleIntegrator => GRID_DOUBLE_INTEGRATOR,
        SystemKind::Pendulum | SystemKind::PendulumAsPrinted => GRID_PENDULUM,
        SystemKind::Dubins => GRID_DUBINS,
    };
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
    })
}

/// Runs `zonoreach run`.
///
/// # Errors
/// Bad configuration, missing binaries, an unwritable output directory (before anything
/// starts), or a child process that failed (with its message).
pub fn run(args: &RunArgs) -> Result<(), Box<dyn Error>> {
    if args.mode == Mode::Realtime {
        return Err(
            "--mode realtime is not available in this build yet; use --mode lockstep".into(),
        );
    }
    let config = load_config(&args.scenario, args.config.as_deref(), &args.set)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&args.scenario));
    let plant_bin = sibling("plant-sim")?;
    let controller_bin = sibling("controller")?;
    let run_id = args
        .run_id
        .clone()
        .unwrap_or_else(|| format!("run-{}", std::process::id()));
    zonoreach_shared::ipc::service_names(&run_id)?;
    prepare_out_dir(&dir)?;
    let report_path = dir.join(format!(".controller-report-{run_id}.json"));
    let mut common: Vec<String> = vec![args.scenario.clone(), "--run-id".into(), run_id.clone()];
    if let Some(c) = &args.config {
        common.push("--config".into());
        common.push(c.display().to_string());
    }
    for s in &args.set {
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
        &["--report".into(), report_path.display().to_string()],
    )?;
    let mut plant = match spawn(&plant_bin, &[]) {
        Ok(p) => p,
        Err(e) => {
            stop(&mut controller, Duration::from_millis(200));
            return Err(e.into());
        }
    };
    // Supervise: both must end with success; the first failure stops the other.
    let grace = Duration::from_millis(500);
    let failure = loop {
        let c = controller.try_wait()?;
        let p = plant.try_wait()?;
        match (c, p) {
            (Some(cs), Some(ps)) => {
                if cs.success() && ps.success() {
                    break None;
                }
                break Some(format!(
                    "controller {cs}: {}; plant-sim {ps}: {}",
                    stderr_of(&mut controller),
                    stderr_of(&mut plant)
                ));
            }
            (Some(cs), None) if !cs.success() => {
                stop(&mut plant, grace);
                break Some(format!(
                    "controller failed ({cs}): {}",
                    stderr_of(&mut controller)
                ));
            }
            (None, Some(ps)) if !ps.success() => {
                stop(&mut controller, grace);
                break Some(format!(
                    "plant-sim failed ({ps}): {}",
                    stderr_of(&mut plant)
                ));
            }
            _ => std::thread::sleep(Duration::from_millis(2)),
        }
    };
    if let Some(f) = failure {
        let _ = std::fs::remove_file(&report_path);
        return Err(f.into());
    }
    let text = std::fs::read_to_string(&report_path)
        .map_err(|e| format!("controller report {}: {e}", report_path.display()))?;
    let _ = std::fs::remove_file(&report_path);
    let report: Value = serde_json::from_str(&text)?;
    let e = experiment_from_report(&config, &report)?;
    let mut s = summary(&e, "zonoreach");
    s["mode"] = "lockstep".into();
    s["processes"] = 2.into();
    s["run_id"] = run_id.clone().into();
    for k in [
        "allocations_after_init",
        "cycles_after_init",
        "rejected_messages",
    ] {
        s[k] = report[k].clone();
    }
    write_atomic(&dir, "trajectory.csv", trajectory_csv(&e).as_bytes())?;
    write_atomic(&dir, "plot.svg", plot::render(&e).as_bytes())?;
    let text = serde_json::to_string_pretty(&s)?;
    write_atomic(&dir, "summary.json", format!("{text}\n").as_bytes())?;
    if args.json {
        println!("{text}");
    } else {
        println!(
            "{} (two processes, lockstep, run id {run_id}): {} in {} steps, {} replans; \
             controller allocations after init: {} in {} cycles; results in {}",
            config.system.name(),
            e.outcome
                .time_to_reach
                .map_or(e.outcome.status.name().to_string(), |t| format!(
                    "reached the target at {t:.2} s"
                )),
            e.outcome.steps,
            e.outcome.replans,
            s["allocations_after_init"],
            s["cycles_after_init"],
            dir.display()
        );
        if let Some(m) = &e.outcome.message {
            println!("  {m}");
        }
    }
    Ok(())
}
