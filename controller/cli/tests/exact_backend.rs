//! The exact BRT backend in closed loop, against the grid backend, and its refusal
//! cases.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use glam::DVec4;
use zonoreach_contract::scenario::{ScenarioConfig, SystemKind};
use zonoreach_core::ChainOfIntegrators4;
use zonoreach_core::exact::ExactBrt;
use zonoreach_core::policy::{BrtBackend, PolicyError, ZonoReach};
use zonoreach_lab::experiment::simulate;
use zonoreach_runtime::closed_loop::Status;
use zonoreach_runtime::harness::grid_brt;

/// `scenario` with `set`, under Algorithm 1's plan (the backends compared where the BRT steers).
fn run(scenario: &str, set: &[&str]) -> (Status, Option<f64>) {
    let set: Vec<String> = ["zonoreach.plan.preset=paper"]
        .iter()
        .chain(set)
        .map(|s| s.to_string())
        .collect();
    let c = ScenarioConfig::load(scenario, None, &set).unwrap();
    let e = simulate(&c).unwrap();
    (e.outcome.status, e.outcome.time_to_reach)
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn double_integrator_exact_is_no_later_than_grid() {
    let (sg, tg) = run("double-integrator", &["zonoreach.brt.backend=grid"]);
    let (se, te) = run("double-integrator", &["zonoreach.brt.backend=exact"]);
    let (tg, te) = (tg.unwrap(), te.unwrap());
    eprintln!("double integrator: grid {tg:.2} s, exact {te:.2} s, time-optimal 1.5354 s");
    assert_eq!((sg, se), (Status::Reached, Status::Reached));
    assert!(te <= tg + 1e-9, "exact {te} later than grid {tg}");
    // The target: within 2 % of the minimum time into the ball (1.56 s, 1.6 %, with the
    // scenario's intermediate radius 0.005; 1.58 s with 0.02).
    assert!(te <= 1.5354 * 1.02, "{te}");
    let (_, t60) = run(
        "double-integrator",
        &["zonoreach.brt.backend=exact", "zonoreach.k=60"],
    );
    let t60 = t60.unwrap();
    eprintln!("double integrator, exact, k = 60: {t60:.2} s");
    assert!(t60 <= 1.5354 * 1.02, "{t60}");
}

/// Fifteen starts of the double integrator (x0 in {-0.8, -0.4, 0.3, 0.6, 0.9} x {-0.5, 0, 0.5}),
/// each against its exact minimum time into the ball (`time_optimal::min_time_to_ball`): the
/// excess of each backend with its intermediate radius from the scenario (exact 0.005, grid
/// 0.02) and with the other one.
/// Prints the table of the book (`cargo test -p zonoreach-cli --test exact_backend
/// starts -- --nocapture`).
#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn double_integrator_starts_exact_vs_grid_against_time_optimal() {
    use zonoreach_baselines::time_optimal::min_time_to_ball;
    // (backend, intermediate radius): the scenario's, then the other one.
    let configs = [
        ("exact", "0.005"),
        ("exact", "0.02"),
        ("grid", "0.02"),
        ("grid", "0.005"),
    ];
    let mut excess = vec![Vec::new(); configs.len()];
    for x in [-0.8, -0.4, 0.3, 0.6, 0.9] {
        for v in [-0.5, 0.0, 0.5] {
            let reference =
                min_time_to_ball(glam::DVec2::new(x, v), glam::DVec2::ZERO, 0.1, 1.0).time;
            let x0 = format!("x0=[{x:?},{v:?}]");
            let mut line = format!("x0 = ({x:5.2}, {v:5.2}): minimum {reference:.3} s;");
            for (i, (brt, r)) in configs.iter().enumerate() {
                let (s, t) = run(
                    "double-integrator",
                    &[
                        &x0,
                        &format!("zonoreach.brt.backend={brt}"),
                        &format!("zonoreach.brt.intermediate_radius={r}"),
                        &format!("zonoreach.brt.exact_intermediate_radius={r}"),
                    ],
                );
                assert_eq!(s, Status::Reached, "{x0} {brt} r = {r}");
                let e = 100.0 * (t.unwrap() / reference - 1.0);
                line += &format!(" {brt} r={r} {e:5.1} %");
                excess[i].push(e);
            }
            eprintln!("{line}");
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let worst = |v: &[f64]| v.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    for ((brt, r), e) in configs.iter().zip(&excess) {
        eprintln!(
            "{brt} r = {r}: mean excess {:.2} %, worst {:.2} %",
            mean(e),
            worst(e)
        );
    }
    // The exact backend is closer to time-optimal than the grid on average, and the smaller
    // intermediate ball (which only a grid-free backend resolves) helps it.
    assert!(mean(&excess[0]) < mean(&excess[2]));
    assert!(mean(&excess[0]) < mean(&excess[1]));
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn every_scenario_runs_with_both_backends() {
    for (scenario, reachable) in [
        ("pendulum", true),
        ("pendulum-as-printed", false),
        ("dubins", true),
    ] {
        for brt in ["grid", "exact"] {
            let (s, t) = run(scenario, &[&format!("zonoreach.brt.backend={brt}")]);
            eprintln!("{scenario} {brt}: {s:?} {t:?}");
            if reachable {
                assert_eq!(s, Status::Reached, "{scenario} {brt}");
            } else {
                assert_eq!(s, Status::GaveUp, "{scenario} {brt}");
            }
        }
    }
    let (s, t) = run("quad-integrator", &[]);
    eprintln!("quad-integrator exact: {s:?} {t:?}");
    assert_eq!(s, Status::Reached);
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn the_grid_backend_refuses_four_dimensions_naming_the_exact_backend() {
    let e = ScenarioConfig::load(
        "quad-integrator",
        None,
        &["zonoreach.brt.backend=grid".into()],
    )
    .unwrap_err();
    assert_eq!(e.field, "zonoreach.brt.backend");
    assert!(e.to_string().contains("exact"), "{e}");
    // The policy itself, built past the configuration check.
    let c = ScenarioConfig::preset(SystemKind::QuadIntegrator);
    let mut s = c.zonoreach;
    s.brt.backend = BrtBackend::Grid;
    let err = grid_brt::<DVec4>(21).err().unwrap();
    assert_eq!(err, PolicyError::GridDimension { dim: 4 });
    assert!(err.to_string().contains("--brt exact"), "{err}");
    // Out-of-capacity and non-finite inputs are typed errors with the exact backend too.
    s.brt.backend = BrtBackend::Exact;
    s.brt.horizon_factor = 10.0;
    assert!(matches!(
        ZonoReach::<_, 128, _>::new(
            ChainOfIntegrators4::default(),
            s,
            c.dt,
            DVec4::ZERO,
            0.1,
            ExactBrt::<DVec4, 128>::new(),
        ),
        Err(PolicyError::InvalidSetting {
            name: "brt.horizon_factor",
            ..
        })
    ));
    s.brt.horizon_factor = 1.0;
    let mut p = ZonoReach::<_, 128, _>::new(
        ChainOfIntegrators4::default(),
        s,
        c.dt,
        DVec4::ZERO,
        0.1,
        ExactBrt::<DVec4, 128>::new(),
    )
    .unwrap();
    assert_eq!(
        p.step(DVec4::new(f64::NAN, 0.0, 0.0, 0.0)).err(),
        Some(PolicyError::NonFiniteState)
    );
    assert!(p.step(DVec4::new(1.0, 0.0, 0.0, 0.0)).is_ok());
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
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
    assert_eq!(v["settings"]["zonoreach"]["brt"]["backend"], "exact");
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_zonoreach"))
        .args(["simulate", "quad-integrator", "--brt", "grid", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(
        msg.contains("zonoreach.brt.backend") && msg.contains("exact"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
