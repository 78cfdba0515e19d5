//! A closed loop with the core crate only: ZonoReach (the paper's settings, k = 50, n_c = 5,
//! the HJ grid backend) drives the double integrator (eq. 22, u_max = 1) from x0 = (0.5, 0.25)
//! into the ball of radius 0.1 around the origin; the plant is stepped by the core's RK4 every
//! dt = 0.01 s.
//!
//! ```text
//! cargo run --release -p zonoreach-core --example closed_loop
//! ```

use glam::DVec2;
use zonoreach_core::hj::HjSolver;
use zonoreach_core::policy::{ZonoReach, ZonoReachSettings};
use zonoreach_core::{DoubleIntegrator, rk4_step};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (dt, x0, radius) = (0.01, DVec2::new(0.5, 0.25), 0.1);
    let plant = DoubleIntegrator::new(1.0)?;
    // The paper's BRT backend: an 81 x 81 grid in f32 (the settings' precision), its arrays
    // allocated once here; the FRT's capacity (64 steps) holds k = 50.
    let grid = HjSolver::<DVec2, Box<[f32]>, f32>::with_buffers([81, 81, 1], |len| {
        vec![0.0; len].into_boxed_slice()
    })?;
    let settings = ZonoReachSettings::paper(50, 5);
    let mut policy = ZonoReach::<_, 64, _>::new(plant, settings, dt, DVec2::ZERO, radius, grid)?;
    let mut x = x0;
    for k in 0..1000 {
        if policy.reached(x) {
            println!("reached the target at t = {:.2} s, x = {x}", k as f64 * dt);
            return Ok(());
        }
        let u = policy.step(x)?.u;
        x = rk4_step(&plant, x, u, dt);
    }
    Err(format!("not reached in 10 s (x = {x})").into())
}
