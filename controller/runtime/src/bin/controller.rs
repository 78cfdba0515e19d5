//! `controller`: the controller process. Receives the plant state on `zonoreach/<run-id>/state`,
//! runs the same policy code as `zonoreach simulate`, publishes the command on
//! `zonoreach/<run-id>/command`, and at the end writes a JSON report (trajectory, outcome,
//! allocation count) for the launcher.
//!
//! ```text
//! controller <scenario> --run-id ID --report FILE [--mode lockstep|realtime] [--config FILE]
//!            [--set KEY=VALUE]... [--timeout-ms 2000] [--startup-timeout-ms 30000]
//!            [--policy NAME] [--cpu N]
//!            [--rt-priority P] [--lock-memory] [--planner-cpu N] [--planner-rt-priority P]
//!            [--record DIR]
//! ```
//!
//! `--record DIR` records the run (both message streams and both run descriptions, in
//! iceoryx2's record format) from a recorder of its own: this binary started again as a child
//! process (`controller --recorder RUN_ID DIR`, a third subscriber with its own node), so that
//! nothing of the recording runs on the controller's threads or allocates in its process.

use core::time::Duration;
use iceoryx2::prelude::*;
use std::process::ExitCode;
use zonoreach_contract::ipc::{self, Mode};
use zonoreach_contract::report::write_json;
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_contract::with_model;
use zonoreach_core::Vector;
use zonoreach_runtime::alloc::{AllocCounts, PoolAlloc};
use zonoreach_runtime::harness::{self, Feedback, PlanningMode, PolicyChoice};
use zonoreach_runtime::node::{self, Allocator, IpcPlant, Liveness};
use zonoreach_runtime::report::ControllerReport;
use zonoreach_transport::endpoint;

/// Counting allocator with a fixed pool of 256 blocks of 64 bytes (16 KiB, static) for the
/// small blocks iceoryx2 allocates per loan; see `zonoreach_runtime::alloc`.
#[global_allocator]
static ALLOC: PoolAlloc<64, 4> = PoolAlloc::new();

struct Args {
    scenario: String,
    run_id: String,
    report: String,
    mode: Mode,
    config: Option<String>,
    set: Vec<String>,
    timeout: Duration,
    startup_timeout: Duration,
    rt: zonoreach_transport::rt::RtOptions,
    planner_rt: zonoreach_transport::rt::RtOptions,
    policy: PolicyChoice,
    record: Option<std::path::PathBuf>,
    /// No start line and no result line (the launcher reports the run itself).
    quiet: bool,
}

const USAGE: &str = "usage: controller <scenario> --run-id ID --report FILE \
                     [--mode lockstep|realtime] [--config FILE] [--set KEY=VALUE]... \
                     [--timeout-ms MS] [--startup-timeout-ms MS] [--cpu N] [--rt-priority P] [--lock-memory] [--policy NAME] \
                     [--planner-cpu N] [--planner-rt-priority P] [--record DIR]";

const HELP: &str = "controller: the ZonoReach controller process. It waits for a plant on the\n\
run's iceoryx2 services (zonoreach/<run-id>/...), runs the scenario's policy against it and\n\
writes a JSON report at the end.

usage: controller <scenario> --run-id ID --report FILE [options]

  <scenario>                  double-integrator, pendulum, pendulum-as-printed, dubins,
                              quad-integrator, double-integrator-chase, dubins-chase
  --run-id ID                 names the run's services; the plant must use the same id
  --report FILE               the JSON report written at the end
  --mode lockstep|realtime    lockstep (default): one command per state, deterministic
  --config FILE               a scenario file merged over the preset
  --set KEY=VALUE             override one setting (repeatable), e.g. zonoreach.k=60
  --policy NAME               zonoreach (default) or a baseline (time-optimal, mpc, nmpc, ...)
  --timeout-ms MS             silence from the plant that ends the run (default 2000)
  --startup-timeout-ms MS     how long to wait for the plant to appear (default 30000)
  --cpu N, --rt-priority P, --lock-memory
                              pin the control thread, SCHED_FIFO, mlockall
  --planner-cpu N, --planner-rt-priority P
                              the same for the planning thread (schedule.replan = planner)
  --record DIR                record the run in iceoryx2's record format
  --quiet                     no start and result lines on stderr
  -h, --help                  this text

example, in two terminals (either first):
  controller double-integrator --run-id demo --report /tmp/demo.json
  plant-sim double-integrator --run-id demo
";

fn parse_args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut a = Args {
        scenario: String::new(),
        run_id: String::new(),
        report: String::new(),
        mode: Mode::Lockstep,
        config: None,
        set: Vec::new(),
        timeout: Duration::from_millis(2000),
        startup_timeout: Duration::from_millis(ipc::STARTUP_TIMEOUT_MS),
        rt: zonoreach_transport::rt::RtOptions::default(),
        planner_rt: zonoreach_transport::rt::RtOptions::default(),
        policy: PolicyChoice::ZonoReach,
        record: None,
        quiet: false,
    };
    let mut seen = std::collections::HashSet::new();
    while let Some(arg) = it.next() {
        // Every option but --set once: a second value would silently win.
        if arg.starts_with("--") && arg != "--set" && !seen.insert(arg.clone()) {
            return Err(format!("{arg} is given twice; give it once"));
        }
        if a.rt
            .parse_arg(&arg, &mut || it.next())
            .map_err(|e| e.to_string())?
        {
            continue;
        }
        let mut val = |name: &str| it.next().ok_or_else(|| format!("{name} needs a value"));
        match arg.as_str() {
            "--run-id" => a.run_id = val("--run-id")?,
            "--report" => a.report = val("--report")?,
            "--record" => a.record = Some(val("--record")?.into()),
            "--quiet" => a.quiet = true,
            "--config" => a.config = Some(val("--config")?),
            "--set" => a.set.push(val("--set")?),
            "--timeout-ms" => {
                a.timeout = ipc::parse_timeout_ms("--timeout-ms", &val("--timeout-ms")?)
                    .map_err(|e| e.to_string())?;
            }
            "--startup-timeout-ms" => {
                let v = val("--startup-timeout-ms")?;
                a.startup_timeout =
                    ipc::parse_timeout_ms("--startup-timeout-ms", &v).map_err(|e| e.to_string())?;
            }
            "--policy" => {
                a.policy = PolicyChoice::parse(&val("--policy")?).map_err(|e| e.to_string())?
            }
            "--planner-cpu" => {
                let v = val("--planner-cpu")?;
                a.planner_rt.cpu = Some(
                    v.parse()
                        .map_err(|_| format!("--planner-cpu {v}: give a CPU index"))?,
                );
            }
            "--planner-rt-priority" => {
                let v = val("--planner-rt-priority")?;
                a.planner_rt.priority = Some(
                    v.parse()
                        .map_err(|_| format!("--planner-rt-priority {v}: give a number"))?,
                );
            }
            "--mode" => a.mode = Mode::parse(&val("--mode")?).map_err(|e| e.to_string())?,
            s if s.starts_with('-') => {
                return Err(format!(
                    "unknown option {s}; {USAGE} (--help explains each)"
                ));
            }
            s => a.scenario = s.to_string(),
        }
    }
    if a.scenario.is_empty() || a.run_id.is_empty() || a.report.is_empty() {
        return Err(USAGE.into());
    }
    Ok(a)
}

fn counts() -> AllocCounts {
    ALLOC.counts()
}

fn activate() {
    ALLOC.activate();
}

/// The run: the port onto the plant, then the one closed loop over it.
fn serve<V: Vector>(
    policy: &mut dyn Feedback<V>,
    cfg: &ScenarioConfig,
    args: &Args,
    node: &Node<ipc::Transport>,
    icfg: &Config,
) -> Result<ControllerReport, String> {
    let liveness = Liveness::default();
    let mut port = IpcPlant::open(
        node,
        icfg,
        &args.run_id,
        cfg,
        args.mode,
        ipc::Timeouts {
            startup: args.startup_timeout,
            silence: args.timeout,
        },
        &liveness,
        counts,
    )
    .map_err(|e| e.to_string())?;
    let alloc = Allocator {
        counts,
        activate,
        capacity: ALLOC.capacity(),
        thread_counts: zonoreach_runtime::alloc::thread_counts,
    };
    node::run(policy, &mut port, cfg, alloc).map_err(|e| e.message(&args.scenario, &args.run_id))
}

/// The recorder child of `--record`: started, and waited for until it is subscribed; stopped
/// by [`RecorderChild::stop`], or when dropped (an early error), never left running.
struct RecorderChild(Option<std::process::Child>);

/// How long the recorder may take to drain, close its files and exit after SIGTERM.
const RECORDER_GRACE: Duration = Duration::from_secs(5);

impl RecorderChild {
    /// Starts `controller --recorder RUN_ID DIR` and waits (at most 10 s) for its "ready".
    fn start(run_id: &str, dir: &std::path::Path) -> Result<Self, String> {
        use std::io::BufRead;
        let exe = std::env::current_exe()
            .map_err(|e| format!("--record: cannot find this binary to start the recorder: {e}"))?;
        let mut child = std::process::Command::new(exe)
            .arg("--recorder")
            .arg(run_id)
            .arg(dir)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .map_err(|e| format!("--record: cannot start the recorder: {e}"))?;
        let out = child.stdout.take();
        let mut me = Self(Some(child));
        let Some(out) = out else {
            return Err("--record: the recorder has no stdout".into());
        };
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut line = String::new();
            let _ = std::io::BufReader::new(out).read_line(&mut line);
            let _ = tx.send(line);
        });
        match rx.recv_timeout(Duration::from_secs(10)) {
            Ok(l) if l.trim() == "ready" => Ok(me),
            _ => {
                let status = me.end();
                Err(format!(
                    "--record: the recorder did not start ({}; its error is above)",
                    status.map_or("still running, killed".to_string(), |s| s.to_string())
                ))
            }
        }
    }

    /// SIGTERM (it drains what is queued, closes its files and exits), then a wait of at most
    /// [`RECORDER_GRACE`], then SIGKILL. Its exit status, if it exited by itself.
    fn end(&mut self) -> Option<std::process::ExitStatus> {
        let mut child = self.0.take()?;
        zonoreach_transport::rt::signal(child.id(), libc::SIGTERM);
        let deadline = std::time::Instant::now() + RECORDER_GRACE;
        loop {
            if let Ok(Some(status)) = child.try_wait() {
                return Some(status);
            }
            if std::time::Instant::now() > deadline {
                let _ = child.kill();
                let _ = child.wait();
                return None;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Ends the recording and says whether it is complete.
    fn stop(mut self) -> Result<(), String> {
        match self.end() {
            Some(status) if status.success() => Ok(()),
            Some(status) => Err(format!(
                "--record: the recorder failed ({status}); its error is above"
            )),
            None => Err(format!(
                "--record: the recorder did not end within {} s of SIGTERM; killed, its \
                 files may be incomplete",
                RECORDER_GRACE.as_secs()
            )),
        }
    }
}

impl Drop for RecorderChild {
    fn drop(&mut self) {
        self.end();
    }
}

/// `controller --recorder RUN_ID DIR`: the recorder child of `--record`.
fn recorder_main(run_id: &str, dir: &std::path::Path) -> ExitCode {
    use std::io::Write;
    let _ = zonoreach_transport::rt::die_with_parent();
    let r = zonoreach_transport::recorder::record_run(run_id, dir, || {
        println!("ready");
        let _ = std::io::stdout().flush();
    });
    let cfg = endpoint::config(run_id);
    if let Ok(cfg) = &cfg {
        endpoint::release_domain(cfg);
    }
    match r {
        Ok(s) => {
            eprintln!(
                "controller: recorded {} states, {} commands and {} + {} run descriptions into {}{}",
                s.records[0],
                s.records[1],
                s.records[2],
                s.records[3],
                dir.display(),
                if s.states_missed + s.commands_missed > 0 {
                    format!(
                        "; INCOMPLETE: the recorder missed {} states and {} commands (its queue \
                         overflowed)",
                        s.states_missed, s.commands_missed
                    )
                } else {
                    String::new()
                }
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("controller --recorder: error: {e}");
            ExitCode::from(2)
        }
    }
}

fn main() -> ExitCode {
    // iceoryx2 warns when no config file exists; the defaults are what we want.
    set_log_level(LogLevel::Error);
    let argv: Vec<String> = std::env::args().collect();
    if argv.get(1).map(String::as_str) == Some("--recorder") {
        return match (argv.get(2), argv.get(3)) {
            (Some(id), Some(dir)) => recorder_main(id, std::path::Path::new(dir)),
            _ => {
                eprintln!("usage: controller --recorder RUN_ID DIR");
                ExitCode::from(2)
            }
        };
    }
    if argv.iter().skip(1).any(|a| a == "--help" || a == "-h") {
        print!("{HELP}");
        return ExitCode::SUCCESS;
    }
    // Dies with the launcher (its SIGTERM ends the run; see below for the report).
    let parent = zonoreach_transport::rt::die_with_parent();
    let result = parse_args().and_then(|args| {
        let text = match &args.config {
            Some(p) => Some(
                std::fs::read_to_string(p).map_err(|e| format!("cannot read --config {p}: {e}"))?,
            ),
            None => None,
        };
        let cfg = ScenarioConfig::load(&args.scenario, text.as_deref(), &args.set)
            .map_err(|e| e.to_string())?;
        zonoreach_contract::report::check_writable(&args.report).map_err(|e| e.to_string())?;
        if args.mode == Mode::Realtime {
            cfg.check_realtime_timeout(args.timeout.as_millis() as u64)
                .map_err(|e| e.to_string())?;
        }
        args.rt.check().map_err(|e| e.to_string())?;
        args.planner_rt.check().map_err(|e| e.to_string())?;
        if let Some(dir) = &args.record {
            zonoreach_transport::recorder::check_new_dir(dir).map_err(|e| e.to_string())?;
        }
        let (icfg, node) = endpoint::open("controller", &args.run_id).map_err(|e| e.to_string())?;
        // The recorder subscribes before this side's ports exist, so it sees the handshake.
        let recorder = match &args.record {
            Some(dir) => Some(RecorderChild::start(&args.run_id, dir)?),
            None => None,
        };
        // Pinning, SCHED_FIFO, mlockall: warnings, not errors, where the system refuses.
        args.rt.apply().map_err(|e| e.to_string())?;
        // The policy is built (all its buffers allocated, the planning thread started) before
        // the first state arrives.
        let model = cfg.model().map_err(|e| e.to_string())?;
        let report = with_model!(model, d => {
            // Plans of schedule.replan = "planner" come from a planning thread started here;
            // lockstep waits for each at its adoption step (deterministic), realtime never waits.
            let mode = PlanningMode::Thread {
                wait: args.mode == Mode::Lockstep,
                thread_counts: Some(zonoreach_runtime::alloc::thread_counts),
                rt: args.planner_rt,
            };
            let mut p =
                harness::build_with(d, &cfg, args.policy, mode).map_err(|e| e.to_string())?;
            if !args.quiet {
                eprintln!(
                    "controller: run {id} ({scenario}, {mode}): waiting for the plant, e.g. \
                     `plant-sim {scenario} --run-id {id} --mode {mode}`",
                    id = args.run_id,
                    scenario = args.scenario,
                    mode = args.mode.name(),
                );
            }
            serve(p.as_mut(), &cfg, &args, &node, &icfg)
        });
        // Drop the ports (inside serve) and the node, then leave nothing of the run behind if
        // this was its last process.
        drop(node);
        let recorded = recorder.map_or(Ok(()), RecorderChild::stop);
        endpoint::release_domain(&icfg);
        let report = report?;
        if node::interrupted(&report) && zonoreach_transport::rt::parent_gone(parent) {
            // The launcher died: nobody will read the report, which would be left behind.
            return Err("the parent process (the launcher) died; the run ended, no report".into());
        }
        // The run's report first: a recording that failed does not take the run with it.
        write_json(&args.report, &report).map_err(|e| e.to_string())?;
        if !args.quiet {
            let at = report
                .time_to_reach_s
                .map_or_else(String::new, |t| format!(" at t = {t:.2} s"));
            eprintln!(
                "controller: {}{at} after {} steps; report in {}",
                report.status.name(),
                report.steps,
                args.report
            );
        }
        recorded?;
        if node::interrupted(&report) {
            return Err("terminated by a signal; report written".into());
        }
        Ok(())
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("controller: error: {e}");
            ExitCode::from(2)
        }
    }
}
