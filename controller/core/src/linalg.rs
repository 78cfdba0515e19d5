//! The small vocabulary of fixed-size linear algebra the kernels are generic over.
//!
//! States are glam's `f64` vectors ([`DVec2`], [`DVec3`], [`DVec4`]) and matrices are the matching
//! `DMat` types. The kernels (discretisation, zonotopes, forward tube) are written once against
//! [`Vector`] and [`Matrix`]; the dimension is a compile-time property of the type, never a heap
//! shape. Every method is `#[inline]` and allocation-free.

#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;
use core::fmt::Debug;
use core::ops::{Add, AddAssign, Div, Index, IndexMut, Mul, MulAssign, Neg, Sub, SubAssign};
use glam::{DMat2, DMat3, DMat4, DVec2, DVec3, DVec4};

/// A column vector of dimension [`Vector::DIM`] with `f64` entries.
pub trait Vector:
    Copy
    + Debug
    + PartialEq
    + Default
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign<f64>
    + Index<usize, Output = f64>
    + IndexMut<usize>
{
    /// The dimension n.
    const DIM: usize;
    /// The zero vector.
    const ZERO: Self;
    /// The n x n matrix type that acts on this vector.
    type Matrix: Matrix<Self>;

    /// Euclidean inner product.
    fn dot(self, rhs: Self) -> f64;

    /// Builds a vector from its entries `f(0), ..., f(n-1)`.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;

    /// Entry-wise absolute value.
    #[inline]
    #[must_use]
    fn abs(self) -> Self {
        Self::from_fn(|i| self[i].abs())
    }

    /// Euclidean norm.
    #[inline]
    #[must_use]
    fn length(self) -> f64 {
        self.dot(self).sqrt()
    }

    /// Sum of absolute values.
    #[inline]
    #[must_use]
    fn norm_l1(self) -> f64 {
        (0..Self::DIM).map(|i| self[i].abs()).sum()
    }

    /// Largest absolute value.
    #[inline]
    #[must_use]
    fn norm_linf(self) -> f64 {
        (0..Self::DIM).fold(0.0, |m, i| f64::max(m, self[i].abs()))
    }

    /// Whether every entry is finite.
    #[inline]
    #[must_use]
    fn is_finite(self) -> bool {
        (0..Self::DIM).all(|i| self[i].is_finite())
    }

    /// The `i`-th unit vector.
    #[inline]
    #[must_use]
    fn unit(i: usize) -> Self {
        Self::from_fn(|j| if i == j { 1.0 } else { 0.0 })
    }

    /// Reads the entries from a slice of length at least `DIM`; `None` if it is shorter.
    #[inline]
    #[must_use]
    fn try_from_slice(s: &[f64]) -> Option<Self> {
        if s.len() < Self::DIM {
            return None;
        }
        Some(Self::from_fn(|i| s[i]))
    }

    /// The generalised cross product of `DIM - 1` vectors: a vector orthogonal to all of them whose
    /// length is the (DIM-1)-volume of the parallelotope they span (zero when they are linearly
    /// dependent). In 2-D this is the perpendicular `(-v.y, v.x)`, in 3-D the cross product.
    ///
    /// # Panics
    /// If `vs.len() != DIM - 1` (a bug in the caller).
    fn orthogonal_complement(vs: &[Self]) -> Self;
}

/// An n x n matrix acting on the vector type `V`.
pub trait Matrix<V>:
    Copy
    + Debug
    + PartialEq
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Mul<V, Output = V>
    + Mul<f64, Output = Self>
{
    /// The identity.
    const IDENTITY: Self;
    /// The zero matrix.
    const ZERO: Self;

    /// Entry at `row`, `col`.
    fn get(&self, row: usize, col: usize) -> f64;

    /// Builds a matrix from its entries `f(row, col)`.
    fn from_fn(f: impl FnMut(usize, usize) -> f64) -> Self;

    /// The transpose.
    #[must_use]
    fn transpose(self) -> Self;

    /// Whether every entry is finite.
    #[must_use]
    fn is_finite(&self) -> bool;

    /// The induced 1-norm (largest absolute column sum).
    #[must_use]
    fn norm_l1(&self) -> f64;
}

macro_rules! impl_linalg {
    ($v:ty, $m:ty, $n:expr) => {
        impl Vector for $v {
            const DIM: usize = $n;
            const ZERO: Self = <$v>::ZERO;
            type Matrix = $m;

            #[inline]
            fn dot(self, rhs: Self) -> f64 {
                <$v>::dot(self, rhs)
            }

            #[inline]
            fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
                let mut out = <$v>::ZERO;
                for i in 0..$n {
                    out[i] = f(i);
                }
                out
            }

            #[inline]
            fn abs(self) -> Self {
                <$v>::abs(self)
            }

            #[inline]
            fn is_finite(self) -> bool {
                <$v>::is_finite(self)
            }

            fn orthogonal_complement(vs: &[Self]) -> Self {
                assert_eq!(
                    vs.len(),
                    $n - 1,
                    "orthogonal_complement takes DIM - 1 vectors"
                );
                orthogonal_complement_impl(vs)
            }
        }

        impl Matrix<$v> for $m {
            const IDENTITY: Self = <$m>::IDENTITY;
            const ZERO: Self = <$m>::ZERO;

            #[inline]
            fn get(&self, row: usize, col: usize) -> f64 {
                self.col(col)[row]
            }

            #[inline]
            fn from_fn(mut f: impl FnMut(usize, usize) -> f64) -> Self {
                let mut out = <$m>::ZERO;
                for c in 0..$n {
                    let col = out.col_mut(c);
                    for r in 0..$n {
                        col[r] = f(r, c);
                    }
                }
                out
            }

            #[inline]
            fn transpose(self) -> Self {
                <$m>::transpose(&self)
            }

            #[inline]
            fn is_finite(&self) -> bool {
                <$m>::is_finite(self)
            }

            #[inline]
            fn norm_l1(&self) -> f64 {
                (0..$n).fold(0.0, |m, c| f64::max(m, self.col(c).abs().element_sum()))
            }
        }
    };
}

impl_linalg!(DVec2, DMat2, 2);
impl_linalg!(DVec3, DMat3, 3);
impl_linalg!(DVec4, DMat4, 4);

/// Generalised cross product by cofactor expansion: entry i is (-1)^(i + n - 1) times the minor
/// of the (n-1) x n matrix whose rows are `vs`, with column i removed. Orthogonal to every row.
fn orthogonal_complement_impl<V: Vector>(vs: &[V]) -> V {
    let n = V::DIM;
    V::from_fn(|i| {
        // (n-1) x (n-1) minor with column i removed, at most 3 x 3 here.
        let mut m = [[0.0_f64; 3]; 3];
        for (r, v) in vs.iter().enumerate() {
            let mut cc = 0;
            for c in 0..n {
                if c != i {
                    m[r][cc] = v[c];
                    cc += 1;
                }
            }
        }
        let det = match n - 1 {
            1 => m[0][0],
            2 => m[0][0] * m[1][1] - m[0][1] * m[1][0],
            _ => {
                m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                    - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                    + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
            }
        };
        if (i + n - 1) % 2 == 0 { det } else { -det }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::prelude::rust_2024::*;

    #[test]
    fn orthogonal_complement_is_orthogonal_and_matches_cross() {
        let a = DVec3::new(1.0, 2.0, -0.5);
        let b = DVec3::new(-0.3, 0.7, 2.0);
        let c = DVec3::orthogonal_complement(&[a, b]);
        assert!((c - a.cross(b)).length() < 1e-15, "{c} vs {}", a.cross(b));
        let p = DVec2::orthogonal_complement(&[DVec2::new(1.0, 0.0)]);
        assert_eq!(p.dot(DVec2::new(1.0, 0.0)), 0.0);
        assert!((p.length() - 1.0).abs() < 1e-15);
        let vs = [
            DVec4::new(1.0, 0.2, 0.0, 0.5),
            DVec4::new(0.0, 1.0, 0.3, -0.2),
            DVec4::new(0.4, 0.0, 1.0, 0.1),
        ];
        let n = DVec4::orthogonal_complement(&vs);
        for v in vs {
            assert!(n.dot(v).abs() < 1e-14);
        }
        assert!(n.length() > 0.1);
    }

    #[test]
    fn matrix_entries_follow_row_col() {
        let m = DMat2::from_fn(|r, c| (10 * r + c) as f64);
        assert_eq!(Matrix::get(&m, 0, 1), 1.0);
        assert_eq!(Matrix::get(&m, 1, 0), 10.0);
        let v = m * DVec2::new(1.0, 0.0);
        assert_eq!(v, DVec2::new(0.0, 10.0));
        assert_eq!(
            DMat2::from_fn(|r, c| if r == 0 && c == 0 { -3.0 } else { 1.0 }).norm_l1(),
            4.0
        );
    }
}
