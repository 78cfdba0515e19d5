//! `zonoreach run`: the two-process lockstep rig (plant-sim and controller over iceoryx2) gives
//! the same trajectory, bit for bit, as the in-process `zonoreach simulate`.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("zonoreach-run-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn zonoreach(args: &[&str], out: &PathBuf) -> (bool, Value, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_zonoreach"))
        .args(args)
        .arg("--out")
        .arg(out)
        .arg("--json")
        .output()
        .unwrap();
    (
        o.status.success(),
        serde_json::from_slice(&o.stdout).unwrap_or(Value::Null),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn same_as_simulate(scenario: &str) {
    let (a, b) = (
        dir(&format!("{scenario}-sim")),
        dir(&format!("{scenario}-run")),
    );
    let (ok, sim, err) = zonoreach(&["simulate", scenario], &a);
    assert!(ok, "{err}");
    let run_id = format!("test-{}-{scenario}", std::process::id());
    let (ok, run, err) = zonoreach(&["run", scenario, "--run-id", &run_id], &b);
    assert!(ok, "{err}");
    assert_eq!(
        run["trajectory_sha256"], sim["trajectory_sha256"],
        "{scenario}: two processes must match in-process"
    );
    assert_eq!(run["status"], sim["status"]);
    assert_eq!(run["steps"], sim["steps"]);
    assert_eq!(run["mode"], "lockstep");
    assert_eq!(run["processes"], 2);
    assert_eq!(run["rejected_messages"], 0);
    // Reported honestly: iceoryx2 0.10 allocates once per loan (see README).
    assert!(run["allocations_after_init"].as_u64().is_some());
    assert_eq!(
        std::fs::read_to_string(a.join("trajectory.csv")).unwrap(),
        std::fs::read_to_string(b.join("trajectory.csv")).unwrap()
    );
    assert!(!b.join(format!(".controller-report-{run_id}.json")).exists());
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

#[test]
fn double_integrator_two_processes_match_simulate() {
    same_as_simulate("double-integrator");
}

#[test]
fn pendulum_two_processes_match_simulate() {
    same_as_simulate("pendulum");
}

#[test]
fn pendulum_as_printed_two_processes_match_simulate() {
    same_as_simulate("pendulum-as-printed");
}

#[test]
fn dubins_two_processes_match_simulate() {
    same_as_simulate("dubins");
}

#[test]
fn bad_input_is_refused_before_anything_starts() {
    let d = dir("bad");
    let (ok, _, err) = zonoreach(&["run", "cartpole"], &d);
    assert!(!ok && err.contains("unknown scenario"), "{err}");
    let (ok, _, err) = zonoreach(&["run", "pendulum", "--run-id", "a/b"], &d);
    assert!(!ok && err.contains("run id"), "{err}");
    let (ok, _, err) = zonoreach(&["run", "pendulum", "--mode", "realtime"], &d);
    assert!(!ok && err.contains("realtime"), "{err}");
    assert!(!d.join("summary.json").exists());
}
