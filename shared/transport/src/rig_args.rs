//! The command line both rig processes share. [`RigArgs`] holds the options of `controller`
//! and `plant-sim` that mean the same on both sides: the scenario, the run id, the pacing, the
//! configuration, the timeouts, the recording, `--quiet` and the real-time options
//! ([`RtArgs`]). Each binary's own clap parser `#[command(flatten)]`s it. [`parse`] parses the
//! process's arguments the way both binaries do: `--help` and `-h` print the help and exit 0,
//! and a usage error prints clap's message, naming the option, and exits 2.
//!
//! `zonoreach run` starts both processes with these options (`controller/cli/src/run.rs`,
//! `common_args` and `spawn_children`). The tests below parse the exact argument list it
//! builds.

use crate::rt::RtOptions;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use core::time::Duration;
use std::path::PathBuf;
use zonoreach_contract::ipc::{self, Mode};
use zonoreach_contract::scenario::SCENARIOS;

/// Why the value of a rig option was refused. clap prints it after
/// `invalid value 'V' for '--OPTION <NAME>': `.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RigValueError {
    /// `--timeout-ms` or `--startup-timeout-ms` is not a whole number of milliseconds from 1
    /// to [`ipc::MAX_TIMEOUT_MS`] (one day).
    #[error(
        "give a whole number of milliseconds from 1 to {max} (one day)",
        max = ipc::MAX_TIMEOUT_MS
    )]
    NotMilliseconds,
    /// A number that must be finite is not (NaN, inf or not a number at all).
    #[error("give a finite number")]
    NotFinite,
}

/// The options of a rig process that `controller` and `plant-sim` both take, with the same
/// meaning. Each side must be given the same scenario, run id and mode (and whatever settings
/// enter the run description: dt, x0, the model).
///
/// The help texts are verbatim (clap wraps nothing without its `wrap_help` feature): a first
/// line for `-h`, then the detail `--help` adds, hard-wrapped to fit 80 columns.
#[derive(Debug, Clone, PartialEq, Eq, clap::Args)]
pub struct RigArgs {
    /// The scenario, the same on both sides
    #[arg(value_name = "SCENARIO", value_parser = PossibleValuesParser::new(SCENARIOS),
          verbatim_doc_comment)]
    pub scenario: String,
    /// The run id, the same on both sides
    ///
    /// It names the run's iceoryx2 services (`zonoreach/<ID>/...`) and
    /// its files, so that rigs with different ids never meet:
    /// 1-64 characters of A-Z a-z 0-9 - _.
    #[arg(long, value_name = "ID", value_parser = run_id, verbatim_doc_comment)]
    pub run_id: String,
    /// The plant's pacing, the same on both sides
    ///
    /// lockstep: the plant waits for the command that answers each
    /// state (deterministic, bit-identical to `zonoreach simulate`).
    /// realtime: the plant advances every dt on the wall clock and
    /// holds the last command when one is late.
    #[arg(long, value_name = "MODE", default_value = "lockstep", value_parser = mode(),
          verbatim_doc_comment)]
    pub mode: Mode,
    /// A TOML scenario file over the preset
    ///
    /// Merged over the scenario's preset; unknown keys are errors.
    /// `zonoreach scenario SCENARIO` prints a complete one.
    #[arg(long, value_name = "FILE", verbatim_doc_comment)]
    pub config: Option<PathBuf>,
    /// Override one setting (repeatable)
    ///
    /// Applied after --config, e.g. --set zonoreach.k=60
    /// --set 'x0=[0.4,0.2]'. Settings of the run description (dt, x0,
    /// the model) must be the same on both sides.
    #[arg(long = "set", value_name = "KEY=VALUE", verbatim_doc_comment)]
    pub set: Vec<String>,
    /// Silence from the peer that ends the run (ms)
    ///
    /// Once the run is under way. In realtime it must be longer than
    /// the scenario's dt.
    #[arg(long, value_name = "MS", default_value_t = 2000, value_parser = millis,
          allow_negative_numbers = true, verbatim_doc_comment)]
    pub timeout_ms: u64,
    /// How long to wait for the peer at start (ms)
    ///
    /// Either side may be started first, within this time of the
    /// other.
    #[arg(long, value_name = "MS", default_value_t = ipc::STARTUP_TIMEOUT_MS,
          value_parser = millis, allow_negative_numbers = true, verbatim_doc_comment)]
    pub startup_timeout_ms: u64,
    /// Record the run into this new directory
    ///
    /// Every state, every command and both run descriptions, in
    /// iceoryx2's record format; `zonoreach replay SCENARIO DIR`
    /// replays it against this build's controller.
    #[arg(long, value_name = "DIR", verbatim_doc_comment)]
    pub record: Option<PathBuf>,
    /// No start line and no result line on stderr
    ///
    /// `zonoreach run` passes it and reports the run itself.
    #[arg(long, verbatim_doc_comment)]
    pub quiet: bool,
    /// `--cpu`, `--rt-priority`, `--lock-memory`.
    #[command(flatten)]
    pub rt: RtArgs,
}

impl RigArgs {
    /// `--timeout-ms` and `--startup-timeout-ms`.
    #[must_use]
    pub fn timeouts(&self) -> ipc::Timeouts {
        ipc::Timeouts {
            startup: Duration::from_millis(self.startup_timeout_ms),
            silence: Duration::from_millis(self.timeout_ms),
        }
    }

    /// The options as the command-line arguments of a child process (a launcher's), which
    /// parse back to `self`: the scenario, `--run-id`, `--mode`, `--config`, each `--set`, the
    /// two timeouts, `--record`, `--quiet`, then the real-time options
    /// ([`RtOptions::to_args`]). Paths are given as [`std::path::Path::display`] shows them.
    #[must_use]
    pub fn to_args(&self) -> Vec<String> {
        let mut v = vec![
            self.scenario.clone(),
            "--run-id".into(),
            self.run_id.clone(),
            "--mode".into(),
            self.mode.name().into(),
        ];
        if let Some(c) = &self.config {
            v.extend(["--config".into(), c.display().to_string()]);
        }
        for s in &self.set {
            v.extend(["--set".into(), s.clone()]);
        }
        v.extend([
            "--timeout-ms".into(),
            self.timeout_ms.to_string(),
            "--startup-timeout-ms".into(),
            self.startup_timeout_ms.to_string(),
        ]);
        if let Some(d) = &self.record {
            v.extend(["--record".into(), d.display().to_string()]);
        }
        if self.quiet {
            v.push("--quiet".into());
        }
        v.extend(RtOptions::from(self.rt).to_args());
        v
    }
}

/// The heading of the real-time options in `--help` ([`RtArgs`]; the controller's planner
/// options go under it too). Set on each option: a `next_help_heading` would also take the
/// options a binary declares after the flattened [`RigArgs`].
pub const RT_HEADING: &str = "Real-time options";

/// The real-time options of a rig process (`--cpu`, `--rt-priority`, `--lock-memory`), as
/// [`RtOptions`] reads and writes them ([`RtOptions::to_args`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::Args)]
pub struct RtArgs {
    /// Pin the main thread to this CPU
    ///
    /// The controller's control thread, the plant's stepping thread.
    /// A CPU that does not exist is an error; a refusal by the system
    /// is a warning.
    #[arg(long, value_name = "N", allow_negative_numbers = true, help_heading = RT_HEADING,
          verbatim_doc_comment)]
    pub cpu: Option<usize>,
    /// Run the main thread under SCHED_FIFO (1-99)
    ///
    /// It needs privilege (CAP_SYS_NICE or an RLIMIT_RTPRIO), else
    /// the process warns and continues. On a 2-core machine do not
    /// busy-poll both processes at RT priority (RT throttling stalls
    /// them for about 50 ms).
    #[arg(long, value_name = "P", allow_negative_numbers = true, help_heading = RT_HEADING,
          verbatim_doc_comment)]
    pub rt_priority: Option<i32>,
    /// Lock the process's memory (mlockall)
    #[arg(long, help_heading = RT_HEADING, verbatim_doc_comment)]
    pub lock_memory: bool,
}

impl From<RtArgs> for RtOptions {
    fn from(a: RtArgs) -> Self {
        Self {
            cpu: a.cpu,
            priority: a.rt_priority,
            lock_memory: a.lock_memory,
        }
    }
}

/// The `--run-id` value: one that can name a run's services ([`ipc::service_names`]).
fn run_id(v: &str) -> Result<String, ipc::InvalidRunId> {
    ipc::service_names(v).map(|_| v.to_string())
}

/// The `--mode` value: lockstep or realtime (clap lists both).
fn mode() -> impl TypedValueParser<Value = Mode> {
    PossibleValuesParser::new([Mode::Lockstep.name(), Mode::Realtime.name()])
        .try_map(|s| Mode::parse(&s))
}

/// A milliseconds value (`--timeout-ms`, `--startup-timeout-ms`): a whole number up to
/// [`ipc::MAX_TIMEOUT_MS`].
///
/// # Errors
/// [`RigValueError::NotMilliseconds`].
pub fn millis(v: &str) -> Result<u64, RigValueError> {
    ipc::parse_timeout_ms("", v)
        .ok()
        .and_then(|d| u64::try_from(d.as_millis()).ok())
        .ok_or(RigValueError::NotMilliseconds)
}

/// A finite number (e.g. `plant-sim --safe-u`).
///
/// # Errors
/// [`RigValueError::NotFinite`] for NaN, infinities and text that is not a number.
pub fn finite(v: &str) -> Result<f64, RigValueError> {
    v.parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or(RigValueError::NotFinite)
}

/// Parses this process's arguments into `P`, a rig binary's parser. On `--help` or `-h` it
/// prints the help to stdout and exits 0; on a usage error it prints the error to stderr
/// ([`explain`]) and exits 2.
pub fn parse<P: clap::Parser>() -> P {
    P::try_parse().unwrap_or_else(|e| explain(e, &mut P::command()).exit())
}

/// `e`, with an option given twice said in words ("--run-id is given twice; give it once").
/// clap's own message for that is `the argument '--run-id <ID>' cannot be used multiple
/// times`. Any other error is returned as it is.
#[must_use]
pub fn explain(e: clap::Error, cmd: &mut clap::Command) -> clap::Error {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    if e.kind() != ErrorKind::ArgumentConflict {
        return e;
    }
    match (e.get(ContextKind::InvalidArg), e.get(ContextKind::PriorArg)) {
        (Some(ContextValue::String(arg)), Some(ContextValue::String(prior))) if arg == prior => {
            let flag = arg.split([' ', '=']).next().unwrap_or(arg);
            cmd.error(
                ErrorKind::ArgumentConflict,
                format!("{flag} is given twice; give it once (only --set repeats)"),
            )
        }
        _ => e,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::error::ErrorKind;
    use clap::{CommandFactory, Parser};

    /// A process that takes the rig arguments only.
    #[derive(Debug, Parser)]
    #[command(name = "rig")]
    struct Rig {
        #[command(flatten)]
        rig: RigArgs,
    }

    fn parse(args: &[&str]) -> Result<RigArgs, clap::Error> {
        Rig::try_parse_from(std::iter::once("rig").chain(args.iter().copied()))
            .map(|r| r.rig)
            .map_err(|e| explain(e, &mut Rig::command()))
    }

    fn refused(args: &[&str]) -> (ErrorKind, String) {
        let e = parse(args).expect_err("refused");
        assert_eq!(e.exit_code(), 2, "a usage error exits 2: {e}");
        (e.kind(), e.to_string())
    }

    #[test]
    fn the_definitions_are_consistent() {
        Rig::command().debug_assert();
    }

    /// The arguments `zonoreach run` gives both children (`common_args` in
    /// controller/cli/src/run.rs), with the real-time options and `--quiet` it adds
    /// (`spawn_children`) and the plant's `--record`.
    #[test]
    fn the_launchers_arguments_are_accepted() {
        let rt = RtOptions {
            cpu: Some(1),
            priority: Some(10),
            lock_memory: true,
        };
        let mut argv: Vec<String> = [
            "dubins",
            "--run-id",
            "run-1234",
            "--mode",
            "realtime",
            "--config",
            "/tmp/dubins.toml",
            "--set",
            "zonoreach.brt.backend=exact",
            "--set",
            "x0=[-0.5,0.25,1.5]",
            "--timeout-ms",
            "2000",
            "--startup-timeout-ms",
            "30000",
            "--quiet",
            "--record",
            "/tmp/rec",
        ]
        .map(String::from)
        .to_vec();
        argv.extend(rt.to_args());
        let argv: Vec<&str> = argv.iter().map(String::as_str).collect();
        let a = parse(&argv).expect("accepted");
        assert_eq!(a.scenario, "dubins");
        assert_eq!(a.run_id, "run-1234");
        assert_eq!(a.mode, Mode::Realtime);
        assert_eq!(a.config, Some(PathBuf::from("/tmp/dubins.toml")));
        assert_eq!(a.set, ["zonoreach.brt.backend=exact", "x0=[-0.5,0.25,1.5]"]);
        assert_eq!(
            a.timeouts(),
            ipc::Timeouts {
                startup: Duration::from_secs(30),
                silence: Duration::from_secs(2),
            }
        );
        assert!(a.quiet);
        assert_eq!(a.record, Some(PathBuf::from("/tmp/rec")));
        assert_eq!(RtOptions::from(a.rt), rt);
    }

    #[test]
    fn to_args_parses_back_to_the_same_options() {
        let full = RigArgs {
            scenario: "pendulum".into(),
            run_id: "r_2".into(),
            mode: Mode::Realtime,
            config: Some(PathBuf::from("/tmp/p q.toml")),
            set: vec!["dt=0.02".into(), "x0=[-0.1,0]".into()],
            timeout_ms: 1,
            startup_timeout_ms: ipc::MAX_TIMEOUT_MS,
            record: Some(PathBuf::from("rec")),
            quiet: true,
            rt: RtArgs {
                cpu: Some(0),
                rt_priority: Some(1),
                lock_memory: true,
            },
        };
        let bare = parse(&["dubins", "--run-id", "x"]).expect("accepted");
        for a in [full, bare] {
            let argv = a.to_args();
            let argv: Vec<&str> = argv.iter().map(String::as_str).collect();
            assert_eq!(parse(&argv).expect("accepted"), a, "{argv:?}");
        }
    }

    #[test]
    fn the_defaults_are_the_documented_ones() {
        let a = parse(&["double-integrator", "--run-id", "bench1"]).expect("accepted");
        assert_eq!(a.mode, Mode::Lockstep);
        assert_eq!(a.timeout_ms, 2000);
        assert_eq!(a.startup_timeout_ms, ipc::STARTUP_TIMEOUT_MS);
        assert!(a.config.is_none() && a.set.is_empty() && a.record.is_none() && !a.quiet);
        assert_eq!(RtOptions::from(a.rt), RtOptions::default());
        // Options in any order, before or after the scenario, and `--flag=value`.
        let b = parse(&["--run-id=bench1", "--mode", "lockstep", "double-integrator"]);
        assert_eq!(b.expect("accepted"), a);
    }

    #[test]
    fn bad_values_are_refused_naming_the_option() {
        for (args, option, why) in [
            (
                &["pendulum", "--run-id", "x", "--timeout-ms", "-5"][..],
                "--timeout-ms",
                "whole number of milliseconds",
            ),
            (
                &["pendulum", "--run-id", "x", "--timeout-ms", "soon"],
                "--timeout-ms",
                "whole number of milliseconds",
            ),
            (
                &[
                    "pendulum",
                    "--run-id",
                    "x",
                    "--startup-timeout-ms",
                    "86400001",
                ],
                "--startup-timeout-ms",
                "one day",
            ),
            (
                &["pendulum", "--run-id", "a/b"],
                "--run-id",
                "run id 'a/b' must be 1-64 characters",
            ),
            (
                &["pendulum", "--run-id", "x", "--mode", "fast"],
                "--mode",
                "lockstep, realtime",
            ),
            (
                &["cartpole", "--run-id", "x"],
                "<SCENARIO>",
                "double-integrator, pendulum",
            ),
            (
                &["pendulum", "--run-id", "x", "--cpu", "-1"],
                "--cpu",
                "invalid digit",
            ),
            (
                &["pendulum", "--run-id", "x", "--rt-priority", "high"],
                "--rt-priority",
                "invalid digit",
            ),
        ] {
            let (kind, msg) = refused(args);
            assert!(
                matches!(kind, ErrorKind::ValueValidation | ErrorKind::InvalidValue),
                "{args:?}: {kind:?}"
            );
            assert!(msg.contains(option) && msg.contains(why), "{args:?}: {msg}");
        }
    }

    #[test]
    fn usage_errors_are_clap_errors_with_exit_status_2() {
        let (kind, msg) = refused(&["pendulum", "--run-id", "x", "--bogus"]);
        assert_eq!(kind, ErrorKind::UnknownArgument);
        assert!(msg.contains("unexpected argument '--bogus'"), "{msg}");
        let (kind, msg) = refused(&["pendulum"]);
        assert_eq!(kind, ErrorKind::MissingRequiredArgument);
        assert!(msg.contains("--run-id <ID>"), "{msg}");
        let (kind, msg) = refused(&["pendulum", "--run-id"]);
        assert_eq!(kind, ErrorKind::InvalidValue);
        assert!(msg.contains("--run-id <ID>"), "{msg}");
        let (_, msg) = refused(&["pendulum", "dubins", "--run-id", "x"]);
        assert!(msg.contains("unexpected argument 'dubins'"), "{msg}");
        // A misspelt option: clap suggests the one there is.
        let (_, msg) = refused(&["pendulum", "--run-id", "x", "--timeout", "5"]);
        assert!(msg.contains("--timeout-ms"), "{msg}");
        for help in ["--help", "-h"] {
            let e = parse(&["pendulum", help]).expect_err("help is an early exit");
            assert_eq!((e.kind(), e.exit_code()), (ErrorKind::DisplayHelp, 0));
        }
    }

    #[test]
    fn an_option_given_twice_is_refused_by_name() {
        for (args, flag) in [
            (
                &["pendulum", "--run-id", "a", "--run-id", "b"][..],
                "--run-id",
            ),
            (
                &["pendulum", "--run-id", "a", "--quiet", "--quiet"],
                "--quiet",
            ),
            (
                &[
                    "pendulum",
                    "--run-id",
                    "a",
                    "--mode=realtime",
                    "--mode",
                    "realtime",
                ],
                "--mode",
            ),
            (
                &["pendulum", "--run-id", "a", "--cpu", "0", "--cpu", "1"],
                "--cpu",
            ),
        ] {
            let (kind, msg) = refused(args);
            assert_eq!(kind, ErrorKind::ArgumentConflict);
            assert!(
                msg.contains(&format!("{flag} is given twice; give it once")),
                "{args:?}: {msg}"
            );
        }
        let a = parse(&[
            "pendulum", "--run-id", "a", "--set", "dt=0.02", "--set", "k=3",
        ]);
        assert_eq!(a.expect("--set repeats").set.len(), 2);
    }

    #[test]
    fn safe_commands_and_timeouts_read_as_numbers() {
        assert_eq!(finite("-0.5"), Ok(-0.5));
        assert_eq!(finite("0"), Ok(0.0));
        for bad in ["nan", "inf", "-inf", "1e400", "u"] {
            assert_eq!(finite(bad), Err(RigValueError::NotFinite), "{bad}");
        }
        assert_eq!(millis("0"), Err(RigValueError::NotMilliseconds));
        assert_eq!(millis("1"), Ok(1));
        assert_eq!(millis("86400000"), Ok(ipc::MAX_TIMEOUT_MS));
        for bad in ["-1", "1.5", "", "86400001"] {
            assert_eq!(millis(bad), Err(RigValueError::NotMilliseconds), "{bad}");
        }
    }
}
