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
    same_as_simulate_set(scenario, policy, runs, brt, &[]);
}

/// What `run` writes is summary.json's schema (the book's summary reference).
fn assert_is_the_summary_schema(scenario: &str, run: &serde_json::Value) {
    let schema = zonoreach_runtime::summary_schema::summary_schema();
    let validator = jsonschema::validator_for(&schema).unwrap();
    let errors: Vec<String> = validator
        .iter_errors(run)
        .map(|e| format!("{e} at {}", e.instance_path()))
        .collect();
    assert!(errors.is_empty(), "{scenario}: {errors:?}");
}

fn same_as_simulate_set(scenario: &str, policy: &str, runs: usize, brt: &str, set: &[&str]) {
    // A short tag per override keeps the run id within its 64 characters; many overrides: their
    // count and a hash of them.
    let mut tag: String = set.iter().map(|s| format!("-s{}", s.len())).collect();
    if tag.len() > 16 {
        use std::hash::{Hash, Hasher};
        let mut h = std::hash::DefaultHasher::new();
        set.hash(&mut h);
        tag = format!("-n{}h{:08x}", set.len(), h.finish() as u32);
    }
    let d = temp_dir(&format!("{scenario}-{policy}-{brt}{tag}"));
    let (sim_dir, run_dir) = (d.join("sim"), d.join("run"));
    let sets: Vec<&str> = set.iter().flat_map(|s| ["--set", s]).collect();
    let mut args = vec!["simulate", scenario, "--policy", policy, "--brt", brt];
    args.extend(&sets);
    args.extend(["--out", sim_dir.to_str().unwrap(), "--json"]);
    let (ok, sim, err) = zonoreach(&args);
    assert!(ok, "{err}");
    for attempt in 0..runs {
        let id = run_id(&format!("{scenario}-{policy}-{brt}{tag}-{attempt}"));
        assert!(id.len() <= 64, "run id {id} too long");
        let mut args = vec![
            "run", scenario, "--policy", policy, "--brt", brt, "--run-id", &id,
        ];
        args.extend(&sets);
        args.extend(["--out", run_dir.to_str().unwrap(), "--json"]);
        let (ok, run, err) = zonoreach(&args);
        assert!(ok, "{err}");
        assert_eq!(
            run["trajectory_sha256"], sim["trajectory_sha256"],
            "{scenario}: two processes must match in-process (run {attempt})"
        );
        assert_eq!(run["status"], sim["status"]);
        assert_eq!(run["steps"], sim["steps"]);
        assert_is_the_summary_schema(scenario, &run);
        assert_eq!(run["run"]["mode"], "lockstep");
        assert_eq!(run["run"]["processes"], 2);
        assert_eq!(run["run"]["rejected_messages"], 0);
        assert_eq!(run["policy"], policy);
        assert_eq!(run["solver"]["solves"], sim["solver"]["solves"]);
        // The identified models' counts (`zonoreach.model = identified`); their accuracy
        // against the model only in-process, where the model is known.
        for k in [
            "trusted_fits",
            "fallbacks",
            "startup_extensions",
            "excitation_steps",
            "excitation",
            "refined_fits",
            "refine_failures",
        ] {
            assert_eq!(run["identify"][k], sim["identify"][k], "identify.{k}");
        }
        assert!(run["identify"]["accuracy"].is_null());
        if !sim["identify"].is_null() {
            assert!(sim["identify"]["trusted_fits"].as_u64().unwrap() > 0);
            assert!(!sim["identify"]["accuracy"].is_null());
        }
        // The planner schedule's counts (its replan times are wall time).
        for k in [
            "plans_requested",
            "plans_adopted",
            "plans_late",
            "plans_failed",
            "plan_age_p50",
            "plan_age_max",
        ] {
            assert_eq!(run["planner"][k], sim["planner"][k], "planner.{k}");
        }
        // No heap allocation in the controller's steady-state cycle, IPC included; iceoryx2's
        // one small block per published command comes from the fixed pool, which never fills.
        // The QP/NLP solvers of the MPC baselines allocate inside their solve (measured and
        // reported, the book).
        if run["step_allocates"] == false {
            assert_eq!(run["run"]["allocations_after_init"], 0, "{run}");
            // The planning thread over its whole life after start-up, which the process's
            // figure (the steady-state window) does not cover (counted only in the
            // controller process).
            if !run["planner"].is_null() {
                assert_eq!(run["planner"]["planner_thread_allocations"], 0, "{run}");
                assert!(sim["planner"]["planner_thread_allocations"].is_null());
            }
        } else {
            println!(
                "{scenario} {policy}: {} heap allocations after init",
                run["run"]["allocations_after_init"]
            );
        }
        assert_eq!(run["run"]["pool_fallbacks_after_init"], 0);
        // One pool block per published command, plus at most a few when iceoryx2 updates a
        // port's connections (a peer port that appeared late on a loaded machine).
        let (pool, cycles) = (
            run["run"]["pool_allocations_after_init"].as_u64().unwrap(),
            run["run"]["cycles_after_init"].as_u64().unwrap(),
        );
        assert!(
            pool >= cycles && pool <= cycles + 4,
            "{pool} pool blocks in {cycles} cycles"
        );
        assert!(run["run"]["pool_high_water"].as_u64().unwrap() <= 4);
        assert_eq!(run["run"]["shm_files_left"], 0);
        assert_eq!(
            run["run"]["ipc"]["commands_on_time"],
            run["steps"].as_u64().unwrap() + 1
        );
        assert!(run["run"]["ipc"]["rtt_us"]["p50"].as_f64().unwrap() > 0.0);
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
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn double_integrator_two_processes_match_simulate() {
    same_as_simulate("double-integrator");
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn pendulum_two_processes_match_simulate() {
    same_as_simulate("pendulum");
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn pendulum_as_printed_two_processes_match_simulate() {
    same_as_simulate("pendulum-as-printed");
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn dubins_two_processes_match_simulate() {
    same_as_simulate("dubins");
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn moving_targets_run_as_two_processes_and_match_simulate() {
    // The path is the controller's (the handshake carries no target): both presets, one run
    // each, one per backend.
    same_as_simulate_brt("double-integrator-chase", "zonoreach", 1, "grid");
    same_as_simulate_brt("dubins-chase", "zonoreach", 1, "exact");
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn exact_backend_runs_as_two_processes_and_matches_simulate() {
    same_as_simulate_brt("double-integrator", "zonoreach", 1, "exact");
    same_as_simulate_brt("dubins", "zonoreach", 1, "exact");
    same_as_simulate_brt("quad-integrator", "zonoreach", 1, "exact");
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn baselines_run_as_two_processes_and_match_simulate() {
    same_as_simulate_with("double-integrator", "time-optimal", 1);
    same_as_simulate_with("double-integrator", "mpc", 1);
    same_as_simulate_with("pendulum", "nmpc", 1);
    same_as_simulate_with("dubins", "nmpc", 1);
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn planner_schedule_runs_as_two_processes_and_matches_simulate() {
    // The controller process makes its plans on a planning thread; in lockstep each adoption
    // step waits for its plan, so the run is `simulate`'s (plans made at the request, in one
    // thread) bit for bit, and neither thread allocates in the steady state.
    let planner = ["zonoreach.schedule.replan=planner"];
    for scenario in ["double-integrator", "pendulum", "dubins"] {
        same_as_simulate_set(scenario, "zonoreach", 1, "grid", &planner);
    }
    same_as_simulate_set("quad-integrator", "zonoreach", 1, "exact", &planner);
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn an_uncertain_plant_and_the_robust_variant_match_simulate_as_two_processes() {
    // The plant's seeded disturbance and noise are drawn in the plant process, the same draws in
    // the same order as in `simulate`; the robust controller sees only the published state.
    let disturbed = [
        "plant.disturbance.on=state",
        "plant.disturbance.lo=[0.0,-0.1]",
        "plant.disturbance.hi=[0.0,0.1]",
        "plant.noise.kind=gaussian",
        "plant.noise.level=[0.001,0.002]",
        "plant.seed=11",
        "zonoreach.robust.enabled=true",
        "zonoreach.robust.disturbance_lo=[0.0,-0.1]",
        "zonoreach.robust.disturbance_hi=[0.0,0.1]",
    ];
    same_as_simulate_set("double-integrator", "zonoreach", 1, "grid", &disturbed);
    same_as_simulate_set("double-integrator", "zonoreach", 1, "exact", &disturbed);
    let mismatched = [
        "plant.noise.kind=uniform",
        "plant.noise.level=[0.005,0.005,0.01]",
        "plant.mismatch.speed=1.1",
        "plant.disturbance.on=input",
        "plant.disturbance.lo=[-0.05]",
        "plant.disturbance.hi=[0.05]",
        "plant.disturbance.pattern=away-from-target",
        "plant.seed=3",
    ];
    same_as_simulate_set("dubins", "nmpc", 1, "grid", &mismatched);
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn identified_models_run_as_two_processes_and_match_simulate() {
    // `zonoreach.model = identified`: the controller process is given no equations (the
    // harness builds the policy on `Unknown`); it fits its models to the states it receives.
    // The same bits as in-process, for the three paper scenarios and a noisy, mismatched
    // pendulum whose controller is told the noise (`identify.noise`) and a noisy Dubins car with
    // the output-error refinement and held state columns; the identification counts agree too.
    let identified = ["zonoreach.model=identified"];
    for (scenario, brt) in [
        ("double-integrator", "exact"),
        ("pendulum", "grid"),
        ("dubins", "exact"),
    ] {
        same_as_simulate_set(scenario, "zonoreach", 1, brt, &identified);
    }
    let noisy = [
        "zonoreach.model=identified",
        "plant.noise.kind=gaussian",
        "plant.noise.level=[0.002,0.01]",
        "plant.mismatch.mass=1.1",
        "plant.mismatch.length=1.1",
        "plant.seed=5",
        "zonoreach.identify.noise=[0.002,0.01]",
    ];
    same_as_simulate_set("pendulum", "zonoreach", 1, "exact", &noisy);
    // The noisy Dubins car with the output-error refinement and held state columns.
    let held = [
        "zonoreach.model=identified",
        "plant.noise.kind=uniform",
        "plant.noise.level=[0.01,0.01,0.02]",
        "plant.mismatch.speed=1.1",
        "plant.seed=3",
        "zonoreach.identify.noise=[0.005773502691896258,0.005773502691896258,0.011547005383792516]",
        "zonoreach.identify.output_error=3",
        "zonoreach.identify.state_after=46",
        "zonoreach.identify.startup_steps=8",
    ];
    same_as_simulate_set("dubins", "zonoreach", 1, "grid", &held);
}
