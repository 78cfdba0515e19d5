//! [`Ekf`]: the extended Kalman filter for Gaussian noise (module docs).

use super::{EstimateError, Sensor};
use crate::discretize::DiscreteModel;
use crate::{Matrix, Vector};

/// The point estimate and its covariance, updated as an extended Kalman filter: the model
/// linearised at the estimate (the caller's [`DiscreteModel`]), process noise covariance `Q`,
/// and the sensor's noise levels as standard deviations (R = diag(σ²)).
///
/// ```
/// use glam::{DMat2, DVec2};
/// use zonoreach_core::discretize::DiscreteModel;
/// use zonoreach_core::estimate::{Ekf, Sensor};
///
/// // A still double integrator whose position is measured with σ = 0.1: the estimate's
/// // position variance falls as 0.01 / (k + 1) from a vague start.
/// let model = DiscreteModel {
///     ad: DMat2::IDENTITY,
///     bd: DVec2::ZERO,
///     ed: DVec2::ZERO,
///     dt: 0.1,
/// };
/// let sensor = Sensor::<DVec2>::components(&[0], &[0.1])?;
/// let mut ekf = Ekf::new(DVec2::ZERO, DMat2::IDENTITY * 1e12, DMat2::ZERO, sensor)?;
/// for _ in 0..100 {
///     ekf.correct(&[1.0])?;
///     ekf.predict(&model, 0.0)?;
/// }
/// assert!((ekf.covariance().x_axis.x - 0.01 / 100.0).abs() < 1e-9);
/// assert!((ekf.estimate().x - 1.0).abs() < 1e-9);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Ekf<V: Vector> {
    x: V,
    p: V::Matrix,
    q: V::Matrix,
    sensor: Sensor<V>,
}

impl<V: Vector> Ekf<V> {
    /// The filter from the estimate `x0` with covariance `p0`, process noise covariance `q`.
    ///
    /// # Errors
    /// [`EstimateError::NonFinite`] for a non-finite `x0`, `p0` or `q`.
    pub fn new(
        x0: V,
        p0: V::Matrix,
        q: V::Matrix,
        sensor: Sensor<V>,
    ) -> Result<Self, EstimateError> {
        if !(x0.is_finite() && p0.is_finite() && q.is_finite()) {
            return Err(EstimateError::NonFinite {
                what: "the EKF's start or Q",
            });
        }
        Ok(Self {
            x: x0,
            p: p0,
            q,
            sensor,
        })
    }

    /// The estimate.
    #[must_use]
    pub fn estimate(&self) -> V {
        self.x
    }

    /// Its covariance.
    #[must_use]
    pub fn covariance(&self) -> V::Matrix {
        self.p
    }

    /// Prediction: x⁻ = A_d x + B_d u + E_d, P⁻ = A_d P A_dᵀ + Q.
    ///
    /// # Errors
    /// [`EstimateError::NonFinite`] for a non-finite model or input.
    pub fn predict(&mut self, model: &DiscreteModel<V>, u: f64) -> Result<(), EstimateError> {
        let finite = model.ad.is_finite() && model.bd.is_finite() && model.ed.is_finite();
        if !(finite && u.is_finite()) {
            return Err(EstimateError::NonFinite {
                what: "the model or the input",
            });
        }
        self.x = model.step(self.x, u);
        self.p = model.ad * self.p * model.ad.transpose() + self.q;
        Ok(())
    }

    /// Correction by `y`, one scalar update per output, the covariance in Joseph form.
    ///
    /// # Errors
    /// [`EstimateError::Outputs`] or [`EstimateError::NonFinite`] for a bad `y`;
    /// [`EstimateError::Covariance`] if an innovation variance is not positive (the filter is
    /// then unchanged).
    pub fn correct(&mut self, y: &[f64]) -> Result<(), EstimateError> {
        let m = self.sensor.outputs();
        if y.len() != m {
            return Err(EstimateError::Outputs {
                expected: m,
                found: y.len(),
            });
        }
        if y.iter().any(|v| !v.is_finite()) {
            return Err(EstimateError::NonFinite {
                what: "a measurement",
            });
        }
        let (x0, p0) = (self.x, self.p);
        for i in 0..m {
            let c = self.sensor.rows()[i];
            let r = self.sensor.noise()[i] * self.sensor.noise()[i];
            let pc = self.p * c;
            let s = c.dot(pc) + r;
            if !(s > 0.0 && s.is_finite()) {
                (self.x, self.p) = (x0, p0);
                return Err(EstimateError::Covariance { output: i });
            }
            let k = pc / s;
            self.x += k * (y[i] - c.dot(self.x));
            // Joseph form: (I - k cᵀ) P (I - k cᵀ)ᵀ + k r kᵀ.
            let ikc = V::Matrix::IDENTITY - V::Matrix::from_fn(|row, col| k[row] * c[col]);
            let krk = V::Matrix::from_fn(|row, col| k[row] * r * k[col]);
            self.p = ikc * self.p * ikc.transpose() + krk;
        }
        Ok(())
    }
}
