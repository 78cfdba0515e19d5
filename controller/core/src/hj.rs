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
//! [`HjSolver::solve`] and the queries never allocate. The inner loop is one fused pass per RK
//! stage over contiguous lines: stencil values, one-sided derivatives, Hamiltonian and dissipation
//! for every node without intermediate derivative arrays, with the scheme chosen by
//! monomorphisation (no per-node dispatch).
//!
//! # Gradient for queries
//! After a solve the node gradients (p- + p+)/2 of the chosen scheme (helperOC's
//! `computeGradients`, hj_reachability's `grad_values`) are stored, and grad V at a query point
//! is their multilinear interpolation. We prefer this to differentiating the multilinear
//! interpolant of V, whose gradient is discontinuous across every cell face and inconsistent with
//! the scheme's own derivatives; the interpolated node gradient is continuous and a query costs
//! one pass over the 2^n cell corners.

#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;
use crate::{InputBox, LinearModel, Matrix, Vector};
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

/// Storage for one of the solver's arrays: anything that derefs to a mutable slice of f64, e.g.
/// `Box<[f64]>` in a process or `&'static mut [f64]` from a `static` array on a microcontroller.
/// The solver never resizes it.
pub trait GridBuffer: core::ops::DerefMut<Target = [f64]> {}

impl<T: core::ops::DerefMut<Target = [f64]>> GridBuffer for T {}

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
                "a grid buffer of {got} doubles is too small: this grid needs {needed}"
            ),
            Self::NonFiniteModel => {
                write!(f, "the linear model (A, B, E) has a NaN or infinite entry")
            }
            Self::NonFinite { what } => write!(f, "{what} is not finite (NaN or infinite)"),
            Self::InvalidBox { axis, lo, hi } => write!(
                f,
                "grid box on axis {axis} is [{lo}, {hi}]; give finite bounds with lo < hi"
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
                    "target radius {radius} must be a finite number greater than 0"
                )
            }
            Self::InvalidCfl { cfl } => write!(f, "CFL number {cfl} must be in (0, 1]"),
            Self::InvalidHorizon { horizon } => {
                write!(
                    f,
                    "horizon {horizon} must be a finite number of seconds greater than 0"
                )
            }
            Self::TooManySteps { needed, limit } => write!(
                f,
                "the CFL condition needs {needed:.3e} time steps, more than the limit of {limit}; \
                 use a shorter horizon, a coarser grid or a larger box spacing"
            ),
            Self::NonFiniteValue { node, time } => write!(
                f,
                "the solve produced a non-finite value at node {node:?} at time-to-go {time} s; \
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
                "query coordinate {value} on axis {axis} is outside the grid box [{lo}, {hi}]"
            ),
        }
    }
}

impl core::error::Error for QueryError {}

/// Index geometry of the padded arrays (Copy, shared by the kernels).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Layout {
    dim: usize,
    n: [usize; 3],
    pad: [usize; 3],
    stride: [usize; 3],
    lo: [f64; 3],
    dx: [f64; 3],
    periodic: [bool; 3],
}

impl Layout {
    fn new(dim: usize, n: [usize; 3]) -> Self {
        let pad = [GHOST, GHOST, if dim == 3 { GHOST } else { 0 }];
        let size = [n[0] + 2 * pad[0], n[1] + 2 * pad[1], n[2] + 2 * pad[2]];
        Self {
            dim,
            n,
            pad,
            stride: [size[1] * size[2], size[2], 1],
            lo: [0.0; 3],
            dx: [1.0; 3],
            periodic: [false; 3],
        }
    }

    fn padded_len(&self) -> usize {
        (self.n[0] + 2 * self.pad[0]) * self.stride[0]
    }

    fn nodes(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    /// Padded index of node i.
    #[inline]
    fn pidx(&self, i: [usize; 3]) -> usize {
        (i[0] + self.pad[0]) * self.stride[0]
            + (i[1] + self.pad[1]) * self.stride[1]
            + (i[2] + self.pad[2]) * self.stride[2]
    }

    /// Unpadded (C-order) index of node i.
    #[inline]
    fn uidx(&self, i: [usize; 3]) -> usize {
        (i[0] * self.n[1] + i[1]) * self.n[2] + i[2]
    }

    /// The contiguous axis (lines run along it).
    fn last(&self) -> usize {
        self.dim - 1
    }

    /// Calls `f(start_node)` for every line along the last axis (start node has last index 0).
    #[inline(always)]
    fn for_each_line(&self, mut f: impl FnMut([usize; 3])) {
        if self.dim == 2 {
            for i0 in 0..self.n[0] {
                f([i0, 0, 0]);
            }
        } else {
            for i0 in 0..self.n[0] {
                for i1 in 0..self.n[1] {
                    f([i0, i1, 0]);
                }
            }
        }
    }

    /// Fills the ghost cells of `v` along every axis (extrapolation away from zero, or wrap).
    fn fill_ghosts(&self, v: &mut [f64]) {
        for axis in 0..self.dim {
            let n = self.n[axis];
            let s = self.stride[axis];
            // Every line along `axis` through interior nodes.
            let (oa, ob) = match (self.dim, axis) {
                (2, 0) => (1, 2),
                (2, _) => (0, 2),
                (_, 0) => (1, 2),
                (_, 1) => (0, 2),
                _ => (0, 1),
            };
            let nb = if self.dim == 2 { 1 } else { self.n[ob] };
            for ia in 0..self.n[oa] {
                for ib in 0..nb {
                    let mut i = [0usize; 3];
                    i[oa] = ia;
                    if self.dim == 3 {
                        i[ob] = ib;
                    }
                    let first = self.pidx(i);
                    let last = first + (n - 1) * s;
                    if self.periodic[axis] {
                        // Node n-1 is node 0: node m maps to m mod (n - 1).
                        let period = n - 1;
                        for k in 1..=GHOST {
                            let left = (period - (k % period)) % period;
                            v[first - k * s] = v[first + left * s];
                            let right = k % period;
                            v[last + k * s] = v[first + right * s];
                        }
                    } else {
                        let e0 = v[first];
                        let g0 = (e0 - v[first + s]).abs() * if e0 < 0.0 { -1.0 } else { 1.0 };
                        let e1 = v[last];
                        let g1 = (e1 - v[last - s]).abs() * if e1 < 0.0 { -1.0 } else { 1.0 };
                        for k in 1..=GHOST {
                            v[first - k * s] = e0 + k as f64 * g0;
                            v[last + k * s] = e1 + k as f64 * g1;
                        }
                    }
                }
            }
        }
    }
}

/// One-sided derivatives (p-, p+) at the centre of a 7-point stencil phi_{-3..3}.
trait Stencil {
    fn derivs(v: &[f64; 7], inv_dx: f64) -> (f64, f64);

    /// Both one-sided derivatives along an axis of stride `s`, for the `n` nodes of a line (along
    /// the contiguous last axis) whose node j is `src[base + j]`, into `pm[..n]` and `pp[..n]`.
    #[inline(always)]
    fn line(
        src: &[f64],
        base: usize,
        s: usize,
        n: usize,
        inv_dx: f64,
        pm: &mut [f64],
        pp: &mut [f64],
    ) {
        line_per_node::<Self>(src, base, s, n, inv_dx, pm, pp);
    }
}

/// [`Stencil::line`] node by node.
#[inline(always)]
fn line_per_node<S: Stencil + ?Sized>(
    src: &[f64],
    base: usize,
    s: usize,
    n: usize,
    inv_dx: f64,
    pm: &mut [f64],
    pp: &mut [f64],
) {
    let at = |k: usize| {
        let off = base + k * s - 3 * s;
        &src[off..off + n]
    };
    let (v0, v1, v2, v3, v4, v5, v6) = (at(0), at(1), at(2), at(3), at(4), at(5), at(6));
    let (pm, pp) = (&mut pm[..n], &mut pp[..n]);
    for j in 0..n {
        let st = [v0[j], v1[j], v2[j], v3[j], v4[j], v5[j], v6[j]];
        let (m, p) = S::derivs(&st, inv_dx);
        pm[j] = m;
        pp[j] = p;
    }
}

struct FirstOrderStencil;
struct Eno2Stencil;
struct Weno5Stencil;

impl Stencil for FirstOrderStencil {
    #[inline(always)]
    fn derivs(v: &[f64; 7], inv_dx: f64) -> (f64, f64) {
        ((v[3] - v[2]) * inv_dx, (v[4] - v[3]) * inv_dx)
    }
}

#[inline(always)]
fn min_abs(a: f64, b: f64) -> f64 {
    if a.abs() <= b.abs() { a } else { b }
}

impl Stencil for Eno2Stencil {
    #[inline(always)]
    fn derivs(v: &[f64; 7], inv_dx: f64) -> (f64, f64) {
        // Delta_m = (phi_{m+1} - phi_m) / dx for m = -2..1.
        let dm2 = (v[2] - v[1]) * inv_dx;
        let dm1 = (v[3] - v[2]) * inv_dx;
        let d0 = (v[4] - v[3]) * inv_dx;
        let d1 = (v[5] - v[4]) * inv_dx;
        let pm = dm1 + 0.5 * min_abs(dm1 - dm2, d0 - dm1);
        let pp = d0 - 0.5 * min_abs(d0 - dm1, d1 - d0);
        (pm, pp)
    }
}

/// WENO5 reconstruction from five consecutive one-sided differences (Osher & Fedkiw, eqs.
/// 3.28–3.39; Jiang & Shu 1996 smoothness indicators and weights 0.1, 0.6, 0.3), with the fixed
/// epsilon 1e-6 of hj_reachability (`WENO_EPS`) so the two solvers agree node for node.
#[inline(always)]
fn weno5(v1: f64, v2: f64, v3: f64, v4: f64, v5: f64) -> f64 {
    let p1 = v1 / 3.0 - 7.0 / 6.0 * v2 + 11.0 / 6.0 * v3;
    let p2 = -v2 / 6.0 + 5.0 / 6.0 * v3 + v4 / 3.0;
    let p3 = v3 / 3.0 + 5.0 / 6.0 * v4 - v5 / 6.0;
    let a = v1 - 2.0 * v2 + v3;
    let b = v1 - 4.0 * v2 + 3.0 * v3;
    let s1 = 13.0 / 12.0 * a * a + 0.25 * b * b;
    let a = v2 - 2.0 * v3 + v4;
    let b = v2 - v4;
    let s2 = 13.0 / 12.0 * a * a + 0.25 * b * b;
    let a = v3 - 2.0 * v4 + v5;
    let b = 3.0 * v3 - 4.0 * v4 + v5;
    let s3 = 13.0 / 12.0 * a * a + 0.25 * b * b;
    // Weights alpha_k = c_k / q_k with q_k = (s_k + eps)^2, normalised. Multiplying numerator
    // and denominator by q1 q2 q3 leaves one division: w_k ~ c_k prod_{m != k} q_m.
    let q1 = (s1 + WENO_EPS) * (s1 + WENO_EPS);
    let q2 = (s2 + WENO_EPS) * (s2 + WENO_EPS);
    let q3 = (s3 + WENO_EPS) * (s3 + WENO_EPS);
    let a1 = 0.1 * (q2 * q3);
    let a2 = 0.6 * (q1 * q3);
    let a3 = 0.3 * (q1 * q2);
    (a1 * p1 + a2 * p2 + a3 * p3) / (a1 + a2 + a3)
}

impl Stencil for Weno5Stencil {
    #[inline(always)]
    fn derivs(v: &[f64; 7], inv_dx: f64) -> (f64, f64) {
        let d = [
            (v[1] - v[0]) * inv_dx,
            (v[2] - v[1]) * inv_dx,
            (v[3] - v[2]) * inv_dx,
            (v[4] - v[3]) * inv_dx,
            (v[5] - v[4]) * inv_dx,
            (v[6] - v[5]) * inv_dx,
        ];
        (
            weno5(d[0], d[1], d[2], d[3], d[4]),
            weno5(d[5], d[4], d[3], d[2], d[1]),
        )
    }
}

/// Coefficients of the linear Hamiltonian (eq. 20), as plain arrays for the kernel.
#[derive(Debug, Clone, Copy)]
struct Coeffs {
    /// A (row-major).
    a: [[f64; 3]; 3],
    /// E + B u_c.
    drift: [f64; 3],
    b: [f64; 3],
    u_r: f64,
}

impl Coeffs {
    /// f0(x) = A x + E + B u_c.
    #[inline(always)]
    fn f0(&self, x: &[f64; 3], dim: usize) -> [f64; 3] {
        let mut out = [0.0; 3];
        for r in 0..dim {
            let mut s = self.drift[r];
            for c in 0..dim {
                s += self.a[r][c] * x[c];
            }
            out[r] = s;
        }
        out
    }
}

/// The fused sweep: for every node, the one-sided derivatives along every axis, then `emit`
/// with the node's unpadded index, f0 and the derivatives. `D` is the dimension (const, so the
/// axis loops unroll).
#[inline(always)]
fn sweep<S: Stencil, const D: usize>(
    lay: &Layout,
    co: &Coeffs,
    src: &[f64],
    mut emit: impl FnMut(usize, &[f64; 3], &[f64; 3], &[f64; 3]),
) {
    let last = D - 1;
    let n_last = lay.n[last];
    let inv_dx = [1.0 / lay.dx[0], 1.0 / lay.dx[1], 1.0 / lay.dx[2]];
    let col_last = [
        co.a[0][last] * lay.dx[last],
        co.a[1][last] * lay.dx[last],
        co.a[2][last] * lay.dx[last],
    ];
    lay.for_each_line(|start| {
        let base = lay.pidx(start);
        let ubase = lay.uidx(start);
        let mut x0 = [0.0; 3];
        for a in 0..D {
            x0[a] = lay.lo[a] + start[a] as f64 * lay.dx[a];
        }
        let f_line = co.f0(&x0, D);
        // Seven shifted slices per axis, each of length n_last, so the inner loop indexes
        // without bounds checks.
        let mut sl: [[&[f64]; 7]; D] = [[&[]; 7]; D];
        for a in 0..D {
            let s = lay.stride[a];
            for k in 0..7 {
                let off = base + k * s - 3 * s;
                sl[a][k] = &src[off..off + n_last];
            }
        }
        for j in 0..n_last {
            let mut f0 = [0.0; 3];
            for r in 0..D {
                f0[r] = f_line[r] + col_last[r] * j as f64;
            }
            let mut pm = [0.0; 3];
            let mut pp = [0.0; 3];
            for a in 0..D {
                let st = [
                    sl[a][0][j],
                    sl[a][1][j],
                    sl[a][2][j],
                    sl[a][3][j],
                    sl[a][4][j],
                    sl[a][5][j],
                    sl[a][6][j],
                ];
                let (m, p) = S::derivs(&st, inv_dx[a]);
                pm[a] = m;
                pp[a] = p;
            }
            emit(ubase + j, &f0, &pm, &pp);
        }
    });
}

/// dV/dtau at every node into `out` (unpadded): the Lax–Friedrichs Hamiltonian (module docs).
/// Uses the AVX2 build of the same kernel where the CPU has it (identical results: Rust never
/// contracts a * b + c into an FMA, so both builds perform the same IEEE operations).
fn rhs<S: Stencil, const D: usize>(
    lay: &Layout,
    co: &Coeffs,
    src: &[f64],
    out: &mut [f64],
    scratch: &mut [f64],
) {
    match crate::simd::level() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `level` found AVX-512F on this CPU, the only requirement of `rhs_avx512`.
        crate::simd::Level::Avx512 => unsafe { rhs_avx512::<S, D>(lay, co, src, out, scratch) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `level` found AVX2 on this CPU, the only requirement of `rhs_avx2`.
        crate::simd::Level::Avx2 => unsafe { rhs_avx2::<S, D>(lay, co, src, out, scratch) },
        _ => rhs_kernel::<S, D>(lay, co, src, out, scratch),
    }
}

/// [`rhs_kernel`] compiled for AVX2.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn rhs_avx2<S: Stencil, const D: usize>(
    lay: &Layout,
    co: &Coeffs,
    src: &[f64],
    out: &mut [f64],
    scratch: &mut [f64],
) {
    rhs_kernel::<S, D>(lay, co, src, out, scratch);
}

/// [`rhs_kernel`] compiled for AVX-512F.
///
/// # Safety
/// The CPU must support AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn rhs_avx512<S: Stencil, const D: usize>(
    lay: &Layout,
    co: &Coeffs,
    src: &[f64],
    out: &mut [f64],
    scratch: &mut [f64],
) {
    rhs_kernel::<S, D>(lay, co, src, out, scratch);
}

/// The per-line kernel: for each axis, one loop over the line computes both one-sided
/// derivatives of every node into a line-sized scratch (six loops' worth of data in L1, never a
/// grid-sized derivative array); a last loop forms the Hamiltonian (eq. 20) with the
/// Lax–Friedrichs dissipation. Every slice of an inner loop has the loop's length, so the loops
/// run without bounds checks and vectorise across the line.
#[inline(always)]
fn rhs_kernel<S: Stencil, const D: usize>(
    lay: &Layout,
    co: &Coeffs,
    src: &[f64],
    out: &mut [f64],
    scratch: &mut [f64],
) {
    let last = D - 1;
    let n = lay.n[last];
    let inv_dx = [1.0 / lay.dx[0], 1.0 / lay.dx[1], 1.0 / lay.dx[2]];
    let col_last = [
        co.a[0][last] * lay.dx[last],
        co.a[1][last] * lay.dx[last],
        co.a[2][last] * lay.dx[last],
    ];
    let b_abs_ur = [
        co.b[0].abs() * co.u_r,
        co.b[1].abs() * co.u_r,
        co.b[2].abs() * co.u_r,
    ];
    let (pm_all, rest) = scratch.split_at_mut(D * n);
    let pp_all = &mut rest[..D * n];
    lay.for_each_line(
        #[inline(always)]
        |start| {
            let base = lay.pidx(start);
            let ubase = lay.uidx(start);
            let mut x0 = [0.0; 3];
            for a in 0..D {
                x0[a] = lay.lo[a] + start[a] as f64 * lay.dx[a];
            }
            let f_line = co.f0(&x0, D);
            for a in 0..D {
                let (pm, pp) = (&mut pm_all[a * n..a * n + n], &mut pp_all[a * n..a * n + n]);
                S::line(src, base, lay.stride[a], n, inv_dx[a], pm, pp);
            }
            let out_line = &mut out[ubase..ubase + n];
            for j in 0..n {
                let mut pf = 0.0;
                let mut pb = 0.0;
                let mut diss = 0.0;
                for a in 0..D {
                    let (m, p) = (pm_all[a * n + j], pp_all[a * n + j]);
                    let f0 = f_line[a] + col_last[a] * j as f64;
                    let avg = 0.5 * (m + p);
                    pf += avg * f0;
                    pb += avg * co.b[a];
                    diss += (f0.abs() + b_abs_ur[a]) * (p - m);
                }
                out_line[j] = pf - co.u_r * pb.abs() + 0.5 * diss;
            }
        },
    );
}

/// Node gradients (p- + p+)/2 into `grads[a]`.
fn gradients<S: Stencil, const D: usize>(
    lay: &Layout,
    co: &Coeffs,
    src: &[f64],
    grads: &mut [impl GridBuffer; 3],
) {
    let [g0, g1, g2] = grads;
    sweep::<S, D>(lay, co, src, |u, _, pm, pp| {
        g0[u] = 0.5 * (pm[0] + pp[0]);
        g1[u] = 0.5 * (pm[1] + pp[1]);
        if D == 3 {
            g2[u] = 0.5 * (pm[2] + pp[2]);
        }
    });
}

/// The solver workspace for a grid of `n0 x n1 (x n2)` nodes (one node on axis 2 in 2-D, at
/// most [`MAX_NODES`] in all), with state type `V` (2-D or 3-D) and arrays of type `S`.
///
/// # Memory
/// Given once to [`HjSolver::with_buffers`], which asks for each array by length: three padded
/// arrays (the value and two RK stages, each (n0 + 6)(n1 + 6)(n2 + 6) doubles in 3-D,
/// (n0 + 6)(n1 + 6) in 2-D), two node arrays (dV/dtau and the target function), n node arrays of
/// gradients and a line scratch of 2 n n_last doubles. [`HjSolver::workspace_bytes`] gives the
/// total (printed as `workspace_bytes` by `zonoreach brt --json`), e.g.:
///
/// | 2-D nodes | bytes | 3-D nodes | bytes |
/// |---|---|---|---|
/// | 21^2 | 32 280 | 11^3 | 171 680 |
/// | 31^2 | 64 600 | 21^3 | 843 840 |
/// | 41^2 | 108 120 | 31^3 | 2 408 800 |
/// | 51^2 | 162 840 | 41^3 | 5 250 560 |
/// | 61^2 | 228 760 | | |
/// | 81^2 | 394 200 | | |
/// | 101^2 | 604 440 | | |
/// | 201^2 | 2 327 640 | | |
#[derive(Debug)]
pub struct HjSolver<V: Vector, S: GridBuffer> {
    lay: Layout,
    value: S,
    stage1: S,
    stage2: S,
    rate: S,
    target: S,
    grads: [S; 3],
    /// Per-line scratch: the one-sided derivatives of one line, 2 n (last-axis nodes) doubles.
    line: S,
    problem: Option<BrtProblem<V>>,
    settings: SolverSettings,
}

impl<V: Vector, Buf: GridBuffer> HjSolver<V, Buf> {
    /// A solver for a grid of `nodes` per axis (`nodes[2] = 1` in 2-D) whose arrays come from
    /// `buffer(len)`, called once per array with the doubles it needs (the only memory the
    /// solver ever uses; zeroed or not, every entry is written before it is read).
    ///
    /// # Errors
    /// [`HjError::UnsupportedShape`] unless V is 2-D with `nodes[2] = 1` or 3-D;
    /// [`HjError::GridShape`] for an axis with fewer than 2 nodes or more than [`MAX_NODES`] in
    /// all; [`HjError::BufferTooSmall`] if a buffer is shorter than asked.
    pub fn with_buffers(
        nodes: [usize; 3],
        mut buffer: impl FnMut(usize) -> Buf,
    ) -> Result<Self, HjError> {
        let dim = V::DIM;
        if !(dim == 2 && nodes[2] == 1 || dim == 3) {
            return Err(HjError::UnsupportedShape { dim });
        }
        let total = nodes[0]
            .checked_mul(nodes[1])
            .and_then(|n| n.checked_mul(nodes[2]));
        if nodes[..dim].iter().any(|&n| n < 2) || total.is_none_or(|t| t > MAX_NODES) {
            return Err(HjError::GridShape { nodes });
        }
        let lay = Layout::new(dim, nodes);
        let p = lay.padded_len();
        let n = lay.nodes();
        let mut z = |len: usize| {
            let b = buffer(len);
            if b.len() < len {
                return Err(HjError::BufferTooSmall {
                    needed: len,
                    got: b.len(),
                });
            }
            Ok(b)
        };
        Ok(Self {
            lay,
            value: z(p)?,
            stage1: z(p)?,
            stage2: z(p)?,
            rate: z(n)?,
            target: z(n)?,
            grads: [z(n)?, z(n)?, if dim == 3 { z(n)? } else { z(0)? }],
            line: z(2 * dim * lay.n[dim - 1])?,
            problem: None,
            settings: SolverSettings::default(),
        })
    }

    /// The doubles [`HjSolver::with_buffers`] asks for, in all, for a grid of `nodes`.
    #[must_use]
    pub fn workspace_len(nodes: [usize; 3]) -> usize {
        let dim = V::DIM;
        let lay = Layout::new(dim, nodes);
        let p = lay.padded_len();
        let n = lay.nodes();
        3 * p + 2 * n + dim * n + 2 * dim * lay.n[dim - 1]
    }

    /// Bytes of the workspace's arrays.
    #[must_use]
    pub fn workspace_bytes(&self) -> usize {
        8 * Self::workspace_len(self.lay.n)
    }

    /// Nodes per axis.
    #[must_use]
    pub fn nodes(&self) -> [usize; 3] {
        self.lay.n
    }

    /// Grid spacing per axis of the last solve.
    #[must_use]
    pub fn spacing(&self) -> [f64; 3] {
        self.lay.dx
    }

    /// Coordinates of node `i` in the current box.
    #[must_use]
    pub fn node_position(&self, i: [usize; 3]) -> V {
        V::from_fn(|a| self.lay.lo[a] + i[a] as f64 * self.lay.dx[a])
    }

    /// The value at node `i` after the last solve.
    ///
    /// # Panics
    /// If `i` is out of range (a bug in the caller).
    #[must_use]
    pub fn node_value(&self, i: [usize; 3]) -> f64 {
        let n = self.lay.n;
        assert!(
            i[0] < n[0] && i[1] < n[1] && i[2] < n[2],
            "node {i:?} out of range"
        );
        self.value[self.lay.pidx(i)]
    }

    /// The node gradient (p- + p+)/2 at node `i` after the last solve.
    ///
    /// # Panics
    /// If `i` is out of range (a bug in the caller).
    #[must_use]
    pub fn node_gradient(&self, i: [usize; 3]) -> V {
        let n = self.lay.n;
        assert!(
            i[0] < n[0] && i[1] < n[1] && i[2] < n[2],
            "node {i:?} out of range"
        );
        let u = self.lay.uidx(i);
        V::from_fn(|a| self.grads[a][u])
    }

    /// Calls `f` with every node value in C order (axis 0 slowest), e.g. to write a .npy file.
    pub fn for_each_value(&self, mut f: impl FnMut(f64)) {
        let n = self.lay.n;
        for i0 in 0..n[0] {
            for i1 in 0..n[1] {
                for i2 in 0..n[2] {
                    f(self.value[self.lay.pidx([i0, i1, i2])]);
                }
            }
        }
    }

    fn validate(&self, p: &BrtProblem<V>, s: &SolverSettings) -> Result<(), HjError> {
        if !p.model.is_finite() {
            return Err(HjError::NonFiniteModel);
        }
        if !p.target_center.is_finite() {
            return Err(HjError::NonFinite {
                what: "target centre",
            });
        }
        if !(p.target_radius.is_finite() && p.target_radius > 0.0) {
            return Err(HjError::InvalidRadius {
                radius: p.target_radius,
            });
        }
        if !(p.horizon.is_finite() && p.horizon > 0.0) {
            return Err(HjError::InvalidHorizon { horizon: p.horizon });
        }
        if !(s.cfl > 0.0 && s.cfl <= 1.0) {
            return Err(HjError::InvalidCfl { cfl: s.cfl });
        }
        for axis in 0..V::DIM {
            let (lo, hi) = (p.lo[axis], p.hi[axis]);
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(HjError::InvalidBox { axis, lo, hi });
            }
            let nodes = self.lay.n[axis];
            let min = s.scheme.min_nodes();
            if nodes < min {
                return Err(HjError::TooFewNodes {
                    axis,
                    nodes,
                    scheme: s.scheme,
                    min,
                });
            }
        }
        if let Some(es) = p.early_stop
            && !(es.state.is_finite() && es.threshold.is_finite())
        {
            return Err(HjError::NonFinite {
                what: "early-stop state or threshold",
            });
        }
        Ok(())
    }

    /// Solves the BRT of `problem` from tau = 0 (V = l) to tau = T (or the early stop).
    ///
    /// # Errors
    /// A typed [`HjError`] for invalid input (before any work), or
    /// [`HjError::NonFiniteValue`] if the solve produced a non-finite value.
    pub fn solve(
        &mut self,
        problem: &BrtProblem<V>,
        settings: &SolverSettings,
    ) -> Result<SolveReport, HjError> {
        self.problem = None;
        self.validate(problem, settings)?;
        let dim = V::DIM;
        let mut lay = self.lay;
        for a in 0..dim {
            lay.lo[a] = problem.lo[a];
            lay.dx[a] = (problem.hi[a] - problem.lo[a]) / (lay.n[a] - 1) as f64;
            lay.periodic[a] = problem.periodic[a];
        }
        self.lay = lay;
        let co = self.coeffs(problem);

        // Target function l(x) = ||x - c|| - r at the nodes, and V(0) = l.
        let c = problem.target_center;
        let period = |a: usize| problem.hi[a] - problem.lo[a];
        lay.for_each_line(|start| {
            for j in 0..lay.n[lay.last()] {
                let mut i = start;
                i[lay.last()] = j;
                let mut d2 = 0.0;
                for a in 0..dim {
                    let mut d = lay.lo[a] + i[a] as f64 * lay.dx[a] - c[a];
                    if lay.periodic[a] {
                        let t = period(a);
                        d -= t * (d / t).round();
                    }
                    d2 += d * d;
                }
                let l = d2.sqrt() - problem.target_radius;
                self.target[lay.uidx(i)] = l;
                self.value[lay.pidx(i)] = l;
            }
        });
        lay.fill_ghosts(&mut self.value);

        // CFL time step from the corners (alpha is convex in x).
        let mut rate_max: f64 = 0.0;
        for corner in 0..(1usize << dim) {
            let mut x = [0.0; 3];
            for a in 0..dim {
                x[a] = if corner & (1 << a) != 0 {
                    problem.hi[a]
                } else {
                    problem.lo[a]
                };
            }
            let f0 = co.f0(&x, dim);
            let mut r = 0.0;
            for a in 0..dim {
                r += (f0[a].abs() + co.b[a].abs() * co.u_r) / lay.dx[a];
            }
            rate_max = rate_max.max(r);
        }
        let dt_cfl = if rate_max > 0.0 {
            settings.cfl / rate_max
        } else {
            problem.horizon
        };
        let needed = ((problem.horizon / dt_cfl) * (1.0 - 1e-12)).ceil().max(1.0);
        if needed.is_nan() || needed > MAX_STEPS as f64 {
            return Err(HjError::TooManySteps {
                needed,
                limit: MAX_STEPS,
            });
        }
        let steps = needed as usize;
        let dt = problem.horizon / steps as f64;

        let mut report = SolveReport {
            steps: 0,
            dt,
            time: 0.0,
            stopped_early: false,
        };
        for step in 0..steps {
            match (settings.scheme, dim) {
                (UpwindScheme::FirstOrder, 2) => {
                    self.step::<FirstOrderStencil, 2>(&co, dt, settings.integrator)
                }
                (UpwindScheme::FirstOrder, _) => {
                    self.step::<FirstOrderStencil, 3>(&co, dt, settings.integrator)
                }
                (UpwindScheme::Eno2, 2) => {
                    self.step::<Eno2Stencil, 2>(&co, dt, settings.integrator)
                }
                (UpwindScheme::Eno2, _) => {
                    self.step::<Eno2Stencil, 3>(&co, dt, settings.integrator)
                }
                (UpwindScheme::Weno5, 2) => {
                    self.step::<Weno5Stencil, 2>(&co, dt, settings.integrator)
                }
                (UpwindScheme::Weno5, _) => {
                    self.step::<Weno5Stencil, 3>(&co, dt, settings.integrator)
                }
            }
            report.steps = step + 1;
            report.time = if step + 1 == steps {
                problem.horizon
            } else {
                (step + 1) as f64 * dt
            };
            if let Some(node) = self.first_non_finite() {
                return Err(HjError::NonFiniteValue {
                    node,
                    time: report.time,
                });
            }
            if let Some(es) = problem.early_stop
                && let Ok(v) = self.interpolate_current(es.state)
                && v <= es.threshold
            {
                report.stopped_early = step + 1 < steps;
                break;
            }
        }
        match (settings.scheme, dim) {
            (UpwindScheme::FirstOrder, 2) => {
                gradients::<FirstOrderStencil, 2>(&lay, &co, &self.value, &mut self.grads)
            }
            (UpwindScheme::FirstOrder, _) => {
                gradients::<FirstOrderStencil, 3>(&lay, &co, &self.value, &mut self.grads)
            }
            (UpwindScheme::Eno2, 2) => {
                gradients::<Eno2Stencil, 2>(&lay, &co, &self.value, &mut self.grads)
            }
            (UpwindScheme::Eno2, _) => {
                gradients::<Eno2Stencil, 3>(&lay, &co, &self.value, &mut self.grads)
            }
            (UpwindScheme::Weno5, 2) => {
                gradients::<Weno5Stencil, 2>(&lay, &co, &self.value, &mut self.grads)
            }
            (UpwindScheme::Weno5, _) => {
                gradients::<Weno5Stencil, 3>(&lay, &co, &self.value, &mut self.grads)
            }
        }
        self.problem = Some(*problem);
        self.settings = *settings;
        Ok(report)
    }

    fn coeffs(&self, p: &BrtProblem<V>) -> Coeffs {
        let mut a = [[0.0; 3]; 3];
        let mut drift = [0.0; 3];
        let mut b = [0.0; 3];
        let d = p.model.e + p.model.b * p.input.center();
        for r in 0..V::DIM {
            for c in 0..V::DIM {
                a[r][c] = p.model.a.get(r, c);
            }
            drift[r] = d[r];
            b[r] = p.model.b[r];
        }
        Coeffs {
            a,
            drift,
            b,
            u_r: p.input.radius(),
        }
    }

    /// One TVD-RK step of size dt, then V <- min(V, l) and the ghost cells.
    fn step<S: Stencil, const D: usize>(&mut self, co: &Coeffs, dt: f64, integ: TimeIntegrator) {
        let lay = self.lay;
        match integ {
            TimeIntegrator::Rk1 => {
                rhs::<S, D>(&lay, co, &self.value, &mut self.rate, &mut self.line);
                combine(&lay, &mut self.value, dt, &self.rate, Some(&self.target));
            }
            TimeIntegrator::Rk2 => {
                rhs::<S, D>(&lay, co, &self.value, &mut self.rate, &mut self.line);
                copy_interior(&lay, &self.value, &mut self.stage1);
                combine(&lay, &mut self.stage1, dt, &self.rate, None);
                lay.fill_ghosts(&mut self.stage1);
                rhs::<S, D>(&lay, co, &self.stage1, &mut self.rate, &mut self.line);
                // V <- 1/2 V + 1/2 (V1 + dt L(V1))
                combine(&lay, &mut self.stage1, dt, &self.rate, None);
                combine_avg(&lay, &mut self.value, 0.5, &self.stage1, Some(&self.target));
            }
            TimeIntegrator::Rk3 => {
                rhs::<S, D>(&lay, co, &self.value, &mut self.rate, &mut self.line);
                copy_interior(&lay, &self.value, &mut self.stage1);
                combine(&lay, &mut self.stage1, dt, &self.rate, None);
                lay.fill_ghosts(&mut self.stage1);
                rhs::<S, D>(&lay, co, &self.stage1, &mut self.rate, &mut self.line);
                // V2 = 3/4 V + 1/4 (V1 + dt L(V1))
                combine(&lay, &mut self.stage1, dt, &self.rate, None);
                copy_interior(&lay, &self.value, &mut self.stage2);
                combine_avg(&lay, &mut self.stage2, 0.75, &self.stage1, None);
                lay.fill_ghosts(&mut self.stage2);
                rhs::<S, D>(&lay, co, &self.stage2, &mut self.rate, &mut self.line);
                // V = 1/3 V + 2/3 (V2 + dt L(V2))
                combine(&lay, &mut self.stage2, dt, &self.rate, None);
                combine_avg(
                    &lay,
                    &mut self.value,
                    1.0 / 3.0,
                    &self.stage2,
                    Some(&self.target),
                );
            }
        }
        lay.fill_ghosts(&mut self.value);
    }

    fn first_non_finite(&self) -> Option<[usize; 3]> {
        let lay = self.lay;
        let mut found = None;
        lay.for_each_line(|start| {
            if found.is_some() {
                return;
            }
            let base = lay.pidx(start);
            let n = lay.n[lay.last()];
            if let Some(j) = self.value[base..base + n]
                .iter()
                .position(|v| !v.is_finite())
            {
                let mut i = start;
                i[lay.last()] = j;
                found = Some(i);
            }
        });
        found
    }

    /// Cell and weights of a point: per axis the lower node index and the fraction in [0, 1].
    fn locate(&self, x: V) -> Result<([usize; 3], [f64; 3]), QueryError> {
        if self.problem.is_none() {
            return Err(QueryError::NotSolved);
        }
        locate::<V>(&self.lay, x)
    }

    /// V(x) by multilinear interpolation.
    ///
    /// # Errors
    /// [`QueryError`] if not solved, non-finite or outside the box.
    pub fn interpolate_value(&self, x: V) -> Result<f64, QueryError> {
        if self.problem.is_none() {
            return Err(QueryError::NotSolved);
        }
        self.interpolate_current(x)
    }

    /// V(x) of the current value array (also during a solve).
    fn interpolate_current(&self, x: V) -> Result<f64, QueryError> {
        let (cell, t) = locate::<V>(&self.lay, x)?;
        let lay = &self.lay;
        let mut v = 0.0;
        for corner in 0..(1usize << V::DIM) {
            let mut w = 1.0;
            let mut i = cell;
            for a in 0..V::DIM {
                if corner & (1 << a) != 0 {
                    i[a] += 1;
                    w *= t[a];
                } else {
                    w *= 1.0 - t[a];
                }
            }
            v += w * self.value[lay.pidx(i)];
        }
        Ok(v)
    }

    /// V(x), grad V(x) and the bang-bang control of eq. (21) at `x`.
    ///
    /// # Errors
    /// [`QueryError`] if not solved, non-finite or outside the box.
    pub fn query(&self, x: V) -> Result<BrtQuery<V>, QueryError> {
        let (cell, t) = self.locate(x)?;
        let Some(p) = self.problem.as_ref() else {
            return Err(QueryError::NotSolved);
        };
        let lay = &self.lay;
        let mut v = 0.0;
        let mut g = V::ZERO;
        for corner in 0..(1usize << V::DIM) {
            let mut w = 1.0;
            let mut i = cell;
            for a in 0..V::DIM {
                if corner & (1 << a) != 0 {
                    i[a] += 1;
                    w *= t[a];
                } else {
                    w *= 1.0 - t[a];
                }
            }
            v += w * self.value[lay.pidx(i)];
            let u = lay.uidx(i);
            for a in 0..V::DIM {
                g[a] += w * self.grads[a][u];
            }
        }
        let control = bang_bang(p.model.b, g, p.input);
        let membership = if v <= 0.0 {
            TubeMembership::InTube
        } else {
            TubeMembership::NotInTube
        };
        Ok(BrtQuery {
            value: v,
            grad: g,
            control,
            membership,
        })
    }
}

/// Cell and weights of `x` in the grid `lay`: per axis the lower node index and the fraction.
fn locate<V: Vector>(lay: &Layout, x: V) -> Result<([usize; 3], [f64; 3]), QueryError> {
    if !x.is_finite() {
        return Err(QueryError::NonFinite);
    }
    let mut cell = [0usize; 3];
    let mut t = [0.0; 3];
    for a in 0..V::DIM {
        let n = lay.n[a];
        let span = (n - 1) as f64;
        let mut s = (x[a] - lay.lo[a]) / lay.dx[a];
        if lay.periodic[a] {
            s = s.rem_euclid(span);
        } else if !(-1e-9..=span + 1e-9).contains(&s) {
            let (lo, hi) = (lay.lo[a], lay.lo[a] + span * lay.dx[a]);
            return Err(QueryError::OutsideBox {
                axis: a,
                value: x[a],
                lo,
                hi,
            });
        }
        let s = s.clamp(0.0, span);
        let i = (s.floor() as usize).min(n - 2);
        cell[a] = i;
        t[a] = s - i as f64;
    }
    Ok((cell, t))
}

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

/// Interior of `src` into `dst` (padded arrays).
fn copy_interior(lay: &Layout, src: &[f64], dst: &mut [f64]) {
    let n = lay.n[lay.last()];
    lay.for_each_line(|start| {
        let b = lay.pidx(start);
        dst[b..b + n].copy_from_slice(&src[b..b + n]);
    });
}

/// dst <- dst + dt * rate on the interior (padded dst, unpadded rate), then min with `target` if
/// given.
fn combine(lay: &Layout, dst: &mut [f64], dt: f64, rate: &[f64], target: Option<&[f64]>) {
    let n = lay.n[lay.last()];
    lay.for_each_line(|start| {
        let b = lay.pidx(start);
        let u = lay.uidx(start);
        let d = &mut dst[b..b + n];
        let r = &rate[u..u + n];
        match target {
            Some(l) => {
                let l = &l[u..u + n];
                for j in 0..n {
                    d[j] = (d[j] + dt * r[j]).min(l[j]);
                }
            }
            None => {
                for j in 0..n {
                    d[j] += dt * r[j];
                }
            }
        }
    });
}

/// dst <- w dst + (1 - w) other on the interior, then min with `target` if given.
fn combine_avg(lay: &Layout, dst: &mut [f64], w: f64, other: &[f64], target: Option<&[f64]>) {
    let n = lay.n[lay.last()];
    lay.for_each_line(|start| {
        let b = lay.pidx(start);
        let u = lay.uidx(start);
        let d = &mut dst[b..b + n];
        let o = &other[b..b + n];
        match target {
            Some(l) => {
                let l = &l[u..u + n];
                for j in 0..n {
                    d[j] = (w * d[j] + (1.0 - w) * o[j]).min(l[j]);
                }
            }
            None => {
                for j in 0..n {
                    d[j] = w * d[j] + (1.0 - w) * o[j];
                }
            }
        }
    });
}

#[cfg(test)]
mod tests;
