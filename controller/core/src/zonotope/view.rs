//! [`ZonoRef`], the borrowed view (a centre and a slice of generators): how the forward tube
//! exposes its reachable sets without copying their shared generators; support functions and
//! the interval hull.

use crate::Vector;

/// A borrowed zonotope: centre and a slice of generators.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZonoRef<'a, V> {
    /// Centre c.
    pub center: V,
    /// Generators g_1..g_p.
    pub generators: &'a [V],
}

#[inline]
pub(super) fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl<'a, V: Vector> ZonoRef<'a, V> {
    /// A view of centre `center` with `generators`.
    #[must_use]
    pub fn new(center: V, generators: &'a [V]) -> Self {
        Self { center, generators }
    }

    /// Number of generators p.
    #[must_use]
    pub fn len(&self) -> usize {
        self.generators.len()
    }

    /// Whether there are no generators (the zonotope is the single point c).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.generators.is_empty()
    }

    /// The interval hull [c - sum |g_i|, c + sum |g_i|] as (lo, hi).
    #[must_use]
    pub fn interval_hull(&self) -> (V, V) {
        let mut r = V::ZERO;
        for &g in self.generators {
            r += g.abs();
        }
        (self.center - r, self.center + r)
    }

    /// The support function h(d) = max over z in Z of d.z = d.c + sum |d.g_i|.
    #[inline]
    #[must_use]
    pub fn support(&self, d: V) -> f64 {
        let mut h = d.dot(self.center);
        for &g in self.generators {
            h += d.dot(g).abs();
        }
        h
    }

    /// A support point: a maximiser of d.z over Z, c + sum sign(d.g_i) g_i (generators with
    /// d.g_i = 0 get coefficient 0).
    #[inline]
    #[must_use]
    pub fn support_point(&self, d: V) -> V {
        let mut p = self.center;
        for &g in self.generators {
            let s = d.dot(g);
            if s > 0.0 {
                p += g;
            } else if s < 0.0 {
                p -= g;
            }
        }
        p
    }

    /// c + G alpha.
    ///
    /// # Panics
    /// If `alpha` is shorter than the number of generators.
    #[must_use]
    pub fn point_at(&self, alpha: &[f64]) -> V {
        let mut p = self.center;
        for (g, &a) in self.generators.iter().zip(&alpha[..self.generators.len()]) {
            p += *g * a;
        }
        p
    }

    /// A length scale of the zonotope and a query point: ||c - y|| + sum ||g_i||_1 (the 1-norm
    /// avoids a square root per generator).
    pub(super) fn scale(&self, y: V) -> f64 {
        let mut s = (self.center - y).length();
        for &g in self.generators {
            s += g.norm_l1();
        }
        s
    }
}
