//! A failed run leaves its report: the controller's `--report` after a killed plant, a plant
//! that never comes, a plant that falls silent and a refusal before state 0 (status `error`,
//! the cause it prints, what happened until then), and `zonoreach run`'s results so far after
//! its plant was killed (exit 3).

use super::*;
use zonoreach_runtime::closed_loop::Status;
use zonoreach_runtime::report::{ControllerReport, ControllerRow};
use zonoreach_runtime::trajectory::{sha256_hex, trajectory_bytes};

/// The controller's report at `path`, read as the launcher reads it (the typed report, unknown
/// fields refused).
fn read_report(path: &Path) -> ControllerReport {
    zonoreach_contract::report::read_json(path)
        .unwrap_or_else(|e| panic!("the failed run's report {}: {e}", path.display()))
}

/// Checks what every failed run's report holds: status `error`, a message containing `cause`
/// that is exactly what the controller printed (`stderr`), a hash that is its rows', and rows
/// numbered 0, 1, ... up to `steps`. The message.
fn assert_failed(r: &ControllerReport, stderr: &str, cause: &str) -> String {
    assert_eq!(r.status, Status::Error, "{r:?}");
    let message = r.message.clone().unwrap_or_default();
    assert!(message.contains(cause), "{message}");
    assert!(
        stderr.contains(&format!("controller: error: {message}")),
        "the report's message is the one printed: {message} / {stderr}"
    );
    let rows: Vec<_> = r.rows.iter().map(ControllerRow::row).collect();
    // Every system of these tests is 2-D.
    assert_eq!(r.trajectory_sha256, sha256_hex(&trajectory_bytes(&rows, 2)));
    let seqs: Vec<u64> = r.rows.iter().map(|row| row.seq).collect();
    let want: Vec<u64> = (0..r.rows.len() as u64).collect();
    assert_eq!(seqs, want, "the rows are the states answered, in order");
    if let Some(last) = r.rows.last() {
        assert_eq!(r.steps, last.seq);
        // Every row answered a state: no final row (the run did not end there).
        assert!(r.rows.iter().all(|row| row.commanded));
    } else {
        assert_eq!((r.steps, r.replans), (0, 0));
    }
    message
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_killed_plant_leaves_the_controllers_report_up_to_its_death() {
    let run = run_id("rep-kill");
    let d = temp_dir("rep-kill");
    let report = d.join("c.json");
    // Algorithm 1's plan: its grid replans keep the run going long enough to kill.
    let controller = start_controller(
        &run,
        &report,
        &[
            "double-integrator",
            "--timeout-ms",
            "5000",
            "--set",
            "zonoreach.plan.preset=paper",
        ],
    );
    let plant = start_plant(&run, &["double-integrator", "--timeout-ms", "5000"]);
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
    let o = controller.wait(Duration::from_secs(10));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    let r = read_report(&report);
    let message = assert_failed(&r, &err, "the plant process died");
    // The rows up to the last state answered, which the message names.
    assert!(r.steps >= 20, "{r:?}");
    assert!(
        message.ends_with(&format!("after state {}", r.steps)),
        "{message}"
    );
    assert_eq!(r.rows[0].x[..2], [0.5, 0.25]);
    // What happened until then: replans and their times, every cycle's latency, the
    // steady state's allocation figures (none).
    assert!(r.replans > 0 && !r.replan_us.is_empty(), "{r:?}");
    assert_eq!(r.replan_us.len() + r.step_us.len(), r.rows.len());
    assert_eq!(r.cycle_us.len(), r.rows.len());
    assert_eq!(r.alloc.allocations_after_init, 0, "{:?}", r.alloc);
    assert_eq!(r.alloc.cycles_after_init, r.steps);
    assert!(!r.frs.is_empty());
    println!("the killed plant's run: {message}");
    let _ = plant.wait(Duration::from_secs(5));
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_controller_whose_plant_never_comes_reports_the_missing_plant() {
    let run = run_id("rep-alone");
    let d = temp_dir("rep-alone");
    let report = d.join("c.json");
    let o = start_controller(
        &run,
        &report,
        &[
            "pendulum",
            "--timeout-ms",
            "300",
            "--startup-timeout-ms",
            "300",
        ],
    )
    .wait(Duration::from_secs(20));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let r = read_report(&report);
    let message = assert_failed(&r, &err, "no run description from the plant");
    assert!(
        message.contains(&format!("plant-sim pendulum running with run id {run}"))
            && message.contains("--startup-timeout-ms"),
        "{message}"
    );
    assert!(r.rows.is_empty() && r.frs.is_empty(), "{r:?}");
    assert_eq!(r.policy, "zonoreach");
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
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
fn a_plant_that_falls_silent_leaves_the_report_up_to_its_last_state() {
    // The test is the plant: states 0, 1 and 2 answered, then silence (its node stays alive,
    // so only the silence timeout ends the run).
    let run = run_id("rep-silent");
    let d = temp_dir("rep-silent");
    let report = d.join("c.json");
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
    let controller = start_controller(&run, &report, &["pendulum", "--timeout-ms", "300"]);
    let descriptions = peer.handshake_as_plant(&run, "pendulum", Mode::Lockstep);
    for seq in 0..3 {
        let sample = publisher.loan_uninit().unwrap();
        sample
            .write_payload(pendulum_state(seq, [core::f64::consts::PI, 0.0]))
            .send()
            .unwrap();
        let deadline = Instant::now() + Duration::from_secs(10);
        let c = loop {
            if let Some(c) = sub.receive().unwrap() {
                break *c;
            }
            assert!(Instant::now() < deadline, "no answer to state {seq}");
            std::thread::sleep(Duration::from_micros(50));
        };
        assert_eq!((c.kind, c.header.seq), (CommandKind::Apply as u32, seq));
    }
    let o = controller.wait(Duration::from_secs(20));
    drop((publisher, sub, descriptions, peer));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    let r = read_report(&report);
    let message = assert_failed(
        &r,
        &err,
        "no valid state from the plant for 300 ms (--timeout-ms; after state 2)",
    );
    assert_eq!((r.steps, r.rows.len()), (2, 3), "{message}");
    assert_eq!(r.rows[0].x[0], core::f64::consts::PI);
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_refusal_before_state_0_leaves_a_report_with_the_cause() {
    let d = temp_dir("rep-refused");
    // A plant at another dt: both stop at the handshake, naming the field.
    let run = run_id("rep-dt");
    let report = d.join("dt.json");
    let (plant, controller) = start_pair(
        &run,
        &[
            "double-integrator",
            "--set",
            "dt=0.02",
            "--timeout-ms",
            "2000",
        ],
        &["double-integrator", "--timeout-ms", "2000"],
        &report,
    );
    let (oc, op) = (
        controller.wait(Duration::from_secs(30)),
        plant.wait(Duration::from_secs(30)),
    );
    let want = "run description mismatch: dt: plant 0.02, controller 0.01";
    let (ec, ep) = (
        String::from_utf8_lossy(&oc.stderr),
        String::from_utf8_lossy(&op.stderr),
    );
    assert!(!oc.status.success() && !op.status.success() && ep.contains(want));
    let r = read_report(&report);
    assert_failed(&r, &ec, want);
    assert!(r.rows.is_empty(), "{r:?}");
    assert_clean(&run);
    a_version_1_plant_is_refused_in_the_report(&d);
    services_of_another_contract_are_refused_in_the_report(&d);
    std::fs::remove_dir_all(&d).unwrap();
}

/// A version-1 plant (its state 0 without a run description): refused by name, in the report
/// in `d` too.
fn a_version_1_plant_is_refused_in_the_report(d: &Path) {
    let run = run_id("rep-v1");
    let report = d.join("v1.json");
    let mut controller = start_controller(&run, &report, &["double-integrator"]);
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
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    let r = read_report(&report);
    assert_failed(&r, &err, "the plant speaks contract version 1");
    assert!(r.rows.is_empty(), "{r:?}");
    assert_clean(&run);
}

/// The state service made with contract version 1's queue of 2 (as a version-1 plant makes it):
/// the controller cannot open its port, and says why in the report in `d` too.
fn services_of_another_contract_are_refused_in_the_report(d: &Path) {
    let run = run_id("rep-v1-services");
    let report = d.join("v1-services.json");
    let peer = Peer::new("plant", &run);
    let (state_name, _) = ipc::service_names(&run).unwrap();
    let name: ServiceName = state_name.as_str().try_into().unwrap();
    let service = peer
        .node()
        .service_builder(&name)
        .publish_subscribe::<PlantState>()
        .history_size(0)
        .subscriber_max_buffer_size(2)
        .enable_safe_overflow(true)
        .subscriber_max_borrowed_samples(2)
        .max_publishers(2)
        .max_subscribers(8)
        .max_nodes(20)
        .create()
        .unwrap();
    let o = start_controller(&run, &report, &["double-integrator"]).wait(Duration::from_secs(20));
    drop((service, peer));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    let r = read_report(&report);
    let message = assert_failed(&r, &err, "subscriber_max_buffer_size");
    assert!(r.rows.is_empty() && r.replan_us.is_empty(), "{message}");
    assert_eq!(r.alloc.cycles_after_init, 0);
    assert_clean(&run);
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn zonoreach_run_whose_plant_is_killed_writes_the_results_so_far_and_exits_3() {
    let run = run_id("rep-launcher");
    let d = temp_dir("rep-launcher");
    let out = d.join("out");
    let launcher = Proc::start(
        "zonoreach",
        &[
            "run",
            "double-integrator",
            "--run-id",
            &run,
            "--out",
            out.to_str().unwrap(),
            "--timeout-ms",
            "5000",
            "--set",
            "zonoreach.plan.preset=paper",
        ],
    );
    {
        let peer = Peer::new("observer", &run);
        let sub = peer
            .state_service(&run)
            .subscriber_builder()
            .create()
            .unwrap();
        watch(&sub, "the run under way", &|s| s.header.seq >= 20);
    }
    let plant = find_pid("plant-sim", &run).unwrap();
    // The plant-sim process of this test's run.
    assert!(zonoreach_transport::rt::signal(plant, libc::SIGKILL));
    let o = launcher.wait(Duration::from_secs(20));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "a failure during the run: {err}");
    assert!(
        err.contains("plant-sim was killed (SIGKILL)") && err.contains("the plant process died"),
        "{err}"
    );
    let s = json_file(&out.join("summary.json"));
    assert_eq!(s["status"], "error", "{s}");
    let message = s["message"].as_str().unwrap_or_default();
    assert!(message.contains("the plant process died"), "{s}");
    let steps = s["steps"].as_u64().unwrap();
    assert!(steps >= 20, "{s}");
    assert_eq!(s["run"]["run_id"], run.as_str());
    // The trajectory so far: a header, one row per state answered.
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert_eq!(csv.lines().count() as u64, steps + 2, "{csv}");
    assert!(out.join("plot.svg").is_file());
    let stray = temporary_files(&out);
    assert!(stray.is_empty(), "{stray:?}");
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}
