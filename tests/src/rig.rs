//! Starting and stopping the real binaries in tests: where they are, unique run ids, children
//! that are always stopped by pid (even when the test panics), and the run's leftover files.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The directory holding the workspace's binaries (`target/<profile>/`), found from the test
/// executable (`target/<profile>/deps/<test>-<hash>`).
///
/// # Panics
/// If the binaries are not there: the two-process tests need `cargo test --workspace`, which
/// builds `zonoreach`, `controller` and `plant-sim` first.
#[must_use]
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("the test executable has a path");
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("tests run from target/<profile>/deps");
    let p = dir.join(name);
    assert!(
        p.is_file(),
        "{} not found: run the tests with `cargo test --workspace` so that the binaries are built",
        p.display()
    );
    p
}

/// A run id unique to this test process and `tag`, so parallel tests never share services.
#[must_use]
pub fn run_id(tag: &str) -> String {
    format!("t{}-{tag}", std::process::id())
}

/// A fresh temporary directory for `tag`.
#[must_use]
pub fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("zonoreach-it-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// A child process that is killed (SIGKILL, by its pid) and reaped when dropped, so a failing
/// test leaves nothing running.
pub struct Proc {
    child: Option<Child>,
    /// Its pid.
    pub pid: u32,
}

impl Proc {
    /// Starts `bin(name)` with `args`, stdout discarded, stderr captured.
    ///
    /// # Panics
    /// If it cannot start.
    #[must_use]
    pub fn start(name: &str, args: &[&str]) -> Self {
        Self::start_program(&bin(name), args)
    }

    /// Starts `program` with `args`, stdout discarded, stderr captured.
    ///
    /// # Panics
    /// If it cannot start.
    #[must_use]
    pub fn start_program(program: &Path, args: &[&str]) -> Self {
        let child = Command::new(program)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the binary");
        let pid = child.id();
        Self {
            child: Some(child),
            pid,
        }
    }

    /// Sends `sig` to the process.
    pub fn signal(&self, sig: i32) {
        // A child we have not reaped yet.
        zonoreach_transport::rt::signal(self.pid, sig);
    }

    /// Whether it has exited (without reaping the output).
    pub fn exited(&mut self) -> bool {
        self.child
            .as_mut()
            .is_some_and(|c| matches!(c.try_wait(), Ok(Some(_))))
    }

    /// Waits at most `limit` for it to exit and returns its output; kills it (and panics) if it
    /// does not.
    ///
    /// # Panics
    /// If it is still running after `limit`.
    pub fn wait(mut self, limit: Duration) -> Output {
        let deadline = Instant::now() + limit;
        while !self.exited() {
            if Instant::now() > deadline {
                self.signal(libc::SIGKILL);
                panic!("pid {} still running after {limit:?}; killed", self.pid);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let child = self.child.take().expect("child present");
        child.wait_with_output().expect("collect output")
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Whether `zonoreach` exited as it should: 0, or 1 with a summary whose status is not
/// `reached` (`simulate` and `run` exit 1 for a run that ended without reaching the target;
/// `summary` is their `--json` output).
#[must_use]
pub fn completed(status: std::process::ExitStatus, summary: &serde_json::Value) -> bool {
    match status.code() {
        Some(0) => true,
        Some(1) => summary["status"].as_str().is_some_and(|s| s != "reached"),
        _ => false,
    }
}

/// Whether a process with this pid exists (and is not a zombie).
#[must_use]
pub fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| {
            let state = s.rsplit(')').next().unwrap_or("").trim_start();
            !state.starts_with('Z')
        })
        .unwrap_or(false)
}

/// Files of run `run_id` in `/dev/shm` and iceoryx2's directory.
#[must_use]
pub fn leftovers(run_id: &str) -> Vec<PathBuf> {
    let cfg = zonoreach_transport::endpoint::config(run_id).expect("valid run id");
    zonoreach_transport::endpoint::leftover_files(&cfg)
}

/// Names in `dir` that start with '.': the temporary files an atomic write leaves if it does not
/// finish (a complete run leaves none).
#[must_use]
pub fn temporary_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .expect("the output directory is readable")
        .map(|e| {
            e.expect("a directory entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .filter(|n| n.starts_with('.'))
        .collect()
}
