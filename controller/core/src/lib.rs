//! ZonoReach's real-time algorithm: the system models and their linearisation (eqs. 13-15),
//! exact zero-order-hold discretisation (eq. 18), fixed-capacity zonotopes, the forward
//! reachable tube and its intermediate target (eqs. 17, 19), the two BRT backends (the exact
//! reach value of the linear model, and the local Hamilton–Jacobi grid solver of eqs. 7, 8, 20)
//! behind one trait, and the ZonoReach policy (Algorithm 1, eq. 21).
//!
//! The crate is `#![no_std]` and has no allocator: a `Vec`, `String`, `Box` or `format!` here is
//! a compile error, so nothing in it can allocate or do I/O. Every buffer has a capacity fixed at
//! compile time (const generics, `heapless`), except the HJ grid's arrays, which the caller
//! provides once ([`hj::HjSolver::with_buffers`]: a `Box<[f64]>` in a process, a `static` array
//! on a microcontroller). The `std` feature (default) takes f64 maths from std and detects
//! AVX2 / AVX-512 at run time; without it maths come from `libm` and the SIMD build is chosen at
//! compile time. Both give the same bits for the operations used here except `sin` and `cos`
//! (pendulum model), which are correctly rounded in neither.
//!
//! # A closed loop
//! ZonoReach with the paper's k = 50 and n_c = 5 and the HJ grid backend (here a coarse
//! 15 x 15 grid in f32, its arrays given once, to keep this quick unoptimised; the paper's
//! 81 x 81 is `examples/closed_loop.rs`) drives the double integrator from (0.5, 0.25) into the
//! ball of radius 0.1 around the origin, the plant stepped by RK4 every 10 ms:
//!
//! ```
//! use glam::DVec2;
//! use zonoreach_core::hj::HjSolver;
//! use zonoreach_core::policy::{ZonoReach, ZonoReachSettings};
//! use zonoreach_core::{DoubleIntegrator, rk4_step};
//!
//! let (plant, dt) = (DoubleIntegrator::new(1.0)?, 0.01);
//! let grid = HjSolver::<DVec2, Box<[f32]>, f32>::with_buffers([15, 15, 1], |len| {
//!     vec![0.0; len].into_boxed_slice()
//! })?;
//! let settings = ZonoReachSettings::paper(50, 5);
//! let mut policy = ZonoReach::<_, 64, _>::new(plant, settings, dt, DVec2::ZERO, 0.1, grid)?;
//! let mut x = DVec2::new(0.5, 0.25);
//! let mut steps = 0;
//! while !policy.reached(x) {
//!     let u = policy.step(x)?.u;
//!     assert!(u.abs() <= 1.0, "the command stays in the input box");
//!     x = rk4_step(&plant, x, u, dt);
//!     steps += 1;
//!     assert!(steps < 250, "reached within 2.5 s");
//! }
//! assert!(x.length() <= 0.1);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![no_std]

#[cfg(all(feature = "std", not(test)))]
extern crate std;
#[cfg(test)]
#[macro_use]
extern crate std;

pub mod brt;
pub mod discretize;
pub mod disturbance;
pub mod dubins_path;
pub mod estimate;
pub mod exact;
pub mod frt;
pub mod hj;
pub mod identify;
pub mod integrate;
pub mod linalg;
mod math;
pub mod model;
pub mod policy;
pub mod rollout;
mod simd;
pub mod target;
pub mod zonotope;

#[cfg(test)]
pub(crate) mod testutil;

pub use integrate::rk4_step;
pub use linalg::{Matrix, Vector};
pub use model::{
    ChainOfIntegrators4, DoubleIntegrator, DubinsCar, Dynamics, InputBox, LinearModel, ModelError,
    Pendulum, PendulumGravity, Unknown, WhyUnreachable, wrap_angle,
};
