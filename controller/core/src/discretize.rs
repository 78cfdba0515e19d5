//! Exact zero-order-hold discretisation of the local affine model (eq. 18), valid for singular A.
//!
//! The paper writes B_d = A^{-1}(e^{A dt} - I) B, which cannot be evaluated when A is singular (all
//! three linearisations here are). The exact zero-order hold is
//!
//! ```text
//! A_d = e^{A dt},   B_d = Phi B,   E_d = Phi E,   Phi = integral_0^dt e^{A s} ds,
//! ```
//!
//! which equals the paper's formula whenever A is invertible (controller/core/DERIVATIONS.md,
//! section 1).
//!
//! # Method
//! Scaling and squaring on the pair (e^{A h}, Phi(h)): with h = dt / 2^s chosen so that
//! ||A h||_1 <= 1/2, both are summed by their Taylor series to order 20 (truncation error below
//! 0.5^21 / 21! ~ 1e-26, far under rounding), then doubled s times with
//! e^{A 2h} = (e^{A h})^2 and Phi(2h) = (I + e^{A h}) Phi(h). This is the same scaling and squaring
//! argument as for Padé approximants, with a Taylor kernel that also yields Phi without inverting
//! anything; it is accurate to a few ulps times the condition of the exponential.

#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;
use crate::{LinearModel, Matrix, Vector};
use core::fmt;

/// The discrete affine model x_{k+1} = A_d x_k + B_d u_k + E_d of eq. (16).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteModel<V: Vector> {
    /// A_d = e^{A dt}.
    pub ad: V::Matrix,
    /// B_d = Phi B.
    pub bd: V,
    /// E_d = Phi E.
    pub ed: V,
    /// The sampling period dt (s).
    pub dt: f64,
}

impl<V: Vector> DiscreteModel<V> {
    /// One step of eq. (16) with input u.
    #[inline]
    #[must_use]
    pub fn step(&self, x: V, u: f64) -> V {
        self.ad * x + self.bd * u + self.ed
    }
}

/// Why a model could not be discretised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DiscretizeError {
    /// The sampling period is not a finite positive number.
    InvalidTimeStep {
        /// The value given.
        dt: f64,
    },
    /// A, B or E has a NaN or infinite entry.
    NonFiniteModel,
    /// e^{A dt} overflowed: ||A dt|| is far too large for this time step.
    Overflow {
        /// The 1-norm of A dt.
        norm: f64,
    },
}

impl fmt::Display for DiscretizeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidTimeStep { dt } => {
                write!(
                    f,
                    "time step dt = {dt:?} must be a finite number greater than 0"
                )
            }
            Self::NonFiniteModel => {
                write!(f, "the linear model (A, B, E) has a NaN or infinite entry")
            }
            Self::Overflow { norm } => write!(
                f,
                "e^(A dt) overflows (||A dt||_1 = {norm:?}); use a smaller time step"
            ),
        }
    }
}

impl core::error::Error for DiscretizeError {}

/// Taylor order of the scaled kernel (see the module docs).
const TAYLOR_ORDER: u32 = 20;

/// e^{A dt} and Phi = integral_0^dt e^{A s} ds by scaling and squaring (module docs).
///
/// # Errors
/// [`DiscretizeError::InvalidTimeStep`] if dt is not finite and positive,
/// [`DiscretizeError::NonFiniteModel`] if A is not finite, [`DiscretizeError::Overflow`] if the
/// result is not finite.
pub fn exp_and_phi<V: Vector>(
    a: V::Matrix,
    dt: f64,
) -> Result<(V::Matrix, V::Matrix), DiscretizeError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(DiscretizeError::InvalidTimeStep { dt });
    }
    if !a.is_finite() {
        return Err(DiscretizeError::NonFiniteModel);
    }
    let norm = a.norm_l1() * dt;
    // Smallest s with norm / 2^s <= 1/2; capped so that a huge norm fails as overflow below.
    let mut s: u32 = 0;
    let mut scaled = norm;
    while scaled > 0.5 && s < 1100 {
        scaled *= 0.5;
        s += 1;
    }
    let h = dt / f64::powi(2.0, s as i32);
    let ah = a * h;
    // Horner: e = I + Ah (I + Ah/2 (I + Ah/3 (...))), phi = h (I + Ah/2 (I + Ah/3 (...))).
    let id = <V::Matrix as Matrix<V>>::IDENTITY;
    let mut e = id;
    let mut p = id;
    for k in (1..=TAYLOR_ORDER).rev() {
        e = id + ah * e * (1.0 / f64::from(k));
        p = id + ah * p * (1.0 / f64::from(k + 1));
    }
    let mut phi = p * h;
    for _ in 0..s {
        phi = phi + e * phi;
        e = e * e;
    }
    if !(e.is_finite() && phi.is_finite()) {
        return Err(DiscretizeError::Overflow { norm });
    }
    Ok((e, phi))
}

/// Discretises the affine model x' = A x + B u + E under zero-order hold with period `dt`
/// (eq. 18 in its exact form: A_d = e^{A dt}, B_d = Phi B, E_d = Phi E).
///
/// ```
/// use glam::{DMat2, DVec2};
/// use zonoreach_core::discretize::discretize;
/// use zonoreach_core::{DoubleIntegrator, Dynamics};
///
/// // The double integrator: A_d = [[1, dt], [0, 1]], B_d = (dt^2 / 2, dt), E_d = 0.
/// let model = DoubleIntegrator::default().linearize(DVec2::ZERO, 0.0)?;
/// let d = discretize(&model, 0.1)?;
/// let ad = DMat2::from_cols(DVec2::new(1.0, 0.0), DVec2::new(0.1, 1.0));
/// assert!(d.ad.abs_diff_eq(ad, 1e-15));
/// assert!(d.bd.abs_diff_eq(DVec2::new(0.005, 0.1), 1e-15));
/// assert_eq!(d.ed, DVec2::ZERO);
/// // One step of the discrete model is the plant's step under zero-order hold.
/// assert!(d.step(DVec2::new(0.5, 0.25), -1.0).abs_diff_eq(DVec2::new(0.52, 0.15), 1e-15));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// As [`exp_and_phi`]; also [`DiscretizeError::NonFiniteModel`] if B or E is not finite.
pub fn discretize<V: Vector>(
    model: &LinearModel<V>,
    dt: f64,
) -> Result<DiscreteModel<V>, DiscretizeError> {
    if !model.is_finite() {
        return Err(DiscretizeError::NonFiniteModel);
    }
    let (ad, phi) = exp_and_phi::<V>(model.a, dt)?;
    let out = DiscreteModel {
        ad,
        bd: phi * model.b,
        ed: phi * model.e,
        dt,
    };
    if !(out.bd.is_finite() && out.ed.is_finite()) {
        return Err(DiscretizeError::Overflow {
            norm: model.a.norm_l1() * dt,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Rng;
    use crate::{DoubleIntegrator, DubinsCar, Dynamics};
    use glam::{DMat2, DMat3, DVec2, DVec3};
    use std::prelude::rust_2024::*;

    fn max_abs<V: Vector>(m: V::Matrix) -> f64 {
        let mut r = 0.0_f64;
        for i in 0..V::DIM {
            for j in 0..V::DIM {
                r = r.max(m.get(i, j).abs());
            }
        }
        r
    }

    /// Reference: the unscaled series sum_k (A dt)^k / k! and sum_k A^k dt^(k+1) / (k+1)! to 200
    /// terms. Independent of the scaled kernel; accurate for ||A dt|| up to a few units.
    fn series_reference<V: Vector>(a: V::Matrix, dt: f64) -> (V::Matrix, V::Matrix) {
        let id = <V::Matrix as Matrix<V>>::IDENTITY;
        let mut term = id; // (A dt)^k / k!
        let mut e = id;
        let mut phi = id * dt;
        for k in 1..200 {
            term = term * a * (dt / k as f64);
            e = e + term;
            phi = phi + term * (dt / (k + 1) as f64);
        }
        (e, phi)
    }

    #[test]
    fn double_integrator_closed_form() {
        let lin = DoubleIntegrator::default()
            .linearize(DVec2::new(0.5, 0.25), 0.0)
            .unwrap();
        for dt in [0.01, 0.1, 1.0, 7.5] {
            let d = discretize(&lin, dt).unwrap();
            let want = DMat2::from_cols(DVec2::new(1.0, 0.0), DVec2::new(dt, 1.0));
            assert!(
                max_abs::<DVec2>(d.ad - want) <= 1e-15 * (1.0 + dt),
                "A_d at dt = {dt}"
            );
            let bd = DVec2::new(dt * dt / 2.0, dt);
            assert!(
                (d.bd - bd).length() <= 1e-15 * (1.0 + dt * dt),
                "B_d {:?} vs {bd:?}",
                d.bd
            );
            assert_eq!(d.ed, DVec2::ZERO);
        }
    }

    #[test]
    fn dubins_closed_form_with_singular_a() {
        // A = [[0,0,-V s],[0,0,V c],[0,0,0]] is nilpotent: e^{A dt} = I + A dt,
        // Phi = I dt + A dt^2 / 2.
        let car = DubinsCar::default();
        let x0 = DVec3::new(-2.0, 0.5, core::f64::consts::FRAC_PI_6);
        let lin = car.linearize(x0, 0.0).unwrap();
        let dt = 0.01;
        let d = discretize(&lin, dt).unwrap();
        let ad = DMat3::IDENTITY + lin.a * dt;
        let phi = DMat3::IDENTITY * dt + lin.a * (dt * dt / 2.0);
        assert!(max_abs::<DVec3>(d.ad - ad) < 1e-17);
        assert!((d.bd - phi * lin.b).length() < 1e-18);
        assert!((d.ed - phi * lin.e).length() < 1e-17);
        // The exact ZOH step of the affine model equals the exact solution of x' = A x + B u + E:
        // for this nilpotent A the solution is a quadratic in t.
        let u = 0.7;
        let x1 = d.step(x0, u);
        let v = lin.f(x0, u);
        let exact = x0 + v * dt + lin.a * v * (dt * dt / 2.0);
        assert!((x1 - exact).length() < 2e-15, "{x1:?} vs {exact:?}");
    }

    #[test]
    fn diagonal_and_rotation_closed_forms() {
        // Diagonal A: e^{a dt} and (e^{a dt} - 1)/a, with a = 0 giving dt.
        let a = DMat2::from_diagonal(DVec2::new(-3.0, 0.0));
        let (e, phi) = exp_and_phi::<DVec2>(a, 0.4).unwrap();
        let e0 = (-1.2_f64).exp();
        assert!((e.x_axis.x - e0).abs() < 1e-15 && (e.y_axis.y - 1.0).abs() < 1e-15);
        assert!((phi.x_axis.x - (e0 - 1.0) / -3.0).abs() < 1e-15);
        assert!((phi.y_axis.y - 0.4).abs() < 1e-16);
        // Rotation generator: e^{A t} = [[cos, -sin], [sin, cos]].
        let w = 2.5;
        let a = DMat2::from_cols(DVec2::new(0.0, w), DVec2::new(-w, 0.0));
        for t in [0.01, 1.0, 10.0] {
            let (e, phi) = exp_and_phi::<DVec2>(a, t).unwrap();
            let (s, c) = (w * t).sin_cos();
            let want = DMat2::from_cols(DVec2::new(c, s), DVec2::new(-s, c));
            assert!(max_abs::<DVec2>(e - want) < 1e-13, "t = {t}: {e:?}");
            // Phi = A^{-1}(e^{At} - I) here since A is invertible.
            let want_phi = a.inverse() * (want - DMat2::IDENTITY);
            assert!(max_abs::<DVec2>(phi - want_phi) < 1e-13, "t = {t}");
        }
    }

    fn check_random<V: Vector>(rng: &mut Rng, scale: f64) {
        let a = <V::Matrix as Matrix<V>>::from_fn(|_, _| rng.uniform() * scale);
        let dt = 0.5 + 0.5 * rng.uniform().abs();
        let (e, phi) = exp_and_phi::<V>(a, dt).unwrap();
        let (e_ref, phi_ref) = series_reference::<V>(a, dt);
        let rel_e = max_abs::<V>(e - e_ref) / max_abs::<V>(e_ref);
        let rel_p = max_abs::<V>(phi - phi_ref) / max_abs::<V>(phi_ref);
        assert!(
            rel_e <= 1e-12,
            "e^(A dt) relative error {rel_e:e} for {a:?}"
        );
        assert!(rel_p <= 1e-12, "Phi relative error {rel_p:e} for {a:?}");
    }

    #[test]
    fn random_matrices_match_high_order_series() {
        let mut rng = Rng::new(0x5eed);
        for _ in 0..200 {
            check_random::<DVec2>(&mut rng, 1.5);
            check_random::<DVec3>(&mut rng, 1.0);
            check_random::<glam::DVec4>(&mut rng, 0.8);
        }
        // Singular random matrices (rank-deficient by construction).
        for _ in 0..50 {
            let u = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform());
            let v = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform());
            let a = DMat3::from_cols(u * 2.0, v, u - v * 0.5); // rank 2
            let (e, phi) = exp_and_phi::<DVec3>(a, 0.7).unwrap();
            let (e_ref, phi_ref) = series_reference::<DVec3>(a, 0.7);
            assert!(max_abs::<DVec3>(e - e_ref) <= 1e-12 * max_abs::<DVec3>(e_ref));
            assert!(max_abs::<DVec3>(phi - phi_ref) <= 1e-12 * max_abs::<DVec3>(phi_ref));
        }
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let lin = DoubleIntegrator::default()
            .linearize(DVec2::ZERO, 0.0)
            .unwrap();
        for dt in [0.0, -0.01, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                discretize(&lin, dt),
                Err(DiscretizeError::InvalidTimeStep { .. })
            ));
        }
        let mut bad = lin;
        bad.e = DVec2::new(f64::NAN, 0.0);
        assert_eq!(discretize(&bad, 0.01), Err(DiscretizeError::NonFiniteModel));
        let huge = DMat2::from_diagonal(DVec2::new(1e6, 0.0));
        assert!(matches!(
            exp_and_phi::<DVec2>(huge, 1.0),
            Err(DiscretizeError::Overflow { .. })
        ));
        assert!(
            DiscretizeError::InvalidTimeStep { dt: 0.0 }
                .to_string()
                .contains("dt = 0")
        );
    }
}
