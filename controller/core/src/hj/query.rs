//! Queries of a solved BRT: V by multilinear interpolation of the node values, grad V by
//! multilinear interpolation of the stored node gradients, and eq. (21)'s command.

use super::grid;
use super::real::Real;
use super::{BrtQuery, GridBuffer, HjSolver, QueryError, TubeMembership, bang_bang};
use crate::Vector;

impl<V: Vector, Buf: GridBuffer<T>, T: Real> HjSolver<V, Buf, T> {
    /// Cell and weights of a point: per axis the lower node index and the fraction in [0, 1].
    fn locate(&self, x: V) -> Result<([usize; 3], [f64; 3]), QueryError> {
        if self.problem.is_none() {
            return Err(QueryError::NotSolved);
        }
        grid::locate::<V>(&self.lay, x)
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
    pub(super) fn interpolate_current(&self, x: V) -> Result<f64, QueryError> {
        let (cell, t) = grid::locate::<V>(&self.lay, x)?;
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
            v += w * self.value[lay.pidx(i)].to_f64();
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
            v += w * self.value[lay.pidx(i)].to_f64();
            let u = lay.uidx(i);
            for a in 0..V::DIM {
                g[a] += w * self.grads[a][u].to_f64();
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
