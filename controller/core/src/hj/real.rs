//! The grid solver's real type: f64 or f32 ([`Precision`]), one kernel source for both.
//!
//! Only the grid's arrays and the kernel's arithmetic are in `T`. Geometry (box, spacing, node
//! positions), the CFL step and the time step count, the target function l(x) and every query
//! (interpolation of V and of the node gradients, eq. (21)'s sign) are computed in f64: values
//! enter `T` when l(x) is written to the grid and the model's coefficients are handed to the
//! kernel, and leave it when a query reads node values (converted exactly to f64 before the
//! multilinear interpolation). With `T = f64` every conversion is the identity, so the f64
//! solver performs exactly the operations it did before it was generic.

use core::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// The floating-point type of the grid solver's arrays and kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum Precision {
    /// Double precision.
    F64,
    /// Single precision: twice the SIMD lanes of f64.
    F32,
}

impl Precision {
    /// A stable name: `"f64"` or `"f32"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::F64 => "f64",
            Self::F32 => "f32",
        }
    }
}

/// f32 or f64: what the kernel needs of its real type. Sealed: implemented for f32 and f64 only.
pub trait Real:
    Copy
    + PartialOrd
    + Default
    + core::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + Send
    + Sync
    + 'static
    + sealed::Sealed
{
    /// The [`Precision`] this type is.
    const PRECISION: Precision;
    /// 0.
    const ZERO: Self;
    /// Values in a 64-byte vector (an AVX-512 register): 8 or 16.
    const LANES: usize;
    /// From f64, rounded to nearest (the identity for f64).
    fn from_f64(x: f64) -> Self;
    /// To f64, exactly.
    fn to_f64(self) -> f64;
    /// |x|.
    fn abs(self) -> Self;
    /// The smaller of two values (as `f64::min`).
    fn min(self, other: Self) -> Self;
    /// Neither NaN nor infinite.
    fn is_finite(self) -> bool;
    /// 2^-e for a positive finite `self` = m 2^e with m in [1, 2) (so `self` times it is in
    /// [1, 2)): exact, from the exponent bits, no division. Clamped to the normal range.
    fn pow2_inverse(self) -> Self;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

impl Real for f64 {
    const PRECISION: Precision = Precision::F64;
    const ZERO: Self = 0.0;
    const LANES: usize = 8;
    #[inline(always)]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        f64::min(self, other)
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn pow2_inverse(self) -> Self {
        let e = ((self.to_bits() >> 52) & 0x7ff).clamp(1, 2045);
        f64::from_bits((2046 - e) << 52)
    }
}

impl Real for f32 {
    const PRECISION: Precision = Precision::F32;
    const ZERO: Self = 0.0;
    const LANES: usize = 16;
    #[inline(always)]
    #[allow(clippy::cast_possible_truncation)]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f32::abs(self)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        f32::min(self, other)
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
    #[inline(always)]
    fn pow2_inverse(self) -> Self {
        let e = ((self.to_bits() >> 23) & 0xff).clamp(1, 253);
        f32::from_bits((254 - e) << 23)
    }
}
