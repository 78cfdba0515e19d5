use super::*;
use crate::frt::ForwardTube;
use crate::testutil::Rng;
use crate::{DoubleIntegrator, DubinsCar, Pendulum, PendulumGravity};
use glam::{DVec2, DVec3};
use std::prelude::rust_2024::*;

/// The time-varying model along `nominal` driven by `inputs`: where the tube's inputs land.
fn drive<D: Dynamics>(d: &D, x0: D::State, h: f64, nominal: &[f64], inputs: &[f64]) -> D::State {
    let (mut xn, mut x) = (x0, x0);
    for (&un, &u) in nominal.iter().zip(inputs) {
        let m = discretize(&d.linearize(xn, un).unwrap(), h).unwrap();
        xn = m.step(xn, un);
        x = m.step(x, u);
    }
    x
}

#[test]
fn a_linear_model_gives_the_time_invariant_tube_whatever_the_nominal() {
    let d = DoubleIntegrator::default();
    let x0 = DVec2::new(0.5, 0.25);
    let mut lti = ForwardTube::<DVec2, 64>::new();
    let m = discretize(&d.linearize(x0, 0.0).unwrap(), 0.01).unwrap();
    lti.compute(&m, x0, d.input_box(), 50).unwrap();
    let mut want = IntermediateTarget::new();
    lti.intermediate_target(DVec2::ZERO, &mut want).unwrap();
    let mut rng = Rng::new(5);
    let mut tube = RolloutTube::<DVec2, 64>::new();
    for _ in 0..5 {
        let nominal: Vec<f64> = (0..50).map(|_| rng.uniform()).collect();
        let mut got = IntermediateTarget::new();
        let a = tube
            .target(
                &d,
                (x0, 0.01),
                &nominal,
                DVec2::ZERO,
                (false, None, None),
                &mut got,
            )
            .unwrap();
        assert_eq!(a.step, want.step);
        assert!((a.distance - want.distance).abs() < 1e-9, "{a:?} {want:?}");
        assert!((got.point - want.point).length() < 1e-9);
        for j in 1..=50 {
            let (lo, hi) = tube.hull(j).unwrap();
            let (wlo, whi) = lti.frs(j).unwrap().interval_hull();
            assert!((lo - wlo).length() < 1e-12 && (hi - whi).length() < 1e-12);
        }
    }
}

#[test]
fn the_inputs_of_x_int_land_on_it_through_the_time_varying_model() {
    let car = DubinsCar::default();
    let mut rng = Rng::new(9);
    let mut tube = RolloutTube::<DVec3, 64>::new();
    for case in 0..40 {
        let x0: DVec3 = rng.vector(3.0);
        let goal: DVec3 = rng.vector(3.0);
        let u = car.input_box();
        let nominal: Vec<f64> = (0..40).map(|_| u.from_coefficient(rng.uniform())).collect();
        let mut it = IntermediateTarget::new();
        let a = tube
            .target(
                &car,
                (x0, 0.05),
                &nominal,
                goal,
                (case % 2 == 0, None, None),
                &mut it,
            )
            .unwrap();
        assert_eq!(it.inputs.len(), a.step);
        assert!(it.inputs.iter().all(|&v| u.contains(v)));
        let x = drive(&car, x0, 0.05, &nominal, &it.inputs);
        assert!(
            (x - it.point).length() < 1e-9,
            "case {case}: {x:?} vs {:?}",
            it.point
        );
        // No set is closer than x_int (brute force over random inputs of the same sets).
        for _ in 0..20 {
            let j = 1 + (rng.uniform().abs() * 39.0) as usize;
            let j = if case % 2 == 0 { 40 } else { j };
            let inputs: Vec<f64> = (0..j).map(|_| u.from_coefficient(rng.uniform())).collect();
            let y = drive(&car, x0, 0.05, &nominal[..j], &inputs);
            assert!(
                (y - goal).length() >= a.distance - 1e-9,
                "case {case}, FRS_{j} is closer"
            );
        }
    }
}

#[test]
fn a_goal_in_the_tube_is_met_at_its_first_set() {
    let p = Pendulum::paper(PendulumGravity::CentreOfMass);
    let x0 = DVec2::new(0.05, 0.0);
    let mut tube = RolloutTube::<DVec2, 32>::new();
    let mut it = IntermediateTarget::new();
    let a = tube
        .target(
            &p,
            (x0, 0.02),
            &[0.0; 30],
            DVec2::ZERO,
            (false, None, None),
            &mut it,
        )
        .unwrap();
    assert_eq!(a.distance, 0.0);
    assert!(it.target_in_frt && it.point == DVec2::ZERO);
    let x = drive(&p, x0, 0.02, &[0.0; 30], &it.inputs);
    assert!(x.length() < 1e-9, "{x:?}");
    // The set before does not hold it.
    let mut before = IntermediateTarget::new();
    tube.target(
        &p,
        (x0, 0.02),
        &vec![0.0; a.step - 1],
        DVec2::ZERO,
        (true, None, None),
        &mut before,
    )
    .unwrap();
    assert!(before.distance > 0.0);
}

#[test]
fn bad_input_is_a_typed_error() {
    let d = DoubleIntegrator::default();
    let mut tube = RolloutTube::<DVec2, 8>::new();
    let mut it = IntermediateTarget::new();
    let e = tube.target(
        &d,
        (DVec2::ZERO, 0.01),
        &[0.0; 9],
        DVec2::ONE,
        (false, None, None),
        &mut it,
    );
    assert!(matches!(
        e,
        Err(RolloutError::Horizon {
            k: 9,
            capacity: 8,
            ..
        })
    ));
    let e = tube.target(
        &d,
        (DVec2::ZERO, 0.01),
        &[],
        DVec2::ONE,
        (false, None, None),
        &mut it,
    );
    assert!(matches!(e, Err(RolloutError::Horizon { k: 0, .. })));
    let e = tube.target(
        &d,
        (DVec2::NAN, 0.01),
        &[0.0],
        DVec2::ONE,
        (false, None, None),
        &mut it,
    );
    assert!(matches!(e, Err(RolloutError::NonFinite { .. })));
    assert!(tube.hull(1).is_none());
}

#[test]
fn a_guide_ranks_the_nominal_states_by_arrival_time() {
    // The Dubins car facing away from the goal pose, turning left at full rate: the kept point
    // is the nominal's own state after `step` steps (its inputs the nominal's prefix), its
    // estimate the step's time plus the time to go, no later state estimated sooner by more
    // than the tie tolerance; a nominal that enters the ball holds it.
    let car = DubinsCar::default();
    let goal = DVec3::ZERO;
    let ttg = |p: DVec3, cutoff: f64| car.time_to_go(p, goal, 0.5, cutoff);
    let guide = Guide {
        radius: 0.5,
        first_ranked: 1,
        sets_hold: false,
        time_to_go: &ttg,
    };
    let x0 = DVec3::new(3.0, 0.0, 0.0);
    let (h, nominal) = (0.16, [1.0; 40]);
    let mut tube = RolloutTube::<DVec3, 64>::new();
    let mut it = IntermediateTarget::new();
    let a = tube
        .target(
            &car,
            (x0, h),
            &nominal,
            goal,
            (false, None, Some(guide)),
            &mut it,
        )
        .unwrap();
    assert!(
        a.step >= 1 && it.inputs.as_slice() == &nominal[..a.step],
        "{a:?}"
    );
    let state = drive(&car, x0, h, &nominal, &nominal[..a.step]);
    assert!((state - it.point).length() < 1e-12);
    let mut best = f64::INFINITY;
    for j in 1..=40 {
        let x = drive(&car, x0, h, &nominal, &nominal[..j]);
        let e = j as f64 * h + car.time_to_go(x, goal, 0.5, f64::INFINITY).unwrap();
        best = best.min(e);
    }
    assert!((a.arrival_s - best).abs() < 1e-12, "{a:?}, best {best}");
    let kept = a.step as f64 * h + car.time_to_go(it.point, goal, 0.5, f64::INFINITY).unwrap();
    assert!(kept < best + 2e-3, "{kept} vs {best}");
    // Straight at the goal from 1.05 m: the state after 0.6 m is the first in the ball.
    let x0 = DVec3::new(-1.05, 0.0, 0.0);
    let a = tube
        .target(
            &car,
            (x0, 0.1),
            &[0.0; 20],
            goal,
            (false, None, Some(guide)),
            &mut it,
        )
        .unwrap();
    assert!(a.distance <= 0.5 && a.step == 6, "{a:?}");
    assert!((a.arrival_s - 0.6).abs() < 1e-12, "{a:?}");
}

#[test]
fn with_a_hold_radius_the_first_set_within_it_holds_the_goal_at_its_nearest_point() {
    // The double integrator's tube is the time-invariant one; the distance of each of its
    // sets from the goal by brute force over directions, dist = max over unit l of
    // (l . goal - h_Z(l)), against the hold's choice.
    let d = DoubleIntegrator::default();
    let (x0, goal, r, k) = (DVec2::new(0.15, -0.15), DVec2::ZERO, 0.1, 60);
    let mut lti = ForwardTube::<DVec2, 64>::new();
    let m = discretize(&d.linearize(x0, 0.0).unwrap(), 0.01).unwrap();
    lti.compute(&m, x0, d.input_box(), k).unwrap();
    let dist = |j: usize| {
        let z = lti.frs(j).unwrap();
        (0..36_000)
            .map(|i| {
                let a = f64::from(i) * core::f64::consts::TAU / 36_000.0;
                let l = DVec2::new(a.cos(), a.sin());
                l.dot(goal) - z.support(l)
            })
            .fold(0.0_f64, f64::max)
    };
    let first = (1..=k).find(|&j| dist(j) <= r).unwrap();
    let nominal = vec![0.0; k];
    let mut tube = RolloutTube::<DVec2, 64>::new();
    let mut held = IntermediateTarget::new();
    let a = tube
        .target(
            &d,
            (x0, 0.01),
            &nominal,
            goal,
            (false, Some(r), None),
            &mut held,
        )
        .unwrap();
    assert_eq!(a.step, first, "{a:?}");
    assert!((a.distance - dist(first)).abs() < 1e-6, "{a:?}");
    let landed = drive(&d, x0, 0.01, &nominal[..first], &held.inputs[..first]);
    assert!((landed - held.point).length() < 1e-9 && landed.length() <= r);
    // Without the hold the tube goes on to sets nearer the goal's centre.
    let mut centre = IntermediateTarget::new();
    let b = tube
        .target(
            &d,
            (x0, 0.01),
            &nominal,
            goal,
            (false, None, None),
            &mut centre,
        )
        .unwrap();
    assert!(b.step > first && b.distance < a.distance, "{b:?}");
}
