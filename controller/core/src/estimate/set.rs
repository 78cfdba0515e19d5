//! [`SetEstimator`]: the guaranteed state set of bounded-noise measurements (module docs).

use super::{EstimateError, Sensor};
use crate::discretize::DiscreteModel;
use crate::zonotope::{ReductionMethod, Zonotope};
use crate::{Matrix, Vector};

/// A zonotope of every state consistent with the model, the inputs and the measurements, in at
/// most `P` generators (P >= 2 n + m: one generator per output and a box of n, for the model
/// error or the rounding, come on top of the reduced set; a larger P keeps the set tighter).
///
/// ```
/// use glam::{DMat2, DVec2};
/// use zonoreach_core::discretize::DiscreteModel;
/// use zonoreach_core::estimate::{Sensor, SetEstimator};
/// use zonoreach_core::zonotope::Zonotope;
///
/// // The double integrator at dt = 0.1 s, its position measured within ±0.01.
/// let dt = 0.1;
/// let model = DiscreteModel {
///     ad: DMat2::from_cols(DVec2::new(1.0, 0.0), DVec2::new(dt, 1.0)),
///     bd: DVec2::new(0.5 * dt * dt, dt),
///     ed: DVec2::ZERO,
///     dt,
/// };
/// let sensor = Sensor::<DVec2>::components(&[0], &[0.01])?;
/// let start = Zonotope::from_box(DVec2::new(-1.0, -1.0), DVec2::new(1.0, 1.0))?;
/// let mut est = SetEstimator::<DVec2, 32>::new(start, sensor)?;
/// let mut x = DVec2::new(0.3, -0.2);
/// for k in 0..40 {
///     let u = if k < 20 { 1.0 } else { -1.0 };
///     let y = [x.x + 0.01 * ((k % 7) as f64 / 3.0 - 1.0)]; // noise within ±0.01
///     est.correct(&y)?;
///     assert!(est.set().contains(x)?, "the set holds the true state");
///     est.predict(&model, u, DVec2::ZERO)?;
///     x = model.step(x, u);
/// }
/// // The velocity, never measured, is known to within a few centimetres a second.
/// let (lo, hi) = est.set().interval_hull();
/// assert!(hi.y - lo.y < 0.1, "{}", hi.y - lo.y);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SetEstimator<V: Vector, const P: usize> {
    set: Zonotope<V, P>,
    sensor: Sensor<V>,
}

/// Relative slack of the strip test (rounding): a residual within the bound times (1 + this)
/// is consistent.
const CONSISTENCY_SLACK: f64 = 1e-9;

/// The allowance for rounding added after each prediction and each correction: this much of
/// the set's extent (|p| + sum |g|) on every axis. The arithmetic's own error is about 1e-15 of
/// it (more where a strip cancels most of a generator); any noise bound is far above it.
pub const ROUNDING: f64 = 1e-10;

impl<V: Vector, const P: usize> SetEstimator<V, P> {
    /// The estimator starting from the set `initial` (it must contain the true state).
    ///
    /// # Errors
    /// [`EstimateError::Capacity`] if `P` < 2 n + m.
    pub fn new(initial: Zonotope<V, P>, sensor: Sensor<V>) -> Result<Self, EstimateError> {
        let needed = 2 * V::DIM + sensor.outputs();
        if P < needed {
            return Err(EstimateError::Capacity {
                capacity: P,
                needed,
            });
        }
        Ok(Self {
            set: initial,
            sensor,
        })
    }

    /// The current set.
    #[must_use]
    pub fn set(&self) -> &Zonotope<V, P> {
        &self.set
    }

    /// The sensor.
    #[must_use]
    pub fn sensor(&self) -> &Sensor<V> {
        &self.sensor
    }

    /// Prediction through the affine model (eq. 16) under input `u`, with the model error in
    /// the box of half-widths `w` (|x_{k+1} - (A_d x_k + B_d u + E_d)| <= w componentwise):
    /// X⁻ = A_d X + B_d u + E_d ⊕ [-w, w], reduced first so that the box and the next
    /// correction fit.
    ///
    /// # Errors
    /// [`EstimateError::NonFinite`] for a non-finite model, input or `w`, or a negative `w`.
    pub fn predict(&mut self, model: &DiscreteModel<V>, u: f64, w: V) -> Result<(), EstimateError> {
        let finite = model.ad.is_finite() && model.bd.is_finite() && model.ed.is_finite();
        if !(finite && u.is_finite()) {
            return Err(EstimateError::NonFinite {
                what: "the model or the input",
            });
        }
        if !w.is_finite() || (0..V::DIM).any(|i| w[i] < 0.0) {
            return Err(EstimateError::NonFinite {
                what: "the model error bound (finite, >= 0)",
            });
        }
        self.set.affine_map(model.ad, model.bd * u + model.ed);
        self.fit(V::DIM)?;
        let w = w + self.rounding();
        self.set.add_box(-w, w)?;
        Ok(())
    }

    /// Correction by the measurement `y` (one value per output): the set intersected with each
    /// output's strip |y_i - c_iᵀ x| <= σ_i, over-approximated by the zonotope of Alamo et al.
    /// with the Frobenius-optimal gain (module docs).
    ///
    /// # Errors
    /// [`EstimateError::Outputs`] or [`EstimateError::NonFinite`] for a bad `y`;
    /// [`EstimateError::Inconsistent`] if a strip misses the set (the set is then as before
    /// the strips, reduced if it had to make room for them).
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
        self.fit(m + V::DIM)?;
        let before = self.set.clone();
        for i in 0..m {
            if let Err(e) = self.strip(i, y[i]) {
                self.set = before;
                return Err(e);
            }
        }
        let r = self.rounding();
        self.set.add_box(-r, r)?;
        Ok(())
    }

    /// [`ROUNDING`] of the set's extent on every axis.
    fn rounding(&self) -> V {
        let mut extent = self.set.center().abs();
        for &g in self.set.generators() {
            extent += g.abs();
        }
        extent * ROUNDING
    }

    /// The set ∩ the strip of output `i` at measurement `yi`, over-approximated (one generator
    /// more).
    fn strip(&mut self, i: usize, yi: f64) -> Result<(), EstimateError> {
        let c = self.sensor.rows()[i];
        let sigma = self.sensor.noise()[i];
        let p = self.set.center();
        let residual = yi - c.dot(p);
        // The set's extent along c: max over the set of |cᵀ (x - p)| = sum |cᵀ g|.
        let extent: f64 = self.set.generators().iter().map(|g| c.dot(*g).abs()).sum();
        let bound = extent + sigma;
        if residual.abs() > bound * (1.0 + CONSISTENCY_SLACK) + f64::MIN_POSITIVE {
            return Err(EstimateError::Inconsistent {
                output: i,
                residual: residual.abs(),
                bound,
            });
        }
        // λ = G Gᵀ c / (cᵀ G Gᵀ c + σ²), with G Gᵀ c = sum_j g_j (g_jᵀ c).
        let mut ggc = V::ZERO;
        for &g in self.set.generators() {
            ggc += g * g.dot(c);
        }
        let denom = c.dot(ggc) + sigma * sigma;
        if denom <= 0.0 {
            // A point set measured without noise: nothing to learn that keeps it a superset.
            return Ok(());
        }
        let lambda = ggc / denom;
        let mut out = Zonotope::<V, P>::point(p + lambda * residual)?;
        for &g in self.set.generators() {
            out.push_generators(&[g - lambda * c.dot(g)])?;
        }
        if sigma > 0.0 {
            out.push_generators(&[lambda * sigma])?;
        }
        self.set = out;
        Ok(())
    }

    /// Reduces the set so that `room` more generators fit.
    fn fit(&mut self, room: usize) -> Result<(), EstimateError> {
        let n = V::DIM;
        if self.set.generators().len() + room <= P {
            return Ok(());
        }
        // The largest order o with o n + room <= P; o >= 1 as P >= 2 n + m (checked in `new`).
        let order = (P - room) / n;
        self.set.reduce(ReductionMethod::Girard, order)?;
        Ok(())
    }
}
