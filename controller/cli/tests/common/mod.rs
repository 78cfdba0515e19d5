//! Helpers shared by the CLI tests (`mod common;` in each test crate).

use serde_json::Value;
use std::process::Command;

/// Runs the `zonoreach` binary: (completed, stdout parsed as JSON or `Null`, stderr), where
/// completed is exit status 0, or 1 with a JSON summary whose status is not `reached` (a run that
/// ended without reaching the target, as `simulate` and `run` report it; a run that did not
/// reach counts as completed only with `--json`, whose summary says so).
pub fn zonoreach(args: &[&str]) -> (bool, Value, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_zonoreach"))
        .args(args)
        .output()
        .unwrap();
    let v = serde_json::from_slice(&o.stdout).unwrap_or(Value::Null);
    (
        completed(o.status.code(), &v),
        v,
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Exit status 0, or 1 for a summary `v` that did not reach the target.
pub fn completed(code: Option<i32>, v: &Value) -> bool {
    match code {
        Some(0) => true,
        Some(1) => v["status"].as_str().is_some_and(|s| s != "reached"),
        _ => false,
    }
}
