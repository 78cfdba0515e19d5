//! `controller`: the controller process. Receives the plant state on `zonoreach/<run-id>/state`,
//! runs the same policy code as `zonoreach simulate`, publishes the command on
//! `zonoreach/<run-id>/command`, and at the end writes a JSON report (trajectory, outcome,
//! allocation count) for the launcher.
//!
//! ```text
//! controller [OPTIONS] --run-id <ID> --report <FILE> <SCENARIO>
//! ```
//!
//! The command line is clap's ([`Cli`]): the options it shares with `plant-sim` are
//! `zonoreach_transport::rig_args::RigArgs`; `--report`, `--policy`, `--planner-cpu` and
//! `--planner-rt-priority` are its own. `controller --help` explains each, with examples.
//!
//! `--record DIR` records the run (both message streams and both run descriptions, in
//! iceoryx2's record format) from a recorder of its own: this binary started again as a child
//! process (`controller --recorder RUN_ID DIR`, a third subscriber with its own node), so that
//! nothing of the recording runs on the controller's threads or allocates in its process.

use clap::builder::{PossibleValuesParser, TypedValueParser};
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
use zonoreach_transport::rig_args::{self, RigArgs};

/// Counting allocator with a fixed pool of 256 blocks of 64 bytes (16 KiB, static) for the
/// small blocks iceoryx2 allocates per loan; see `zonoreach_runtime::alloc`.
#[global_allocator]
static ALLOC: PoolAlloc<64, 4> = PoolAlloc::new();

/// What the run needs of the command line ([`Cli`], resolved).
struct Args {
    scenario: String,
    run_id: String,
    report: String,
    mode: Mode,
    config: Option<std::path::PathBuf>,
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

const ABOUT: &str = "The ZonoReach controller process: it waits for a plant on the run's iceoryx2
services, runs the scenario's policy against it and writes a JSON report.";

const LONG_ABOUT: &str = "\
The ZonoReach controller process. It waits for a plant (plant-sim, or any plant
that follows shared/IPC-CONTRACT.md) on the run's iceoryx2 services
(zonoreach/<run-id>/...), exchanges run descriptions with it (a difference in
system, pacing, dt, input box, model or x0 stops both, naming the field), runs
the scenario's policy against it and writes a JSON report at the end.

It prints one line when it starts (what it waits for) and one when it ends (how
the run ended); --quiet leaves both out. Exit status: 0 when the run ended (its
outcome is in the report), 2 for a usage error, bad input, a failure during the
run or a signal.";

const EXAMPLES: &str = "\
Examples:
  A paper experiment by hand, in two terminals with the same run id (either
  first, within --startup-timeout-ms of the other):
    plant-sim double-integrator --run-id bench1
    controller double-integrator --run-id bench1 --report /tmp/bench1.json

  Paced on the wall clock, pinned, from another start (the settings of the run
  description, such as x0 and dt, must be the same on both sides):
    plant-sim double-integrator --run-id bench2 --mode realtime \\
        --set 'x0=[0.4,0.2]' --cpu 1
    controller double-integrator --run-id bench2 --mode realtime \\
        --set 'x0=[0.4,0.2]' --cpu 0 --report /tmp/bench2.json

  Algorithm 1 as the paper states it, recorded for `zonoreach replay`; a
  baseline instead of ZonoReach:
    controller double-integrator --run-id bench3 --report /tmp/bench3.json \\
        --set zonoreach.plan.preset=paper --record /tmp/bench3-rec
    controller double-integrator --run-id bench4 --report /tmp/bench4.json \\
        --policy mpc

  `zonoreach run double-integrator` starts both processes itself.";

/// The command line of the controller process.
#[derive(Debug, clap::Parser)]
#[command(name = "controller", about = ABOUT, long_about = LONG_ABOUT, after_help = EXAMPLES)]
struct Cli {
    #[command(flatten)]
    rig: RigArgs,
    /// The JSON report written at the end
    ///
    /// The trajectory, the outcome, the timings, the allocation figures
    /// and the rejected and lost states (`zonoreach run` reads it).
    /// A run that fails once under way
    /// (a dead or silent plant, a refusal before state 0) writes it
    /// too: status error, the cause, what happened until then.
    #[arg(long, value_name = "FILE", verbatim_doc_comment)]
    report: String,
    /// zonoreach, or a baseline of the scenario
    ///
    /// Baselines: time-optimal, mpc, mpc-q-diag, mpc-no-terminal and
    /// mpc-tuned for the double integrator; nmpc and nmpc-tuned for
    /// the pendulum and the Dubins car; nmpc-100 for the pendulum.
    #[arg(long, value_name = "NAME", default_value = "zonoreach", value_parser = policy(),
          verbatim_doc_comment)]
    policy: PolicyChoice,
    /// Pin the planning thread to this CPU
    ///
    /// With --set zonoreach.schedule.replan=planner (--cpu then pins
    /// the control thread only).
    #[arg(long, value_name = "N", help_heading = rig_args::RT_HEADING,
          allow_negative_numbers = true, verbatim_doc_comment)]
    planner_cpu: Option<usize>,
    /// Run the planning thread under SCHED_FIFO
    ///
    /// With --set zonoreach.schedule.replan=planner: its priority
    /// (1-99).
    #[arg(long, value_name = "P", help_heading = rig_args::RT_HEADING,
          allow_negative_numbers = true, verbatim_doc_comment)]
    planner_rt_priority: Option<i32>,
}

/// The `--policy` value: one of the policies' names (clap lists them).
fn policy() -> impl TypedValueParser<Value = PolicyChoice> {
    PossibleValuesParser::new(PolicyChoice::ALL.map(PolicyChoice::name))
        .try_map(|s| PolicyChoice::parse(&s))
}

impl From<Cli> for Args {
    fn from(c: Cli) -> Self {
        let timeouts = c.rig.timeouts();
        Self {
            timeout: timeouts.silence,
            startup_timeout: timeouts.startup,
            rt: c.rig.rt.into(),
            planner_rt: zonoreach_transport::rt::RtOptions {
                cpu: c.planner_cpu,
                priority: c.planner_rt_priority,
                lock_memory: false,
            },
            scenario: c.rig.scenario,
            run_id: c.rig.run_id,
            report: c.report,
            mode: c.rig.mode,
            config: c.rig.config,
            set: c.rig.set,
            policy: c.policy,
            record: c.rig.record,
            quiet: c.rig.quiet,
        }
    }
}

fn counts() -> AllocCounts {
    ALLOC.counts()
}

fn activate() {
    ALLOC.activate();
}

/// How a run that started ended: its report, and for a failed run (its port onto the plant
/// failed: a dead or silent plant, a refusal before state 0) the cause, which is also the
/// report's message.
struct Ended {
    report: ControllerReport,
    failure: Option<String>,
}

/// The run: the port onto the plant, then the one closed loop over it.
fn serve<V: Vector>(
    policy: &mut dyn Feedback<V>,
    cfg: &ScenarioConfig,
    args: &Args,
    node: &Node<ipc::Transport>,
    icfg: &Config,
) -> Ended {
    let liveness = Liveness::default();
    let alloc = Allocator {
        counts,
        activate,
        capacity: ALLOC.capacity(),
        thread_counts: zonoreach_runtime::alloc::thread_counts,
    };
    let opened = IpcPlant::open(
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
    );
    let mut port = match opened {
        Ok(p) => p,
        Err(e) => {
            let message = e.to_string();
            return Ended {
                report: node::report_before_port(policy, cfg, args.mode, alloc, message.clone()),
                failure: Some(message),
            };
        }
    };
    match node::run(policy, &mut port, cfg, alloc) {
        Ok(report) => Ended {
            report,
            failure: None,
        },
        Err(f) => {
            let (message, report) = f.worded(&args.scenario, &args.run_id);
            Ended {
                report,
                failure: Some(message),
            }
        }
    }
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
    // Dies with the launcher (its SIGTERM ends the run; see `run` for the report).
    let parent = zonoreach_transport::rt::die_with_parent();
    // `--help` and `-h` exit 0 here, a usage error exits 2 naming the option.
    let args = Args::from(rig_args::parse::<Cli>());
    match run(&args, parent) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("controller: error: {e}");
            ExitCode::from(2)
        }
    }
}

/// The scenario of the run, and every check that can be made before anything starts.
fn load(args: &Args) -> Result<ScenarioConfig, String> {
    let cfg = ScenarioConfig::load_from(&args.scenario, args.config.as_deref(), &args.set)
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
    Ok(cfg)
}

/// The run: the checks, the node, the recorder, the policy, the closed loop, the report.
/// `parent` is the launcher's pid ([`zonoreach_transport::rt::die_with_parent`]).
fn run(args: &Args, parent: i32) -> Result<(), String> {
    let cfg = load(args)?;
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
    let ended = with_model!(model, d => {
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
        serve(p.as_mut(), &cfg, args, &node, &icfg)
    });
    // Drop the ports (inside serve) and the node, then leave nothing of the run behind if
    // this was its last process.
    drop(node);
    let recorded = recorder.map_or(Ok(()), RecorderChild::stop);
    endpoint::release_domain(&icfg);
    let Ended { report, failure } = ended;
    if (node::interrupted(&report) || failure.is_some())
        && zonoreach_transport::rt::parent_gone(parent)
    {
        // The launcher died: nobody will read the report, which would be left behind.
        return Err(failure.map_or_else(String::new, |f| format!("{f}; "))
            + "the parent process (the launcher) died; the run ended, no report");
    }
    // The run's report first, a failed run's too (its status `error`, the cause its
    // message): a recording that failed does not take the run with it.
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
    if let Some(f) = failure {
        // The cause, as the report's message has it (the recorder's error, if any, is above).
        return Err(f);
    }
    recorded?;
    if node::interrupted(&report) {
        return Err("terminated by a signal; report written".into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::error::ErrorKind;
    use clap::{CommandFactory, Parser};
    use zonoreach_transport::rt::RtOptions;

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("controller").chain(args.iter().copied()))
            .map_err(|e| rig_args::explain(e, &mut Cli::command()))
    }

    #[test]
    fn the_definitions_are_consistent() {
        Cli::command().debug_assert();
    }

    /// Exactly what `zonoreach run` passes the controller (controller/cli/src/run.rs:
    /// `common_args`, then the controller's part of `spawn_children`).
    #[test]
    fn the_launchers_arguments_are_accepted() {
        let rt = RtOptions {
            cpu: Some(0),
            priority: Some(20),
            lock_memory: true,
        };
        let planner = RtOptions {
            cpu: Some(1),
            priority: Some(10),
            lock_memory: false,
        };
        let mut argv: Vec<String> = [
            "pendulum",
            "--run-id",
            "run-77",
            "--mode",
            "lockstep",
            "--config",
            "p.toml",
            "--set",
            "zonoreach.schedule.replan=planner",
            "--timeout-ms",
            "2000",
            "--startup-timeout-ms",
            "30000",
            "--report",
            "out/.controller-report-run-77.json",
            "--policy",
            PolicyChoice::Nmpc.name(),
            "--quiet",
        ]
        .map(String::from)
        .to_vec();
        argv.extend(rt.to_args());
        argv.extend(planner.to_planner_args());
        let argv: Vec<&str> = argv.iter().map(String::as_str).collect();
        let a = Args::from(parse(&argv).expect("accepted"));
        assert_eq!(
            (a.scenario.as_str(), a.run_id.as_str()),
            ("pendulum", "run-77")
        );
        assert_eq!(a.mode, Mode::Lockstep);
        assert_eq!(a.config, Some(std::path::PathBuf::from("p.toml")));
        assert_eq!(a.set, ["zonoreach.schedule.replan=planner"]);
        assert_eq!(
            (a.timeout, a.startup_timeout),
            (Duration::from_secs(2), Duration::from_secs(30))
        );
        assert_eq!(a.report, "out/.controller-report-run-77.json");
        assert_eq!(a.policy, PolicyChoice::Nmpc);
        assert!(a.quiet && a.record.is_none());
        assert_eq!((a.rt, a.planner_rt), (rt, planner));
    }

    #[test]
    fn every_policy_is_accepted_by_its_name() {
        for p in PolicyChoice::ALL {
            let a = parse(&[
                "dubins",
                "--run-id",
                "x",
                "--report",
                "r.json",
                "--policy",
                p.name(),
            ]);
            assert_eq!(a.expect("accepted").policy, p);
        }
        let a = parse(&["dubins", "--run-id", "x", "--report", "r.json"]).expect("accepted");
        assert_eq!(a.policy, PolicyChoice::ZonoReach);
    }

    #[test]
    fn bad_values_name_the_option() {
        for (extra, option) in [
            (&["--policy", "mcp"][..], "--policy"),
            (&["--planner-cpu", "-1"], "--planner-cpu"),
            (&["--planner-rt-priority", "max"], "--planner-rt-priority"),
        ] {
            let argv: Vec<&str> = ["pendulum", "--run-id", "x", "--report", "r.json"]
                .iter()
                .chain(extra)
                .copied()
                .collect();
            let e = parse(&argv).map(|_| ()).expect_err("refused");
            assert_eq!(e.exit_code(), 2);
            assert!(e.to_string().contains(option), "{extra:?}: {e}");
        }
        let e = parse(&["pendulum", "--run-id", "x"])
            .map(|_| ())
            .expect_err("refused");
        assert_eq!(e.kind(), ErrorKind::MissingRequiredArgument);
        assert!(e.to_string().contains("--report <FILE>"), "{e}");
    }

    #[test]
    fn the_help_has_the_examples() {
        let help = Cli::command().render_long_help().to_string();
        assert!(
            help.contains("plant-sim double-integrator --run-id bench1"),
            "{help}"
        );
        assert!(
            help.contains("controller double-integrator --run-id bench1 --report"),
            "{help}"
        );
    }
}
