//! Starting and stopping the real binaries in tests: built fresh on first use and found, unique
//! run ids, children that are always stopped by pid (even when the test panics), and the run's
//! leftover files.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// A binary (`--bin`) or an example (`--example`) of a package.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Bin,
    Example,
}

/// The workspace's programs the tests start, by group: (kind, name, package). A group is built
/// by one `cargo build` on first use of any of its programs, so that a test which starts one
/// program never waits for another's build while the first one's start-up wait runs out. The
/// rig's group also holds what `zonoreach run` starts from its own directory (`plant-sim`,
/// `controller`).
const GROUPS: [&[(Kind, &str, &str)]; 2] = [
    &[
        (Kind::Bin, "controller", "zonoreach-runtime"),
        (Kind::Bin, "plant-sim", "zonoreach-plant-sim"),
        (Kind::Bin, "zonoreach", "zonoreach-cli"),
        (Kind::Example, "plant", "zonoreach-plant-sim"),
    ],
    &[
        (Kind::Bin, "ipc-echo", "zonoreach-benches"),
        (Kind::Bin, "bench-medians", "zonoreach-benches"),
    ],
];

/// The path of the workspace's binary `name`, built for this test's profile on first use in
/// this test process (with the rest of its group, `GROUPS`), so a test never runs a stale
/// build.
///
/// The build is `$CARGO build -p <package>... --bin <name>... --example <name>...`
/// (`--release` when this test runs from `target/release`, `--profile <p>` from another
/// profile's directory) against the workspace's manifest and into this test's target directory
/// ([`target_dir`]); when everything is up to date it costs one no-op `cargo build`.
///
/// # Panics
/// For a binary that is not one of the workspace's, or if the build fails (with cargo's
/// stderr).
#[must_use]
pub fn bin(name: &str) -> PathBuf {
    program(Kind::Bin, name)
}

/// The path of the workspace's example `name` (`<package>/examples/<name>.rs`), built as
/// [`bin`] builds a binary.
///
/// # Panics
/// For an example that is not one of the workspace's, or if the build fails (with cargo's
/// stderr).
#[must_use]
pub fn example(name: &str) -> PathBuf {
    program(Kind::Example, name)
}

/// [`bin`] or [`example`].
fn program(kind: Kind, name: &str) -> PathBuf {
    static BUILT: [OnceLock<Vec<PathBuf>>; GROUPS.len()] =
        [const { OnceLock::new() }; GROUPS.len()];
    let (g, i) = GROUPS
        .iter()
        .enumerate()
        .find_map(|(g, group)| {
            let i = group.iter().position(|&(k, n, _)| k == kind && n == name)?;
            Some((g, i))
        })
        .unwrap_or_else(|| panic!("{name} is not a program of the workspace the tests know"));
    BUILT[g].get_or_init(|| build(GROUPS[g]))[i].clone()
}

/// The target directory the tests run from and [`bin`] builds into (`CARGO_TARGET_DIR` when set
/// and absolute, else the directory holding `<profile>/deps/<test executable>`).
///
/// # Panics
/// If the test executable is not in a cargo target directory.
#[must_use]
pub fn target_dir() -> PathBuf {
    Layout::of_this_test().target_dir
}

/// Where this test executable was built: the target directory, the profile and the target
/// triple (with `--target`).
struct Layout {
    target_dir: PathBuf,
    profile: String,
    triple: Option<String>,
}

impl Layout {
    /// From the test executable's path, `<target>/[<triple>/]<profile>/deps/<test>-<hash>`
    /// (the target directory is the one with cargo's `CACHEDIR.TAG`).
    fn of_this_test() -> Self {
        let exe = std::env::current_exe().expect("the test executable has a path");
        let profile_dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("tests run from <target>/<profile>/deps");
        let name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned());
        let profile = name(profile_dir).expect("a profile directory has a name");
        let up = profile_dir.parent().expect("a target directory");
        let (derived, triple) = match up.parent() {
            Some(root)
                if !up.join("CACHEDIR.TAG").is_file() && root.join("CACHEDIR.TAG").is_file() =>
            {
                (root.to_path_buf(), name(up))
            }
            _ => (up.to_path_buf(), None),
        };
        let target_dir = std::env::var_os("CARGO_TARGET_DIR")
            .map(PathBuf::from)
            .filter(|d| d.is_absolute())
            .unwrap_or(derived);
        Self {
            target_dir,
            profile,
            triple,
        }
    }
}

/// Builds the programs of `group` for this test's profile and target; their paths, in the
/// group's order (from cargo's artifact messages).
fn build(group: &[(Kind, &str, &str)]) -> Vec<PathBuf> {
    let lay = Layout::of_this_test();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate is in the workspace")
        .to_path_buf();
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut cmd = Command::new(&cargo);
    cmd.current_dir(&root)
        .arg("build")
        .arg("--manifest-path")
        .arg(root.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&lay.target_dir)
        .arg("--message-format=json-render-diagnostics");
    let mut packages: Vec<&str> = group.iter().map(|&(.., p)| p).collect();
    packages.sort_unstable();
    packages.dedup();
    for p in packages {
        cmd.args(["-p", p]);
    }
    for &(kind, name, _) in group {
        cmd.args([kind.flag(), name]);
    }
    match lay.profile.as_str() {
        "debug" => {}
        "release" => {
            cmd.arg("--release");
        }
        other => {
            cmd.args(["--profile", other]);
        }
    }
    if let Some(t) = &lay.triple {
        cmd.args(["--target", t]);
    }
    let out = cmd.stdin(Stdio::null()).output().unwrap_or_else(|e| {
        panic!(
            "cannot run {} to build the tests' programs: {e}",
            cargo.to_string_lossy()
        )
    });
    assert!(
        out.status.success(),
        "building the tests' programs failed ({cmd:?}):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let artifacts: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .filter(|m: &serde_json::Value| m["reason"] == "compiler-artifact")
        .collect();
    let profile_dir = lay
        .target_dir
        .join(lay.triple.unwrap_or_default())
        .join(&lay.profile);
    group
        .iter()
        .map(|&(kind, name, _)| {
            let kind_name = match kind {
                Kind::Bin => "bin",
                Kind::Example => "example",
            };
            let p = artifacts
                .iter()
                .filter(|m| m["target"]["name"] == name && m["target"]["kind"][0] == kind_name)
                .find_map(|m| m["executable"].as_str().map(PathBuf::from))
                .unwrap_or_else(|| match kind {
                    Kind::Bin => profile_dir.join(name),
                    Kind::Example => profile_dir.join("examples").join(name),
                });
            assert!(
                p.is_file(),
                "cargo built {name} but {} is not a file",
                p.display()
            );
            p
        })
        .collect()
}

impl Kind {
    /// Cargo's option selecting a target of this kind.
    fn flag(self) -> &'static str {
        match self {
            Self::Bin => "--bin",
            Self::Example => "--example",
        }
    }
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
        // The result's manifest is the directory's own bookkeeping, not a temporary.
        .filter(|n| n.starts_with('.') && n != ".zonoreach-result.json")
        .collect()
}
