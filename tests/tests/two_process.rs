//! The two-process rig with real processes: `zonoreach run` (launcher), `plant-sim` and
//! `controller` over iceoryx2. Every test uses its own run id (so its own iceoryx2 domain and
//! services), stops every process it starts by pid, and checks that the run left no files in
//! `/dev/shm` or iceoryx2's directory.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use core::time::Duration;
use iceoryx2::prelude::*;
use serde_json::Value;
use std::path::Path;
use std::time::Instant;
use zonoreach_shared::ipc::{
    self, Command, CommandKind, Header, PlantState, SystemId, Transport, endpoint,
};
use zonoreach_tests::rig::{Proc, alive, leftovers, run_id, temp_dir, temporary_files};

fn json_file(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn zonoreach(args: &[&str]) -> (bool, Value, String) {
    let o = Proc::start("zonoreach", args).wait(Duration::from_secs(120));
    (
        o.status.success(),
        serde_json::from_slice(&o.stdout).unwrap_or(Value::Null),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn assert_clean(run: &str) {
    let left = leftovers(run);
    assert!(left.is_empty(), "run {run} left files behind: {left:?}");
}

fn same_as_simulate(scenario: &str) {
    same_as_simulate_with(scenario, "zonoreach", 2);
}

fn same_as_simulate_with(scenario: &str, policy: &str, runs: usize) {
    same_as_simulate_brt(scenario, policy, runs, "grid");
}

fn same_as_simulate_brt(scenario: &str, policy: &str, runs: usize, brt: &str) {
    let d = temp_dir(&format!("{scenario}-{policy}-{brt}"));
    let (sim_dir, run_dir) = (d.join("sim"), d.join("run"));
    let (ok, sim, err) = zonoreach(&[
        "simulate",
        scenario,
        "--policy",
        policy,
        "--brt",
        brt,
        "--out",
        sim_dir.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "{err}");
    for attempt in 0..runs {
        let id = run_id(&format!("{scenario}-{policy}-{brt}-{attempt}"));
        let (ok, run, err) = zonoreach(&[
            "run",
            scenario,
            "--policy",
            policy,
            "--brt",
            brt,
            "--run-id",
            &id,
            "--out",
            run_dir.to_str().unwrap(),
            "--json",
        ]);
        assert!(ok, "{err}");
        assert_eq!(
            run["trajectory_sha256"], sim["trajectory_sha256"],
            "{scenario}: two processes must match in-process (run {attempt})"
        );
        assert_eq!(run["status"], sim["status"]);
        assert_eq!(run["steps"], sim["steps"]);
        assert_eq!(run["mode"], "lockstep");
        assert_eq!(run["processes"], 2);
        assert_eq!(run["rejected_messages"], 0);
        assert_eq!(run["policy"], policy);
        assert_eq!(run["solver"]["solves"], sim["solver"]["solves"]);
        // No heap allocation in the controller's steady-state cycle, IPC included; iceoryx2's
        // one small block per published command comes from the fixed pool, which never fills.
        // The QP/NLP solvers of the MPC baselines allocate inside their solve (measured and
        // reported, README).
        if run["step_allocates"] == false {
            assert_eq!(run["allocations_after_init"], 0, "{run}");
        } else {
            println!(
                "{scenario} {policy}: {} heap allocations after init",
                run["allocations_after_init"]
            );
        }
        assert_eq!(run["pool_fallbacks_after_init"], 0);
        // One pool block per published command, plus at most a few when iceoryx2 updates a
        // port's connections (a peer port that appeared late on a loaded machine).
        let (pool, cycles) = (
            run["pool_allocations_after_init"].as_u64().unwrap(),
            run["cycles_after_init"].as_u64().unwrap(),
        );
        assert!(
            pool >= cycles && pool <= cycles + 4,
            "{pool} pool blocks in {cycles} cycles"
        );
        assert!(run["pool_high_water"].as_u64().unwrap() <= 4);
        assert_eq!(run["shm_files_left"], 0);
        assert_eq!(
            run["ipc"]["commands_on_time"],
            run["steps"].as_u64().unwrap() + 1
        );
        assert!(run["ipc"]["rtt_us"]["p50"].as_f64().unwrap() > 0.0);
        assert_eq!(
            std::fs::read_to_string(sim_dir.join("trajectory.csv")).unwrap(),
            std::fs::read_to_string(run_dir.join("trajectory.csv")).unwrap()
        );
        let stray = temporary_files(&run_dir);
        assert!(stray.is_empty(), "temporary files left: {stray:?}");
        assert_clean(&id);
    }
    std::fs::remove_dir_all(&d).unwrap();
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
fn exact_backend_runs_as_two_processes_and_matches_simulate() {
    same_as_simulate_brt("double-integrator", "zonoreach", 1, "exact");
    same_as_simulate_brt("dubins", "zonoreach", 1, "exact");
    same_as_simulate_brt("quad-integrator", "zonoreach", 1, "exact");
}

#[test]
fn baselines_run_as_two_processes_and_match_simulate() {
    same_as_simulate_with("double-integrator", "time-optimal", 1);
    same_as_simulate_with("double-integrator", "mpc", 1);
    same_as_simulate_with("pendulum", "nmpc", 1);
    same_as_simulate_with("dubins", "nmpc", 1);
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

#[test]
fn killing_the_plant_stops_the_controller_with_the_cause() {
    let run = run_id("kill-plant");
    let d = temp_dir("kill-plant");
    let report = d.join("c.json");
    // A 5 s timeout: only the liveness check can end the controller quickly.
    let controller = Proc::start(
        "controller",
        &[
            "double-integrator",
            "--run-id",
            &run,
            "--report",
            report.to_str().unwrap(),
            "--timeout-ms",
            "5000",
        ],
    );
    let plant = Proc::start(
        "plant-sim",
        &[
            "double-integrator",
            "--run-id",
            &run,
            "--timeout-ms",
            "5000",
        ],
    );
    // Watch the run and kill the plant once it is under way.
    {
        let peer = Peer::new("observer", &run);
        let sub = peer
            .state_service(&run)
            .subscriber_builder()
            .create()
            .unwrap();
        watch(&sub, "the run under way", &|s| s.header.seq >= 20);
    }
    plant.signal(libc::SIGKILL);
    let killed = Instant::now();
    let o = controller.wait(Duration::from_secs(10));
    let noticed = killed.elapsed();
    let err = String::from_utf8_lossy(&o.stderr);
    println!("controller noticed the dead plant after {noticed:?}: {err}");
    assert!(!o.status.success());
    assert!(err.contains("plant-sim process died"), "{err}");
    // It did not wait for its 5 s timeout.
    assert!(noticed < Duration::from_secs(4), "{noticed:?}");
    assert!(!report.exists(), "a failed controller writes no report");
    let _ = plant.wait(Duration::from_secs(5));
    assert_clean(&run);

    // Through the launcher: it reports the cause and cleans up.
    let run2 = run_id("kill-plant-launcher");
    let launcher = Proc::start(
        "zonoreach",
        &[
            "run",
            "double-integrator",
            "--run-id",
            &run2,
            "--out",
            d.join("out").to_str().unwrap(),
            "--timeout-ms",
            "5000",
        ],
    );
    let mut launcher = launcher;
    let deadline = Instant::now() + Duration::from_secs(30);
    let plant_pid = loop {
        if let Some(p) = find_pid("plant-sim", &run2) {
            break p;
        }
        if launcher.exited() || Instant::now() > deadline {
            let o = launcher.wait(Duration::from_secs(1));
            panic!(
                "the launcher ended before its plant was seen: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    std::thread::sleep(Duration::from_millis(300));
    // SAFETY: kill(2) on the plant-sim process of this test's run.
    unsafe { libc::kill(plant_pid as libc::pid_t, libc::SIGKILL) };
    let o = launcher.wait(Duration::from_secs(10));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("plant-sim was killed (SIGKILL)") && err.contains("died"),
        "{err}"
    );
    assert!(!d.join("out").join("summary.json").exists());
    assert_clean(&run2);
    std::fs::remove_dir_all(&d).unwrap();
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

#[test]
fn realtime_plant_applies_the_safe_command_and_a_new_controller_takes_over() {
    let run = run_id("kill-controller");
    let d = temp_dir("kill-controller");
    let (plant_report, c1, c2) = (d.join("plant.json"), d.join("c1.json"), d.join("c2.json"));
    let max_missed = 10;
    let plant = Proc::start(
        "plant-sim",
        &[
            "double-integrator",
            "--run-id",
            &run,
            "--mode",
            "realtime",
            "--max-missed",
            &max_missed.to_string(),
            "--report",
            plant_report.to_str().unwrap(),
            "--timeout-ms",
            "10000",
        ],
    );
    let controller_args = |report: &Path| {
        vec![
            "double-integrator".to_string(),
            "--run-id".into(),
            run.clone(),
            "--mode".into(),
            "realtime".into(),
            "--report".into(),
            report.display().to_string(),
        ]
    };
    let a1 = controller_args(&c1);
    let first = Proc::start(
        "controller",
        &a1.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    let peer = Peer::new("observer", &run);
    let sub = peer
        .state_service(&run)
        .subscriber_builder()
        .create()
        .unwrap();
    let wait_for = |what: &str, pred: &dyn Fn(&PlantState) -> bool| watch(&sub, what, pred);
    // Kill it once it has been commanding the plant for a while.
    let commands = peer
        .command_service(&run)
        .subscriber_builder()
        .create()
        .unwrap();
    let mut applied = 0;
    let deadline = Instant::now() + Duration::from_secs(30);
    while applied < 20 {
        while let Some(c) = commands.receive().unwrap() {
            if c.kind == CommandKind::Apply as u32 {
                applied += 1;
            }
        }
        assert!(Instant::now() < deadline, "the controller never got going");
        std::thread::sleep(Duration::from_micros(200));
    }
    let kill_seq = wait_for("the next state", &|_| true).header.seq as usize;
    first.signal(libc::SIGKILL);
    let _ = first.wait(Duration::from_secs(5));
    let safe = wait_for("the safe command after the kill", &|s| {
        s.flags & PlantState::FLAG_SAFE_COMMAND != 0 && s.header.seq as usize > kill_seq
    });
    // A controller started again reconnects and the run continues to the target.
    let a2 = controller_args(&c2);
    let second = Proc::start(
        "controller",
        &a2.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    let o = plant.wait(Duration::from_secs(30));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o2 = second.wait(Duration::from_secs(10));
    assert!(
        o2.status.success(),
        "{}",
        String::from_utf8_lossy(&o2.stderr)
    );
    drop(sub);
    drop(commands);
    drop(peer);

    let p = json_file(&plant_report);
    let r2 = json_file(&c2);
    assert_eq!(p["mode"], "realtime");
    assert_eq!(p["status"], "finished", "{p}");
    assert_eq!(r2["status"], "reached", "{r2}\n{p}");
    assert!(p["safe_steps"].as_u64().unwrap() >= 1);
    let rows = p["rows"].as_array().unwrap();
    let first_safe = rows
        .iter()
        .position(|r| r["safe"] == true && r["seq"].as_u64().unwrap() as usize > kill_seq)
        .unwrap();
    // The safe command came within the configured number of periods of the last command.
    let Some(last_answer) = rows[..first_safe]
        .iter()
        .rposition(|r| r["answered"] == true || r["late"] == true)
    else {
        let brief: Vec<String> = rows[..first_safe + 5]
            .iter()
            .map(|r| format!("{}:{}{}", r["seq"], r["answered"], r["safe"]))
            .collect();
        panic!("no command before the safe one (kill at {kill_seq}): {brief:?}\n{r2}");
    };
    assert!(
        first_safe - last_answer <= max_missed,
        "safe command {} periods after the last command",
        first_safe - last_answer
    );
    assert_eq!(rows[first_safe]["u"], 0.0);
    assert!(safe.header.seq as usize > first_safe);
    // Recorded: the episode, and the run went on with commands after it.
    let episodes = p["safe_episodes"].as_array().unwrap();
    assert!(
        episodes.iter().all(|e| e["to_t"].is_number()),
        "every safe episode ended when commands returned: {episodes:?}"
    );
    assert!(
        rows[first_safe..]
            .iter()
            .any(|r| r["answered"] == true || r["late"] == true)
    );
    // The controller's own steady state allocated nothing on the heap.
    assert_eq!(r2["alloc"]["allocations_after_init"], 0);
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn sigterm_to_the_launcher_stops_both_children_and_leaves_complete_files() {
    let run = run_id("sigterm");
    let d = temp_dir("sigterm");
    let out = d.join("out");
    let launcher = Proc::start(
        "zonoreach",
        &[
            "run",
            "dubins",
            "--mode",
            "realtime",
            "--run-id",
            &run,
            "--out",
            out.to_str().unwrap(),
        ],
    );
    {
        let peer = Peer::new("observer", &run);
        let sub = peer
            .state_service(&run)
            .subscriber_builder()
            .create()
            .unwrap();
        watch(&sub, "the run under way", &|s| s.header.seq >= 30);
    }
    let children: Vec<u32> = ["plant-sim", "controller"]
        .iter()
        .map(|n| find_pid(n, &run).unwrap())
        .collect();
    launcher.signal(libc::SIGTERM);
    let o = launcher.wait(Duration::from_secs(15));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("interrupted by SIGTERM"), "{err}");
    for pid in children {
        assert!(!alive(pid), "child {pid} still running");
    }
    // What was written is complete: valid JSON, a CSV of whole rows, no temporary files.
    let s = json_file(&out.join("summary.json"));
    assert_eq!(s["status"], "interrupted");
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert!(csv.ends_with('\n'));
    let cols = csv.lines().next().unwrap().split(',').count();
    assert!(csv.lines().all(|l| l.split(',').count() == cols));
    assert!(csv.lines().count() > 30);
    assert!(
        std::fs::read_to_string(out.join("plot.svg"))
            .unwrap()
            .trim_end()
            .ends_with("</svg>")
    );
    let stray = temporary_files(&out);
    assert!(stray.is_empty(), "{stray:?}");
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn rogue_states_are_rejected_counted_and_answered_with_hold() {
    let run = run_id("rogue");
    let d = temp_dir("rogue");
    let report = d.join("c.json");
    // The test plays the plant.
    let peer = Peer::new("plant", &run);
    let publisher = peer
        .state_service(&run)
        .publisher_builder()
        .create()
        .unwrap();
    let sub = peer
        .command_service(&run)
        .subscriber_builder()
        .create()
        .unwrap();
    let controller = Proc::start(
        "controller",
        &[
            "pendulum",
            "--run-id",
            &run,
            "--report",
            report.to_str().unwrap(),
            "--timeout-ms",
            "10000",
        ],
    );
    let state_svc = peer.state_service(&run);
    let deadline = Instant::now() + Duration::from_secs(30);
    while state_svc.dynamic_config().number_of_subscribers() == 0
        || peer
            .command_service(&run)
            .dynamic_config()
            .number_of_publishers()
            == 0
    {
        assert!(Instant::now() < deadline, "controller never connected");
        std::thread::sleep(Duration::from_millis(2));
    }
    let good = |seq: u64, x: [f64; 2]| PlantState {
        header: Header::new(SystemId::Pendulum, seq, seq * 10_000_000),
        dim: 2,
        flags: 0,
        x: [x[0], x[1], 0.0, 0.0],
    };
    let exchange = |m: PlantState| -> Command {
        let sample = publisher.loan_uninit().unwrap();
        sample.write_payload(m).send().unwrap();
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            if let Some(c) = sub.receive().unwrap() {
                let c = *c;
                assert!(c.u.is_finite(), "non-finite command {c:?}");
                return c;
            }
            assert!(Instant::now() < deadline, "no answer to {m:?}");
            std::thread::sleep(Duration::from_micros(50));
        }
    };
    let x0 = [core::f64::consts::PI, 0.0];
    let c = exchange(good(0, x0));
    assert_eq!((c.kind, c.header.seq), (CommandKind::Apply as u32, 0));
    let mut bad = Vec::new();
    let mut m = good(1, x0);
    m.header.magic = 0xdead_beef;
    bad.push(("magic", m));
    let mut m = good(1, x0);
    m.header.version = ipc::CONTRACT_VERSION + 1;
    bad.push(("version", m));
    let mut m = good(1, x0);
    m.header.system = SystemId::Dubins as u16;
    bad.push(("system", m));
    // A repeated sequence number with another payload (an exact repeat is a retransmission).
    bad.push(("repeated seq", good(0, [0.5, 0.5])));
    bad.push(("nan", good(1, [f64::NAN, 0.0])));
    bad.push(("inf", good(1, [0.0, f64::INFINITY])));
    let mut m = good(1, x0);
    m.dim = 3;
    bad.push(("dim", m));
    for (what, m) in &bad {
        let c = exchange(*m);
        assert_eq!(c.kind, CommandKind::Hold as u32, "{what}: {c:?}");
        assert_eq!(c.header.seq, m.header.seq, "{what}");
        assert_eq!(c.u, 0.0);
    }
    let c = exchange(good(5, x0));
    assert_eq!((c.kind, c.header.seq), (CommandKind::Apply as u32, 5));
    let c = exchange(good(3, x0));
    assert_eq!(c.kind, CommandKind::Hold as u32, "out of order");
    // Inside the target ball: the controller finishes.
    let c = exchange(good(6, [0.0, 0.0]));
    assert_eq!((c.kind, c.header.seq), (CommandKind::Finish as u32, 6));
    let o = controller.wait(Duration::from_secs(10));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = json_file(&report);
    assert_eq!(r["rejected_messages"], 8);
    let by = &r["rejected_by_reason"];
    assert_eq!(
        (
            &by["magic"],
            &by["version"],
            &by["system"],
            &by["sequence"],
            &by["value"]
        ),
        (&1.into(), &1.into(), &1.into(), &2.into(), &3.into()),
        "{by}"
    );
    assert_eq!(r["status"], "reached");
    drop(publisher);
    drop(sub);
    drop(state_svc);
    drop(peer);
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_input_is_refused_before_anything_starts_with_the_cause() {
    let d = temp_dir("bad");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let (ok, _, err) = zonoreach(&["run", "cartpole", "--out", o]);
    assert!(!ok && err.contains("unknown scenario"), "{err}");
    let (ok, _, err) = zonoreach(&["run", "pendulum", "--run-id", "a/b", "--out", o]);
    assert!(!ok && err.contains("run id"), "{err}");
    let (ok, _, err) = zonoreach(&["run", "pendulum", "--safe-u", "5", "--out", o]);
    assert!(!ok && err.contains("--safe-u"), "{err}");
    let (ok, _, err) = zonoreach(&["run", "pendulum", "--out", "/proc/zonoreach-out"]);
    assert!(!ok && err.contains("output directory"), "{err}");
    assert!(!out.join("summary.json").exists());

    // A binary not found next to the launcher.
    let lone = d.join("lone");
    std::fs::create_dir_all(&lone).unwrap();
    std::fs::copy(
        zonoreach_tests::rig::bin("zonoreach"),
        lone.join("zonoreach"),
    )
    .unwrap();
    let o2 = std::process::Command::new(lone.join("zonoreach"))
        .args(["run", "pendulum", "--out", o])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o2.stderr);
    assert!(
        !o2.status.success() && err.contains("plant-sim binary was not found"),
        "{err}"
    );

    // A run id already in use.
    let run = run_id("in-use");
    let plant = Proc::start(
        "plant-sim",
        &["pendulum", "--run-id", &run, "--timeout-ms", "20000"],
    );
    let cfg = endpoint::config(&run).unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while endpoint::peer(&cfg, &format!("plant-{run}")) != Ok(endpoint::Peer::Alive) {
        assert!(Instant::now() < deadline);
        std::thread::sleep(Duration::from_millis(5));
    }
    let (ok, _, err) = zonoreach(&["run", "pendulum", "--run-id", &run, "--out", o]);
    assert!(!ok && err.contains("is in use"), "{err}");
    let o3 =
        Proc::start("plant-sim", &["pendulum", "--run-id", &run]).wait(Duration::from_secs(20));
    assert!(String::from_utf8_lossy(&o3.stderr).contains("is in use"));
    plant.signal(libc::SIGTERM);
    let o4 = plant.wait(Duration::from_secs(10));
    assert!(!o4.status.success());
    assert_clean(&run);

    // A missing peer: each side alone gives up within its timeout, naming what it waited for.
    let run = run_id("alone");
    let o = Proc::start(
        "plant-sim",
        &["pendulum", "--run-id", &run, "--timeout-ms", "300"],
    )
    .wait(Duration::from_secs(20));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("no controller connected"),
        "{e}"
    );
    let report = d.join("alone.json");
    let o = Proc::start(
        "controller",
        &[
            "pendulum",
            "--run-id",
            &run,
            "--report",
            report.to_str().unwrap(),
            "--timeout-ms",
            "300",
        ],
    )
    .wait(Duration::from_secs(20));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("no valid state from the plant"),
        "{e}"
    );
    assert_clean(&run);

    // A mismatched peer: the plant runs another system. Both give up within their timeout,
    // naming the cause.
    let run = run_id("mismatch");
    let report = d.join("c.json");
    let plant = Proc::start(
        "plant-sim",
        &["dubins", "--run-id", &run, "--timeout-ms", "1000"],
    );
    let controller = Proc::start(
        "controller",
        &[
            "pendulum",
            "--run-id",
            &run,
            "--report",
            report.to_str().unwrap(),
            "--timeout-ms",
            "1000",
        ],
    );
    let oc = controller.wait(Duration::from_secs(20));
    let op = plant.wait(Duration::from_secs(20));
    let ec = String::from_utf8_lossy(&oc.stderr);
    let ep = String::from_utf8_lossy(&op.stderr);
    assert!(
        !oc.status.success() && ec.contains("wrong system id"),
        "{ec}"
    );
    assert!(
        !op.status.success() && ep.contains("wrong system id"),
        "{ep}"
    );
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn realtime_runs_through_the_launcher_end_when_the_controller_says_so() {
    let d = temp_dir("realtime");
    for (scenario, status) in [
        ("pendulum", "reached"),
        ("pendulum-as-printed", "unreachable"),
    ] {
        let id = run_id(&format!("rt-{scenario}"));
        let out = d.join(scenario);
        let (ok, s, err) = zonoreach(&[
            "run",
            scenario,
            "--mode",
            "realtime",
            "--run-id",
            &id,
            "--out",
            out.to_str().unwrap(),
            "--json",
        ]);
        assert!(ok, "{err}");
        assert_eq!(s["mode"], "realtime");
        assert_eq!(s["status"], status, "{s}");
        // The plant stopped on the controller's Finish (even a late one), long before the 10 s
        // time limit of 1,000 periods (about 60 when unloaded; a loaded machine stretches the
        // run by missed periods and safe-command episodes).
        assert!(s["steps"].as_u64().unwrap() < 500, "{s}");
        let ipc = &s["ipc"];
        let periods = s["steps"].as_u64().unwrap();
        assert_eq!(
            ipc["commands_on_time"].as_u64().unwrap() + ipc["periods_missed"].as_u64().unwrap(),
            periods,
            "every period is on time or missed: {ipc}"
        );
        assert_eq!(s["allocations_after_init"], 0);
        assert_eq!(s["shm_files_left"], 0);
        let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        assert_eq!(
            csv.lines().count() as u64,
            periods + 2,
            "header + one row per state"
        );
        assert_clean(&id);
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// The no-alloc claim over long runs: a target ball too small to enter keeps every scenario's
/// controller cycling until the time limit (a longer control horizon keeps the test short).
#[test]
fn controller_cycle_makes_no_heap_allocation_over_thousands_of_cycles() {
    let d = temp_dir("long");
    for (scenario, extra) in [
        (
            "double-integrator",
            vec!["time_limit=12", "zonoreach.n_c=25", "target=[60.0,0.0]"],
        ),
        ("pendulum", vec!["time_limit=15", "zonoreach.n_c=25"]),
        (
            "pendulum-as-printed",
            vec!["time_limit=15", "zonoreach.n_c=25", "x0=[0.01,0.0]"],
        ),
        (
            "dubins",
            vec!["time_limit=12", "zonoreach.n_c=40", "target=[30.0,0.0,0.0]"],
        ),
    ] {
        let id = run_id(&format!("long-{scenario}"));
        let out = d.join(scenario);
        let mut args = vec![
            "run",
            scenario,
            "--run-id",
            &id,
            "--out",
            out.to_str().unwrap(),
            "--json",
            "--set",
            "target_radius=0.0001",
        ];
        for e in &extra {
            args.push("--set");
            args.push(e);
        }
        let (ok, s, err) = zonoreach(&args);
        assert!(ok, "{scenario}: {err}");
        assert_eq!(s["status"], "time_limit", "{scenario}: {}", s["message"]);
        let cycles = s["cycles_after_init"].as_u64().unwrap();
        assert!(cycles >= 1000, "{scenario}: only {cycles} cycles");
        assert_eq!(s["allocations_after_init"], 0, "{scenario}");
        assert_eq!(s["pool_fallbacks_after_init"], 0, "{scenario}");
        let pool = s["pool_allocations_after_init"].as_u64().unwrap();
        assert!(
            pool >= cycles && pool <= cycles + 4,
            "{pool} pool blocks in {cycles} cycles"
        );
        assert!(s["pool_high_water"].as_u64().unwrap() <= 2);
        println!(
            "{scenario}: {cycles} cycles, 0 heap allocations, {} pool blocks (high water {})",
            s["pool_allocations_after_init"], s["pool_high_water"]
        );
        assert_clean(&id);
    }
    std::fs::remove_dir_all(&d).unwrap();
}
