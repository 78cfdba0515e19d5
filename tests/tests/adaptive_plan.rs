//! The adaptive FRT horizon (`zonoreach.plan.frt_stretch`) on the double integrator, against its
//! closed-form minimum time (eq. 23): from starts that move away from the target, where the
//! paper's 50-step tube cannot hold the target, the stretched tube holds it, the BRT aims at the
//! target itself, and the run reaches within a few percent of the minimum on both backends.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use glam::DVec2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use zonoreach_baselines::time_optimal::min_time_to_ball;
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_lab::experiment::simulate_policy;
use zonoreach_runtime::closed_loop::Status;
use zonoreach_runtime::harness::PolicyChoice;

/// Algorithm 1's plan first (the presets' default is the adaptive plan), then `overrides`.
fn overrides(o: &[&str]) -> Vec<String> {
    ["zonoreach.plan.preset=paper"]
        .iter()
        .chain(o)
        .map(|s| (*s).to_owned())
        .collect()
}

fn run(x0: [f64; 2], overrides_: &[&str]) -> (Status, Option<f64>) {
    let mut o = overrides(overrides_);
    o.push(format!("x0=[{},{}]", x0[0], x0[1]));
    let c = ScenarioConfig::load("double-integrator", None, &o).unwrap();
    let e = simulate_policy(&c, PolicyChoice::parse("zonoreach").unwrap()).unwrap();
    (e.outcome.status, e.outcome.time_to_reach)
}

fn min_time(x0: [f64; 2]) -> f64 {
    min_time_to_ball(DVec2::from(x0), DVec2::ZERO, 0.1, 1.0).time
}

#[test]
fn moving_away_the_paper_tube_gives_up_and_the_stretched_tube_reaches() {
    // x0 = [-1, -1]: 1 behind the target and moving away at 1; the minimum is 3.32 s.
    let x0 = [-1.0, -1.0];
    let t_min = min_time(x0);
    assert!((t_min - 3.32).abs() < 0.01, "{t_min}");
    let (status, _) = run(x0, &["zonoreach.brt.backend=exact"]);
    assert_eq!(status, Status::GaveUp);
    for brt in ["zonoreach.brt.backend=exact", "zonoreach.brt.backend=grid"] {
        let (status, t) = run(x0, &[brt, "zonoreach.plan.frt_stretch=16"]);
        assert_eq!(status, Status::Reached, "{brt}");
        let t = t.unwrap();
        assert!(
            t >= t_min - 1e-9 && t <= 1.03 * t_min,
            "{brt}: {t} s, minimum {t_min} s"
        );
    }
}

#[test]
fn stretched_runs_from_random_starts_reach_near_the_minimum() {
    // Twelve seeded starts in [-1.5, 1.5]^2, the exact backend: every one reaches, and the mean
    // excess over the minimum (starts at least 0.2 s away) is under 3 %.
    let mut rng = ChaCha8Rng::seed_from_u64(33);
    let mut excess = Vec::new();
    for _ in 0..12 {
        let x0 = [rng.random_range(-1.5..1.5), rng.random_range(-1.5..1.5)];
        let t_min = min_time(x0);
        let (status, t) = run(
            x0,
            &[
                "zonoreach.brt.backend=exact",
                "zonoreach.plan.frt_stretch=16",
            ],
        );
        assert_eq!(status, Status::Reached, "{x0:?}");
        let t = t.unwrap();
        assert!(
            t >= t_min - 1e-9,
            "{x0:?}: {t} s under the minimum {t_min} s"
        );
        if t_min >= 0.2 {
            excess.push((t - t_min) / t_min);
        }
    }
    let mean = excess.iter().sum::<f64>() / excess.len() as f64;
    assert!(mean < 0.03, "mean excess {mean}");
}

#[test]
fn a_falling_pendulum_swings_round_along_the_rollout_tube() {
    // x0 = [-0.35, -0.6]: falling away faster than the torque can catch; the minimum (1.32 s)
    // swings down and back up. The tube linearised at the state cannot hold that (the paper's
    // settings give up; stretched, the run gives up or times out); linearised along rollouts
    // it does.
    let pendulum = |o: &[&str]| {
        let mut o = overrides(o);
        o.push("x0=[-0.35,-0.6]".to_owned());
        let c = ScenarioConfig::load("pendulum", None, &o).unwrap();
        let e = simulate_policy(&c, PolicyChoice::parse("zonoreach").unwrap()).unwrap();
        (c, e.outcome.status, e.outcome.time_to_reach)
    };
    let (c, status, _) = pendulum(&["zonoreach.brt.backend=exact"]);
    assert_eq!(status, Status::GaveUp);
    let t_min = zonoreach_lab::sweep::reference_min_time_s(&c).unwrap();
    assert!((t_min - 1.32).abs() < 0.011, "{t_min}");
    let (_, status, _) = pendulum(&[
        "zonoreach.brt.backend=exact",
        "zonoreach.plan.frt_stretch=16",
    ]);
    assert!(
        matches!(status, Status::GaveUp | Status::TimeLimit),
        "{status:?}"
    );
    for brt in ["zonoreach.brt.backend=exact", "zonoreach.brt.backend=grid"] {
        let (_, status, t) = pendulum(&[
            brt,
            "zonoreach.plan.frt_model=rollout",
            "zonoreach.plan.frt_stretch=16",
            "zonoreach.plan.approach=plan",
        ]);
        assert_eq!(status, Status::Reached, "{brt}");
        let t = t.unwrap();
        assert!(
            t >= t_min - 1e-9 && t <= 1.3 * t_min,
            "{brt}: {t} s, minimum {t_min} s"
        );
    }
}

#[test]
fn the_pendulum_following_its_plan_into_the_target_reaches_near_the_minimum_without_a_brt() {
    // `plan.approach = "plan-only"`: the rollout tube's inputs all the way to its first set within
    // the target; no BRT is solved, so the two backends run the same trajectory.
    let pendulum = |x0: &str, brt: &str| {
        let o: Vec<String> = [
            brt,
            "zonoreach.plan.frt_model=rollout",
            "zonoreach.plan.frt_stretch=16",
            "zonoreach.plan.approach=plan-only",
            x0,
        ]
        .map(str::to_owned)
        .to_vec();
        let c = ScenarioConfig::load("pendulum", None, &o).unwrap();
        let e = simulate_policy(&c, PolicyChoice::parse("zonoreach").unwrap()).unwrap();
        let t_min = zonoreach_lab::sweep::reference_min_time_s(&c).unwrap();
        (e, t_min)
    };
    for x0 in [
        "x0=[0.2617993877991494,0]",
        "x0=[-0.35,-0.6]",
        "x0=[0.15,-0.6]",
    ] {
        let (exact, t_min) = pendulum(x0, "zonoreach.brt.backend=exact");
        let (grid, _) = pendulum(x0, "zonoreach.brt.backend=grid");
        assert_eq!(exact.outcome.status, Status::Reached, "{x0}");
        assert_eq!(exact.trajectory_sha256, grid.trajectory_sha256, "{x0}");
        assert!(
            exact.rows.iter().all(|r| r.value.is_nan()),
            "{x0}: a BRT value"
        );
        let t = exact.outcome.time_to_reach.unwrap();
        // The paper start's minimum is 0.49 s; the swing round's 1.32 s.
        assert!(
            t >= t_min - 1e-9 && t <= 1.25 * t_min,
            "{x0}: {t} s, minimum {t_min} s"
        );
    }
}

#[test]
fn a_stretch_of_one_is_the_paper_tube_bit_for_bit() {
    // plan.frt_stretch = 1 (the default) with the other new settings at their defaults computes
    // what the paper's settings compute: the same trajectory hash as without the keys.
    let hash = |o: &[&str]| {
        let c = ScenarioConfig::load("pendulum", None, &overrides(o)).unwrap();
        simulate_policy(&c, PolicyChoice::parse("zonoreach").unwrap())
            .unwrap()
            .trajectory_sha256
    };
    let plain = hash(&["zonoreach.brt.backend=exact"]);
    let explicit = hash(&[
        "zonoreach.brt.backend=exact",
        "zonoreach.plan.frt_stretch=1",
        "zonoreach.plan.target_set=closest",
        "zonoreach.plan.approach=brt",
        "zonoreach.plan.frt_model=local",
    ]);
    assert_eq!(plain, explicit);
    assert_ne!(
        plain,
        hash(&[
            "zonoreach.brt.backend=exact",
            "zonoreach.plan.frt_stretch=16"
        ])
    );
}

#[test]
fn bad_adaptive_settings_are_refused_by_name() {
    for (o, name) in [
        ("zonoreach.plan.frt_stretch=0", "frt_stretch"),
        ("zonoreach.plan.frt_stretch=65", "frt_stretch"),
        ("zonoreach.plan.target_set=middle", "target_set"),
        ("zonoreach.plan.approach=guess", "approach"),
        ("zonoreach.plan.frt_model=global", "frt_model"),
        ("zonoreach.plan.approach=plan-only", "approach"),
    ] {
        let err = ScenarioConfig::load("double-integrator", None, &overrides(&[o]))
            .err()
            .unwrap_or_else(|| panic!("{o} accepted"));
        assert!(err.to_string().contains(name), "{o}: {err}");
    }
    let err = ScenarioConfig::load(
        "double-integrator",
        None,
        &[
            "zonoreach.plan.frt_stretch=4".to_owned(),
            "zonoreach.model=identified".to_owned(),
        ],
    )
    .err()
    .unwrap();
    assert!(err.to_string().contains("frt_stretch"), "{err}");
    for other in [
        "zonoreach.model=identified",
        "zonoreach.robust.enabled=true",
    ] {
        let err = ScenarioConfig::load(
            "double-integrator",
            None,
            &[
                "zonoreach.plan.frt_model=rollout".to_owned(),
                other.to_owned(),
            ],
        )
        .err()
        .unwrap_or_else(|| panic!("rollout with {other} accepted"));
        assert!(err.to_string().contains("frt_model"), "{other}: {err}");
    }
}

#[test]
fn a_dubins_car_facing_away_turns_round_near_the_minimum_time() {
    // Poses facing away from the target pose, where the tube linearised at the state only
    // moves further away (the paper's settings give up). Ranked by the Dubins time to go along
    // rollouts, the car turns round and reaches within 10 % of the closed-form minimum on both
    // backends.
    let guided = [
        "zonoreach.plan.frt_model=rollout",
        "zonoreach.plan.frt_stretch=16",
        "zonoreach.plan.approach=plan",
        "zonoreach.plan.target_metric=time-to-go",
    ];
    for (x0, backends) in [
        ("x0=[3,0,0]", &["exact", "grid"][..]),
        ("x0=[-1.5,1.5,-3.1416]", &["exact"][..]),
        ("x0=[0,3,-1.5708]", &["exact"][..]),
    ] {
        let load = |o: &[&str]| {
            let mut o = overrides(o);
            o.push(x0.to_owned());
            ScenarioConfig::load("dubins", None, &o).unwrap()
        };
        let paper = load(&["zonoreach.brt.backend=exact"]);
        let t_min = zonoreach_lab::sweep::reference_min_time_s(&paper).unwrap();
        let e = simulate_policy(&paper, PolicyChoice::parse("zonoreach").unwrap()).unwrap();
        if x0 == "x0=[3,0,0]" {
            assert_eq!(e.outcome.status, Status::GaveUp, "{x0}");
        }
        for brt in backends {
            let mut o = guided.to_vec();
            let b = format!("zonoreach.brt.backend={brt}");
            o.push(&b);
            let c = load(&o);
            let e = simulate_policy(&c, PolicyChoice::parse("zonoreach").unwrap()).unwrap();
            assert_eq!(e.outcome.status, Status::Reached, "{x0} {brt}");
            let t = e.outcome.time_to_reach.unwrap();
            assert!(
                t >= t_min - 1e-9 && t <= 1.1 * t_min,
                "{x0} {brt}: {t} s, minimum {t_min} s"
            );
        }
    }
}

#[test]
fn the_time_to_go_metric_is_refused_where_it_has_no_meaning() {
    // With the tube linearised at the state (it ranks rollout states), and on a system with no
    // closed-form time to go.
    let err = ScenarioConfig::load(
        "dubins",
        None,
        &overrides(&["zonoreach.plan.target_metric=time-to-go"]),
    )
    .err()
    .unwrap();
    assert!(err.to_string().contains("target_metric"), "{err}");
    let c = ScenarioConfig::load(
        "pendulum",
        None,
        &overrides(&[
            "zonoreach.plan.frt_model=rollout",
            "zonoreach.plan.target_metric=time-to-go",
        ]),
    )
    .unwrap();
    let err = simulate_policy(&c, PolicyChoice::parse("zonoreach").unwrap())
        .err()
        .unwrap();
    assert!(err.to_string().contains("target_metric"), "{err}");
}
