//! The continuous-time counterpart of an identified model (module docs, "Continuous time"):
//! what the grid backend solves and eq. (21)'s B.

use super::IdentifyError;
use super::matrix::{log_matrix, solve};
use crate::discretize::{DiscreteModel, exp_and_phi};
use crate::{LinearModel, Vector};

/// The continuous-time model x' = A x + B u + E whose exact zero-order hold with period `dt` is
/// `model` (module docs): what the grid backend solves and eq. (21)'s B.
///
/// # Errors
/// [`IdentifyError::NoContinuousModel`] when A_d has no usable real logarithm or Phi is singular.
pub fn continuous<V: Vector>(model: &DiscreteModel<V>) -> Result<LinearModel<V>, IdentifyError> {
    let a = log_matrix::<V>(model.ad).ok_or(IdentifyError::NoContinuousModel)? * (1.0 / model.dt);
    let (_, phi) = exp_and_phi::<V>(a, model.dt).map_err(|_| IdentifyError::NoContinuousModel)?;
    let b = solve::<V>(phi, model.bd).ok_or(IdentifyError::NoContinuousModel)?;
    let e = solve::<V>(phi, model.ed).ok_or(IdentifyError::NoContinuousModel)?;
    let out = LinearModel { a, b, e };
    if !out.is_finite() {
        return Err(IdentifyError::NoContinuousModel);
    }
    Ok(out)
}
