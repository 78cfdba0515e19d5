//! Time integration: one TVD Runge–Kutta step (order 1, 2 or 3, Shu–Osher form) of dV/dtau,
//! then the tube's projection V <- min(V, l) of eq. (7) and the ghost cells.

use super::grid::Layout;
use super::kernel::{Coeffs, rhs};
use super::real::Real;
use super::stencil::Stencil;
use super::{GridBuffer, HjSolver, TimeIntegrator};
use crate::Vector;

impl<V: Vector, Buf: GridBuffer<T>, T: Real> HjSolver<V, Buf, T> {
    /// One TVD-RK step of size dt, then V <- min(V, l) and the ghost cells.
    pub(super) fn step<S: Stencil, const D: usize>(
        &mut self,
        co: &Coeffs,
        dt: T,
        integ: TimeIntegrator,
    ) {
        let lay = self.lay;
        let c = T::from_f64;
        match integ {
            TimeIntegrator::Rk1 => {
                rhs::<S, D, T>(&lay, co, &self.value, &mut self.rate, &mut self.line);
                combine(&lay, &mut self.value, dt, &self.rate, Some(&self.target));
            }
            TimeIntegrator::Rk2 => {
                rhs::<S, D, T>(&lay, co, &self.value, &mut self.rate, &mut self.line);
                copy_interior(&lay, &self.value, &mut self.stage1);
                combine(&lay, &mut self.stage1, dt, &self.rate, None);
                lay.fill_ghosts(&mut self.stage1);
                rhs::<S, D, T>(&lay, co, &self.stage1, &mut self.rate, &mut self.line);
                // V <- 1/2 V + 1/2 (V1 + dt L(V1))
                combine(&lay, &mut self.stage1, dt, &self.rate, None);
                combine_avg(
                    &lay,
                    &mut self.value,
                    c(0.5),
                    &self.stage1,
                    Some(&self.target),
                );
            }
            TimeIntegrator::Rk3 => {
                rhs::<S, D, T>(&lay, co, &self.value, &mut self.rate, &mut self.line);
                copy_interior(&lay, &self.value, &mut self.stage1);
                combine(&lay, &mut self.stage1, dt, &self.rate, None);
                lay.fill_ghosts(&mut self.stage1);
                rhs::<S, D, T>(&lay, co, &self.stage1, &mut self.rate, &mut self.line);
                // V2 = 3/4 V + 1/4 (V1 + dt L(V1))
                combine(&lay, &mut self.stage1, dt, &self.rate, None);
                copy_interior(&lay, &self.value, &mut self.stage2);
                combine_avg(&lay, &mut self.stage2, c(0.75), &self.stage1, None);
                lay.fill_ghosts(&mut self.stage2);
                rhs::<S, D, T>(&lay, co, &self.stage2, &mut self.rate, &mut self.line);
                // V = 1/3 V + 2/3 (V2 + dt L(V2))
                combine(&lay, &mut self.stage2, dt, &self.rate, None);
                combine_avg(
                    &lay,
                    &mut self.value,
                    c(1.0 / 3.0),
                    &self.stage2,
                    Some(&self.target),
                );
            }
        }
        lay.fill_ghosts(&mut self.value);
    }
}

/// Interior of `src` into `dst` (padded arrays).
pub(super) fn copy_interior<T: Real>(lay: &Layout, src: &[T], dst: &mut [T]) {
    let n = lay.n[lay.last()];
    lay.for_each_line(|start| {
        let b = lay.pidx(start);
        dst[b..b + n].copy_from_slice(&src[b..b + n]);
    });
}

/// dst <- dst + dt * rate on the interior (padded dst, unpadded rate), then min with `target` if
/// given.
pub(super) fn combine<T: Real>(
    lay: &Layout,
    dst: &mut [T],
    dt: T,
    rate: &[T],
    target: Option<&[T]>,
) {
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
pub(super) fn combine_avg<T: Real>(
    lay: &Layout,
    dst: &mut [T],
    w: T,
    other: &[T],
    target: Option<&[T]>,
) {
    let n = lay.n[lay.last()];
    let one_minus_w = T::from_f64(1.0) - w;
    lay.for_each_line(|start| {
        let b = lay.pidx(start);
        let u = lay.uidx(start);
        let d = &mut dst[b..b + n];
        let o = &other[b..b + n];
        match target {
            Some(l) => {
                let l = &l[u..u + n];
                for j in 0..n {
                    d[j] = (w * d[j] + one_minus_w * o[j]).min(l[j]);
                }
            }
            None => {
                for j in 0..n {
                    d[j] = w * d[j] + one_minus_w * o[j];
                }
            }
        }
    });
}
