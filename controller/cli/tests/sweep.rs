//! `zonoreach sweep`: the rows do not depend on the thread count, a row is the single run of
//! its configuration, sweep.json agrees with sweep.csv, and bad flags exit 2 naming the flag.
//! (Spec parsing and the cap: the unit tests of `controller/lab/src/sweep/tests.rs`.)

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

mod common;

use std::process::Command;
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_lab::experiment::simulate_policy;
use zonoreach_lab::sweep::{self, SweepInput, SweepPlan, rows_identical};
use zonoreach_runtime::closed_loop::Status;

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| (*s).to_string()).collect()
}

/// The double integrator with the exact backend and uniform sensor noise (so that the seeds
/// matter), nine starts, two seeds, two policies.
fn plan() -> SweepPlan {
    SweepPlan::new(&SweepInput {
        scenario: "double-integrator",
        file: None,
        set: &strings(&[
            "zonoreach.brt.backend=exact",
            "plant.noise.kind=\"uniform\"",
            "plant.noise.level=[0.01,0.01]",
        ]),
        starts: "grid:-0.8,0.8,3;-0.5,0.5,3",
        start_seed: 0,
        seeds: "3,11",
        policies: &strings(&[
            "zonoreach",
            "zonoreach@zonoreach.brt.exact_intermediate_radius=0.02",
            "time-optimal",
        ]),
        min_time: true,
    })
    .unwrap()
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn rows_do_not_depend_on_the_thread_count() {
    let plan = plan();
    assert_eq!(plan.runs(), 9 * 2 * 3);
    let one = plan.run(&sweep::pool(Some(1)).unwrap(), &|| {});
    let two = plan.run(&sweep::pool(Some(2)).unwrap(), &|| {});
    assert_eq!(one.threads, 1);
    assert_eq!(two.threads, 2);
    rows_identical(&one.rows, &two.rows).unwrap();
    // The seeds matter (the noise differs), and the rows are in index order.
    assert!(one.rows.iter().all(|r| r.trajectory_sha256.is_some()));
    assert_ne!(
        one.rows[0].trajectory_sha256, one.rows[3].trajectory_sha256,
        "seed 3 and seed 11 of the same start and policy ran the same trajectory"
    );
    for (i, r) in one.rows.iter().enumerate() {
        let (s, k, p) = plan.indices(i);
        assert_eq!(
            (r.start_index, r.seed, r.policy_index),
            (s, plan.seeds[k], p)
        );
    }
    // A changed number is caught, to the bit.
    let mut other = two.rows.clone();
    other[5].control_effort = f64::from_bits(other[5].control_effort.to_bits() ^ 1);
    let e = rows_identical(&one.rows, &other).unwrap_err();
    let e = e.to_string();
    assert!(e.starts_with("row 5 "), "{e}");
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_row_is_the_single_run_of_its_configuration() {
    let plan = plan();
    let result = plan.run(&sweep::pool(Some(2)).unwrap(), &|| {});
    for i in [0, 7, 25, plan.runs() - 1] {
        let row = &result.rows[i];
        let policy = &plan.policies[row.policy_index];
        // The configuration as the brief states it: the scenario, the --sets, the policy's
        // overrides, x0=[start], plant.seed=seed, through ScenarioConfig::load.
        let start: Vec<String> = row.start.iter().map(|x| format!("{x:?}")).collect();
        let mut set = plan.set.clone();
        set.extend(policy.spec.overrides.iter().cloned());
        set.push(format!("x0=[{}]", start.join(",")));
        set.push(format!("plant.seed={}", row.seed));
        let config = ScenarioConfig::load("double-integrator", None, &set).unwrap();
        assert_eq!(config, plan.config(i));
        let e = simulate_policy(&config, policy.spec.choice).unwrap();
        assert_eq!(row.status, e.outcome.status);
        assert_eq!(row.time_to_reach_s, e.outcome.time_to_reach);
        assert_eq!(
            row.trajectory_sha256.as_deref(),
            Some(&*e.trajectory_sha256)
        );
        assert_eq!((row.switches, row.replans), {
            let (s, _) = e.control_figures();
            (s, e.outcome.replans)
        });
        assert_eq!(
            row.control_effort.to_bits(),
            e.control_figures().1.to_bits()
        );
        // The minimum time is the summary's reference (the closed form for this system).
        let reference = zonoreach_baselines::time_optimal::min_time_to_ball(
            glam::DVec2::new(row.start[0], row.start[1]),
            glam::DVec2::ZERO,
            0.1,
            1.0,
        )
        .time;
        assert_eq!(row.min_time_s, Some(reference));
        assert!(
            row.true_final_distance.is_some(),
            "a noisy plant has a true distance"
        );
    }
}

/// Splits one CSV line (fields quoted when they hold a comma).
fn fields(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn sweep_json_agrees_with_the_csv_rows() {
    let dir = std::env::temp_dir().join(format!("zonoreach-sweep-{}-json", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (ok, doc, err) = common::zonoreach(&[
        "sweep",
        "double-integrator",
        "--json",
        "--out",
        dir.to_str().unwrap(),
        "--set",
        "zonoreach.brt.backend=exact",
        // Algorithm 1's plan, which does not reach from every start.
        "--set",
        "zonoreach.plan.preset=paper",
        "--starts",
        "grid:-1,1,5;-1,1,4",
        "--policy",
        "zonoreach",
        "--policy",
        "zonoreach@zonoreach.brt.exact_intermediate_radius=0.02",
        "--threads",
        "2",
        "--compare-one-thread",
    ]);
    assert!(ok, "{err}");
    assert_eq!(doc["counts"]["runs"], 40);
    assert_eq!(doc["threads"], 2);
    assert_eq!(doc["one_thread"]["identical"], true);
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let header = fields(lines.next().unwrap());
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<Vec<String>> = lines.map(fields).collect();
    assert_eq!(rows.len(), 40);
    assert!(rows.iter().all(|r| r.len() == header.len()));
    let svg = std::fs::read_to_string(dir.join("sweep.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("success rate"));
    for p in doc["per_policy"].as_array().unwrap() {
        let label = p["policy"].as_str().unwrap();
        let mine: Vec<&Vec<String>> = rows.iter().filter(|r| r[col("policy")] == label).collect();
        let reached: Vec<&&Vec<String>> = mine
            .iter()
            .filter(|r| r[col("status")] == Status::Reached.name())
            .collect();
        assert_eq!(p["runs"], mine.len());
        assert_eq!(p["reached"], reached.len());
        assert!(!reached.is_empty() && reached.len() < mine.len(), "{label}");
        assert_eq!(
            p["success_rate"].as_f64().unwrap(),
            reached.len() as f64 / mine.len() as f64
        );
        let num = |r: &Vec<String>, c: &str| r[col(c)].parse::<f64>().unwrap();
        let mut times: Vec<f64> = reached.iter().map(|r| num(r, "time_to_reach_s")).collect();
        times.sort_by(f64::total_cmp);
        let rank = |q: f64| times[((q * times.len() as f64).ceil() as usize).max(1) - 1];
        let t = &p["time_to_reach_s"];
        assert_eq!(t["p50"].as_f64().unwrap(), rank(0.5));
        assert_eq!(t["p90"].as_f64().unwrap(), rank(0.9));
        assert_eq!(t["max"].as_f64().unwrap(), *times.last().unwrap());
        let known: Vec<(f64, f64)> = reached
            .iter()
            .map(|r| (num(r, "time_to_reach_s"), num(r, "reference_min_time_s")))
            .filter(|&(_, m)| m > 0.0)
            .collect();
        assert_eq!(p["with_min_time"], known.len());
        let n = known.len() as f64;
        let mean_excess = known.iter().map(|(t, m)| t - m).sum::<f64>() / n;
        let mean_pct = known.iter().map(|(t, m)| (t - m) / m * 100.0).sum::<f64>() / n;
        let worst = known
            .iter()
            .map(|(t, m)| (t - m) / m * 100.0)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((p["mean_excess_s"].as_f64().unwrap() - mean_excess).abs() < 1e-12);
        assert!((p["mean_excess_pct"].as_f64().unwrap() - mean_pct).abs() < 1e-9);
        assert_eq!(p["worst_excess_pct"].as_f64().unwrap(), worst);
        // The nominal plant has no true distance.
        assert!(p["true_in_target_rate"].is_null());
        assert!(
            mine.iter()
                .all(|r| r[col("true_final_distance")].is_empty())
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn bad_flags_exit_2_naming_the_flag_before_any_run() {
    let dir = std::env::temp_dir().join(format!("zonoreach-sweep-{}-bad", std::process::id()));
    for (args, what) in [
        (
            vec!["--starts", "grid:-1,1,3"],
            "--starts: 1 axis given but the double-integrator state has 2",
        ),
        (
            vec!["--starts", "grid:1,-1,3;0,1,2"],
            "--starts: axis 0: LO 1",
        ),
        (
            vec!["--seeds", "-1"],
            "--seeds: '-1' is not an unsigned integer",
        ),
        (vec!["--policy", "nmpc"], "--policy 'nmpc'"),
        (vec!["--policy", "zonoreach@zonoreach.k=0"], "zonoreach.k"),
        (vec!["--threads", "0"], "--threads"),
        (vec!["--threads", "10000"], "per core"),
        (
            vec!["--starts", "grid:-1,1,400;-1,1,300"],
            "more runs than a sweep can hold: 120000 starts",
        ),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_zonoreach"))
            .args(["sweep", "double-integrator", "--out"])
            .arg(&dir)
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(what), "{args:?}: {err}");
        assert!(!dir.join("sweep.csv").exists(), "{args:?} wrote results");
    }
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn progress_counts_every_step_and_no_min_time_leaves_the_excess_empty() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    for min_time in [true, false] {
        let plan = SweepPlan::new(&SweepInput {
            scenario: "double-integrator",
            file: None,
            set: &strings(&["zonoreach.brt.backend=exact"]),
            starts: "random:4:-0.9,0.9;-0.5,0.5",
            start_seed: 1,
            seeds: "1",
            policies: &strings(&["zonoreach", "zonoreach@zonoreach.k=40", "time-optimal"]),
            min_time,
        })
        .unwrap();
        // The three policies share one minimum-time problem: 4 of them, then 12 runs.
        assert_eq!(plan.reference_configs.len(), 1);
        assert_eq!(plan.steps(), if min_time { 4 + 12 } else { 12 });
        let calls = AtomicUsize::new(0);
        let result = plan.run(&sweep::pool(Some(2)).unwrap(), &|| {
            calls.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(calls.into_inner(), plan.steps());
        let report = sweep::SweepReport::new(&plan, &result, None);
        for (r, s) in result.rows.iter().zip(result.rows.iter().skip(1)) {
            if r.start_index == s.start_index {
                assert_eq!(r.min_time_s, s.min_time_s, "one minimum time per start");
            }
        }
        if min_time {
            assert!(result.rows.iter().all(|r| r.min_time_s.is_some()));
        } else {
            assert!(
                result
                    .rows
                    .iter()
                    .all(|r| r.min_time_s.is_none() && r.excess_s.is_none())
            );
            assert!(
                report
                    .per_policy
                    .iter()
                    .all(|p| p.with_min_time == 0 && p.mean_excess_pct.is_none())
            );
            assert!(report.min_time_method.contains("--no-min-time"));
        }
    }
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn the_horizon_study_is_a_sweep_mode() {
    let dir = std::env::temp_dir().join(format!("zonoreach-sweep-{}-study", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (ok, doc, err) = common::zonoreach(&[
        "sweep",
        "double-integrator",
        "--study",
        "horizon",
        "--brt",
        "exact",
        "--starts",
        "values:-1,0.5;-1,0.25",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    // One policy per setting (the paper's first), the excess over starts of at least 0.2 s.
    assert_eq!(doc["counts"]["policies"], 22);
    assert_eq!(doc["counts"]["runs"], 22 * 4);
    assert_eq!(doc["policies"][0]["label"], "paper");
    assert_eq!(doc["excess_floor_s"], 0.2);
    let stats = |label: &str| {
        doc["per_policy"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["policy"] == label)
            .unwrap()
            .clone()
    };
    // From [-1, -1] the paper's tube gives up; the stretched tube reaches from all four.
    assert_eq!(stats("paper")["statuses"]["gave_up"], 1);
    assert_eq!(stats("stretch16")["reached"], 4);
    assert_eq!(stats("rollout16-plan-only")["reached"], 4);
    let svg = std::fs::read_to_string(dir.join("sweep.svg")).unwrap();
    assert!(svg.contains("success rate") && svg.contains("mean excess over the minimum time"));
    // --study replaces --policy; a negative floor is refused.
    let (ok, _, err) = common::zonoreach(&[
        "sweep",
        "pendulum",
        "--study",
        "horizon",
        "--policy",
        "zonoreach",
    ]);
    assert!(!ok && err.contains("--study"), "{err}");
    let (ok, _, err) = common::zonoreach(&[
        "sweep",
        "pendulum",
        "--study",
        "horizon",
        "--excess-floor=-1",
    ]);
    assert!(!ok && err.contains("--excess-floor"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
