//! The baselines through the same harness: `zonoreach simulate --policy`, `zonoreach compare`,
//! and the paper's reference figures (section 6, Table 1; controller/core/DERIVATIONS.md,
//! section 6).

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

mod common;
use common::zonoreach;
use serde_json::Value;
use std::path::PathBuf;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("zonoreach-bl-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn simulate(scenario: &str, policy: &str) -> Value {
    let d = dir(&format!("{scenario}-{policy}"));
    let (ok, s, err) = zonoreach(&[
        "simulate",
        scenario,
        "--policy",
        policy,
        "--out",
        d.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "{scenario} {policy}: {err}");
    // No NaN ever reaches the plant: every applied command in the trajectory is finite.
    let csv = std::fs::read_to_string(d.join("trajectory.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let ui = header.iter().position(|h| *h == "u").unwrap();
    for line in csv.lines().skip(1) {
        let u: f64 = line.split(',').nth(ui).unwrap().parse().unwrap();
        assert!(u.is_finite() && u.abs() <= 2.0 + 1e-12, "{policy}: u = {u}");
    }
    std::fs::remove_dir_all(&d).unwrap();
    s
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn double_integrator_baselines_reproduce_the_reference_times() {
    let t = simulate("double-integrator", "time-optimal");
    assert_eq!(t["policy"], "time-optimal");
    let reach = t["time_to_reach_s"].as_f64().unwrap();
    assert!(reach <= 1.55, "time-optimal reached at {reach}");
    let min = t["reference_min_time_s"].as_f64().unwrap();
    assert!((min - 1.5354).abs() < 1e-3, "{min}");
    assert!(reach >= min - 1e-9, "nothing beats the minimum time");

    // The paper's MPC (Q = I, LQR terminal cost): 2.51 s.
    let m = simulate("double-integrator", "mpc");
    let reach = m["time_to_reach_s"].as_f64().unwrap();
    assert!((reach - 2.51).abs() <= 0.1, "mpc reached at {reach}");
    assert_eq!(m["solver"]["fallbacks"], 0);
    assert!(m["solver"]["solves"].as_u64().unwrap() > 0);
    assert_eq!(
        m["solver"]["per_solve"].as_array().unwrap().len() as u64,
        m["solver"]["solves"].as_u64().unwrap()
    );
    // Reported, not asserted against the paper: the other MPC settings.
    for p in ["mpc-q-diag", "mpc-no-terminal"] {
        let s = simulate("double-integrator", p);
        assert_eq!(s["status"], "reached", "{p}");
        println!("{p}: {}", s["time_to_reach_s"]);
    }
    // ZonoReach's own summary carries the reference too.
    let z = simulate("double-integrator", "zonoreach");
    assert_eq!(z["reference_min_time_s"], t["reference_min_time_s"]);
    assert!(z["solver"].is_null());
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn nmpc_reports_its_solver_status_per_replan() {
    for (scenario, policy) in [("pendulum", "nmpc"), ("dubins", "nmpc")] {
        let s = simulate(scenario, policy);
        assert_eq!(s["status"], "reached", "{scenario} {policy}: {s}");
        let per = s["solver"]["per_solve"].as_array().unwrap();
        assert!(!per.is_empty());
        assert!(
            per.iter()
                .all(|p| p["status"].is_string() && p["iterations"].is_u64())
        );
        let counts = s["solver"]["status_counts"].as_object().unwrap();
        let total: u64 = counts.values().map(|v| v.as_u64().unwrap()).sum();
        assert_eq!(total, per.len() as u64);
        assert!(s["step_allocates"].as_bool().unwrap());
    }
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn compare_runs_every_policy_of_the_scenario() {
    let d = dir("compare");
    let (ok, doc, err) = zonoreach(&[
        "compare",
        "double-integrator",
        "--out",
        d.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "{err}");
    let names: Vec<&str> = doc["table"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["policy"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "zonoreach",
            "time-optimal",
            "mpc",
            "mpc-q-diag",
            "mpc-no-terminal",
            "mpc-tuned"
        ]
    );
    // The minimum time and every policy's excess over it.
    assert!((doc["reference_min_time_s"].as_f64().unwrap() - 1.5354).abs() < 1e-4);
    for row in doc["table"].as_array().unwrap() {
        let excess = row["excess_over_min_time_s"].as_f64().unwrap();
        assert!(excess >= -1e-9, "{row}: faster than the minimum time");
    }
    assert!(doc["table"][0]["replan_us_p99"].as_f64().unwrap() > 0.0);
    let svg = std::fs::read_to_string(d.join("compare.svg")).unwrap();
    assert!(svg.trim_end().ends_with("</svg>"));
    // One legend entry per policy, with its time to reach.
    for n in &names {
        assert!(
            svg.contains(&format!("\n{n} (")),
            "{n} is not in the legend"
        );
    }
    assert!(d.join("compare.json").is_file());
    // Each policy's trajectory, in trajectory.csv's columns, one row per step and a final row.
    for (n, run) in names.iter().zip(doc["runs"].as_array().unwrap()) {
        let csv = std::fs::read_to_string(d.join(format!("trajectory-{n}.csv"))).unwrap();
        assert!(csv.starts_with("t,x0,x1,u,"), "{n}");
        assert_eq!(
            csv.lines().count() as u64,
            run["steps"].as_u64().unwrap() + 2,
            "{n}"
        );
        // The summary's replans are the rows marked `replan`.
        let marked = csv.lines().skip(1).filter(|l| l.ends_with(",1")).count();
        assert_eq!(marked as u64, run["replans"].as_u64().unwrap(), "{n}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_policy_must_exist_for_the_scenario() {
    let d = dir("bad-policy");
    let o = d.to_str().unwrap();
    let (ok, _, err) = zonoreach(&["simulate", "pendulum", "--policy", "mpc", "--out", o]);
    assert!(
        !ok && err.contains("not defined for pendulum") && err.contains("nmpc"),
        "{err}"
    );
    let (ok, _, err) = zonoreach(&["simulate", "dubins", "--policy", "lqr", "--out", o]);
    assert!(!ok && err.contains("unknown policy 'lqr'"), "{err}");
    let (ok, _, err) = zonoreach(&["run", "dubins", "--policy", "time-optimal", "--out", o]);
    assert!(!ok && err.contains("not defined for dubins"), "{err}");
    assert!(!d.join("summary.json").exists());
}
