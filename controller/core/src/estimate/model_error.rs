//! [`model_error`]: the box W that bounds what the affine prediction of eq. (16) misses of the
//! plant's step from a set (controller/core/DERIVATIONS.md, section 8, "The model error").

use super::EstimateError;
use crate::discretize::exp_and_phi;
#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;
use crate::zonotope::Zonotope;
use crate::{Dynamics, Matrix, Vector};

/// Doublings of the a-priori enclosure tried before giving up ([`model_error`]).
const ENCLOSURE_TRIES: usize = 8;

/// Half-widths w with |x_{k+1} - (A_d x_k + B_d u + E_d)| <= w for every x_k in `set`, where
/// the affine model is `d` linearised at the set's centre under `u` and discretised at `dt`,
/// and x_{k+1} is the exact flow of `d` over dt under the constant `u`; plus an allowance for
/// the plant's RK4 step against that flow.
///
/// How (DERIVATIONS.md, section 8): the states of the step stay in a box B around the centre
/// (an a-priori enclosure: B = R + dt F(B) holds with F a bound of |f| over B); over B the
/// linearisation misses at most r = `d.linearisation_remainder(c, B, u)`; that error, passed
/// through the linear flow, is at most Φ(|A|) r with Φ(|A|) = ∫₀^dt e^{|A| s} ds (|e^{A s}| <=
/// e^{|A| s} elementwise). RK4's own error adds (L dt)⁵ / 60 e^{L dt} ‖F‖ / L, L = ‖A‖∞ + the
/// remainder's slopes: twice the local error of RK4 on an affine system (h Σ_{k>=4} (hA)^k /
/// (k+1)! f), an allowance, not a proof for a nonlinear f.
///
/// The set is not wrapped: an angle that wraps past ±π leaves it (keep the angles' sets
/// away from ±π, or unwrap the measurements).
///
/// # Errors
/// [`EstimateError::NoModelError`] if `d` has no remainder bound, or no enclosure is found
/// (a step far too long for the set); [`EstimateError::NonFinite`] for a `dt` that is not
/// finite and > 0 or a non-finite `u`.
pub fn model_error<D: Dynamics, const P: usize>(
    d: &D,
    set: &Zonotope<D::State, P>,
    u: f64,
    dt: f64,
) -> Result<D::State, EstimateError> {
    let none = EstimateError::NoModelError { system: d.name() };
    if !(dt.is_finite() && dt > 0.0 && u.is_finite()) {
        return Err(EstimateError::NonFinite {
            what: "the step dt (> 0) or the input",
        });
    }
    let c = set.center();
    let (lo, hi) = set.interval_hull();
    let radius = (hi - lo) * 0.5;
    let (a, _) = d.jacobians(c, u);
    let abs_a = <D::State as Vector>::Matrix::from_fn(|i, j| a.get(i, j).abs());
    let fc = d.f(c, u).abs();
    // |f| over the box of half-widths b: |f(c)| + |A| b + the remainder over b.
    let f_bound = |b: D::State| -> Option<D::State> {
        Some(fc + abs_a * b + d.linearisation_remainder(c, b, u)?)
    };
    let mut enclosure = radius + f_bound(radius).ok_or(none)? * (2.0 * dt);
    let mut found = false;
    for _ in 0..ENCLOSURE_TRIES {
        let need = radius + f_bound(enclosure).ok_or(none)? * dt;
        if (0..D::State::DIM).all(|i| need[i] <= enclosure[i]) {
            found = true;
            break;
        }
        enclosure = need * 2.0;
    }
    if !found {
        return Err(none);
    }
    let r = d.linearisation_remainder(c, enclosure, u).ok_or(none)?;
    let (_, phi_abs) = exp_and_phi::<D::State>(abs_a, dt).map_err(|_| none)?;
    let linearisation = phi_abs * r;
    // The remainder's slope along each axis over the enclosure, by a difference: for a
    // remainder quadratic in b, (r(b + b_j e_j) - r(b)) / b_j = 3 Q b_j >= its slope 2 Q b_j.
    let mut slope = 0.0;
    for j in 0..D::State::DIM {
        if enclosure[j] > 0.0 {
            let wider = enclosure + D::State::unit(j) * enclosure[j];
            let r2 = d.linearisation_remainder(c, wider, u).ok_or(none)?;
            slope += (r2 - r).norm_linf() / enclosure[j];
        }
    }
    let l = (0..D::State::DIM)
        .map(|i| (0..D::State::DIM).map(|j| a.get(i, j).abs()).sum::<f64>())
        .fold(0.0f64, f64::max)
        + slope;
    // RK4 on x' = A x + b misses the flow by h sum_{k>=4} (hA)^k / (k+1)! f, at most
    // (L h)^5 / 120 e^{L h} |f| / L; doubled.
    let ld = l * dt;
    let rk4 = if l > 0.0 {
        ld.powi(5) / 60.0 * ld.exp() * f_bound(enclosure).ok_or(none)?.norm_linf() / l
    } else {
        0.0
    };
    let w = linearisation + D::State::from_fn(|_| rk4);
    if !w.is_finite() {
        return Err(none);
    }
    Ok(w)
}
