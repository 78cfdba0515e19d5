//! The command line of `plant-sim` ([`Cli`]): the options it shares with `controller`
//! ([`RigArgs`]) and its own (`--report`, `--max-missed`, `--safe-u`), resolved into [`Args`].

use core::time::Duration;
use std::path::PathBuf;
use zonoreach_contract::ipc::Mode;
use zonoreach_transport::rig_args::{self, RigArgs};
use zonoreach_transport::rt::RtOptions;

/// What the run needs of the command line ([`Cli`], resolved).
pub struct Args {
    pub scenario: String,
    pub run_id: String,
    pub mode: Mode,
    pub config: Option<PathBuf>,
    pub set: Vec<String>,
    pub timeout: Duration,
    pub startup_timeout: Duration,
    pub rt: RtOptions,
    pub max_missed: u32,
    pub safe_u: f64,
    pub report: Option<String>,
    pub record: Option<PathBuf>,
    /// No start line and no result line (the launcher reports the run itself).
    pub quiet: bool,
}

const ABOUT: &str = "The simulated plant of a ZonoReach run: it integrates the scenario's model and
exchanges state and commands with the controller over iceoryx2.";

const LONG_ABOUT: &str = "\
The simulated plant of a ZonoReach run. It integrates the scenario's model
(RK4 under zero-order hold, the same code as `zonoreach simulate`), publishes
its state and applies the controller's commands over the run's iceoryx2
services (zonoreach/<run-id>/...). First it exchanges run descriptions with the
controller: a difference in system, pacing, dt, input box, model or x0 stops
both, naming the field.

It prints one line when it starts (what it waits for) and one when it ends (how
the run ended); --quiet leaves both out. Exit status: 0 when the run ended (the
controller finished it, or the time limit in realtime), 2 for a usage error,
bad input, a failure during the run or a signal.";

const EXAMPLES: &str = "\
Examples:
  A paper experiment by hand, in two terminals with the same run id (either
  first, within --startup-timeout-ms of the other):
    plant-sim double-integrator --run-id bench1
    controller double-integrator --run-id bench1 --report /tmp/bench1.json

  Paced on the wall clock, pinned, from another start (the settings of the run
  description, such as x0 and dt, must be the same on both sides), with the
  plant's report (the safe command 0 after 20 silent periods):
    plant-sim double-integrator --run-id bench2 --mode realtime \\
        --set 'x0=[0.4,0.2]' --cpu 1 --report /tmp/bench2-plant.json \\
        --max-missed 20 --safe-u 0
    controller double-integrator --run-id bench2 --mode realtime \\
        --set 'x0=[0.4,0.2]' --cpu 0 --report /tmp/bench2.json

  Recorded from the plant's side, then replayed against this build:
    plant-sim double-integrator --run-id bench3 --record /tmp/bench3-rec
    controller double-integrator --run-id bench3 --report /tmp/bench3.json
    zonoreach replay double-integrator /tmp/bench3-rec

  `zonoreach run double-integrator` starts both processes itself.";

/// The command line of the plant process.
#[derive(Debug, clap::Parser)]
#[command(name = "plant-sim", about = ABOUT, long_about = LONG_ABOUT, after_help = EXAMPLES)]
pub struct Cli {
    #[command(flatten)]
    pub rig: RigArgs,
    /// A JSON report at the end
    ///
    /// What the plant applied (its rows), on-time / late / missed
    /// commands, safe-command periods and the IPC round trip.
    #[arg(long, value_name = "FILE", verbatim_doc_comment)]
    pub report: Option<String>,
    /// Realtime: silent periods before --safe-u
    ///
    /// After this many consecutive periods without a command the
    /// plant applies --safe-u until commands return (a controller
    /// started again with the same run id reconnects).
    #[arg(long, value_name = "N", default_value_t = 10,
          value_parser = clap::value_parser!(u32).range(1..),
          allow_negative_numbers = true, verbatim_doc_comment)]
    pub max_missed: u32,
    /// Realtime: the safe command
    ///
    /// A finite number within the scenario's input box.
    #[arg(long, value_name = "U", default_value_t = 0.0, value_parser = rig_args::finite,
          allow_negative_numbers = true, verbatim_doc_comment)]
    pub safe_u: f64,
}

impl From<Cli> for Args {
    fn from(c: Cli) -> Self {
        let timeouts = c.rig.timeouts();
        Self {
            timeout: timeouts.silence,
            startup_timeout: timeouts.startup,
            rt: c.rig.rt.into(),
            scenario: c.rig.scenario,
            run_id: c.rig.run_id,
            mode: c.rig.mode,
            config: c.rig.config,
            set: c.rig.set,
            max_missed: c.max_missed,
            safe_u: c.safe_u,
            report: c.report,
            record: c.rig.record,
            quiet: c.rig.quiet,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::error::ErrorKind;
    use clap::{CommandFactory, Parser};

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("plant-sim").chain(args.iter().copied()))
            .map_err(|e| rig_args::explain(e, &mut Cli::command()))
    }

    #[test]
    fn the_definitions_are_consistent() {
        Cli::command().debug_assert();
    }

    /// Exactly what `zonoreach run` passes the plant (controller/cli/src/run.rs:
    /// `common_args`, then the plant's part of `spawn_children`).
    #[test]
    fn the_launchers_arguments_are_accepted() {
        let rt = RtOptions {
            cpu: Some(1),
            priority: Some(20),
            lock_memory: true,
        };
        let safe_u = (-0.5f64).to_string();
        let mut argv: Vec<String> = [
            "double-integrator",
            "--run-id",
            "run-77",
            "--mode",
            "realtime",
            "--config",
            "di.toml",
            "--set",
            "dt=0.02",
            "--timeout-ms",
            "2000",
            "--startup-timeout-ms",
            "30000",
            "--report",
            "out/.plant-report-run-77.json",
            "--max-missed",
            "10",
            "--safe-u",
            &safe_u,
            "--quiet",
            "--record",
            "/tmp/rec",
        ]
        .map(String::from)
        .to_vec();
        argv.extend(rt.to_args());
        let argv: Vec<&str> = argv.iter().map(String::as_str).collect();
        let a = Args::from(parse(&argv).expect("accepted"));
        assert_eq!(
            (a.scenario.as_str(), a.run_id.as_str()),
            ("double-integrator", "run-77")
        );
        assert_eq!(a.mode, Mode::Realtime);
        assert_eq!(a.config, Some(PathBuf::from("di.toml")));
        assert_eq!(a.set, ["dt=0.02"]);
        assert_eq!(
            (a.timeout, a.startup_timeout),
            (Duration::from_secs(2), Duration::from_secs(30))
        );
        assert_eq!(a.report.as_deref(), Some("out/.plant-report-run-77.json"));
        assert_eq!((a.max_missed, a.safe_u), (10, -0.5));
        assert!(a.quiet);
        assert_eq!(a.record, Some(PathBuf::from("/tmp/rec")));
        assert_eq!(a.rt, rt);
    }

    #[test]
    fn the_defaults_are_the_documented_ones() {
        let a = Args::from(parse(&["pendulum", "--run-id", "x"]).expect("accepted"));
        assert_eq!((a.max_missed, a.safe_u), (10, 0.0));
        assert!(a.report.is_none() && a.record.is_none() && !a.quiet);
        assert_eq!(a.mode, Mode::Lockstep);
    }

    #[test]
    fn bad_values_name_the_option() {
        for (args, option, why) in [
            (
                &["--max-missed", "0"][..],
                "--max-missed",
                "0 is not in 1..",
            ),
            (&["--max-missed", "-3"], "--max-missed", "-3 is not in 1.."),
            (&["--safe-u", "nan"], "--safe-u", "give a finite number"),
            (&["--safe-u", "up"], "--safe-u", "give a finite number"),
        ] {
            let argv: Vec<&str> = ["pendulum", "--run-id", "x"]
                .iter()
                .chain(args)
                .copied()
                .collect();
            let e = parse(&argv).map(|_| ()).expect_err("refused");
            let msg = e.to_string();
            assert_eq!(e.exit_code(), 2);
            assert!(msg.contains(option) && msg.contains(why), "{args:?}: {msg}");
        }
        let e = parse(&[
            "pendulum", "--run-id", "x", "--safe-u", "1", "--safe-u", "2",
        ])
        .map(|_| ())
        .expect_err("refused");
        assert_eq!(e.kind(), ErrorKind::ArgumentConflict);
        assert!(e.to_string().contains("--safe-u is given twice"), "{e}");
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
