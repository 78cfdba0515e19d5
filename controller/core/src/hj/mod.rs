//! The local Hamilton–Jacobi backward reachable tube on a fixed-size grid (section 4.3,
//! eqs. 7, 8, 20, 21).
//!
//! # Problem
//! Around the intermediate target, the linearised continuous-time model x' = A x + B u + E with
//! a box input u in [u_lo, u_hi], the target set {x : l(x) <= 0} with l(x) = ||x - c|| - r, and a
//! horizon T. The value V(x, tau) at time-to-go tau (tau = T - t) is the reach value of eq. (6); it
//! solves the variational inequality (7), which we integrate forward in tau as
//!
//! ```text
//! V_tau = H(x, grad V),   then   V <- min(V, l)   after every time step,
//! H(x, p) = min over u of p.(A x + B u + E) = p.(A x + E + B u_c) - u_r |p.B|        (eq. 20)
//! ```
//!
//! (u_c, u_r: centre and half-width of the input box; the minimum over the box in closed form).
//! The `min(V, l)` projection is the value form of eq. (7) (helperOC's `minWith = 'minVWithL'`).
//!
//! # Scheme
//! The textbook level-set method (Osher & Fedkiw, "Level Set Methods and Dynamic Implicit
//! Surfaces", 2003; as in helperOC and hj_reachability):
//! - Lax–Friedrichs numerical Hamiltonian with per-node dissipation coefficients
//!   alpha_i(x) = max over u of |f_i(x, u)| = |(A x + E + B u_c)_i| + |B_i| u_r:
//!   `V_tau = H(x, (p- + p+)/2) + 1/2 sum_i alpha_i (p+_i - p-_i)` (the sign of the dissipation is
//!   that of a diffusion in tau);
//! - one-sided derivatives p-, p+ by first-order upwind differences, ENO2 or WENO5
//!   ([`UpwindScheme`]; WENO5 with the Jiang–Shu weights and hj_reachability's epsilon 1e-6);
//! - TVD Runge–Kutta of order 1, 2 or 3 ([`TimeIntegrator`], Shu–Osher form);
//! - time step from the CFL condition: dt = cfl / max_x sum_i alpha_i(x) / dx_i, the maximum
//!   taken over the grid's corners (alpha is convex in x), and the horizon is split into
//!   ceil(T / dt) equal steps so the last one lands exactly on T;
//! - three ghost cells per side, filled by extrapolation away from zero (values keep growing in
//!   magnitude beyond the edge, so the boundary does not create a spurious target), or by
//!   wrapping on periodic axes.
//!
//! # Fixed size, no allocation
//! Node counts per axis are a run-time shape within the capacity [`MAX_NODES`] (one node on
//! axis 2 in 2-D); the box is chosen per solve. All arrays live in one [`HjSolver`] workspace
//! whose buffers the caller provides once ([`HjSolver::with_buffers`]; this crate cannot
//! allocate);
//! [`HjSolver::solve`] and the queries never allocate. The kernel runs along contiguous lines:
//! per axis, both one-sided derivatives of the line's nodes into a line-sized scratch, then one
//! loop forming the Hamiltonian and the dissipation (no grid-sized derivative array), with the
//! scheme chosen by monomorphisation (no per-node dispatch).
//!
//! # Gradient for queries
//! After a solve the node gradients (p- + p+)/2 of the chosen scheme (helperOC's
//! `computeGradients`, hj_reachability's `grad_values`) are stored, and grad V at a query point
//! is their multilinear interpolation. We prefer this to differentiating the multilinear
//! interpolant of V, whose gradient is discontinuous across every cell face and inconsistent with
//! the scheme's own derivatives; the interpolated node gradient is continuous and a query costs
//! one pass over the 2^n cell corners.
//!
//! # Example
//! The BRT of the double integrator around the origin (radius 0.1, horizon 1 s) on a 41 x 41
//! grid over [-1, 1]^2, and eq. (21)'s command at a state inside it:
//!
//! ```
//! use glam::DVec2;
//! use zonoreach_core::hj::{BrtProblem, HjSolver, SolverSettings, TubeMembership};
//! use zonoreach_core::{DoubleIntegrator, Dynamics};
//!
//! let plant = DoubleIntegrator::default();
//! let mut grid = HjSolver::<DVec2, Box<[f64]>>::with_buffers([41, 41, 1], |len| {
//!     vec![0.0; len].into_boxed_slice()
//! })?;
//! let problem = BrtProblem {
//!     model: plant.linearize(DVec2::ZERO, 0.0)?,
//!     input: plant.input_box(),
//!     target_center: DVec2::ZERO,
//!     target_radius: 0.1,
//!     horizon: 1.0,
//!     lo: DVec2::splat(-1.0),
//!     hi: DVec2::splat(1.0),
//!     periodic: [false; 3],
//!     early_stop: None,
//!     disturbance: None,
//! };
//! let report = grid.solve(&problem, &SolverSettings::default())?;
//! assert_eq!(report.time, 1.0);
//! // From rest at 0.3 the ball is 2 sqrt(0.2) = 0.89 s away (bang-bang): inside the 1 s tube,
//! // and the command accelerates towards the origin.
//! let q = grid.query(DVec2::new(0.3, 0.0))?;
//! assert_eq!(q.membership, TubeMembership::InTube);
//! assert_eq!(q.control, -1.0);
//! // At (0.9, 0.9), moving away at 0.9 m/s, it is not.
//! assert!(grid.query(DVec2::new(0.9, 0.9))?.value > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::{InputBox, LinearModel, Vector};
use core::fmt;

/// Ghost cells per side (enough for WENO5).
const GHOST: usize = 3;

/// WENO5's epsilon in the nonlinear weights, as in hj_reachability.
const WENO_EPS: f64 = 1e-6;

/// The most time steps one solve may take (a guard against a CFL step that is absurdly small).
pub const MAX_STEPS: usize = 1_000_000;

/// The grid's capacity: the most nodes a grid may have, 41^3 = 68 921 (262^2 in 2-D). The node
/// count per axis is a run-time shape within it; the arrays are the caller's
/// ([`HjSolver::with_buffers`]), sized for the shape asked for.
pub const MAX_NODES: usize = 41 * 41 * 41;

/// Storage for one of the solver's arrays: anything that derefs to a mutable slice of the
/// solver's real type `T` ([`Real`]: f64 by default, or f32), e.g. `Box<[f64]>` in a process or
/// `&'static mut [f32]` from a `static` array on a microcontroller. The solver never resizes it.
pub trait GridBuffer<T: Real = f64>: core::ops::DerefMut<Target = [T]> {}

impl<T: Real, B: core::ops::DerefMut<Target = [T]>> GridBuffer<T> for B {}

/// Spatial upwind scheme for the one-sided derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum UpwindScheme {
    /// First-order one-sided differences.
    FirstOrder,
    /// Second-order essentially non-oscillatory (ENO2).
    Eno2,
    /// Fifth-order weighted ENO (WENO5).
    Weno5,
}

impl UpwindScheme {
    /// The fewest nodes per axis the scheme's stencil needs.
    #[must_use]
    pub fn min_nodes(self) -> usize {
        match self {
            Self::FirstOrder => 2,
            Self::Eno2 => 3,
            Self::Weno5 => 5,
        }
    }

    /// A stable name (`first-order`, `eno2`, `weno5`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::FirstOrder => "first-order",
            Self::Eno2 => "eno2",
            Self::Weno5 => "weno5",
        }
    }
}

/// TVD Runge–Kutta time integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum TimeIntegrator {
    /// Forward Euler.
    Rk1,
    /// Second-order TVD Runge–Kutta (Heun).
    Rk2,
    /// Third-order TVD Runge–Kutta (Shu–Osher).
    Rk3,
}

impl TimeIntegrator {
    /// A stable name (`rk1`, `rk2`, `rk3`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Rk1 => "rk1",
            Self::Rk2 => "rk2",
            Self::Rk3 => "rk3",
        }
    }
}

/// Numerical settings of a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    /// Spatial scheme.
    pub scheme: UpwindScheme,
    /// Time integrator.
    pub integrator: TimeIntegrator,
    /// CFL number in (0, 1].
    pub cfl: f64,
}

impl Default for SolverSettings {
    /// WENO5, RK3, CFL 0.75 (hj_reachability's "very high accuracy" preset).
    fn default() -> Self {
        Self {
            scheme: UpwindScheme::Weno5,
            integrator: TimeIntegrator::Rk3,
            cfl: 0.75,
        }
    }
}

/// Stop the solve as soon as the value at `state` is at most `threshold`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EarlyStop<V> {
    /// The query state.
    pub state: V,
    /// The value threshold (0: stop once the state is in the tube).
    pub threshold: f64,
}

/// One local BRT problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrtProblem<V: Vector> {
    /// The linear model x' = A x + B u + E (the plant linearised at the intermediate target).
    pub model: LinearModel<V>,
    /// The input box U.
    pub input: InputBox,
    /// Target centre c.
    pub target_center: V,
    /// Target radius r > 0.
    pub target_radius: f64,
    /// Horizon T > 0 (s).
    pub horizon: f64,
    /// Lower corner of the grid's box.
    pub lo: V,
    /// Upper corner of the grid's box.
    pub hi: V,
    /// Periodic axes: the axis spans one period hi - lo, and the node at hi is the node at lo.
    pub periodic: [bool; 3],
    /// Optional early stop.
    pub early_stop: Option<EarlyStop<V>>,
    /// The robust variant's disturbance box (lo, hi) on the state derivative: the Hamiltonian
    /// becomes the game's, min over u and max over w of p.(A x + B u + E + w) (eq. 20 with the
    /// disturbance as the opponent; the max over a box in closed form, p.c_w + sum_i r_i |p_i|),
    /// and the Lax-Friedrichs dissipation bound gains r_i. `None`: the nominal problem.
    pub disturbance: Option<(V, V)>,
}

/// Why a BRT solve was refused or stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HjError {
    /// Only 2-D and 3-D grids are supported, with one node on axis 2 in 2-D.
    UnsupportedShape {
        /// The state dimension.
        dim: usize,
    },
    /// The grid has more nodes than [`MAX_NODES`], or an axis has fewer than 2.
    GridShape {
        /// Nodes per axis asked for.
        nodes: [usize; 3],
    },
    /// A buffer handed to [`HjSolver::with_buffers`] is shorter than the grid needs.
    BufferTooSmall {
        /// Doubles needed.
        needed: usize,
        /// Doubles given.
        got: usize,
    },
    /// A, B or E has a NaN or infinite entry.
    NonFiniteModel,
    /// The target centre or the early-stop state is not finite.
    NonFinite {
        /// Which value.
        what: &'static str,
    },
    /// A box bound is not finite, or lo >= hi on an axis.
    InvalidBox {
        /// The axis.
        axis: usize,
        /// Lower bound given.
        lo: f64,
        /// Upper bound given.
        hi: f64,
    },
    /// Fewer nodes on an axis than the scheme's stencil needs.
    TooFewNodes {
        /// The axis.
        axis: usize,
        /// Nodes on that axis.
        nodes: usize,
        /// The scheme.
        scheme: UpwindScheme,
        /// The minimum for that scheme.
        min: usize,
    },
    /// The target radius is not a finite number > 0.
    InvalidRadius {
        /// The value given.
        radius: f64,
    },
    /// The CFL number is not in (0, 1].
    InvalidCfl {
        /// The value given.
        cfl: f64,
    },
    /// The horizon is not a finite number > 0.
    InvalidHorizon {
        /// The value given.
        horizon: f64,
    },
    /// The CFL condition needs more time steps than [`MAX_STEPS`] (the dynamics are far too fast
    /// for the grid spacing, or not finite at the box corners).
    TooManySteps {
        /// Steps the CFL condition asks for (may be infinite).
        needed: f64,
        /// The limit.
        limit: usize,
    },
    /// The disturbance box is not finite or has lo > hi on an axis.
    InvalidDisturbance {
        /// The axis.
        axis: usize,
    },
    /// The solve produced a non-finite value; it stopped there.
    NonFiniteValue {
        /// The node (per-axis indices; unused axes 0).
        node: [usize; 3],
        /// The time-to-go tau reached when it happened (s).
        time: f64,
    },
}

impl fmt::Display for HjError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnsupportedShape { dim } => write!(
                f,
                "the HJ grid supports 2-D and 3-D states (one node on axis 2 in 2-D); this one \
                 has {dim}"
            ),
            Self::GridShape { nodes } => write!(
                f,
                "a grid of {nodes:?} nodes per axis: every axis needs at least 2 nodes and the \
                 grid at most {MAX_NODES} nodes in all (41^3, or 262^2 in 2-D)"
            ),
            Self::BufferTooSmall { needed, got } => write!(
                f,
                "a grid buffer of {got} values is too small: this grid needs {needed}"
            ),
            Self::NonFiniteModel => {
                write!(f, "the linear model (A, B, E) has a NaN or infinite entry")
            }
            Self::NonFinite { what } => write!(f, "{what} is not finite (NaN or infinite)"),
            Self::InvalidDisturbance { axis } => write!(
                f,
                "the disturbance box on axis {axis} is not a box: give finite bounds with lo <= hi"
            ),
            Self::InvalidBox { axis, lo, hi } => write!(
                f,
                "grid box on axis {axis} is [{lo:?}, {hi:?}]; give finite bounds with lo < hi"
            ),
            Self::TooFewNodes {
                axis,
                nodes,
                scheme,
                min,
            } => write!(
                f,
                "axis {axis} has {nodes} nodes but {} needs at least {min}",
                scheme.name()
            ),
            Self::InvalidRadius { radius } => {
                write!(
                    f,
                    "target radius {radius:?} must be a finite number greater than 0"
                )
            }
            Self::InvalidCfl { cfl } => write!(f, "CFL number {cfl:?} must be in (0, 1]"),
            Self::InvalidHorizon { horizon } => {
                write!(
                    f,
                    "horizon {horizon:?} must be a finite number of seconds greater than 0"
                )
            }
            Self::TooManySteps { needed, limit } => write!(
                f,
                "the CFL condition needs {needed:.3e} time steps, more than the limit of {limit}; \
                 use a shorter horizon, a coarser grid or a larger box spacing"
            ),
            Self::NonFiniteValue { node, time } => write!(
                f,
                "the solve produced a non-finite value at node {node:?} at time-to-go {time:?} s; \
                 check the model and the box (the CFL step may be too large for this problem)"
            ),
        }
    }
}

impl core::error::Error for HjError {}

/// What a finished solve did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveReport {
    /// Time steps taken.
    pub steps: usize,
    /// The time step (s).
    pub dt: f64,
    /// The time-to-go reached (the horizon, unless stopped early).
    pub time: f64,
    /// Whether the early-stop condition ended the solve.
    pub stopped_early: bool,
}

/// Whether a query point is in the tube.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TubeMembership {
    /// V(x) <= 0: the target is reachable within the horizon.
    InTube,
    /// V(x) > 0: the point is outside the tube; the control is still the greedy descent of V.
    NotInTube,
}

/// The answer to a query at a point of the box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrtQuery<V> {
    /// V(x) by multilinear interpolation.
    pub value: f64,
    /// grad V(x): multilinear interpolation of the node gradients (module docs).
    pub grad: V,
    /// The bang-bang control of eq. (21): the input-box corner minimising (B.grad V) u
    /// (-u_max sign(B^T grad V) for a symmetric box; the box centre when B^T grad V = 0).
    pub control: f64,
    /// Whether the point is in the tube.
    pub membership: TubeMembership,
}

/// Why a query has no answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum QueryError {
    /// No solve has completed yet.
    NotSolved,
    /// The point is not finite.
    NonFinite,
    /// The point lies outside the grid's box on a non-periodic axis.
    OutsideBox {
        /// The axis.
        axis: usize,
        /// The coordinate.
        value: f64,
        /// Box lower bound on that axis.
        lo: f64,
        /// Box upper bound on that axis.
        hi: f64,
    },
}

impl fmt::Display for QueryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotSolved => write!(f, "no BRT has been solved yet"),
            Self::NonFinite => write!(f, "the query point is not finite"),
            Self::OutsideBox {
                axis,
                value,
                lo,
                hi,
            } => write!(
                f,
                "query coordinate {value:?} on axis {axis} is outside the grid box [{lo:?}, {hi:?}]"
            ),
        }
    }
}

impl core::error::Error for QueryError {}

mod grid;
mod integrate;
mod kernel;
mod query;
mod real;
mod solve;
mod stencil;

pub use real::{Precision, Real};
pub use solve::HjSolver;

/// The bang-bang control of eq. (21) for a box input: argmin over u in U of (B.p) u, i.e.
/// u = -u_max sign(B^T p) for a symmetric box; the box centre when B^T p = 0.
#[inline]
#[must_use]
pub fn bang_bang<V: Vector>(b: V, p: V, input: InputBox) -> f64 {
    let s = b.dot(p);
    if s > 0.0 {
        input.lo()
    } else if s < 0.0 {
        input.hi()
    } else {
        input.center()
    }
}

#[cfg(test)]
mod tests;
