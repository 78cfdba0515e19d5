//! f64 maths without std: the methods std gives `f64` (square root, rounding, trigonometry),
//! from `libm` when the `std` feature is off.
//!
//! With `std`, f64's inherent methods win over this trait's (Rust resolves inherent methods
//! first), so the default build computes exactly what it always did; the trait is then unused.
//! `sqrt`, `floor`, `ceil`, `round` and `trunc` are exact in both (IEEE 754 defines them), so
//! only `sin` and `cos` may differ in the last bit between the two builds.

/// The f64 methods the crate uses that `core` lacks.
#[allow(dead_code, unreachable_pub)]
pub trait F64Ext: Sized {
    /// Square root.
    fn sqrt(self) -> Self;
    /// Largest integer <= self.
    fn floor(self) -> Self;
    /// Smallest integer >= self.
    fn ceil(self) -> Self;
    /// Nearest integer, ties away from zero.
    fn round(self) -> Self;
    /// Integer part.
    fn trunc(self) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// e^self.
    fn exp(self) -> Self;
    /// (sin, cos).
    fn sin_cos(self) -> (Self, Self);
    /// self^n.
    fn powi(self, n: i32) -> Self;
    /// The least non-negative remainder of self / rhs.
    fn rem_euclid(self, rhs: Self) -> Self;
    /// The four-quadrant arctangent of self / x.
    fn atan2(self, x: Self) -> Self;
    /// Arccosine.
    fn acos(self) -> Self;
    /// sqrt(self^2 + y^2) without overflow.
    fn hypot(self, y: Self) -> Self;
}

impl F64Ext for f64 {
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    fn floor(self) -> Self {
        libm::floor(self)
    }
    fn ceil(self) -> Self {
        libm::ceil(self)
    }
    fn round(self) -> Self {
        libm::round(self)
    }
    fn trunc(self) -> Self {
        libm::trunc(self)
    }
    fn sin(self) -> Self {
        libm::sin(self)
    }
    fn cos(self) -> Self {
        libm::cos(self)
    }
    fn exp(self) -> Self {
        libm::exp(self)
    }
    fn sin_cos(self) -> (Self, Self) {
        (libm::sin(self), libm::cos(self))
    }
    fn powi(self, n: i32) -> Self {
        libm::pow(self, f64::from(n))
    }
    fn rem_euclid(self, rhs: Self) -> Self {
        // std's definition: r = self % rhs, then shifted into [0, |rhs|).
        let r = self % rhs;
        if r < 0.0 { r + rhs.abs() } else { r }
    }
    fn atan2(self, x: Self) -> Self {
        libm::atan2(self, x)
    }
    fn acos(self) -> Self {
        libm::acos(self)
    }
    fn hypot(self, y: Self) -> Self {
        libm::hypot(self, y)
    }
}
