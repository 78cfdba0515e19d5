//! The ZonoReach controller: exact zero-order-hold discretisation, fixed-capacity zonotopes and
//! the forward reachable tube with its intermediate target.

pub mod discretize;
pub mod frt;
pub mod zonotope;

#[cfg(test)]
pub(crate) mod testutil;
