//! Order reduction (Girard 2005, Combastel 2003: keep the top n (o - 1) generators under the
//! method's ranking and box the rest, so the result contains the original) and compaction
//! (zero and parallel generators merged).

use super::view::sign;
use super::{ReductionMethod, Zonotope, ZonotopeError};
use crate::Vector;
use heapless::Vec as HVec;

impl<V: Vector, const P: usize> Zonotope<V, P> {
    /// Removes zero generators and merges parallel ones (g and t g become (1 + |t|) g, which
    /// describes the same set), in place. Two generators count as parallel when the sine of
    /// their angle is below `tol`.
    pub fn compact(&mut self, tol: f64) {
        let mut out: HVec<V, P> = HVec::new();
        for &g in self.generators.iter() {
            let gl = g.length();
            if gl == 0.0 {
                continue;
            }
            let mut merged = false;
            for h in out.iter_mut() {
                let t = h.dot(g) / h.dot(*h);
                // Residual of g orthogonal to h: |g| sin(angle).
                if (g - *h * t).length() <= tol * gl {
                    *h += g * sign(t);
                    merged = true;
                    break;
                }
            }
            if !merged {
                // Cannot fail: `out` never holds more than `self.generators`.
                let _ = out.push(g);
            }
        }
        self.generators = out;
    }

    /// Order reduction to at most `order * n` generators with `method` (see [`ReductionMethod`]):
    /// keeps the n (order - 1) highest-ranked generators and replaces the rest by their interval
    /// hull. Does nothing if the zonotope already has at most `order * n` generators. The result
    /// contains the original.
    ///
    /// # Errors
    /// [`ZonotopeError::InvalidOrder`] if `order` is 0.
    pub fn reduce(&mut self, method: ReductionMethod, order: usize) -> Result<(), ZonotopeError> {
        if order == 0 {
            return Err(ZonotopeError::InvalidOrder { order });
        }
        let n = V::DIM;
        if self.generators.len() <= order * n {
            return Ok(());
        }
        let key = |g: &V| match method {
            ReductionMethod::Girard => g.norm_l1() - g.norm_linf(),
            ReductionMethod::Combastel => g.length(),
        };
        // Descending by rank; in-place, no allocation, deterministic.
        self.generators
            .sort_unstable_by(|a, b| key(b).total_cmp(&key(a)));
        let keep = n * (order - 1);
        let mut radius = V::ZERO;
        for &g in &self.generators[keep..] {
            radius += g.abs();
        }
        self.generators.truncate(keep);
        for axis in 0..n {
            if radius[axis] > 0.0 {
                // Cannot fail: keep + n <= order * n < previous length <= P.
                let _ = self.generators.push(V::unit(axis) * radius[axis]);
            }
        }
        Ok(())
    }
}
