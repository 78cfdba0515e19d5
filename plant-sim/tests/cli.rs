//! The `plant-sim` binary's command line (clap): `--help` and `-h` explain every option with
//! examples and exit 0; a usage error (an unknown option, a bad value, a missing or repeated
//! option) exits 2 with clap's message naming the option; bad input found after parsing exits 2
//! with its cause, before the process touches shared memory; the launcher's arguments are
//! accepted. (This test target also makes `cargo test --workspace` build the binary, which the
//! two-process tests of the `tests` crate start.)

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

#[path = "../../tests/src/run_to_end.rs"]
mod run_to_end;

use std::time::Duration;

/// The binary's exit code, stdout and stderr for `args` (killed, and the test failed, if it
/// is still running after 30 s).
fn plant_sim(args: &[&str]) -> (Option<i32>, String, String) {
    let bin = std::path::Path::new(env!("CARGO_BIN_EXE_plant-sim"));
    run_to_end::run_to_end(bin, args, Duration::from_secs(30))
}

/// A run id of this test process alone.
fn run_id(tag: &str) -> String {
    format!("plant-cli-{}-{tag}", std::process::id())
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn help_explains_every_option_with_the_examples() {
    for help in ["--help", "-h"] {
        // Help wins over the missing required option.
        for args in [vec![help], vec!["pendulum", help]] {
            let (code, out, err) = plant_sim(&args);
            assert_eq!(code, Some(0), "{args:?}: {err}");
            assert!(
                out.contains("Usage: plant-sim [OPTIONS] --run-id <ID> <SCENARIO>"),
                "{out}"
            );
            for option in [
                "<SCENARIO>",
                "--run-id",
                "--mode",
                "--config",
                "--set",
                "--timeout-ms",
                "--startup-timeout-ms",
                "--max-missed",
                "--safe-u",
                "--report",
                "--record",
                "--quiet",
                "--cpu",
                "--rt-priority",
                "--lock-memory",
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
    let (code, _, err) = plant_sim(&["pendulum", "--run-id", "x", "--bogus"]);
    assert!(
        code == Some(2)
            && err.contains("error: unexpected argument '--bogus' found")
            && err.contains("Usage: plant-sim")
            && err.contains("--help"),
        "{err}"
    );
    let (code, _, err) = plant_sim(&["pendulum"]);
    assert!(
        code == Some(2)
            && err.contains("the following required arguments were not provided")
            && err.contains("--run-id <ID>"),
        "{err}"
    );
    let (code, _, err) = plant_sim(&[
        "pendulum", "--run-id", "a", "--safe-u", "0", "--safe-u", "1",
    ]);
    assert!(
        code == Some(2) && err.contains("--safe-u is given twice; give it once"),
        "{err}"
    );
    for (extra, option, why) in [
        (
            &["--timeout-ms", "soon"][..],
            "--timeout-ms <MS>",
            "whole number of milliseconds",
        ),
        (
            &["--timeout-ms", "-1"],
            "--timeout-ms <MS>",
            "whole number of milliseconds",
        ),
        (
            &["--startup-timeout-ms", "1e3"],
            "--startup-timeout-ms <MS>",
            "whole number",
        ),
        (
            &["--mode", "fast"],
            "--mode <MODE>",
            "[possible values: lockstep, realtime]",
        ),
        (
            &["--max-missed", "0"],
            "--max-missed <N>",
            "0 is not in 1..",
        ),
        (&["--safe-u", "nan"], "--safe-u <U>", "give a finite number"),
        (
            &["--rt-priority", "high"],
            "--rt-priority <P>",
            "invalid digit",
        ),
    ] {
        let args: Vec<&str> = ["pendulum", "--run-id", "x"]
            .iter()
            .chain(extra)
            .copied()
            .collect();
        let (code, _, err) = plant_sim(&args);
        assert!(
            code == Some(2) && err.contains(option) && err.contains(why),
            "{extra:?}: {err}"
        );
    }
    let (code, _, err) = plant_sim(&["cartpole", "--run-id", "x"]);
    assert!(
        code == Some(2) && err.contains("invalid value 'cartpole' for '<SCENARIO>'"),
        "{err}"
    );
    let (code, _, err) = plant_sim(&["pendulum", "--run-id", "a/b"]);
    assert!(code == Some(2) && err.contains("run id 'a/b'"), "{err}");
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn bad_input_is_refused_with_the_cause() {
    for (extra, why) in [
        (
            &["--safe-u", "7"][..],
            "--safe-u 7.0 is outside the input box [-2.0, 2.0]",
        ),
        (&["--cpu", "100000"], "--cpu 100000: this machine has CPUs"),
        (
            &["--config", "/nonexistent/zonoreach.toml"],
            "cannot read --config /nonexistent/",
        ),
        (&["--set", "model.u_max=0"], "model.u_max"),
        (
            &["--report", "/proc/zonoreach-no-such-dir/p.json"],
            "cannot write --report",
        ),
    ] {
        let args: Vec<&str> = ["pendulum", "--run-id", "x"]
            .iter()
            .chain(extra)
            .copied()
            .collect();
        let (code, _, err) = plant_sim(&args);
        assert!(
            code == Some(2) && err.contains("plant-sim: error: ") && err.contains(why),
            "{extra:?}: {err}"
        );
        assert!(
            !err.contains("waiting for the controller"),
            "{extra:?}: {err}"
        );
    }
}

/// The arguments `zonoreach run` passes (controller/cli/src/run.rs: `common_args` and
/// `spawn_children`; no real-time priority, so that a privileged test run does not run under
/// SCHED_FIFO), with a short start-up wait and no controller: parsed and checked, the plant
/// waits for the controller, says so unless `--quiet`, and gives up naming it.
#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn the_launchers_arguments_are_accepted() {
    for quiet in [true, false] {
        let run = run_id(if quiet { "launcher-quiet" } else { "launcher" });
        let dir = std::env::temp_dir().join(&run);
        let report = dir.join("plant.json");
        let record = dir.join("rec");
        std::fs::create_dir_all(&dir).unwrap();
        let safe_u = (-0.5f64).to_string();
        let mut args = vec![
            "double-integrator",
            "--run-id",
            &run,
            "--mode",
            "realtime",
            "--set",
            "x0=[0.4,0.2]",
            "--timeout-ms",
            "2000",
            "--startup-timeout-ms",
            "300",
            "--report",
            report.to_str().unwrap(),
            "--max-missed",
            "10",
            "--safe-u",
            &safe_u,
            "--record",
            record.to_str().unwrap(),
            "--cpu",
            "0",
        ];
        if quiet {
            args.push("--quiet");
        }
        let (code, _, err) = plant_sim(&args);
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(
            code == Some(2)
                && err.contains("no controller sent its run description")
                && !err.contains("Usage:"),
            "{err}"
        );
        assert_eq!(
            err.contains(&format!(
                "plant-sim: run {run} (double-integrator, realtime): waiting for the controller"
            )),
            !quiet,
            "{err}"
        );
    }
}
