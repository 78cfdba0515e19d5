//! No heap allocation during a BRT solve or its queries (after the workspace is created), in
//! both precisions.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use glam::{DVec2, DVec3};
use zonoreach_core::hj::{BrtProblem, EarlyStop, SolverSettings, TimeIntegrator, UpwindScheme};
use zonoreach_core::{DoubleIntegrator, DubinsCar, Dynamics};
use zonoreach_runtime::harness::{grid_brt, grid_brt_in};
use zonoreach_tests::{CountingAlloc, count_allocations};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[test]
fn solve_and_queries_allocate_nothing() {
    let di = DoubleIntegrator::default();
    let p2 = BrtProblem {
        model: di.linearize(DVec2::ZERO, 0.0).unwrap(),
        input: di.input_box(),
        target_center: DVec2::ZERO,
        target_radius: 0.1,
        horizon: 0.5,
        lo: DVec2::splat(-1.0),
        hi: DVec2::splat(1.0),
        periodic: [false; 3],
        disturbance: None,
        early_stop: Some(EarlyStop {
            state: DVec2::new(0.9, 0.9),
            threshold: -1.0,
        }),
    };
    let car = DubinsCar::default();
    let x0 = DVec3::new(-2.0, 0.5, 0.5);
    let p3 = BrtProblem {
        model: car.linearize(x0, 0.0).unwrap(),
        input: car.input_box(),
        target_center: x0,
        target_radius: 0.1,
        horizon: 0.2,
        lo: x0 - DVec3::splat(0.4),
        hi: x0 + DVec3::splat(0.4),
        periodic: [false, false, true],
        disturbance: None,
        early_stop: None,
    };
    let mut s2 = grid_brt::<DVec2>(51).unwrap();
    let mut s3 = grid_brt::<DVec3>(21).unwrap();
    let mut s2_32 = grid_brt_in::<DVec2, f32>(51).unwrap();
    let mut s3_32 = grid_brt_in::<DVec3, f32>(21).unwrap();
    let (sum, n) = count_allocations(|| {
        let mut sum = 0.0;
        for scheme in [
            UpwindScheme::FirstOrder,
            UpwindScheme::Eno2,
            UpwindScheme::Weno5,
        ] {
            for integrator in [
                TimeIntegrator::Rk1,
                TimeIntegrator::Rk2,
                TimeIntegrator::Rk3,
            ] {
                let st = SolverSettings {
                    scheme,
                    integrator,
                    cfl: 0.75,
                };
                sum += s2.solve(&p2, &st).unwrap().steps as f64;
                sum += s3.solve(&p3, &st).unwrap().steps as f64;
                sum += s2_32.solve(&p2, &st).unwrap().steps as f64;
                sum += s3_32.solve(&p3, &st).unwrap().steps as f64;
                sum += s2_32.query(DVec2::new(0.3, 0.2)).unwrap().control;
                sum += s3_32.query(x0).unwrap().value;
                for i in 0..100 {
                    let t = f64::from(i) * 0.01;
                    sum += s2.query(DVec2::new(0.3 - t, 0.2)).unwrap().control;
                    sum += s3
                        .query(x0 + DVec3::new(0.1, -t * 0.3, 0.05))
                        .unwrap()
                        .value;
                }
                sum += f64::from(u8::from(s2.query(DVec2::new(5.0, 0.0)).is_err()));
            }
        }
        sum
    });
    assert!(sum.is_finite());
    assert_eq!(n, 0, "BRT solves and queries allocated {n} times");
}
