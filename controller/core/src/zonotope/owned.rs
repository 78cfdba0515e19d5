//! [`Zonotope`], the owned zonotope with at most `P` generators inline (a `heapless::Vec`): the
//! set operations of the FRT (affine maps, Minkowski sums with an input box) and the queries
//! through its view.

use super::{MAX_DIM, Projection, ZonoRef, ZonotopeError};
use crate::{InputBox, Vector};
use heapless::Vec as HVec;

/// A zonotope with at most `P` generators, stored inline.
///
/// ```
/// use glam::DVec2;
/// use zonoreach_core::zonotope::Zonotope;
///
/// // The box [-1, 1] x [-0.5, 0.5] (two generators), room for four.
/// let mut z = Zonotope::<DVec2, 4>::from_box(DVec2::new(-1.0, -0.5), DVec2::new(1.0, 0.5))?;
/// assert_eq!(z.generators().len(), 2);
/// assert_eq!(z.signed_distance(DVec2::new(3.0, 0.0))?, 2.0);
/// assert_eq!(z.signed_distance(DVec2::ZERO)?, -0.5);
/// // Minkowski sum with the segment from -(1, 1) to (1, 1): a hexagon.
/// z.push_generators(&[DVec2::new(1.0, 1.0)])?;
/// assert_eq!(z.interval_hull(), (DVec2::new(-2.0, -1.5), DVec2::new(2.0, 1.5)));
/// assert_eq!(z.support(DVec2::X), 2.0);
/// assert!(z.contains(DVec2::new(1.9, 1.4))?);
/// assert!(!z.contains(DVec2::new(1.9, -1.4))?);
/// // The capacity is a compile-time bound: a fifth generator is an error, not a reallocation.
/// assert!(z.push_generators(&[DVec2::X, DVec2::Y]).is_err());
/// # Ok::<(), zonoreach_core::zonotope::ZonotopeError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Zonotope<V: Vector, const P: usize> {
    pub(super) center: V,
    pub(super) generators: HVec<V, P>,
}

impl<V: Vector, const P: usize> Zonotope<V, P> {
    /// The origin, no generators.
    #[must_use]
    pub fn origin() -> Self {
        Self {
            center: V::ZERO,
            generators: HVec::new(),
        }
    }

    /// Moves the zonotope by `by`.
    pub fn translate(&mut self, by: V) {
        self.center += by;
    }

    /// The single point `center` (no generators).
    ///
    /// # Errors
    /// [`ZonotopeError::NonFinite`] if the centre is not finite.
    pub fn point(center: V) -> Result<Self, ZonotopeError> {
        if !center.is_finite() {
            return Err(ZonotopeError::NonFinite {
                what: "zonotope centre",
            });
        }
        Ok(Self {
            center,
            generators: HVec::new(),
        })
    }

    /// The zonotope with `center` and `generators`.
    ///
    /// # Errors
    /// [`ZonotopeError::Capacity`] if there are more than `P` generators,
    /// [`ZonotopeError::NonFinite`] for a non-finite centre or generator.
    pub fn new(center: V, generators: &[V]) -> Result<Self, ZonotopeError> {
        let mut z = Self::point(center)?;
        z.push_generators(generators)?;
        Ok(z)
    }

    /// The axis-aligned box [lo, hi] (one generator per axis of non-zero width).
    ///
    /// # Errors
    /// [`ZonotopeError::InvertedBox`] or [`ZonotopeError::NonFinite`]; capacity if `P < n`.
    pub fn from_box(lo: V, hi: V) -> Result<Self, ZonotopeError> {
        let mut z = Self::point(V::ZERO)?;
        z.add_box(lo, hi)?;
        Ok(z)
    }

    /// Centre c.
    #[must_use]
    pub fn center(&self) -> V {
        self.center
    }

    /// The generators.
    #[must_use]
    pub fn generators(&self) -> &[V] {
        &self.generators
    }

    /// A borrowed view for the read-only operations.
    #[must_use]
    pub fn as_ref(&self) -> ZonoRef<'_, V> {
        ZonoRef {
            center: self.center,
            generators: &self.generators,
        }
    }

    /// The compiled generator capacity `P`.
    #[must_use]
    pub const fn capacity(&self) -> usize {
        P
    }

    /// Appends generators; all or nothing.
    ///
    /// # Errors
    /// [`ZonotopeError::Capacity`] or [`ZonotopeError::NonFinite`], leaving `self` unchanged.
    pub fn push_generators(&mut self, gens: &[V]) -> Result<(), ZonotopeError> {
        let needed = self.generators.len() + gens.len();
        if needed > P {
            return Err(ZonotopeError::Capacity {
                capacity: P,
                needed,
            });
        }
        if gens.iter().any(|g| !g.is_finite()) {
            return Err(ZonotopeError::NonFinite {
                what: "zonotope generator",
            });
        }
        for &g in gens {
            // Cannot fail: capacity checked above.
            let _ = self.generators.push(g);
        }
        Ok(())
    }

    /// The affine map M Z + b, in place.
    pub fn affine_map(&mut self, m: V::Matrix, b: V) {
        self.center = m * self.center + b;
        for g in self.generators.iter_mut() {
            *g = m * *g;
        }
    }

    /// The Minkowski sum Z + other, in place; all or nothing.
    ///
    /// # Errors
    /// [`ZonotopeError::Capacity`] if the generators do not fit.
    pub fn minkowski_sum(&mut self, other: ZonoRef<'_, V>) -> Result<(), ZonotopeError> {
        if !other.center.is_finite() {
            return Err(ZonotopeError::NonFinite {
                what: "zonotope centre",
            });
        }
        self.push_generators(other.generators)?;
        self.center += other.center;
        Ok(())
    }

    /// The Minkowski sum Z + b U with the input box U (the B_d U term of eq. 17): the centre
    /// moves by b * centre(U) and b * radius(U) becomes a generator.
    ///
    /// # Errors
    /// [`ZonotopeError::Capacity`] if full, [`ZonotopeError::NonFinite`] if b is not finite.
    pub fn add_input_box(&mut self, b: V, u: InputBox) -> Result<(), ZonotopeError> {
        if !b.is_finite() {
            return Err(ZonotopeError::NonFinite {
                what: "input matrix B",
            });
        }
        self.push_generators(&[b * u.radius()])?;
        self.center += b * u.center();
        Ok(())
    }

    /// The Minkowski sum Z + [lo, hi] with an axis-aligned box in state space (one generator per
    /// axis of non-zero width); all or nothing.
    ///
    /// # Errors
    /// [`ZonotopeError::InvertedBox`], [`ZonotopeError::NonFinite`] or [`ZonotopeError::Capacity`].
    pub fn add_box(&mut self, lo: V, hi: V) -> Result<(), ZonotopeError> {
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(ZonotopeError::NonFinite { what: "box bound" });
        }
        let mut gens = [V::ZERO; MAX_DIM];
        let mut k = 0;
        for axis in 0..V::DIM {
            if lo[axis] > hi[axis] {
                return Err(ZonotopeError::InvertedBox {
                    axis,
                    lo: lo[axis],
                    hi: hi[axis],
                });
            }
            let r = 0.5 * (hi[axis] - lo[axis]);
            if r > 0.0 {
                gens[k] = V::unit(axis) * r;
                k += 1;
            }
        }
        self.push_generators(&gens[..k])?;
        self.center += (lo + hi) * 0.5;
        Ok(())
    }
}

impl<V: Vector, const P: usize> Zonotope<V, P> {
    /// As [`ZonoRef::interval_hull`].
    #[must_use]
    pub fn interval_hull(&self) -> (V, V) {
        self.as_ref().interval_hull()
    }

    /// As [`ZonoRef::support`].
    #[must_use]
    pub fn support(&self, d: V) -> f64 {
        self.as_ref().support(d)
    }

    /// As [`ZonoRef::support_point`].
    #[must_use]
    pub fn support_point(&self, d: V) -> V {
        self.as_ref().support_point(d)
    }

    /// Projection of `y` onto Z with its coefficients alpha (one per generator).
    ///
    /// # Errors
    /// [`ZonotopeError::NonFinite`] if `y` is not finite.
    pub fn project(&self, y: V) -> Result<(Projection<V>, HVec<f64, P>), ZonotopeError> {
        let mut alpha: HVec<f64, P> = HVec::new();
        for _ in 0..self.generators.len() {
            let _ = alpha.push(0.0);
        }
        let pr = self.as_ref().project_into(y, &mut alpha, None)?;
        Ok((pr, alpha))
    }

    /// Whether `y` lies in Z; see [`ZonoRef::contains`].
    ///
    /// # Errors
    /// [`ZonotopeError::NonFinite`] if `y` is not finite.
    pub fn contains(&self, y: V) -> Result<bool, ZonotopeError> {
        self.as_ref().contains(y)
    }

    /// Signed distance; see [`ZonoRef::signed_distance`].
    ///
    /// # Errors
    /// [`ZonotopeError::NonFinite`] if `y` is not finite.
    pub fn signed_distance(&self, y: V) -> Result<f64, ZonotopeError> {
        self.as_ref().signed_distance(y)
    }
}
