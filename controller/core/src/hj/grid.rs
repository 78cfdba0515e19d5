//! The grid: index geometry of the padded arrays (three ghost cells per side), the boundary
//! (extrapolation away from zero, or wrapping on periodic axes), the one traversal of the grid
//! (lines along the contiguous last axis, [`Layout::for_each_line`]) and the location of a
//! point in it.

use super::real::Real;
use super::{GHOST, QueryError};
use crate::Vector;
#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;

/// Index geometry of the padded arrays (Copy, shared by the kernels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Layout {
    pub(super) dim: usize,
    pub(super) n: [usize; 3],
    pub(super) pad: [usize; 3],
    pub(super) stride: [usize; 3],
    pub(super) lo: [f64; 3],
    pub(super) dx: [f64; 3],
    pub(super) periodic: [bool; 3],
    /// The kernel's lines: the nodes along the last axis rounded up to a whole number of
    /// `lanes` (one 64-byte vector of the real type), so that every inner loop runs whole
    /// vectors, never a scalar remainder (see `kernel`).
    pub(super) line: usize,
    /// Values per 64-byte vector: 8 (f64) or 16 (f32).
    pub(super) lanes: usize,
}

impl Layout {
    /// The layout of an `n` grid in `dim` dimensions, for a real type of `lanes` values per
    /// 64 bytes.
    pub(super) fn new(dim: usize, n: [usize; 3], lanes: usize) -> Self {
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
            line: n[dim - 1].div_ceil(lanes) * lanes,
            lanes,
        }
    }

    /// The padded grid's values, without the slack.
    pub(super) fn grid_len(&self) -> usize {
        (self.n[0] + 2 * self.pad[0]) * self.stride[0]
    }

    /// A padded array's length: the padded grid and then two vectors of slack, which the
    /// kernel's whole-vector lines read past the last node (the values it computes from them
    /// are never used; the solver keeps the slack at 0 so they are ordinary numbers).
    pub(super) fn padded_len(&self) -> usize {
        self.grid_len() + 2 * self.lanes
    }

    pub(super) fn nodes(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    /// Padded index of node i.
    #[inline]
    pub(super) fn pidx(&self, i: [usize; 3]) -> usize {
        (i[0] + self.pad[0]) * self.stride[0]
            + (i[1] + self.pad[1]) * self.stride[1]
            + (i[2] + self.pad[2]) * self.stride[2]
    }

    /// Unpadded (C-order) index of node i.
    #[inline]
    pub(super) fn uidx(&self, i: [usize; 3]) -> usize {
        (i[0] * self.n[1] + i[1]) * self.n[2] + i[2]
    }

    /// The contiguous axis (lines run along it).
    pub(super) fn last(&self) -> usize {
        self.dim - 1
    }

    /// Calls `f(start_node)` for every line along the last axis (start node has last index 0).
    #[inline(always)]
    pub(super) fn for_each_line(&self, mut f: impl FnMut([usize; 3])) {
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
    pub(super) fn fill_ghosts<T: Real>(&self, v: &mut [T]) {
        let (zero, one) = (T::ZERO, T::from_f64(1.0));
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
                        let g0 = (e0 - v[first + s]).abs() * if e0 < zero { -one } else { one };
                        let e1 = v[last];
                        let g1 = (e1 - v[last - s]).abs() * if e1 < zero { -one } else { one };
                        for k in 1..=GHOST {
                            let k_t = T::from_f64(k as f64);
                            v[first - k * s] = e0 + k_t * g0;
                            v[last + k * s] = e1 + k_t * g1;
                        }
                    }
                }
            }
        }
    }
}

/// Cell and weights of `x` in the grid `lay`: per axis the lower node index and the fraction.
#[inline]
pub(super) fn locate<V: Vector>(lay: &Layout, x: V) -> Result<([usize; 3], [f64; 3]), QueryError> {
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
