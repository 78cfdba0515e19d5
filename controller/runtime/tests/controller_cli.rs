//! The `controller` binary's command line (clap): `--help` and `-h` explain every option with
//! examples and exit 0; a usage error (an unknown option, a bad value, a missing or repeated
//! option) exits 2 with clap's message naming the option; bad input found after parsing exits 2
//! with its cause, before the process touches shared memory; the launcher's arguments are
//! accepted. (This test target also makes `cargo test --workspace` build the binary, which the
//! two-process tests of the `tests` crate start.)

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

#[path = "../../../tests/src/run_to_end.rs"]
mod run_to_end;

use std::time::Duration;

/// The binary's exit code, stdout and stderr for `args` (killed, and the test failed, if it
/// is still running after 30 s).
fn controller(args: &[&str]) -> (Option<i32>, String, String) {
    let bin = std::path::Path::new(env!("CARGO_BIN_EXE_controller"));
    run_to_end::run_to_end(bin, args, Duration::from_secs(30))
}

/// A run id of this test process alone.
fn run_id(tag: &str) -> String {
    format!("controller-cli-{}-{tag}", std::process::id())
}

fn report_path(tag: &str) -> String {
    std::env::temp_dir()
        .join(format!("{}.json", run_id(tag)))
        .to_str()
        .unwrap()
        .to_string()
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn help_explains_every_option_with_the_examples() {
    for help in ["--help", "-h"] {
        // Help wins over the missing required options.
        for args in [vec![help], vec!["pendulum", help]] {
            let (code, out, err) = controller(&args);
            assert_eq!(code, Some(0), "{args:?}: {err}");
            assert!(
                out.contains(
                    "Usage: controller [OPTIONS] --run-id <ID> --report <FILE> <SCENARIO>"
                ),
                "{out}"
            );
            for option in [
                "<SCENARIO>",
                "--run-id",
                "--report",
                "--mode",
                "--config",
                "--set",
                "--timeout-ms",
                "--startup-timeout-ms",
                "--policy",
                "--record",
                "--quiet",
                "--cpu",
                "--rt-priority",
                "--lock-memory",
                "--planner-cpu",
                "--planner-rt-priority",
                "double-integrator, pendulum",
            ] {
                assert!(out.contains(option), "{help}: {option} missing from {out}");
            }
            for example in [
                "Examples:",
                "plant-sim double-integrator --run-id bench1\n",
                "controller double-integrator --run-id bench1 --report /tmp/bench1.json\n",
            ] {
                assert!(
                    out.contains(example),
                    "{help}: {example} missing from {out}"
                );
            }
        }
    }
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn usage_errors_exit_2_with_clap_messages() {
    let report = report_path("usage");
    let (code, _, err) = controller(&["pendulum", "--run-id", "x", "--report", &report, "--bogus"]);
    assert!(
        code == Some(2)
            && err.contains("error: unexpected argument '--bogus' found")
            && err.contains("Usage: controller")
            && err.contains("--help"),
        "{err}"
    );
    let (code, _, err) = controller(&["pendulum"]);
    assert!(
        code == Some(2)
            && err.contains("the following required arguments were not provided")
            && err.contains("--run-id <ID>")
            && err.contains("--report <FILE>"),
        "{err}"
    );
    let (code, _, err) = controller(&["pendulum", "--run-id", "a", "--run-id", "b"]);
    assert!(
        code == Some(2) && err.contains("--run-id is given twice; give it once"),
        "{err}"
    );
    let ok = ["pendulum", "--run-id", "x", "--report", &report];
    for (extra, option, why) in [
        (
            &["--timeout-ms", "-5"][..],
            "--timeout-ms <MS>",
            "whole number of milliseconds",
        ),
        (
            &["--startup-timeout-ms", "soon"],
            "--startup-timeout-ms <MS>",
            "whole number",
        ),
        (
            &["--mode", "fast"],
            "--mode <MODE>",
            "[possible values: lockstep, realtime]",
        ),
        (
            &["--policy", "pid"],
            "--policy <NAME>",
            "[possible values: zonoreach,",
        ),
        (&["--cpu", "first"], "--cpu <N>", "invalid digit"),
        (
            &["--planner-rt-priority", "max"],
            "--planner-rt-priority <P>",
            "invalid digit",
        ),
    ] {
        let args: Vec<&str> = ok.iter().chain(extra).copied().collect();
        let (code, _, err) = controller(&args);
        assert!(
            code == Some(2) && err.contains(option) && err.contains(why),
            "{extra:?}: {err}"
        );
    }
    let (code, _, err) = controller(&["cartpole", "--run-id", "x", "--report", &report]);
    assert!(
        code == Some(2)
            && err.contains("invalid value 'cartpole' for '<SCENARIO>'")
            && err.contains("double-integrator, pendulum"),
        "{err}"
    );
    let (code, _, err) = controller(&["pendulum", "--run-id", "a/b", "--report", &report]);
    assert!(code == Some(2) && err.contains("run id 'a/b'"), "{err}");
    assert!(
        !std::path::Path::new(&report).exists(),
        "no report for refused input"
    );
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn bad_input_is_refused_with_the_cause() {
    let report = report_path("bad-input");
    let ok = ["pendulum", "--run-id", "x", "--report", &report];
    for (extra, why) in [
        (
            &["--policy", "time-optimal"][..],
            "policy 'time-optimal' is not defined for pendulum",
        ),
        (&["--cpu", "100000"], "--cpu 100000: this machine has CPUs"),
        (
            &["--rt-priority", "100"],
            "--rt-priority 100: SCHED_FIFO priorities are",
        ),
        (
            &["--config", "/nonexistent/zonoreach.toml"],
            "cannot read --config /nonexistent/",
        ),
        (&["--set", "zonoreach.kk=60"], "did you mean zonoreach.k"),
        (
            &["--mode", "realtime", "--timeout-ms", "5"],
            "--timeout-ms 5",
        ),
    ] {
        let args: Vec<&str> = ok.iter().chain(extra).copied().collect();
        let (code, _, err) = controller(&args);
        assert!(
            code == Some(2) && err.contains("controller: error: ") && err.contains(why),
            "{extra:?}: {err}"
        );
        assert!(!err.contains("waiting for the plant"), "{extra:?}: {err}");
    }
    assert!(
        !std::path::Path::new(&report).exists(),
        "no report for refused input"
    );
}

/// The arguments `zonoreach run` passes (controller/cli/src/run.rs: `common_args` and
/// `spawn_children`; the real-time priority left out, so that a privileged test run does not
/// busy-poll under SCHED_FIFO), with a short start-up wait and no plant: parsed and checked,
/// the controller waits for the plant, says so unless `--quiet`, and gives up naming it.
#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn the_launchers_arguments_are_accepted() {
    for quiet in [true, false] {
        let tag = if quiet { "launcher-quiet" } else { "launcher" };
        let run = run_id(tag);
        let report = report_path(tag);
        let mut args = vec![
            "double-integrator",
            "--run-id",
            &run,
            "--mode",
            "lockstep",
            "--set",
            "zonoreach.k=60",
            "--timeout-ms",
            "2000",
            "--startup-timeout-ms",
            "300",
            "--report",
            &report,
            "--policy",
            "zonoreach",
            "--cpu",
            "0",
            "--planner-cpu",
            "0",
        ];
        if quiet {
            args.push("--quiet");
        }
        let (code, _, err) = controller(&args);
        assert!(
            code == Some(2)
                && err.contains("no run description from the plant")
                && !err.contains("Usage:"),
            "{err}"
        );
        assert_eq!(
            err.contains(&format!(
                "controller: run {run} (double-integrator, lockstep): waiting for the plant"
            )),
            !quiet,
            "{err}"
        );
        // The failed run leaves its report: status error and the cause.
        let text = std::fs::read_to_string(&report).unwrap();
        assert!(
            text.contains("\"error\"") && text.contains("no run description"),
            "{text}"
        );
        std::fs::remove_file(&report).unwrap();
    }
}
