//! The contract both ZonoReach processes compile against: the fixed-size linear algebra
//! vocabulary ([`linalg`]) and the system models of the paper's section 5 ([`model`]).
//!
//! Nothing here allocates.

pub mod ipc;
pub mod linalg;
pub mod model;
pub mod rt;
pub mod scenario;
pub mod stats;

pub use linalg::{Matrix, Vector};
pub use model::{
    ChainOfIntegrators4, DoubleIntegrator, DubinsCar, Dynamics, InputBox, LinearModel, ModelError,
    Pendulum, PendulumGravity, wrap_angle,
};
