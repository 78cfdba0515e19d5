//! Tests of the `time_optimal` baseline.

use super::*;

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
