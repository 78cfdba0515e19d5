//! State estimation from measurements y = C x + v, for a controller that does not see the
//! state: a guaranteed set ([`SetEstimator`], bounded noise) and a point estimate with a
//! covariance ([`Ekf`], Gaussian noise), both in fixed capacity with no allocation; and
//! whether a sensor can determine the state at all ([`observability_rank`]).
//!
//! # The set-membership estimator
//! [`SetEstimator`] keeps a zonotope X_k (eq. 11) that contains every state consistent with the
//! model, the inputs and the measurements so far. Each step is
//!
//! - **prediction** through the discrete affine model of eq. (16) (A_d, B_d, E_d at the
//!   estimate's centre): X⁻ = A_d X + B_d u + E_d ⊕ W, with W a box that bounds what the affine
//!   model misses (the linearisation error over the set, a disturbance, rounding);
//! - **correction** by each measured output i, the strip S_i = { x : |y_i - c_iᵀ x| <= σ_i }
//!   (σ_i the noise bound): X⁻ ∩ S_i is contained in the zonotope
//!   `⟨p + λ (y_i - c_iᵀ p), [(I - λ c_iᵀ) G, σ_i λ]⟩` for every λ ∈ Rⁿ (Alamo, Bravo and Camacho,
//!   "Guaranteed state estimation by zonotopes", Automatica 41(6), 2005, Property 1), and
//!   λ = G Gᵀ c_i / (c_iᵀ G Gᵀ c_i + σ_i²) minimises the Frobenius norm of its generators
//!   (the same gain as the zonotopic Kalman filter: Combastel, "Zonotopes and Kalman observers:
//!   gain optimality under distinct uncertainty paradigms and robust convergence", Automatica
//!   55, 2015, with P = G Gᵀ and R = σ_i²);
//! - **order reduction** (Girard 2005, [`ReductionMethod::Girard`]: the generators furthest
//!   from axis-aligned are kept, the rest boxed) to keep within the compiled capacity `P`,
//!   which only enlarges the set. The capacity sets how tight the set stays: for the double
//!   integrator with its position measured, P = 32 keeps the velocity's interval about 0.15 m/s
//!   wide where P = 12 lets it grow to about 1 m/s (the boxes of repeated reductions).
//!
//! So the set contains the true state at every step whenever the initial set does, the noise
//! stays within σ and the plant's step stays within the affine model ⊕ W (the set is not
//! wrapped: an angle that wraps past ±π leaves it). A measurement that
//! no state of X⁻ explains (the strip misses the set) means one of those bounds was broken: it
//! is an error ([`EstimateError::Inconsistent`]), never silently ignored. The derivation of the
//! strip update, and of W for the integrators (whose RK4 step is their exact flow), is in
//! `controller/core/DERIVATIONS.md`, section 8.
//!
//! # The extended Kalman filter
//! [`Ekf`] is the point estimate a user compares with: prediction x⁻ = A_d x + B_d u + E_d,
//! P⁻ = A_d P A_dᵀ + Q, then one scalar update per output (equivalent to the joint update for
//! a diagonal R), with the covariance in Joseph form, P = (I - k cᵀ) P (I - k cᵀ)ᵀ + k r kᵀ, so
//! it stays symmetric and positive semi-definite in floating point.

use crate::Vector;
#[cfg(doc)]
use crate::zonotope::ReductionMethod;
use crate::zonotope::{MAX_DIM, ZonotopeError};
use core::fmt;
use heapless::Vec as HVec;

mod ekf;
mod model_error;
mod observe;
mod set;
#[cfg(test)]
mod tests;

pub use ekf::Ekf;
pub use model_error::model_error;
pub use observe::observability_rank;
pub use set::SetEstimator;

/// What is measured: outputs y_i = c_iᵀ x + v_i, each with its noise level (the bound σ_i of
/// |v_i| for the set-membership estimator, the standard deviation for the EKF).
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor<V: Vector> {
    rows: HVec<V, MAX_DIM>,
    noise: HVec<f64, MAX_DIM>,
}

impl<V: Vector> Sensor<V> {
    /// Outputs with rows `rows` of C and noise levels `noise` (one per row).
    ///
    /// # Errors
    /// [`EstimateError::Sensor`] for no row, more rows than the state has components, a row of
    /// zeros or not finite, a count of noise levels that is not the rows', or a noise level that
    /// is negative or not finite.
    pub fn new(rows: &[V], noise: &[f64]) -> Result<Self, EstimateError> {
        let bad = |what| Err(EstimateError::Sensor { what });
        if rows.is_empty() || rows.len() > V::DIM {
            return bad("the number of outputs (1 up to the state's dimension)");
        }
        if noise.len() != rows.len() {
            return bad("the number of noise levels (one per output)");
        }
        if rows.iter().any(|r| !r.is_finite() || r.dot(*r) == 0.0) {
            return bad("an output row (finite, not all zero)");
        }
        if noise.iter().any(|s| !(s.is_finite() && *s >= 0.0)) {
            return bad("a noise level (finite, >= 0)");
        }
        let mut s = Self {
            rows: HVec::new(),
            noise: HVec::new(),
        };
        // Cannot fail: at most V::DIM <= MAX_DIM of each, checked above.
        let _ = s.rows.extend_from_slice(rows);
        let _ = s.noise.extend_from_slice(noise);
        Ok(s)
    }

    /// The components `axes` of the state, each with its noise level (C's rows unit vectors).
    ///
    /// # Errors
    /// As [`Sensor::new`], and [`EstimateError::Sensor`] for an axis past the state's dimension.
    pub fn components(axes: &[usize], noise: &[f64]) -> Result<Self, EstimateError> {
        if axes.iter().any(|&a| a >= V::DIM) {
            return Err(EstimateError::Sensor {
                what: "a measured component (below the state's dimension)",
            });
        }
        let mut rows: HVec<V, MAX_DIM> = HVec::new();
        for &a in axes.iter().take(MAX_DIM) {
            // Cannot fail: at most MAX_DIM pushed.
            let _ = rows.push(V::unit(a));
        }
        if axes.len() > MAX_DIM {
            return Err(EstimateError::Sensor {
                what: "the number of outputs (1 up to the state's dimension)",
            });
        }
        Self::new(&rows, noise)
    }

    /// The rows of C.
    #[must_use]
    pub fn rows(&self) -> &[V] {
        &self.rows
    }

    /// The noise levels, one per output.
    #[must_use]
    pub fn noise(&self) -> &[f64] {
        &self.noise
    }

    /// The number of outputs m.
    #[must_use]
    pub fn outputs(&self) -> usize {
        self.rows.len()
    }

    /// The noise-free outputs C x.
    #[must_use]
    pub fn measure(&self, x: V) -> HVec<f64, MAX_DIM> {
        self.rows.iter().map(|c| c.dot(x)).collect()
    }
}

/// Why an estimator step failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EstimateError {
    /// A sensor description is refused; `what` names the part and what it must be.
    Sensor {
        /// The part, with its rule.
        what: &'static str,
    },
    /// A measurement vector of the wrong length.
    Outputs {
        /// The sensor's outputs.
        expected: usize,
        /// The measurement's length.
        found: usize,
    },
    /// A measurement, input or model value is NaN or infinite.
    NonFinite {
        /// Which value.
        what: &'static str,
    },
    /// The compiled capacity cannot hold a step: P must be at least 2 n + m.
    Capacity {
        /// The capacity P.
        capacity: usize,
        /// What a step needs.
        needed: usize,
    },
    /// Output `output`'s strip misses the predicted set: no state the model allows explains the
    /// measurement, so a declared bound (noise, model error, the initial set) was broken.
    Inconsistent {
        /// The output.
        output: usize,
        /// |y_i - c_iᵀ p| (the measurement's distance from the centre's output).
        residual: f64,
        /// The largest the residual can be: the set's extent along c_i plus σ_i.
        bound: f64,
    },
    /// A covariance update lost positive definiteness (the innovation variance was not
    /// positive): the noise levels or Q are degenerate.
    Covariance {
        /// The output.
        output: usize,
    },
    /// No bound of the model error for this system, or none for this step (far too long for
    /// the set).
    NoModelError {
        /// The system's name.
        system: &'static str,
    },
    /// A zonotope operation failed.
    Zonotope(ZonotopeError),
}

impl From<ZonotopeError> for EstimateError {
    fn from(e: ZonotopeError) -> Self {
        Self::Zonotope(e)
    }
}

impl fmt::Display for EstimateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Sensor { what } => write!(f, "sensor refused: {what}"),
            Self::Outputs { expected, found } => write!(
                f,
                "a measurement has {found} outputs; the sensor has {expected}"
            ),
            Self::NonFinite { what } => write!(f, "{what} is not finite (NaN or infinite)"),
            Self::Capacity { capacity, needed } => write!(
                f,
                "the estimate's zonotope holds {capacity} generators; a step needs {needed} \
                 (2 n + m): compile with a larger capacity"
            ),
            Self::Inconsistent {
                output,
                residual,
                bound,
            } => write!(
                f,
                "output {output}'s measurement is {residual:?} from the estimate's, more than \
                 the {bound:?} the set and the noise bound allow: the noise, the model error or \
                 the initial set broke its declared bound"
            ),
            Self::Covariance { output } => write!(
                f,
                "the EKF's innovation variance for output {output} is not positive: give \
                 noise levels > 0 or a positive definite Q"
            ),
            Self::NoModelError { system } => write!(
                f,
                "no bound of the model error of {system} over this step: give the model error \
                 box yourself, or a shorter dt"
            ),
            Self::Zonotope(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for EstimateError {}
