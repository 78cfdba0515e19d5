//! The ZonoReach controller: exact zero-order-hold discretisation, fixed-capacity zonotopes and
//! the forward reachable tube with its intermediate target, the exact linear reach value,
//! and the local Hamilton–Jacobi BRT solver.

pub mod alloc;
pub mod baseline;
pub mod experiment;
pub mod harness;
pub mod latency;
pub mod npy;
pub mod plot;
pub mod sim;

#[cfg(test)]
pub(crate) mod testutil;
