//! Fixed-capacity zonotopes (eq. 11): Z = { c + sum_i alpha_i g_i | alpha_i in [-1, 1] }.
//!
//! [`Zonotope`] owns its generators in a `heapless::Vec` whose capacity `P` is a const generic;
//! [`ZonoRef`] is a borrowed view (a centre and a slice of generators), which is how the forward
//! tube exposes its reachable sets without copying their shared generators. Nothing here
//! allocates, and exceeding a capacity is a [`ZonotopeError::Capacity`], never a panic or a
//! truncation.
//!
//! # Projection
//! The Euclidean projection of a point onto a zonotope is computed by the
//! Gilbert–Johnson–Keerthi (GJK) distance algorithm (Gilbert, Johnson and Keerthi, "A fast
//! procedure for computing the distance between complex objects in three-dimensional space",
//! IEEE J. Robotics and Automation 4(2), 1988), which only needs the support point of the
//! zonotope, O(p n). The closest point is a convex combination of at most n + 1 vertices; each
//! vertex is c + sum_i s_i g_i for a sign pattern s, so the convex combination of the sign
//! patterns is a coefficient vector alpha in [-1, 1]^p that reproduces the closest point. For the
//! forward tube these coefficients are the admissible input sequence
//! (controller/core/DERIVATIONS.md, section 2). On polytopes GJK terminates finitely; a cap on
//! the iterations is reported in [`Projection::converged`].

use core::fmt;

mod depth;
mod gjk;
mod owned;
mod reduce;
mod view;

pub use owned::Zonotope;
pub use view::ZonoRef;

/// The largest state dimension the zonotope code supports (the GJK simplex holds n + 1 points).
pub const MAX_DIM: usize = 4;

/// Upper bound on GJK iterations; reaching it is reported, not an error.
pub(super) const GJK_MAX_ITERATIONS: usize = 256;

/// Relative tolerance of GJK's termination test ||v||^2 - v.w <= TOL ||v||^2.
pub(super) const GJK_REL_TOL: f64 = 1e-13;

/// Absolute floor of GJK's termination test, relative to the squared extent of the problem.
pub(super) const GJK_ABS_TOL: f64 = 1e-15;

/// Relative size (to the zonotope's extent) below which a distance counts as zero.
pub(super) const CONTAINMENT_REL_TOL: f64 = 1e-11;

/// Why a zonotope operation failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ZonotopeError {
    /// The result would need more generators than the compiled capacity.
    Capacity {
        /// The compiled capacity (the const generic `P`, or the length of a caller's buffer).
        capacity: usize,
        /// How many generators the operation needed.
        needed: usize,
    },
    /// A centre, generator, point or box bound is NaN or infinite.
    NonFinite {
        /// Which value.
        what: &'static str,
    },
    /// A reduction order below 1.
    InvalidOrder {
        /// The order given.
        order: usize,
    },
    /// A state-space box with lo > hi in some component.
    InvertedBox {
        /// The component.
        axis: usize,
        /// Its lower bound.
        lo: f64,
        /// Its upper bound.
        hi: f64,
    },
}

impl fmt::Display for ZonotopeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Capacity { capacity, needed } => write!(
                f,
                "zonotope needs {needed} generators but its capacity is {capacity}; \
                 reduce the order first or compile with a larger capacity"
            ),
            Self::NonFinite { what } => write!(f, "{what} is not finite (NaN or infinite)"),
            Self::InvalidOrder { order } => {
                write!(
                    f,
                    "reduction order {order} is invalid; it must be at least 1"
                )
            }
            Self::InvertedBox { axis, lo, hi } => write!(
                f,
                "box component {axis} is inverted (lo = {lo:?} > hi = {hi:?}); give lo <= hi"
            ),
        }
    }
}

impl core::error::Error for ZonotopeError {}

/// Order-reduction methods. Both keep the generators that matter most and replace the rest by
/// their interval hull (a box, n axis-aligned generators), so the result always contains the
/// original zonotope.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ReductionMethod {
    /// A. Girard, "Reachability of uncertain linear systems using zonotopes", HSCC 2005:
    /// generators ranked by ||g||_1 - ||g||_inf (how far they are from axis-aligned; an
    /// axis-aligned generator loses nothing when boxed).
    Girard,
    /// C. Combastel, "A state bounding observer based on zonotopes", ECC 2003: generators ranked
    /// by their Euclidean length ||g||_2.
    Combastel,
}

/// The result of projecting a point y onto a zonotope.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection<V> {
    /// The closest point of the zonotope, c + G alpha for the returned coefficients.
    pub point: V,
    /// Euclidean distance ||point - y|| (0 when y is inside).
    pub distance: f64,
    /// Whether y lies in the zonotope (distance below the containment tolerance).
    pub inside: bool,
    /// GJK iterations taken.
    pub iterations: usize,
    /// False if GJK stopped at its iteration cap; `point` is then still a point of the zonotope
    /// and `distance` an upper bound.
    pub converged: bool,
    /// The final search direction y - point scaled to unit length, or zero when inside; a good
    /// warm start for the projection of a nearby problem.
    pub direction: V,
}

/// A finished GJK distance query ([`ZonoRef::distance_query`]); the coefficients of the closest
/// point follow from it with [`ZonoRef::coefficients`].
#[derive(Debug, Clone, Copy)]
pub struct DistanceQuery<V> {
    simplex: gjk::Simplex<V>,
    /// Distance from the query point to the zonotope (0 inside).
    pub distance: f64,
    /// Whether the query point is inside (distance below 1e-11 of the problem's scale).
    pub inside: bool,
    /// GJK iterations taken.
    pub iterations: usize,
    /// False if GJK stopped at its iteration cap.
    pub converged: bool,
    /// Unit direction from the closest point to the query point (zero inside).
    pub direction: V,
}

#[cfg(test)]
mod tests;
