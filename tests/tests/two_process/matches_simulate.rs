//! Lockstep two-process runs give the trajectory of `zonoreach simulate`, bit for bit, for
//! every scenario, both BRT backends and every baseline.

use super::*;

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
