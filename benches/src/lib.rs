//! Shared inputs of the criterion benchmarks in `benches/` (the kernels and the rig).

use glam::{DVec2, DVec3};
use zonoreach_core::hj::BrtProblem;
use zonoreach_core::{DoubleIntegrator, DubinsCar, Dynamics};

/// The double integrator's BRT benchmark problem: linearised at the origin, target r = 0.1 at
/// the origin, box [-1, 1]^2, horizon 0.5 s.
#[must_use]
pub fn di_brt_problem() -> BrtProblem<DVec2> {
    BrtProblem {
        model: DoubleIntegrator::default()
            .linearize(DVec2::ZERO, 0.0)
            .expect("valid"),
        input: DoubleIntegrator::default().input_box(),
        target_center: DVec2::ZERO,
        target_radius: 0.1,
        horizon: 0.5,
        lo: DVec2::splat(-1.0),
        hi: DVec2::splat(1.0),
        periodic: [false; 3],
        disturbance: None,
        early_stop: None,
    }
}

/// The linearised Dubins car's BRT benchmark problem: linearised at Table 1's x0, target r = 0.1
/// there, box x0 +- 0.5, horizon 0.4 s.
#[must_use]
pub fn dubins_brt_problem() -> BrtProblem<DVec3> {
    let car = DubinsCar::default();
    let x0 = DVec3::new(-2.0, 0.5, core::f64::consts::FRAC_PI_6);
    BrtProblem {
        model: car.linearize(x0, 0.0).expect("valid"),
        input: car.input_box(),
        target_center: x0,
        target_radius: 0.1,
        horizon: 0.4,
        lo: x0 - DVec3::splat(0.5),
        hi: x0 + DVec3::splat(0.5),
        periodic: [false; 3],
        disturbance: None,
        early_stop: None,
    }
}
