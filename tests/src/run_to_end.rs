//! Runs a program to its end under a time limit: its exit code, stdout and stderr. A program
//! still running at the limit is killed (by its pid: `Child::kill`) and the caller panics, so
//! a test never leaves it behind. One file for every crate's CLI tests: the `tests` crate
//! exports it, and `controller/runtime/tests/controller_cli.rs` and `plant-sim/tests/cli.rs`
//! include it by path (they cannot depend on the `tests` crate, which depends on them).

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// `program args` with stdin closed, run until it exits (at most `limit`): (exit code, stdout,
/// stderr). Panics, after killing it, if it is still running at `limit`.
///
/// # Panics
/// If the program cannot be started, or is still running at `limit`.
#[must_use]
pub fn run_to_end(program: &Path, args: &[&str], limit: Duration) -> (Option<i32>, String, String) {
    let mut child = Command::new(program)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", program.display()));
    let deadline = Instant::now() + limit;
    while child.try_wait().ok().flatten().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            let o = child.wait_with_output();
            let err = o.map(|o| String::from_utf8_lossy(&o.stderr).into_owned());
            panic!(
                "{} {args:?} did not end within {limit:?}: {}",
                program.display(),
                err.unwrap_or_default()
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let Output {
        status,
        stdout,
        stderr,
    } = child
        .wait_with_output()
        .unwrap_or_else(|e| panic!("cannot wait for {}: {e}", program.display()));
    (
        status.code(),
        String::from_utf8_lossy(&stdout).into_owned(),
        String::from_utf8_lossy(&stderr).into_owned(),
    )
}
