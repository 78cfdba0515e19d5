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
