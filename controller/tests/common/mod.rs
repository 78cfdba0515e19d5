//! Helpers shared by the CLI tests (`mod common;` in each test crate).

use serde_json::Value;
use std::process::Command;

/// Runs the `zonoreach` binary: (success, stdout parsed as JSON or `Null`, stderr).
pub fn zonoreach(args: &[&str]) -> (bool, Value, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_zonoreach"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.success(),
        serde_json::from_slice(&o.stdout).unwrap_or(Value::Null),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}
