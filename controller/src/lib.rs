//! The ZonoReach controller: exact zero-order-hold discretisation, fixed-capacity zonotopes and
//! the forward reachable tube with its intermediate target, the exact linear reach value,
//! and the local Hamilton–Jacobi BRT solver.

pub mod alloc;
pub mod baseline;
pub mod closed_loop;
pub mod experiment;
pub mod harness;
pub mod latency;
pub mod node;
pub mod npy;
pub mod planner;
pub mod plot;
pub mod report;

#[cfg(test)]
pub(crate) mod testutil;
