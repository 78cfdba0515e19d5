//! The observed transitions the fits are made from ([`TransitionWindow`], a ring buffer of
//! fixed capacity).

use super::IdentifyError;
use crate::Vector;

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Transition<V> {
    pub(super) x: V,
    pub(super) u: f64,
    pub(super) next: V,
}

/// The last `W` transitions (x_k, u_k, x_{k+1}) the controller observed, a ring buffer of fixed
/// capacity: pushing to a full window drops the oldest.
#[derive(Debug, Clone)]
pub struct TransitionWindow<V: Vector, const W: usize> {
    buf: [Transition<V>; W],
    /// Index of the next slot written.
    head: usize,
    len: usize,
}

impl<V: Vector, const W: usize> Default for TransitionWindow<V, W> {
    fn default() -> Self {
        Self::new()
    }
}

impl<V: Vector, const W: usize> TransitionWindow<V, W> {
    /// An empty window.
    #[must_use]
    pub fn new() -> Self {
        Self {
            buf: [Transition {
                x: V::ZERO,
                u: 0.0,
                next: V::ZERO,
            }; W],
            head: 0,
            len: 0,
        }
    }

    /// Adds the transition from `x` under `u` to `next`; a non-finite one is refused (and not
    /// stored).
    ///
    /// # Errors
    /// [`IdentifyError::NonFinite`].
    pub fn push(&mut self, x: V, u: f64, next: V) -> Result<(), IdentifyError> {
        if !(x.is_finite() && u.is_finite() && next.is_finite()) {
            return Err(IdentifyError::NonFinite);
        }
        if W == 0 {
            return Ok(());
        }
        self.buf[self.head] = Transition { x, u, next };
        self.head = (self.head + 1) % W;
        self.len = (self.len + 1).min(W);
        Ok(())
    }

    /// Transitions held.
    #[must_use]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether none is held.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Forgets every transition.
    pub fn clear(&mut self) {
        self.len = 0;
        self.head = 0;
    }

    /// The transition of age `age` (0: the newest).
    pub(super) fn get(&self, age: usize) -> Transition<V> {
        self.buf[(self.head + W - 1 - age) % W]
    }
}
