//! Issue 8: the exact BRT backend in closed loop, against the grid backend, and its refusal
//! cases.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use glam::DVec4;
use zonoreach_controller::experiment::{policy_settings, simulate};
use zonoreach_controller::policy::{BrtBackend, PolicyError, ZonoReach};
use zonoreach_controller::sim::Status;
use zonoreach_shared::ChainOfIntegrators4;
use zonoreach_shared::scenario::{ScenarioConfig, SystemKind};

fn run(scenario: &str, set: &[&str]) -> (Status, Option<f64>) {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let c = ScenarioConfig::load(scenario, None, &set).unwrap();
    let e = simulate(&c).unwrap();
    (e.outcome.status, e.outcome.time_to_reach)
}

#[test]
fn double_integrator_exact_is_no_later_than_grid() {
    let (sg, tg) = run("double-integrator", &["zonoreach.brt=grid"]);
    let (se, te) = run("double-integrator", &["zonoreach.brt=exact"]);
    let (tg, te) = (tg.unwrap(), te.unwrap());
    eprintln!("double integrator: grid {tg:.2} s, exact {te:.2} s, time-optimal 1.5354 s");
    assert_eq!((sg, se), (Status::Reached, Status::Reached));
    assert!(te <= tg + 1e-9, "exact {te} later than grid {tg}");
    // With Table 1's k = 50 the exact backend reaches at 1.58 s, 2.9 % above the minimum time:
    // the loss is the intermediate-target phase (t = 0.79-1.10 s, before the goal ball enters
    // the 0.5 s FRT), where both backends aim at x_int and the command alternates between
    // replans. Not a backend error; a longer look-ahead removes it (below).
    assert!(te <= 1.5354 * 1.03, "{te}");
    let (_, t60) = run(
        "double-integrator",
        &["zonoreach.brt=exact", "zonoreach.k=60"],
    );
    let t60 = t60.unwrap();
    eprintln!("double integrator, exact, k = 60: {t60:.2} s");
    assert!(t60 <= 1.5354 * 1.02, "{t60}");
}

#[test]
fn every_scenario_runs_with_both_backends() {
    for (scenario, reachable) in [
        ("pendulum", true),
        ("pendulum-as-printed", false),
        ("dubins", true),
    ] {
        for brt in ["grid", "exact"] {
            let (s, t) = run(scenario, &[&format!("zonoreach.brt={brt}")]);
            eprintln!("{scenario} {brt}: {s:?} {t:?}");
            if reachable {
                assert_eq!(s, Status::Reached, "{scenario} {brt}");
            } else {
                assert_eq!(s, Status::Unreachable, "{scenario} {brt}");
            }
        }
    }
    let (s, t) = run("quad-integrator", &[]);
    eprintln!("quad-integrator exact: {s:?} {t:?}");
    assert_eq!(s, Status::Reached);
}

#[test]
fn the_grid_backend_refuses_four_dimensions_naming_the_exact_backend() {
    let e =
        ScenarioConfig::load("quad-integrator", None, &["zonoreach.brt=grid".into()]).unwrap_err();
    assert_eq!(e.field, "zonoreach.brt");
    assert!(e.to_string().contains("exact"), "{e}");
    // The policy itself, built past the configuration check.
    let c = ScenarioConfig::preset(SystemKind::QuadIntegrator);
    let mut s = policy_settings(&c);
    s.brt = BrtBackend::Grid;
    let r =
        ZonoReach::<_, 128, 21, 21, 21>::new(ChainOfIntegrators4::default(), s, DVec4::ZERO, 0.1);
    let err = r.err().unwrap();
    assert_eq!(err, PolicyError::GridDimension { dim: 4 });
    assert!(err.to_string().contains("--brt exact"), "{err}");
    // Out-of-capacity and non-finite inputs are typed errors with the exact backend too.
    s.brt = BrtBackend::Exact;
    s.brt_horizon_factor = 10.0;
    assert!(matches!(
        ZonoReach::<_, 128, 1, 1, 1>::new(ChainOfIntegrators4::default(), s, DVec4::ZERO, 0.1),
        Err(PolicyError::InvalidSetting {
            name: "brt_horizon_factor",
            ..
        })
    ));
    s.brt_horizon_factor = 1.0;
    let mut p =
        ZonoReach::<_, 128, 1, 1, 1>::new(ChainOfIntegrators4::default(), s, DVec4::ZERO, 0.1)
            .unwrap();
    assert_eq!(
        p.step(DVec4::new(f64::NAN, 0.0, 0.0, 0.0)).err(),
        Some(PolicyError::NonFiniteState)
    );
    assert!(p.step(DVec4::new(1.0, 0.0, 0.0, 0.0)).is_ok());
}

#[test]
fn simulate_quad_integrator_with_the_brt_flag() {
    let dir = std::env::temp_dir().join(format!("zonoreach-exact-{}", std::process::id()));
    let ok = std::process::Command::new(env!("CARGO_BIN_EXE_zonoreach"))
        .args([
            "simulate",
            "quad-integrator",
            "--brt",
            "exact",
            "--json",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    assert_eq!(v["status"], "reached");
    assert_eq!(v["settings"]["zonoreach"]["brt"], "exact");
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_zonoreach"))
        .args(["simulate", "quad-integrator", "--brt", "grid", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(
        msg.contains("zonoreach.brt") && msg.contains("exact"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
