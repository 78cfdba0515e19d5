//! Tests of the `time_optimal` baseline.

use super::*;
use crate::baseline::run_to_target;
use zonoreach_plant_sim::Plant;

fn scenario() -> ScenarioConfig {
    ScenarioConfig::preset(SystemKind::DoubleIntegrator)
}

/// Exact state after time t under constant u from x.
fn flow(x: DVec2, u: f64, t: f64) -> DVec2 {
    DVec2::new(x.x + x.y * t + 0.5 * u * t * t, x.y + u * t)
}

/// Independent reference: brute force over the switching time t1 (u = s then -s), first
/// entry into the ball found by sampling the exact trajectory at 1e-5 s and bisecting.
fn brute_force_min_time(x0: DVec2, r: f64) -> f64 {
    let mut best = f64::INFINITY;
    for s in [1.0, -1.0] {
        for i in 0..=3000 {
            let t1 = i as f64 * 1e-3;
            let xs = flow(x0, s, t1);
            let at = |t: f64| {
                if t <= t1 {
                    flow(x0, s, t)
                } else {
                    flow(xs, -s, t - t1)
                }
            };
            let mut t = 0.0;
            while t < best.min(4.0) {
                let tn = t + 1e-3;
                if at(tn).length() <= r {
                    let (mut a, mut b) = (t, tn);
                    for _ in 0..60 {
                        let m = 0.5 * (a + b);
                        if at(m).length() <= r { b = m } else { a = m }
                    }
                    best = best.min(b);
                    break;
                }
                t = tn;
            }
        }
    }
    best
}

#[test]
fn minimum_time_to_the_ball_is_1_5354_s() {
    let c = scenario();
    let x0 = DVec2::new(c.x0[0], c.x0[1]);
    let m = min_time_to_ball(x0, DVec2::ZERO, c.target_radius, 1.0);
    assert!((m.time - 1.5354).abs() < 1e-3, "min time {}", m.time);
    assert_eq!(
        m.plan.first_sign, -1.0,
        "u = -1 first (controller/core/DERIVATIONS.md, section 5)"
    );
    assert!(
        (m.plan.switch_time - 0.918).abs() < 1e-3,
        "switch {}",
        m.plan.switch_time
    );
    assert!((m.entry.length() - 0.1).abs() < 1e-12);
    let brute = brute_force_min_time(x0, c.target_radius);
    assert!(
        (m.time - brute).abs() < 2e-3,
        "closed form {} vs brute force {brute}",
        m.time
    );
    // To the origin itself: 1.708 s, one switch (controller/core/DERIVATIONS.md, section 5).
    let p = min_time_to_point(x0, DVec2::ZERO, 1.0);
    assert!(
        (p.time - 1.708).abs() < 1e-3 && p.first_sign == -1.0,
        "{p:?}"
    );
}

#[test]
fn point_to_point_time_matches_the_flow() {
    // Follow the closed-form plan exactly and land on y.
    let x = DVec2::new(0.3, -0.7);
    for y in [
        DVec2::new(-0.2, 0.4),
        DVec2::new(1.0, 0.0),
        DVec2::new(0.0, -2.0),
    ] {
        let p = min_time_to_point(x, y, 2.0);
        let (s, t1) = (p.first_sign, p.switch_time);
        let end = flow(flow(x, s * 2.0, t1), -s * 2.0, p.time - t1);
        assert!((end - y).length() < 1e-12, "miss {end:?} for {y:?}");
        // No faster two-arc plan: scan switching times on a grid for a shorter hit.
        for sign in [1.0, -1.0] {
            for i in 0..=2000 {
                let t1 = p.time * i as f64 / 2000.0;
                let mid = flow(x, sign * 2.0, t1);
                for j in 0..=200 {
                    let t2 = (p.time - t1) * j as f64 / 200.0 * 0.98;
                    assert!(
                        (flow(mid, -sign * 2.0, t2) - y).length() > 1e-3 || t1 + t2 > 0.98 * p.time
                    );
                }
            }
        }
    }
}

#[test]
fn switching_curve_law_ties() {
    // On the curve x1 = -x2|x2|/2: slide along it.
    assert_eq!(switching_curve_law(DVec2::new(-0.5, 1.0), 1.0), -1.0);
    assert_eq!(switching_curve_law(DVec2::new(0.5, -1.0), 1.0), 1.0);
    assert_eq!(switching_curve_law(DVec2::ZERO, 1.0), 0.0);
    assert_eq!(switching_curve_law(DVec2::new(0.5, 0.25), 1.0), -1.0);
    assert_eq!(switching_curve_law(DVec2::new(-0.5, 0.0), 2.0), 2.0);
}

/// Tolerance of the closed-loop time: the sampled loop checks the ball at multiples of dt
/// and holds u over each step, so the entry comes up to 2 dt after the continuous optimum.
const CLOSED_LOOP_TOL_STEPS: f64 = 2.0;

#[test]
fn closed_loop_reaches_the_ball_in_the_minimum_time() {
    let c = scenario();
    let x0 = DVec2::new(c.x0[0], c.x0[1]);
    let mut policy = TimeOptimal::new(&c, TimeOptimalAim::TargetBall).unwrap();
    let t_min = policy.min_time_from(x0);
    let plant = Plant::new(DoubleIntegrator::default(), x0, c.dt).unwrap();
    let (run, _) = run_to_target(plant, &mut policy, DVec2::ZERO, 0.1, c.time_limit).unwrap();
    let t = run.time_to_reach.unwrap();
    eprintln!("time-optimal (ball): reached at {t:.2} s, minimum {t_min:.4} s");
    assert!(t >= t_min - 1e-9, "faster than the minimum time: {t}");
    assert!(t <= t_min + CLOSED_LOOP_TOL_STEPS * c.dt, "{t} vs {t_min}");
    assert!(t <= 1.55 + 1e-9, "at most 1.55 s, got {t}");
    assert!(run.log.iter().all(|s| s.u.abs() == 1.0));
    // Eq. (23) to the origin enters the ball later (about 1.61 s: it aims at the centre).
    let mut policy = TimeOptimal::new(&c, TimeOptimalAim::Centre).unwrap();
    let plant = Plant::new(DoubleIntegrator::default(), x0, c.dt).unwrap();
    let (run, _) = run_to_target(plant, &mut policy, DVec2::ZERO, 0.1, c.time_limit).unwrap();
    let t = run.time_to_reach.unwrap();
    eprintln!("time-optimal (eq. 23 to the origin): reached the ball at {t:.2} s");
    assert!((t - 1.608).abs() <= CLOSED_LOOP_TOL_STEPS * c.dt, "{t}");
}

#[test]
fn bad_input_is_a_typed_error() {
    let mut c = ScenarioConfig::preset(SystemKind::Pendulum);
    assert!(matches!(
        TimeOptimal::new(&c, TimeOptimalAim::TargetBall),
        Err(BaselineError::WrongSystem { .. })
    ));
    c = scenario();
    c.target = vec![0.0, 0.5];
    assert_eq!(
        TimeOptimal::new(&c, TimeOptimalAim::Centre).unwrap_err(),
        BaselineError::TargetNotAtRest { velocity: 0.5 }
    );
    c = scenario();
    c.target = vec![0.0];
    assert!(matches!(
        TimeOptimal::new(&c, TimeOptimalAim::TargetBall),
        Err(BaselineError::WrongDimension { .. })
    ));
    c = scenario();
    c.model.u_max = -1.0;
    assert!(matches!(
        TimeOptimal::new(&c, TimeOptimalAim::TargetBall),
        Err(BaselineError::Model(_))
    ));
    // A single arc: the first arc has zero length, the sign is the arc flown.
    let p = min_time_to_point(DVec2::new(0.0, 1.0), DVec2::new(0.5, 0.0), 1.0);
    assert_eq!((p.first_sign, p.switch_time), (-1.0, p.time));
    let mut p = TimeOptimal::new(&scenario(), TimeOptimalAim::TargetBall).unwrap();
    let e = p.step(DVec2::new(f64::NAN, 0.0)).unwrap_err();
    assert_eq!(e, BaselineError::NonFiniteState);
    assert!(e.to_string().contains("NaN"));
}
