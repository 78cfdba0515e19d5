//! The controller process's steady-state cycle makes no heap allocation.

use super::*;

/// The no-alloc claim over long runs: a target ball too small for Algorithm 1 to enter keeps
/// every scenario's controller cycling until the time limit (a longer control horizon keeps the test short);
/// with the planner schedule, on both the control and the planning thread.
#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn controller_cycle_makes_no_heap_allocation_over_thousands_of_cycles() {
    let d = temp_dir("long");
    for (scenario, extra) in [
        (
            "double-integrator",
            vec!["time_limit=12", "zonoreach.n_c=25", "target=[60.0,0.0]"],
        ),
        (
            "double-integrator",
            vec![
                "time_limit=12",
                "zonoreach.n_c=25",
                "target=[60.0,0.0]",
                "zonoreach.schedule.replan=planner",
            ],
        ),
        ("pendulum", vec!["time_limit=15", "zonoreach.n_c=15"]),
        (
            "pendulum-as-printed",
            vec!["time_limit=15", "zonoreach.n_c=15", "x0=[0.01,0.0]"],
        ),
        (
            "dubins",
            vec!["time_limit=12", "zonoreach.n_c=40", "target=[30.0,0.0,0.0]"],
        ),
    ] {
        let planner = extra.contains(&"zonoreach.schedule.replan=planner");
        let label = if planner {
            format!("{scenario}-planner")
        } else {
            scenario.to_owned()
        };
        let id = run_id(&format!("long-{label}"));
        let out = d.join(&label);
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
            // Algorithm 1's plan (the presets' plan followed into the target lands even in
            // this ball).
            "--set",
            "zonoreach.plan.preset=paper",
        ];
        for e in &extra {
            args.push("--set");
            args.push(e);
        }
        let (ok, s, err) = zonoreach(&args);
        assert!(ok, "{scenario}: {err}");
        assert_eq!(s["status"], "time_limit", "{scenario}: {}", s["message"]);
        let cycles = s["run"]["cycles_after_init"].as_u64().unwrap();
        assert!(cycles >= 1000, "{scenario}: only {cycles} cycles");
        assert_eq!(s["run"]["allocations_after_init"], 0, "{label}");
        if planner {
            assert_eq!(s["planner"]["planner_thread_allocations"], 0, "{label}");
            assert!(
                s["planner"]["plans_adopted"].as_u64().unwrap() >= 40,
                "{label}"
            );
        }
        assert_eq!(s["run"]["pool_fallbacks_after_init"], 0, "{label}");
        let pool = s["run"]["pool_allocations_after_init"].as_u64().unwrap();
        assert!(
            pool >= cycles && pool <= cycles + 4,
            "{pool} pool blocks in {cycles} cycles"
        );
        assert!(s["run"]["pool_high_water"].as_u64().unwrap() <= 2);
        println!(
            "{label}: {cycles} cycles, 0 heap allocations, {} pool blocks (high water {})",
            s["run"]["pool_allocations_after_init"], s["run"]["pool_high_water"]
        );
        assert_clean(&id);
    }
    std::fs::remove_dir_all(&d).unwrap();
}
