//! Realtime pacing: the safe command when the controller goes silent, a new controller taking
//! over, and runs that the controller ends.

use super::*;

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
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
    check_safe_command_and_takeover(&p, &r2, kill_seq, max_missed, &safe);
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

/// Checks the reports of
/// [`realtime_plant_applies_the_safe_command_and_a_new_controller_takes_over`]: the plant's
/// (`p`) safe command came within `max_missed` periods of the last command after the kill at
/// `kill_seq` and before the observed safe state `safe`, its episode ended when commands
/// returned, and the second controller (`r2`) reached the target allocating nothing.
fn check_safe_command_and_takeover(
    p: &Value,
    r2: &Value,
    kill_seq: usize,
    max_missed: usize,
    safe: &PlantState,
) {
    assert_eq!(p["mode"], "realtime");
    assert_eq!(p["status"], "finished", "{p}");
    assert_eq!(r2["status"], "reached", "{r2}\n{p}");
    assert!(p["ipc"]["safe_steps"].as_u64().unwrap() >= 1);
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
    let episodes = p["ipc"]["safe_episodes"].as_array().unwrap();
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
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn realtime_runs_through_the_launcher_end_when_the_controller_says_so() {
    let d = temp_dir("realtime");
    for (scenario, status) in [("pendulum", "reached"), ("pendulum-as-printed", "gave_up")] {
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
            // Algorithm 1's plan: its progress watch gives up on the as-printed pendulum.
            "--set",
            "zonoreach.plan.preset=paper",
        ]);
        assert!(ok, "{err}");
        assert_eq!(s["run"]["mode"], "realtime");
        assert_eq!(s["status"], status, "{s}");
        // The plant stopped on the controller's Finish (even a late one), long before the 10 s
        // time limit of 1,000 periods (about 60 when unloaded; a loaded machine stretches the
        // run by missed periods and safe-command episodes).
        assert!(s["steps"].as_u64().unwrap() < 500, "{s}");
        let ipc = &s["run"]["ipc"];
        let periods = s["steps"].as_u64().unwrap();
        assert_eq!(
            ipc["commands_on_time"].as_u64().unwrap() + ipc["periods_missed"].as_u64().unwrap(),
            periods,
            "every period is on time or missed: {ipc}"
        );
        assert_eq!(s["run"]["allocations_after_init"], 0);
        assert_eq!(s["run"]["shm_files_left"], 0);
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

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn realtime_with_no_late_plan_and_no_missed_period_is_the_lockstep_trajectory() {
    // The hardware-in-the-loop property of the planner schedule: when every plan was ready at
    // its adoption step and every period got its command in time, a realtime run applied
    // exactly what lockstep applies, so its trajectory hash is lockstep's. A plan delay of 5
    // periods leaves the pendulum's ~12 ms replan a wide margin; whether a given run meets the
    // condition depends on the machine's load, so the equality is asserted for every run that
    // reports it (at most three runs), never that one must.
    let d = temp_dir("planner-hil");
    let set = [
        "--set",
        "zonoreach.schedule.replan=planner",
        "--set",
        "zonoreach.schedule.plan_delay=5",
    ];
    let out = d.join("out");
    let out = out.to_str().unwrap();
    let id = run_id("planner-hil-lockstep");
    let mut args = vec!["run", "pendulum", "--run-id", &id, "--out", out, "--json"];
    args.extend(set);
    let (ok, lockstep, err) = zonoreach(&args);
    assert!(ok, "{err}");
    assert_clean(&id);
    let mut qualified = 0;
    for attempt in 0..3 {
        let id = run_id(&format!("planner-hil-rt-{attempt}"));
        let mut args = vec![
            "run", "pendulum", "--mode", "realtime", "--run-id", &id, "--out", out, "--json",
        ];
        args.extend(set);
        let (ok, rt, err) = zonoreach(&args);
        assert!(ok, "{err}");
        assert_clean(&id);
        assert_eq!(rt["run"]["allocations_after_init"], 0, "{rt}");
        assert_eq!(rt["planner"]["planner_thread_allocations"], 0, "{rt}");
        let clean = rt["planner"]["plans_late"] == 0
            && rt["run"]["ipc"]["periods_missed"] == 0
            && rt["run"]["ipc"]["commands_late"] == 0
            && rt["run"]["ipc"]["safe_steps"] == 0;
        if clean {
            qualified += 1;
            assert_eq!(
                rt["trajectory_sha256"], lockstep["trajectory_sha256"],
                "a realtime run without late plans or missed periods must be the lockstep run"
            );
        }
    }
    println!("{qualified} of 3 realtime runs had no late plan and no missed period");
    std::fs::remove_dir_all(&d).unwrap();
}
