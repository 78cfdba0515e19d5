//! Observability of a linear model by a sensor: the rank of [C; C A; ...; C A^(n-1)]
//! (Kalman's rank test), which says whether the outputs determine the state.

use super::Sensor;
use crate::zonotope::MAX_DIM;
use crate::{Matrix, Vector};

/// The rank of the observability matrix of `a` (continuous or discrete: the same subspace)
/// seen through `sensor`: n when the outputs determine the whole state; less, and the
/// directions the outputs never see are unobservable. Rows are counted independent above a
/// relative tolerance of 1e-9 of the largest row.
///
/// ```
/// use glam::{DMat2, DVec2};
/// use zonoreach_core::estimate::{Sensor, observability_rank};
///
/// // The double integrator: x0' = x1, x1' = u.
/// let a = DMat2::from_cols(DVec2::ZERO, DVec2::new(1.0, 0.0));
/// let position = Sensor::<DVec2>::components(&[0], &[0.01])?;
/// let velocity = Sensor::<DVec2>::components(&[1], &[0.01])?;
/// assert_eq!(observability_rank(&a, &position), 2);
/// assert_eq!(observability_rank(&a, &velocity), 1); // the position never shows
/// # Ok::<(), zonoreach_core::estimate::EstimateError>(())
/// ```
#[must_use]
pub fn observability_rank<V: Vector>(a: &V::Matrix, sensor: &Sensor<V>) -> usize {
    let n = V::DIM;
    // The rows c_iᵀ A^k, k < n: (A^k)ᵀ c_i as vectors.
    let at = a.transpose();
    let mut rows = [V::ZERO; MAX_DIM * MAX_DIM];
    let mut count = 0;
    for &c in sensor.rows() {
        let mut r = c;
        for _ in 0..n {
            rows[count] = r;
            count += 1;
            r = at * r;
        }
    }
    rank(&mut rows[..count])
}

/// The rank of `rows` by Gram–Schmidt elimination (in place), with the relative tolerance of
/// [`observability_rank`].
fn rank<V: Vector>(rows: &mut [V]) -> usize {
    let scale = rows.iter().fold(0.0f64, |m, r| m.max(r.length()));
    if scale == 0.0 {
        return 0;
    }
    let mut basis = [V::ZERO; MAX_DIM];
    let mut r = 0;
    for row in rows.iter() {
        let mut v = *row;
        for b in &basis[..r] {
            v -= *b * v.dot(*b);
        }
        let len = v.length();
        if len > 1e-9 * scale && r < V::DIM {
            basis[r] = v / len;
            r += 1;
        }
    }
    r
}
