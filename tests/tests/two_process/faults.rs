//! A killed plant, SIGTERM to the launcher, rogue states and bad input: each ends as it must,
//! with the cause, and leaves nothing behind.

use super::*;

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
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
    assert!(err.contains("the plant process died"), "{err}");
    // It did not wait for its 5 s timeout.
    assert!(noticed < Duration::from_secs(4), "{noticed:?}");
    // A failed run leaves its report: status error, the cause, the rows until then.
    let r = json_file(&report);
    assert_eq!(r["status"], "error", "{r}");
    assert!(
        r["message"]
            .as_str()
            .is_some_and(|m| m.contains("the plant process died")),
        "{r}"
    );
    let _ = plant.wait(Duration::from_secs(5));
    assert_clean(&run);

    the_launcher_reports_a_killed_plant(&d);
    std::fs::remove_dir_all(&d).unwrap();
}

/// Through the launcher: a killed plant's run reports the cause, writes the results so far and
/// cleans up (`d`: the test's directory).
fn the_launcher_reports_a_killed_plant(d: &Path) {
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
            // Algorithm 1's plan: its grid replans keep the run going long enough to kill.
            "--set",
            "zonoreach.plan.preset=paper",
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
    // The plant-sim process of this test's run.
    assert!(zonoreach_transport::rt::signal(plant_pid, libc::SIGKILL));
    let o = launcher.wait(Duration::from_secs(10));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("plant-sim was killed (SIGKILL)") && err.contains("died"),
        "{err}"
    );
    // The results until the plant died: status error, the cause; exit 3.
    assert_eq!(o.status.code(), Some(3), "{err}");
    let s = json_file(&d.join("out").join("summary.json"));
    assert_eq!(s["status"], "error", "{s}");
    assert!(
        s["message"].as_str().is_some_and(|m| m.contains("died")),
        "{s}"
    );
    assert_clean(&run2);
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn sigterm_or_sighup_to_the_launcher_stops_both_children_and_leaves_complete_files() {
    for (sig, name) in [(libc::SIGTERM, "SIGTERM"), (libc::SIGHUP, "SIGHUP")] {
        let run = run_id(&format!("launcher-{name}"));
        let d = temp_dir(&format!("launcher-{name}"));
        let out = d.join("out");
        let args = [
            "run",
            "dubins",
            "--mode",
            "realtime",
            "--run-id",
            &run,
            "--out",
            out.to_str().unwrap(),
        ];
        let (launcher, children) = launch_under_way(&run, &args, 30);
        launcher.signal(sig);
        let o = launcher.wait(Duration::from_secs(15));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success());
        assert!(err.contains(&format!("interrupted by {name}")), "{err}");
        for pid in children {
            assert!(!alive(pid), "{name}: child {pid} still running");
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
}

/// The test as the plant of a controller started by hand: its state publisher, command
/// subscriber and the controller process.
struct HandPlant {
    publisher: iceoryx2::port::publisher::Publisher<Transport, PlantState, ()>,
    sub: iceoryx2::port::subscriber::Subscriber<Transport, Command, ()>,
    descriptions: endpoint::Descriptions,
    controller: Proc,
    // Last: the test's node outlives its ports.
    peer: Peer,
}

impl HandPlant {
    /// A pendulum controller of run `run` (dt 0.01 s) with `extra` options, connected.
    fn start(run: &str, report: &std::path::Path, extra: &[&str]) -> Self {
        let peer = Peer::new("plant", run);
        let publisher = peer
            .state_service(run)
            .publisher_builder()
            .create()
            .unwrap();
        let sub = peer
            .command_service(run)
            .subscriber_builder()
            .create()
            .unwrap();
        let mut args = vec![
            "pendulum",
            "--run-id",
            run,
            "--report",
            report.to_str().unwrap(),
            "--timeout-ms",
            "10000",
        ];
        args.extend_from_slice(extra);
        let controller = Proc::start("controller", &args);
        let mode = if extra.contains(&"realtime") {
            Mode::Realtime
        } else {
            Mode::Lockstep
        };
        let descriptions = peer.handshake_as_plant(run, "pendulum", mode);
        Self {
            publisher,
            sub,
            descriptions,
            controller,
            peer,
        }
    }

    /// Publishes `m` and returns the controller's answer.
    fn exchange(&self, m: PlantState) -> Command {
        let sample = self.publisher.loan_uninit().unwrap();
        sample.write_payload(m).send().unwrap();
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            if let Some(c) = self.sub.receive().unwrap() {
                let c = *c;
                assert!(c.u.is_finite(), "non-finite command {c:?}");
                return c;
            }
            assert!(Instant::now() < deadline, "no answer to {m:?}");
            std::thread::sleep(Duration::from_micros(50));
        }
    }

    /// Waits for the controller, then drops the test's ports and node.
    fn finish(self) -> std::process::Output {
        let o = self.controller.wait(Duration::from_secs(10));
        drop((self.publisher, self.sub, self.descriptions, self.peer));
        o
    }
}

/// A valid pendulum state `seq` (dt 0.01 s).
fn pendulum_state(seq: u64, x: [f64; 2]) -> PlantState {
    PlantState {
        header: Header::new(SystemId::Pendulum, seq, seq * 10_000_000),
        dim: 2,
        flags: 0,
        x: [x[0], x[1], 0.0, 0.0],
    }
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn rogue_states_are_rejected_counted_and_answered_with_hold() {
    let run = run_id("rogue");
    let d = temp_dir("rogue");
    let report = d.join("c.json");
    let hand = HandPlant::start(&run, &report, &[]);
    let good = pendulum_state;
    let exchange = |m: PlantState| hand.exchange(m);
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
    // Skipped states: lockstep needs state 1 after state 0.
    bad.push(("skipped seq", good(1000, x0)));
    let mut m = good(1, x0);
    m.header.sim_time_ns += 1;
    bad.push(("time", m));
    let mut m = good(1, x0);
    m.x[3] = f64::NAN;
    bad.push(("padding", m));
    let mut m = good(1, x0);
    m.flags = 8;
    bad.push(("unknown flag", m));
    for (what, m) in &bad {
        let c = exchange(*m);
        assert_eq!(c.kind, CommandKind::Hold as u32, "{what}: {c:?}");
        assert_eq!(c.header.seq, m.header.seq, "{what}");
        assert_eq!(
            c.header.sim_time_ns, m.header.sim_time_ns,
            "{what}: the time echoed"
        );
        assert_eq!(c.u, 0.0);
    }
    let c = exchange(good(1, x0));
    assert_eq!((c.kind, c.header.seq), (CommandKind::Apply as u32, 1));
    assert_eq!(
        c.header.sim_time_ns, 10_000_000,
        "the answer carries its state's time"
    );
    let c = exchange(good(0, x0));
    assert_eq!(c.kind, CommandKind::Hold as u32, "out of order");
    // Inside the target ball: the controller finishes.
    let c = exchange(good(2, [0.0, 0.0]));
    assert_eq!((c.kind, c.header.seq), (CommandKind::Finish as u32, 2));
    let o = hand.finish();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = json_file(&report);
    assert_eq!(r["rejected_messages"], 12);
    let by = &r["rejected_by_reason"];
    assert_eq!(
        (
            &by["magic"],
            &by["version"],
            &by["system"],
            &by["sequence"],
            &by["value"],
            &by["time"],
            &by["reserved"]
        ),
        (
            &1.into(),
            &1.into(),
            &1.into(),
            &3.into(),
            &3.into(),
            &1.into(),
            &2.into()
        ),
        "{by}"
    );
    assert_eq!(r["status"], "reached");
    assert_eq!(r["states_lost"], 0, "lockstep loses no state");
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn bad_input_is_refused_before_anything_starts_with_the_cause() {
    let d = temp_dir("bad");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    launcher_refuses_bad_settings(&out, o);
    children_refuse_an_option_given_twice();
    children_refuse_a_report_they_cannot_write();
    launcher_refuses_to_run_without_its_binaries(&d, o);
    a_run_id_in_use_is_refused(o);
    a_side_alone_gives_up_naming_its_peer(&d);
    std::fs::remove_dir_all(&d).unwrap();
}

/// Bad settings of `zonoreach run` (writing to `o`, the directory `out`): each refused, naming
/// the cause, before any child starts.
fn launcher_refuses_bad_settings(out: &Path, o: &str) {
    let (ok, _, err) = zonoreach(&["run", "cartpole", "--out", o]);
    assert!(!ok && err.contains("unknown scenario"), "{err}");
    let (ok, _, err) = zonoreach(&["run", "pendulum", "--run-id", "a/b", "--out", o]);
    assert!(!ok && err.contains("run id"), "{err}");
    let (ok, _, err) = zonoreach(&["run", "pendulum", "--safe-u", "5", "--out", o]);
    assert!(!ok && err.contains("--safe-u"), "{err}");
    let (ok, _, err) = zonoreach(&["run", "pendulum", "--out", "/proc/zonoreach-out"]);
    assert!(!ok && err.contains("output directory"), "{err}");
    // A period the peer's timeout cannot wait for, refused before any child starts (the
    // launcher names its children's pids when it starts them), naming both.
    let (ok, _, err) = zonoreach(&[
        "run",
        "double-integrator",
        "--mode",
        "realtime",
        "--set",
        "dt=3",
        "--out",
        o,
    ]);
    assert!(
        !ok && err.contains("dt = 3.0 s") && err.contains("--timeout-ms 2000"),
        "{err}"
    );
    assert!(
        !err.contains("plant-sim pid"),
        "children were started: {err}"
    );
    // Sizes derived from settings are bounded (the run's logs are allocated up front).
    let (ok, _, err) = zonoreach(&["run", "pendulum", "--set", "dt=1e-300", "--out", o]);
    assert!(!ok && err.contains("at most 1000000"), "{err}");
    assert!(!out.join("summary.json").exists());
}

/// An option given twice (the second value would silently win): refused by either child.
fn children_refuse_an_option_given_twice() {
    for bin in ["controller", "plant-sim"] {
        let o = Proc::start(bin, &["pendulum", "--run-id", "a", "--run-id", "b"])
            .wait(Duration::from_secs(20));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains("--run-id is given twice"),
            "{bin}: {err}"
        );
    }
}

/// A report that cannot be written is refused before the run, by either child.
fn children_refuse_a_report_they_cannot_write() {
    for (bin, extra) in [
        ("controller", vec!["--report"]),
        ("plant-sim", vec!["--report"]),
    ] {
        let run = run_id(&format!("no-report-{bin}"));
        let mut args = vec!["pendulum", "--run-id", &run];
        args.extend(extra);
        args.push("/proc/zonoreach-no-such-dir/report.json");
        let o = Proc::start(bin, &args).wait(Duration::from_secs(20));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success()
                && err.contains("cannot write --report")
                && err.contains("before the run"),
            "{bin}: {err}"
        );
        assert_clean(&run);
    }
}

/// A binary not found next to the launcher (a lone copy of it in `d`, writing to `o`).
fn launcher_refuses_to_run_without_its_binaries(d: &Path, o: &str) {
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
}

/// A run id already in use: refused by the launcher (writing to `o`) and by a second plant.
fn a_run_id_in_use_is_refused(o: &str) {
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
}

/// A missing peer: each side alone gives up within its timeout, naming what it waited for (the
/// controller's report in `d`).
fn a_side_alone_gives_up_naming_its_peer(d: &Path) {
    let run = run_id("alone");
    let o = Proc::start(
        "plant-sim",
        &[
            "pendulum",
            "--run-id",
            &run,
            "--timeout-ms",
            "300",
            "--startup-timeout-ms",
            "300",
        ],
    )
    .wait(Duration::from_secs(20));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("no controller sent its run description"),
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
            "--startup-timeout-ms",
            "300",
        ],
    )
    .wait(Duration::from_secs(20));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success()
            && e.contains("no run description from the plant")
            && e.contains("--startup-timeout-ms"),
        "{e}"
    );
    assert_clean(&run);
}

/// Starts plant-sim and controller of run `run` with their own arguments (after the scenario
/// and the run id) and returns both outputs, each with its stderr.
fn pair(run: &str, plant: &[&str], controller: &[&str], report: &Path) -> [(bool, String); 2] {
    let (p, c) = start_pair(
        run,
        &[plant, &["--timeout-ms", "2000"]].concat(),
        &[controller, &["--timeout-ms", "2000"]].concat(),
        report,
    );
    [
        c.wait(Duration::from_secs(30)),
        p.wait(Duration::from_secs(30)),
    ]
    .map(|o| {
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    })
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_plant_and_a_controller_that_describe_different_runs_both_stop_naming_the_field() {
    // Contract v2's handshake: the field that differs first and both values, on both sides,
    // before state 0 (so no wrong run is reported as reached).
    let d = temp_dir("handshake");
    let report = d.join("c.json");
    let cases: [(&str, &[&str], &[&str], &str); 4] = [
        (
            "dt",
            &["double-integrator", "--set", "dt=0.01"],
            &["double-integrator", "--set", "dt=0.05"],
            "run description mismatch: dt: plant 0.01, controller 0.05",
        ),
        (
            "system",
            &["dubins"],
            &["pendulum"],
            "run description mismatch: system: plant dubins, controller pendulum",
        ),
        (
            "mass",
            &["pendulum", "--set", "model.mass=2"],
            &["pendulum"],
            "run description mismatch: mass: plant 2.0, controller 1.0",
        ),
        (
            "x0",
            &["double-integrator", "--set", "x0=[0.5, 0.3]"],
            &["double-integrator"],
            "run description mismatch: x0[1]: plant 0.3, controller 0.25",
        ),
    ];
    for (what, plant, controller, want) in cases {
        let run = run_id(&format!("hs-{what}"));
        let [(c_ok, ec), (p_ok, ep)] = pair(&run, plant, controller, &report);
        assert!(!c_ok && ec.contains(want), "{what}: controller: {ec}");
        assert!(!p_ok && ep.contains(want), "{what}: plant: {ep}");
        // A failed handshake leaves its report: status error and the cause.
        let r = json_file(&report);
        assert_eq!(r["status"], "error", "{what}: {r}");
        assert!(
            r["message"].as_str().is_some_and(|m| m.contains(want)),
            "{what}: {r}"
        );
        std::fs::remove_file(&report).unwrap();
        assert_clean(&run);
    }
    // The pacing is part of the run: a realtime plant and a lockstep controller.
    let run = run_id("hs-mode");
    let [(c_ok, ec), (p_ok, ep)] = pair(
        &run,
        &["double-integrator", "--mode", "realtime"],
        &["double-integrator"],
        &report,
    );
    let want = "run description mismatch: mode: plant realtime, controller lockstep";
    assert!(!c_ok && ec.contains(want), "{ec}");
    assert!(!p_ok && ep.contains(want), "{ep}");
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn peers_of_contract_version_1_are_refused_by_name() {
    // A version-1 plant sends no description and starts with state 0 (version 1 in its
    // header): the controller refuses it by name at once, not after its start-up wait.
    let d = temp_dir("v1-peers");
    let report = d.join("c.json");
    let run = run_id("v1-plant");
    let mut controller = Proc::start(
        "controller",
        &[
            "double-integrator",
            "--run-id",
            &run,
            "--report",
            report.to_str().unwrap(),
        ],
    );
    {
        let peer = Peer::new("plant", &run);
        let publisher = peer
            .state_service(&run)
            .publisher_builder()
            .create()
            .unwrap();
        let mut s0 = PlantState {
            header: Header::new(SystemId::DoubleIntegrator, 0, 0),
            dim: 2,
            flags: 0,
            x: [0.5, 0.25, 0.0, 0.0],
        };
        s0.header.version = 1;
        let t0 = Instant::now();
        while !controller.exited() {
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "the controller kept waiting"
            );
            let sample = publisher.loan_uninit().unwrap();
            sample.write_payload(s0).send().unwrap();
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let o = controller.wait(Duration::from_secs(5));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("the plant speaks contract version 1"),
        "{e}"
    );
    assert_clean(&run);

    // A version-1 controller publishes commands and no description: plant-sim refuses it.
    let run = run_id("v1-controller");
    let mut plant = Proc::start("plant-sim", &["double-integrator", "--run-id", &run]);
    {
        let peer = Peer::new("controller", &run);
        let _publisher = peer
            .command_service(&run)
            .publisher_builder()
            .create()
            .unwrap();
        let _subscriber = peer
            .state_service(&run)
            .subscriber_builder()
            .create()
            .unwrap();
        let t0 = Instant::now();
        while !plant.exited() {
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "the plant kept waiting"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    let o = plant.wait(Duration::from_secs(5));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("it speaks contract version 1"),
        "{e}"
    );
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn killing_the_launcher_takes_both_children_with_it_and_leaves_nothing() {
    let run = run_id("launcher-kill");
    let d = temp_dir("launcher-kill");
    let out = d.join("out");
    let args = [
        "run",
        "dubins",
        "--mode",
        "realtime",
        "--run-id",
        &run,
        "--out",
        out.to_str().unwrap(),
    ];
    let (launcher, children) = launch_under_way(&run, &args, 20);
    launcher.signal(libc::SIGKILL);
    let _ = launcher.wait(Duration::from_secs(5));
    // The kernel's parent-death signal (SIGTERM) ends both children's runs at once.
    let t0 = Instant::now();
    while children.iter().any(|&p| alive(p)) && t0.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(10));
    }
    for pid in &children {
        assert!(!alive(*pid), "child {pid} outlived the launcher");
    }
    println!(
        "both children gone {:?} after the launcher's SIGKILL",
        t0.elapsed()
    );
    // Neither left its report behind for a launcher that will never read it.
    if out.exists() {
        let stray = temporary_files(&out);
        assert!(stray.is_empty(), "{stray:?}");
    }
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_controller_failure_inside_run_fails_the_run_with_its_cause() {
    // Every setting is in its validated range, but together they ask the grid solver for more
    // CFL steps than its limit at the first replan (a 2560 s BRT horizon on a box that the
    // 4e5 target ball makes as tall in velocity as it is wide in position): status `error`,
    // the cause in the summary and in the launcher's message, and a non-zero exit, as
    // `simulate` does.
    let run = run_id("controller-fails");
    let d = temp_dir("controller-fails");
    let out = d.join("out");
    let (code, s, err) = zonoreach_code(&[
        "run",
        "double-integrator",
        "--run-id",
        &run,
        "--out",
        out.to_str().unwrap(),
        "--json",
        // A loaded machine (tests run in parallel) must not turn this into a timeout.
        "--timeout-ms",
        "20000",
        "--set",
        "zonoreach.plan.preset=paper",
        "--set",
        "dt=2",
        "--set",
        "time_limit=20",
        "--set",
        "zonoreach.k=128",
        "--set",
        "zonoreach.n_c=1",
        "--set",
        "zonoreach.brt.horizon_factor=10",
        "--set",
        "zonoreach.brt.cfl=0.05",
        "--set",
        "zonoreach.brt.intermediate_radius=4e5",
        "--set",
        "target_radius=4e5",
        "--set",
        "x0=[1e6,0]",
    ]);
    assert_eq!(code, Some(3), "a failure during the run exits 3: {err}");
    assert!(err.contains("CFL condition needs"), "{err}");
    assert_eq!(s["status"], "error", "{s}");
    assert!(
        s["message"]
            .as_str()
            .unwrap()
            .contains("CFL condition needs"),
        "{s}"
    );
    assert_eq!(json_file(&out.join("summary.json"))["status"], "error");
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_plant_started_after_the_silence_timeout_still_finds_the_controller() {
    // The start-up wait (--startup-timeout-ms, 30 s by default) is apart from the in-run
    // silence timeout: a controller with --timeout-ms 1000 waits for a plant started 2.5 s
    // later, and the run then completes.
    let run = run_id("late-plant");
    let d = temp_dir("late-plant");
    let report = d.join("c.json");
    let controller = Proc::start(
        "controller",
        &[
            "double-integrator",
            "--run-id",
            &run,
            "--report",
            report.to_str().unwrap(),
            "--timeout-ms",
            "1000",
        ],
    );
    // From the moment the controller waits (its state subscriber is there), 2.5 times its
    // --timeout-ms before the plant starts.
    {
        let peer = Peer::new("observer", &run);
        let state = peer.state_service(&run);
        let deadline = Instant::now() + Duration::from_secs(30);
        while state.dynamic_config().number_of_subscribers() == 0 {
            assert!(Instant::now() < deadline, "the controller never subscribed");
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    std::thread::sleep(Duration::from_millis(2500));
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
    let oc = controller.wait(Duration::from_secs(60));
    let op = plant.wait(Duration::from_secs(20));
    assert!(
        oc.status.success(),
        "{}",
        String::from_utf8_lossy(&oc.stderr)
    );
    assert!(
        op.status.success(),
        "{}",
        String::from_utf8_lossy(&op.stderr)
    );
    assert_eq!(json_file(&report)["status"], "reached");
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn realtime_counts_the_states_it_never_received() {
    // Realtime takes the newest state, so a gap in the sequence numbers is accepted (lockstep
    // refuses it) and counted as states lost.
    let run = run_id("lost");
    let d = temp_dir("lost");
    let report = d.join("c.json");
    let hand = HandPlant::start(&run, &report, &["--mode", "realtime"]);
    let x0 = [core::f64::consts::PI, 0.0];
    for seq in [0, 1, 4, 5, 9] {
        let c = hand.exchange(pendulum_state(seq, x0));
        assert_eq!((c.kind, c.header.seq), (CommandKind::Apply as u32, seq));
    }
    let c = hand.exchange(pendulum_state(10, [0.0, 0.0]));
    assert_eq!((c.kind, c.header.seq), (CommandKind::Finish as u32, 10));
    let o = hand.finish();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = json_file(&report);
    assert_eq!(r["states_lost"], 2 + 3, "{r}");
    assert_eq!(r["rejected_messages"], 0);
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_report_left_by_an_earlier_run_of_the_id_is_never_read() {
    // What a launcher that died leaves: both children's reports, under the run id, in --out.
    let d = temp_dir("stale-report");
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let run = run_id("stale");
    for name in [
        format!(".controller-report-{run}.json"),
        format!(".plant-report-{run}.json"),
    ] {
        std::fs::write(out.join(name), b"{\"left\": \"by an earlier run\"}").unwrap();
    }
    let (ok, s, err) = zonoreach(&[
        "run",
        "double-integrator",
        "--run-id",
        &run,
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "{err}");
    assert_eq!(s["status"], "reached");
    assert_eq!(s["run"]["run_id"], run.as_str());
    let left = temporary_files(&out);
    assert!(left.is_empty(), "{left:?}");
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

/// Waits up to `limit` for every process of run `run` to be gone; kills (and names) any left.
fn children_gone_within(run: &str, limit: Duration) -> Vec<String> {
    let deadline = Instant::now() + limit;
    loop {
        let left: Vec<(&str, u32)> = ["plant-sim", "controller"]
            .iter()
            .filter_map(|n| find_pid(n, run).map(|p| (*n, p)))
            .collect();
        if left.is_empty() {
            return Vec::new();
        }
        if Instant::now() > deadline {
            for (_, pid) in &left {
                zonoreach_transport::rt::signal(*pid, libc::SIGKILL);
            }
            return left.iter().map(|(n, p)| format!("{n} {p}")).collect();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_launcher_that_dies_as_it_starts_its_children_takes_them_with_it() {
    use std::io::BufRead;
    use std::process::{Command, Stdio};
    for case in ["sigkill at the pid line", "stderr a closed pipe"] {
        let run = run_id(if case.starts_with("sigkill") {
            "die-kill"
        } else {
            "die-pipe"
        });
        let d = temp_dir(&run);
        let out = d.join("out");
        let mut launcher = Command::new(zonoreach_tests::rig::bin("zonoreach"))
            .args(["run", "double-integrator", "--run-id", &run, "--out"])
            .arg(&out)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stderr = launcher.stderr.take().unwrap();
        if case.starts_with("sigkill") {
            // The moment the launcher names its children: they have just been forked.
            let mut lines = std::io::BufReader::new(stderr).lines();
            let line = lines.next().unwrap().unwrap();
            assert!(line.contains("pid"), "{line}");
            zonoreach_transport::rt::signal(launcher.id(), libc::SIGKILL);
        } else {
            // Its first write (the pid line) kills it with SIGPIPE.
            drop(stderr);
            drop(launcher.stdout.take());
        }
        let status = launcher.wait().unwrap();
        assert!(!status.success(), "{case}: {status}");
        let left = children_gone_within(&run, Duration::from_secs(3));
        assert!(
            left.is_empty(),
            "{case}: children alive 3 s after the launcher died: {left:?}"
        );
        // A child killed before it could handle SIGTERM may leave a report's temporary file or
        // a dead node's records; the next run of the id removes them and runs cleanly.
        let (ok, s, err) = zonoreach(&[
            "run",
            "double-integrator",
            "--run-id",
            &run,
            "--out",
            out.to_str().unwrap(),
            "--json",
        ]);
        assert!(ok, "{case}: the next run of the id: {err}");
        assert_eq!(s["run"]["shm_files_left"], 0, "{case}");
        let left = temporary_files(&out);
        assert!(left.is_empty(), "{case}: {left:?}");
        assert_clean(&run);
        std::fs::remove_dir_all(&d).unwrap();
    }
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn two_launchers_of_one_run_id_at_the_same_instant_one_runs_the_other_is_refused() {
    for attempt in 0..3 {
        let run = run_id(&format!("twin-{attempt}"));
        let d = temp_dir(&run);
        let (a, b) = (d.join("a"), d.join("b"));
        let args = |o: &Path| {
            vec![
                "run".to_string(),
                "double-integrator".into(),
                "--run-id".into(),
                run.clone(),
                "--out".into(),
                o.display().to_string(),
            ]
        };
        let (args_a, args_b) = (args(&a), args(&b));
        let pa: Vec<&str> = args_a.iter().map(String::as_str).collect();
        let pb: Vec<&str> = args_b.iter().map(String::as_str).collect();
        let first = Proc::start("zonoreach", &pa);
        let second = Proc::start("zonoreach", &pb);
        let (oa, ob) = (
            first.wait(Duration::from_secs(60)),
            second.wait(Duration::from_secs(60)),
        );
        let codes = [oa.status.code(), ob.status.code()];
        let errs = [
            String::from_utf8_lossy(&oa.stderr).into_owned(),
            String::from_utf8_lossy(&ob.stderr).into_owned(),
        ];
        assert!(
            codes.contains(&Some(0)) && codes.contains(&Some(2)),
            "one runs, one is refused: {codes:?} {errs:?}"
        );
        let loser = usize::from(codes[1] == Some(2));
        assert!(
            errs[loser].contains(&format!("run id '{run}' is in use")),
            "{}",
            errs[loser]
        );
        assert!(
            !errs[loser].contains("plant-sim pid"),
            "the loser started children: {}",
            errs[loser]
        );
        // The winner's run was not disturbed: no state rejected.
        let winner = [&a, &b][1 - loser];
        let s = json_file(&winner.join("summary.json"));
        assert_eq!(s["status"], "reached");
        assert_eq!(s["run"]["rejected_messages"], 0);
        assert_clean(&run);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
