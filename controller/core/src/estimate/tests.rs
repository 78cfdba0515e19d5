//! The estimators against independent references: the strip update against sampled points of
//! the exact intersection and against a brute-force search for the gain, containment of the
//! true state over seeded closed runs of the RK4 plant, and the EKF against the Kalman filter's
//! closed-form steady state and a joint (matrix-inverse) update.

use super::*;
use crate::discretize::{DiscreteModel, discretize};
use crate::zonotope::Zonotope;
use crate::{ChainOfIntegrators4, DoubleIntegrator, Dynamics, Matrix, Vector, rk4_step};
use glam::{DMat2, DVec2, DVec4};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A uniform draw in [-1, 1].
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    2.0 * rng.random::<f64>() - 1.0
}

/// The squared Frobenius norm of the strip update's generators for gain `lambda`.
fn frobenius(z: &Zonotope<DVec2, 16>, c: DVec2, sigma: f64, lambda: DVec2) -> f64 {
    let g: f64 = z
        .generators()
        .iter()
        .map(|g| (*g - lambda * c.dot(*g)).length_squared())
        .sum();
    g + sigma * sigma * lambda.length_squared()
}

#[test]
fn the_strip_update_contains_the_intersection_and_its_gain_is_frobenius_optimal() {
    let mut rng = ChaCha8Rng::seed_from_u64(38);
    for case in 0..50 {
        let gens: std::vec::Vec<DVec2> = (0..5)
            .map(|_| DVec2::new(unit(&mut rng), unit(&mut rng)))
            .collect();
        let prior = Zonotope::<DVec2, 16>::new(DVec2::new(0.2, -0.1), &gens).unwrap();
        let c = DVec2::new(unit(&mut rng), unit(&mut rng));
        let sigma = 0.05 + 0.2 * rng.random::<f64>();
        // A measurement some state of the prior explains.
        let a: std::vec::Vec<f64> = (0..5).map(|_| unit(&mut rng)).collect();
        let x_true = prior.as_ref().point_at(&a);
        let y = c.dot(x_true) + sigma * unit(&mut rng);
        let sensor = Sensor::new(&[c], &[sigma]).unwrap();
        let mut est = SetEstimator::<DVec2, 16>::new(prior.clone(), sensor).unwrap();
        est.correct(&[y]).unwrap();
        // Every sampled point of the prior inside the strip is in the result.
        let mut inside = 0;
        for _ in 0..2000 {
            let alpha: std::vec::Vec<f64> = (0..5).map(|_| unit(&mut rng)).collect();
            let x = prior.as_ref().point_at(&alpha);
            if (y - c.dot(x)).abs() <= sigma {
                inside += 1;
                assert!(est.set().contains(x).unwrap(), "case {case}: {x:?} lost");
            }
        }
        assert!(inside > 0, "case {case}: no sample in the strip");
        // The gain: no λ of a grid around it does better on the Frobenius norm.
        let ggc: DVec2 = prior.generators().iter().map(|g| *g * g.dot(c)).sum();
        let lambda = ggc / (c.dot(ggc) + sigma * sigma);
        let best = frobenius(&prior, c, sigma, lambda);
        for i in -10..=10 {
            for j in -10..=10 {
                let l = lambda + DVec2::new(f64::from(i), f64::from(j)) * 0.02;
                assert!(
                    frobenius(&prior, c, sigma, l) >= best - 1e-12,
                    "case {case}"
                );
            }
        }
    }
}

#[test]
fn a_measurement_no_state_explains_is_an_error_and_changes_nothing() {
    let prior = Zonotope::<DVec2, 8>::from_box(DVec2::splat(-1.0), DVec2::splat(1.0)).unwrap();
    let sensor = Sensor::components(&[0], &[0.1]).unwrap();
    let mut est = SetEstimator::new(prior.clone(), sensor).unwrap();
    let e = est.correct(&[1.5]).unwrap_err();
    assert!(matches!(
        e,
        EstimateError::Inconsistent { output: 0, bound, .. } if (bound - 1.1).abs() < 1e-12
    ));
    assert_eq!(est.set(), &prior);
    // Just inside the bound: consistent.
    est.correct(&[1.1]).unwrap();
    assert!(est.correct(&[]).is_err());
    assert!(est.correct(&[f64::NAN]).is_err());
}

/// Asserts that `z` holds `x`: along every axis and 64 random directions d (seeded),
/// d·(x - p) <= sum |d·g| (the support function, exact sums, no iteration; rounding allowed at
/// 1e-12 of the extent).
fn assert_holds<V: Vector, const P: usize>(
    z: &Zonotope<V, P>,
    x: V,
    rng: &mut ChaCha8Rng,
    at: &str,
) {
    let dirs = (0..V::DIM)
        .map(|i| V::unit(i))
        .chain((0..64).map(|_| V::from_fn(|_| unit(rng))));
    for d in dirs {
        let reach: f64 = z.generators().iter().map(|g| d.dot(*g).abs()).sum();
        let along = d.dot(x - z.center());
        let scale = reach + d.dot(z.center()).abs() + 1.0;
        assert!(
            along.abs() <= reach + 1e-12 * scale,
            "{at}: the set lost the true state along {d:?}: {along:?} beyond its reach {reach:?}"
        );
    }
}

/// One seeded run of `plant` under random bang-bang inputs from a random start in `start_box`,
/// its `axes` measured with uniform noise of `sigma`: whether the set held the true state at
/// every step, and the set's mean width along each measured... (returned: the steps run).
fn contained_run<D, const P: usize>(
    plant: &D,
    seed: u64,
    axes: &[usize],
    sigma: f64,
    dt: f64,
    steps: usize,
) -> (usize, f64)
where
    D: Dynamics,
{
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = D::State::DIM;
    let x0 = D::State::from_fn(|_| 0.5 * unit(&mut rng));
    let start =
        Zonotope::<D::State, P>::from_box(D::State::from_fn(|_| -1.0), D::State::from_fn(|_| 1.0))
            .unwrap();
    let sensor = Sensor::<D::State>::components(axes, &[sigma; 4][..axes.len()]).unwrap();
    let mut est = SetEstimator::<D::State, P>::new(start, sensor.clone()).unwrap();
    let mut x = x0;
    let mut width = 0.0;
    for k in 0..steps {
        let y: std::vec::Vec<f64> = sensor
            .measure(x)
            .iter()
            .map(|v| v + sigma * unit(&mut rng))
            .collect();
        est.correct(&y)
            .unwrap_or_else(|e| panic!("seed {seed}, step {k}: {e}"));
        assert_holds(est.set(), x, &mut rng, &format!("seed {seed}, step {k}"));
        let (lo, hi) = est.set().interval_hull();
        width += (0..n).map(|i| hi[i] - lo[i]).sum::<f64>() / n as f64;
        let u = if rng.random::<f64>() < 0.5 { -1.0 } else { 1.0 };
        let model = discretize(&plant.linearize(est.set().center(), u).unwrap(), dt).unwrap();
        // The model error over the set (for the integrators, whose RK4 step is their exact
        // flow, the RK4 allowance alone).
        let w = model_error(plant, est.set(), u, dt).unwrap();
        est.predict(&model, u, w).unwrap();
        x = rk4_step(plant, x, u, dt);
        if plant.angle_axes().iter().any(|&i| x[i].abs() > 2.5) {
            // The pendulum falls; past here its angle would wrap, which the set does not.
            return (k + 1, width / (k + 1) as f64);
        }
    }
    (steps, width / steps as f64)
}

#[test]
fn the_set_holds_the_true_state_of_every_seeded_run_of_the_integrators() {
    let di = DoubleIntegrator::new(1.0).unwrap();
    let quad = ChainOfIntegrators4::default();
    let mut widths = [0.0; 2];
    for seed in 0..100 {
        widths[0] += contained_run::<_, 32>(&di, seed, &[0], 0.01, 0.01, 300).1;
        widths[1] += contained_run::<_, 48>(&quad, seed, &[0], 0.01, 0.04, 200).1;
    }
    // The unmeasured components are learnt: the mean interval width (over the axes and the
    // steps, the first included) falls below the start's 2: 0.13 for the double integrator,
    // 1.34 for the chain of four, whose acceleration and jerk a position known to 0.01 pins
    // only loosely (a third difference over dt = 0.04 s amplifies the noise about 150 times).
    let mean = widths.map(|w| w / 100.0);
    std::println!("mean set widths over 100 seeds: {mean:?}");
    assert!(mean[0] < 0.2 && mean[1] < 1.6, "{mean:?}");
}

#[test]
fn the_ekf_reaches_the_kalman_filters_closed_form_steady_state() {
    // A random walk per axis (A = I, Q = q I) with both components measured (R = r I): the
    // predicted variance solves P² - q P - q r = 0.
    let (q, r): (f64, f64) = (0.04, 0.25);
    let model = DiscreteModel {
        ad: DMat2::IDENTITY,
        bd: DVec2::ZERO,
        ed: DVec2::ZERO,
        dt: 1.0,
    };
    let sensor = Sensor::components(&[0, 1], &[r.sqrt(), r.sqrt()]).unwrap();
    let mut ekf = Ekf::new(DVec2::ZERO, DMat2::IDENTITY, DMat2::IDENTITY * q, sensor).unwrap();
    for _ in 0..500 {
        ekf.predict(&model, 0.0).unwrap();
        ekf.correct(&[0.3, -0.1]).unwrap();
    }
    let prior = 0.5 * (q + (q * q + 4.0 * q * r).sqrt());
    let post = prior * r / (prior + r);
    let p = ekf.covariance();
    assert!((p.x_axis.x - post).abs() < 1e-12, "{p:?} vs {post}");
    assert!((p.y_axis.y - post).abs() < 1e-12);
    assert!(p.x_axis.y.abs() < 1e-15);
    assert!((ekf.estimate() - DVec2::new(0.3, -0.1)).length() < 1e-9);
}

#[test]
fn the_ekfs_scalar_updates_are_the_joint_update() {
    // A correlated prior, two outputs of a 2-D state: the joint update with the 2 x 2 inverse
    // of S = C P Cᵀ + R written out is the reference.
    let p0 = DMat2::from_cols(DVec2::new(2.0, 0.6), DVec2::new(0.6, 1.0));
    let x0 = DVec2::new(0.1, 0.2);
    let rows = [DVec2::new(1.0, 0.5), DVec2::new(-0.3, 1.0)];
    let sd = [0.4, 0.7];
    let y = [0.5, -0.2];
    let mut ekf = Ekf::new(x0, p0, DMat2::ZERO, Sensor::new(&rows, &sd).unwrap()).unwrap();
    ekf.correct(&y).unwrap();
    let c = DMat2::from_cols(
        DVec2::new(rows[0].x, rows[1].x),
        DVec2::new(rows[0].y, rows[1].y),
    );
    let r = DMat2::from_diagonal(DVec2::new(sd[0] * sd[0], sd[1] * sd[1]));
    let s = c * p0 * c.transpose() + r;
    let det = s.x_axis.x * s.y_axis.y - s.y_axis.x * s.x_axis.y;
    let s_inv = DMat2::from_cols(
        DVec2::new(s.y_axis.y, -s.x_axis.y) / det,
        DVec2::new(-s.y_axis.x, s.x_axis.x) / det,
    );
    let k = p0 * c.transpose() * s_inv;
    let x = x0 + k * (DVec2::new(y[0], y[1]) - c * x0);
    let p = (DMat2::IDENTITY - k * c) * p0;
    assert!(
        (ekf.estimate() - x).length() < 1e-12,
        "{:?} vs {x:?}",
        ekf.estimate()
    );
    let d = ekf.covariance() - p;
    assert!(
        d.x_axis.length() + d.y_axis.length() < 1e-12,
        "{:?} vs {p:?}",
        ekf.covariance()
    );
}

#[test]
fn bad_sensors_and_capacities_name_what_is_wrong() {
    let words = |e: EstimateError| std::format!("{e}");
    let e = Sensor::<DVec2>::components(&[2], &[0.1]).unwrap_err();
    assert!(words(e).contains("a measured component"), "{}", words(e));
    let e = Sensor::<DVec2>::new(&[DVec2::ZERO], &[0.1]).unwrap_err();
    assert!(words(e).contains("an output row"));
    let e = Sensor::<DVec2>::components(&[0], &[-0.1]).unwrap_err();
    assert!(words(e).contains("a noise level"));
    let e = Sensor::<DVec2>::components(&[0], &[0.1, 0.2]).unwrap_err();
    assert!(words(e).contains("the number of noise levels"));
    let e = Sensor::<DVec4>::components(&[0, 1, 2, 3, 0], &[0.1; 5]).unwrap_err();
    assert!(words(e).contains("the number of outputs"));
    let start = Zonotope::<DVec2, 4>::point(DVec2::ZERO).unwrap();
    let sensor = Sensor::components(&[0], &[0.1]).unwrap();
    let e = SetEstimator::new(start, sensor).unwrap_err();
    assert_eq!(
        e,
        EstimateError::Capacity {
            capacity: 4,
            needed: 5
        }
    );
}

#[test]
fn observability_is_the_rank_of_the_outputs_and_their_derivatives() {
    use crate::{DubinsCar, Pendulum, PendulumGravity};
    use glam::DVec3;
    let di = DoubleIntegrator::new(1.0).unwrap();
    let a2 = di.linearize(DVec2::ZERO, 0.0).unwrap().a;
    let rank2 = |axes: &[usize]| {
        observability_rank(
            &a2,
            &Sensor::<DVec2>::components(axes, &[0.01; 2][..axes.len()]).unwrap(),
        )
    };
    assert_eq!((rank2(&[0]), rank2(&[1]), rank2(&[0, 1])), (2, 1, 2));
    // The pendulum's angle alone determines its state; its angular velocity alone does too
    // wherever gravity's torque changes with the angle (cos theta != 0), not at theta = pi/2.
    let p = Pendulum::paper(PendulumGravity::CentreOfMass);
    let at = |theta: f64| p.linearize(DVec2::new(theta, 0.0), 0.0).unwrap().a;
    let angle = Sensor::<DVec2>::components(&[0], &[0.01]).unwrap();
    let omega = Sensor::<DVec2>::components(&[1], &[0.01]).unwrap();
    assert_eq!(observability_rank(&at(0.3), &angle), 2);
    assert_eq!(observability_rank(&at(0.3), &omega), 2);
    assert_eq!(
        observability_rank(&at(core::f64::consts::FRAC_PI_2), &omega),
        1
    );
    // The Dubins car: x and y determine the heading (its speed is not zero); the heading alone
    // does not determine the position.
    let car = DubinsCar::default();
    let a3 = car.linearize(DVec3::new(0.0, 0.0, 0.4), 0.0).unwrap().a;
    let xy = Sensor::<DVec3>::components(&[0, 1], &[0.01, 0.01]).unwrap();
    let heading = Sensor::<DVec3>::components(&[2], &[0.01]).unwrap();
    assert_eq!(observability_rank(&a3, &xy), 3);
    assert_eq!(observability_rank(&a3, &heading), 1);
    // The chain of four from its position: all four.
    let quad = ChainOfIntegrators4::default();
    let a4 = quad.linearize(DVec4::ZERO, 0.0).unwrap().a;
    let pos = Sensor::<DVec4>::components(&[0], &[0.01]).unwrap();
    assert_eq!(observability_rank(&a4, &pos), 4);
}

#[test]
fn the_set_holds_the_true_state_of_the_pendulum_and_the_car_with_the_computed_model_error() {
    use crate::{DubinsCar, Pendulum, PendulumGravity};
    let pendulum = Pendulum::paper(PendulumGravity::CentreOfMass);
    let car = DubinsCar::default();
    let (mut steps, mut widths) = ([0; 2], [0.0; 2]);
    for seed in 0..100 {
        // The angle alone (until the upright pendulum has fallen past 2.5 rad); the car's x
        // and y. Every step of every run asserts that the set holds the true state.
        let (k, w) = contained_run::<_, 32>(&pendulum, seed, &[0], 0.01, 0.01, 150);
        (steps[0], widths[0]) = (steps[0] + k, widths[0] + w);
        let (k, w) = contained_run::<_, 40>(&car, seed, &[0, 1], 0.01, 0.01, 300);
        (steps[1], widths[1]) = (steps[1] + k, widths[1] + w);
    }
    let mean = widths.map(|w| w / 100.0);
    std::println!("steps held: {steps:?}; mean set widths: {mean:?}");
    assert!(steps[0] > 5000 && steps[1] == 30_000, "{steps:?}");
    // The pendulum's velocity is learnt from its angle. The car's heading is not learnt from
    // its position: from a heading known to ±1 rad the linearisation's error (V r² / 2 per
    // unit time in x and y) swamps the 1 cm a step the heading shows in, and the heading's
    // interval grows (an open point of the estimator, not of containment).
    assert!(mean[0] < 0.3, "{mean:?}");
}

#[test]
fn the_model_error_of_a_linear_system_is_rounding_and_of_the_pendulum_its_curvature() {
    use crate::{Pendulum, PendulumGravity};
    let di = DoubleIntegrator::new(1.0).unwrap();
    let set = Zonotope::<DVec2, 8>::from_box(DVec2::splat(-0.1), DVec2::splat(0.1)).unwrap();
    let w = model_error(&di, &set, 1.0, 0.01).unwrap();
    assert!(w.max_element() < 1e-11, "{w:?}");
    // The pendulum's angle known to ±0.1 rad: the angular velocity's error is about
    // dt (G / I) r² / 2 = 0.01 * 14.7 * 0.01 / 2 = 7.4e-4, the angle's dt / 2 of it.
    let p = Pendulum::paper(PendulumGravity::CentreOfMass);
    let w = model_error(&p, &set, 0.0, 0.01).unwrap();
    assert!(w.y > 7.0e-4 && w.y < 9.0e-4, "{w:?}");
    assert!(w.x > 3.0e-6 && w.x < 6.0e-6, "{w:?}");
    // The true successor of every sampled point of the set is within w of the affine model's.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let model = discretize(&p.linearize(DVec2::ZERO, 0.0).unwrap(), 0.01).unwrap();
    for _ in 0..2000 {
        let x = DVec2::new(0.1 * unit(&mut rng), 0.1 * unit(&mut rng));
        let miss = (rk4_step(&p, x, 0.0, 0.01) - model.step(x, 0.0)).abs();
        assert!(miss.x <= w.x && miss.y <= w.y, "{miss:?} > {w:?}");
    }
}
