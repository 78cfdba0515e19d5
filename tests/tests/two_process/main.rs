//! The two-process rig with real processes: `zonoreach run` (launcher), `plant-sim` and
//! `controller` over iceoryx2. Every test uses its own run id (so its own iceoryx2 domain and
//! services), stops every process it starts by pid, and checks that the run left no files in
//! `/dev/shm` or iceoryx2's directory.
//!
//! One test binary, by theme: [`matches_simulate`] (lockstep runs are `simulate` bit for bit),
//! [`faults`] (dead peers, signals, rogue messages, bad input), [`realtime`] (wall-clock pacing,
//! the safe command, reconnection), [`allocations`] (the controller's steady-state cycle),
//! [`record_replay`] (recordings and their replay), [`reports`] (a failed run's report),
//! [`python_plant`] (a plant in Python against the Rust controller), [`rust_plant`] (the
//! smallest plant in Rust, an example of `plant-sim`, against it), [`stops`] (a process or the
//! whole rig stopped and continued).

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use core::time::Duration;
use iceoryx2::prelude::*;
use serde_json::Value;
use std::path::Path;
use std::time::Instant;
use zonoreach_contract::ipc::{
    self, Command, CommandKind, Header, Mode, PlantState, Role, RunDescription, SystemId, Transport,
};
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_tests::rig::{Proc, alive, completed, leftovers, run_id, temp_dir, temporary_files};
use zonoreach_transport::endpoint;

fn json_file(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn zonoreach(args: &[&str]) -> (bool, Value, String) {
    let o = Proc::start("zonoreach", args).wait(Duration::from_secs(120));
    let v = serde_json::from_slice(&o.stdout).unwrap_or(Value::Null);
    (
        completed(o.status, &v),
        v,
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `zonoreach args` with its exit status (the CLI's table: 1 not reached, 2 bad input, 3 a
/// failure during the run, 4 a replay diverged).
fn zonoreach_code(args: &[&str]) -> (Option<i32>, Value, String) {
    let o = Proc::start("zonoreach", args).wait(Duration::from_secs(120));
    let v = serde_json::from_slice(&o.stdout).unwrap_or(Value::Null);
    (
        o.status.code(),
        v,
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Starts `zonoreach run` with `args` and returns it once the run is under way (an observer saw
/// state `seq`), with the pids of its plant-sim and controller.
fn launch_under_way(run: &str, args: &[&str], seq: u64) -> (Proc, Vec<u32>) {
    let launcher = Proc::start("zonoreach", args);
    {
        let peer = Peer::new("observer", run);
        let sub = peer
            .state_service(run)
            .subscriber_builder()
            .create()
            .unwrap();
        watch(&sub, "the run under way", &|s| s.header.seq >= seq);
    }
    let children = ["plant-sim", "controller"]
        .iter()
        .map(|n| find_pid(n, run).unwrap())
        .collect();
    (launcher, children)
}

/// Starts `controller` of run `run` with `args` (the scenario first), `--run-id` and
/// `--report report`.
fn start_controller(run: &str, report: &Path, args: &[&str]) -> Proc {
    let rest = ["--run-id", run, "--report", report.to_str().unwrap()];
    Proc::start("controller", &[args, &rest].concat())
}

/// Starts `plant-sim` of run `run` with `args` (the scenario first) and `--run-id`.
fn start_plant(run: &str, args: &[&str]) -> Proc {
    Proc::start("plant-sim", &[args, &["--run-id", run]].concat())
}

/// Starts the plant, then the controller, of run `run` ([`start_plant`],
/// [`start_controller`]).
fn start_pair(run: &str, plant: &[&str], controller: &[&str], report: &Path) -> (Proc, Proc) {
    (
        start_plant(run, plant),
        start_controller(run, report, controller),
    )
}

fn assert_clean(run: &str) {
    let left = leftovers(run);
    assert!(left.is_empty(), "run {run} left files behind: {left:?}");
}

/// The test's own iceoryx2 endpoint in a run's domain.
struct Peer {
    node: Option<Node<Transport>>,
    cfg: Config,
}

impl Peer {
    fn new(role: &str, run: &str) -> Self {
        set_log_level(LogLevel::Error);
        let cfg = endpoint::config(run).unwrap();
        let node = Some(endpoint::node(&format!("{role}-{run}"), &cfg).unwrap());
        Self { node, cfg }
    }
    fn node(&self) -> &Node<Transport> {
        self.node.as_ref().unwrap()
    }
    fn state_service(&self, run: &str) -> endpoint::Service<PlantState> {
        endpoint::services(self.node(), run).unwrap().0
    }
    fn command_service(&self, run: &str) -> endpoint::Service<Command> {
        endpoint::services(self.node(), run).unwrap().1
    }
    /// The plant's side of the handshake with the controller of run `run`, for `scenario`'s
    /// preset at `mode`: waits (at most 30 s) for the controller's description and answers it.
    /// Keep the ports until the run ends (the controller's resends stay in their queue; call
    /// `answer` again to answer them).
    fn handshake_as_plant(&self, run: &str, scenario: &str, mode: Mode) -> endpoint::Descriptions {
        let cfg = ScenarioConfig::load(scenario, None, &[]).unwrap();
        let mine = RunDescription::of(&cfg, mode, Role::Plant).unwrap();
        let d = endpoint::Descriptions::open(self.node(), run, mine).unwrap();
        let deadline = Instant::now() + Duration::from_secs(30);
        while d.answer().unwrap() == 0 {
            assert!(
                Instant::now() < deadline,
                "the controller never sent its description"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        d
    }
}

impl Drop for Peer {
    /// The test's node goes last: if the run's processes ended while it was alive, the run's
    /// domain is now the test's to release.
    fn drop(&mut self) {
        drop(self.node.take());
        endpoint::release_domain(&self.cfg);
    }
}

/// The first state on `sub` that satisfies `pred` (at most 30 s; `what` names it on failure).
fn watch(
    sub: &iceoryx2::port::subscriber::Subscriber<Transport, PlantState, ()>,
    what: &str,
    pred: &dyn Fn(&PlantState) -> bool,
) -> PlantState {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        while let Some(s) = sub.receive().unwrap() {
            if pred(&s) {
                return *s;
            }
        }
        assert!(Instant::now() < deadline, "never saw {what}");
        std::thread::sleep(Duration::from_micros(200));
    }
}

/// The pid of the process named `name` whose command line contains `run`.
fn find_pid(name: &str, run: &str) -> Option<u32> {
    for e in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(format!("/proc/{pid}/cmdline")) else {
            continue;
        };
        let args: Vec<String> = cmd
            .split(|&b| b == 0)
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        if args.first().is_some_and(|a| a.ends_with(name)) && args.iter().any(|a| a == run) {
            return Some(pid);
        }
    }
    None
}

mod allocations;
mod faults;
mod matches_simulate;
mod python_plant;
mod realtime;
mod record_replay;
mod reports;
mod rust_plant;
mod stops;
