//! The ZonoReach controller: exact zero-order-hold discretisation, fixed-capacity zonotopes and
//! the forward reachable tube with its intermediate target, the exact linear reach value,
//! and the local Hamilton–Jacobi BRT solver.

pub mod alloc;
pub mod baseline;
pub mod discretize;
pub mod exact;
pub mod experiment;
pub mod frt;
pub mod harness;
pub mod hj;
pub mod latency;
pub mod npy;
pub mod plot;
pub mod policy;
pub mod sim;
pub mod zonotope;

#[cfg(test)]
pub(crate) mod testutil;
