//! The exact reach value of the discretised linear model, from the zonotopes themselves
//! (NOTES.md): under zero-order hold with box inputs and a ball target of radius r at c,
//!
//! ```text
//! V(x) = min over 0 <= j <= k of ( dist(c, FRS_j(x)) - r ),
//! ```
//!
//! the value of eq. (6) restricted to piecewise-constant inputs on the sampling grid, where
//! FRS_j(x) is the zonotope reached from x in j steps (FRS_0(x) = {x}). Only the centre of FRS_j
//! depends on x. This is the reference the grid solver is tested against (as dt -> 0 it
//! converges to the continuous-time value the grid approximates).

use crate::discretize::DiscreteModel;
use crate::frt::{ForwardTube, FrtError, IntermediateTarget};
use zonoreach_shared::{InputBox, Vector};

/// Evaluates the exact value with a forward tube of capacity `K` steps, reusing its buffers.
#[derive(Debug, Clone)]
pub struct ExactValue<V: Vector, const K: usize> {
    tube: ForwardTube<V, K>,
    it: IntermediateTarget<V, K>,
}

impl<V: Vector, const K: usize> Default for ExactValue<V, K> {
    fn default() -> Self {
        Self::new()
    }
}

impl<V: Vector, const K: usize> ExactValue<V, K> {
    /// Buffers for horizons up to `K`.
    #[must_use]
    pub fn new() -> Self {
        Self {
            tube: ForwardTube::new(),
            it: IntermediateTarget::new(),
        }
    }

    /// min over 0 <= j <= k of dist(center, FRS_j(x)) - radius, and the j that attains it (the
    /// earliest on ties; 0 means x itself).
    ///
    /// # Errors
    /// As [`ForwardTube::compute`] and [`ForwardTube::intermediate_target`].
    pub fn value(
        &mut self,
        model: &DiscreteModel<V>,
        input: InputBox,
        k: usize,
        x: V,
        center: V,
        radius: f64,
    ) -> Result<(f64, usize), FrtError> {
        let d0 = (x - center).length();
        if d0 == 0.0 {
            return Ok((-radius, 0));
        }
        self.tube.compute(model, x, input, k)?;
        self.tube.intermediate_target(center, &mut self.it)?;
        if self.it.distance < d0 {
            Ok((self.it.distance - radius, self.it.step))
        } else {
            Ok((d0 - radius, 0))
        }
    }
}
