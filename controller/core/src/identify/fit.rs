//! The equation-error fit (module docs, "The regression", "Method", "Sensor noise", "Held state
//! columns"): the identified model's centred form [`Fit`], the regression's settings, and the
//! square-root least-squares fit of a window of transitions.

use super::matrix::givens_row;
#[cfg(doc)]
use super::refine_output_error;
use super::window::{Transition, TransitionWindow};
use super::{IdentifyError, MAX_P, diff};
use crate::discretize::DiscreteModel;
#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;
use crate::{Matrix, Vector};

/// An identified local model in the regression's centred form: x_{k+1} = x_k + (A_d - I)
/// (x_k - x_ref) + B_d u_k + g.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit<V: Vector> {
    /// A_d.
    pub ad: V::Matrix,
    /// B_d.
    pub bd: V,
    /// g: the increment at x_ref with u = 0.
    pub g: V,
    /// The state the fit is centred at (the replan's state).
    pub x_ref: V,
    /// The input's excitation (module docs): the part of the input's scaled column that the
    /// states and the constant do not explain, in [0, 1] (a held fit, "Held state columns":
    /// the constant alone); 1 for the prior models.
    pub excitation: f64,
    /// Transitions used.
    pub samples: usize,
}

impl<V: Vector> Fit<V> {
    /// The model that predicts no motion (x_{k+1} = x_k): the ridge's target before any fit.
    #[must_use]
    pub fn persistence(x_ref: V) -> Self {
        Self {
            ad: <V::Matrix as Matrix<V>>::IDENTITY,
            bd: V::ZERO,
            g: V::ZERO,
            x_ref,
            excitation: 1.0,
            samples: 0,
        }
    }

    /// The centred form of a discrete model (e.g. the Jacobian model's), at `x_ref`.
    #[must_use]
    pub fn from_discrete(model: &DiscreteModel<V>, x_ref: V) -> Self {
        Self {
            ad: model.ad,
            bd: model.bd,
            g: model.step(x_ref, 0.0) - x_ref,
            x_ref,
            excitation: 1.0,
            samples: 0,
        }
    }

    /// The same model centred at `x0` (angles: the short way round from x_ref).
    #[must_use]
    pub fn recentred(&self, x0: V, angles: &[usize]) -> Self {
        let id = <V::Matrix as Matrix<V>>::IDENTITY;
        let shift = diff(x0, self.x_ref, angles);
        Self {
            g: self.g + (self.ad - id) * shift,
            x_ref: x0,
            ..*self
        }
    }

    /// The model in absolute coordinates (eq. 16) around x_ref: E_d = g - (A_d - I) x_ref.
    #[must_use]
    pub fn discrete(&self, dt: f64) -> DiscreteModel<V> {
        let id = <V::Matrix as Matrix<V>>::IDENTITY;
        DiscreteModel {
            ad: self.ad,
            bd: self.bd,
            ed: self.g - (self.ad - id) * self.x_ref,
            dt,
        }
    }

    /// Entry (row r, column c) of M = [A_d - I | B_d | g].
    pub(super) fn m(&self, r: usize, c: usize) -> f64 {
        let n = V::DIM;
        if c < n {
            self.ad.get(r, c) - if r == c { 1.0 } else { 0.0 }
        } else if c == n {
            self.bd[r]
        } else {
            self.g[r]
        }
    }
}

/// The regression's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Regression {
    /// Transitions used (the newest `window`).
    pub window: usize,
    /// Forgetting factor lambda in (0, 1].
    pub forgetting: f64,
    /// Ridge weight rho >= 0, a fraction of the data's weight.
    pub prior_weight: f64,
    /// The measured states' noise: standard deviation sigma_i per state component (zeros, or
    /// anything not above 0: noise-free data, the plain least squares). With noise the fit is
    /// bias-compensated (module docs, "Sensor noise").
    pub noise_sd: [f64; 4],
    /// With noise: the noise ridge's weight mu >= 0 (module docs, "Sensor noise"): a state
    /// column follows the data where its RMS variation over the window is well above
    /// sqrt(1 + mu) sigma_j, the prior below.
    pub noise_weight: f64,
    /// Gauss-Newton steps of the output-error refinement ([`refine_output_error`], module docs
    /// "Output error"); 0: none, the equation-error fit alone.
    pub output_error_iterations: usize,
    /// The output-error refinement's ridge weight r >= 0 towards "no motion" (M = 0).
    pub output_error_ridge: f64,
    /// While the window holds fewer transitions than this, the fit keeps the prior's state
    /// columns of A_d and fits only B_d and g (module docs, "Held state columns"); 0: never.
    pub hold_state_below: usize,
}

/// Fits the local model at `x0` to the newest `reg.window` transitions of `data`, with the ridge
/// towards `prior` (module docs). `angles`: the state components that are angles. Never
/// allocates.
///
/// # Errors
/// [`IdentifyError::NotEnoughData`] below n + 2 transitions, [`IdentifyError::NonFinite`],
/// [`IdentifyError::RankDeficient`] (only without a ridge).
pub fn fit<V: Vector, const W: usize>(
    data: &TransitionWindow<V, W>,
    x0: V,
    angles: &[usize],
    reg: &Regression,
    prior: &Fit<V>,
) -> Result<Fit<V>, IdentifyError> {
    let n = V::DIM;
    let p = n + 2;
    let count = data.len().min(reg.window);
    if count < p {
        return Err(IdentifyError::NotEnoughData {
            have: count,
            need: p,
        });
    }
    if !x0.is_finite() {
        return Err(IdentifyError::NonFinite);
    }
    let prior = prior.recentred(x0, angles);
    // Held state columns: the increments less the prior's state part, on [1; u] alone.
    let hold = data.len() < reg.hold_state_below;
    // The rows once (angles wrapped), then the column scales: the weighted RMS of each column.
    let mut rows = [([0.0_f64; MAX_P], V::ZERO); W];
    for (age, slot) in rows.iter_mut().enumerate().take(count) {
        *slot = regression_row(data.get(age), x0, angles, &prior, hold);
    }
    let (scale, total) = column_scales(&rows[..count], p, reg.forgetting);
    let mut r = [[0.0_f64; MAX_P]; MAX_P];
    let mut z = [[0.0_f64; 4]; MAX_P];
    fold_data(
        &mut r,
        &mut z,
        &rows[..count],
        &scale,
        (hold, reg.forgetting),
    );
    // The input's column (scaled to norm sqrt(W)) orthogonal to the states' and the constant's.
    let excitation = (r[n + 1][n + 1].abs() / total.sqrt()).min(1.0);
    fold_ridges(&mut r, &mut z, reg, &prior, (&scale, total), hold);
    let rmax = (0..p).fold(0.0_f64, |m, k| m.max(r[k][k].abs()));
    for k in 0..p {
        // (A NaN pivot is rank deficient too.)
        if r[k][k].abs().partial_cmp(&(rmax * 1e-14)) != Some(core::cmp::Ordering::Greater) {
            return Err(IdentifyError::RankDeficient);
        }
    }
    if reg.noise_sd[..n].iter().any(|&sd| sd > 0.0) && !hold {
        compensate_noise(&r, &mut z, reg, &prior, (&scale, total));
    }
    // Back substitution: R theta = Z, theta (p x n) the scaled M^T.
    let theta = back_substitute(&r, &z, p, n);
    let m = |i: usize, j: usize| theta[j][i] / scale[j];
    // (Held: the prior's columns as they are, not through the scaling's rounding.)
    let ad = if hold {
        prior.ad
    } else {
        <V::Matrix as Matrix<V>>::from_fn(|i, j| m(i, j) + if i == j { 1.0 } else { 0.0 })
    };
    let out = Fit {
        ad,
        bd: V::from_fn(|i| m(i, n + 1)),
        g: V::from_fn(|i| m(i, n)),
        x_ref: x0,
        excitation,
        samples: count,
    };
    if !(out.ad.is_finite() && out.bd.is_finite() && out.g.is_finite()) {
        return Err(IdentifyError::NonFinite);
    }
    Ok(out)
}

/// The regression row of transition `t` for the fit at `x0` ([`fit`]): the regressor phi in the
/// internal column order [z; 1; u] and the increment d (with `hold`, less the prior's state
/// part).
fn regression_row<V: Vector>(
    t: Transition<V>,
    x0: V,
    angles: &[usize],
    prior: &Fit<V>,
    hold: bool,
) -> ([f64; MAX_P], V) {
    let n = V::DIM;
    let z = diff(t.x, x0, angles);
    let mut d = diff(t.next, t.x, angles);
    if hold {
        for i in 0..n {
            for j in 0..n {
                d[i] -= prior.m(i, j) * z[j];
            }
        }
    }
    let mut phi = [0.0; MAX_P];
    for i in 0..n {
        phi[i] = z[i];
    }
    // Internal order [z; 1; u]: the input last, so its pivot measures the excitation.
    phi[n] = 1.0;
    phi[n + 1] = t.u;
    (phi, d)
}

/// The column scales s_j of the first `p` columns of `rows` (newest first, weight
/// `forgetting`^age): the weighted RMS of each column (1 for a column that is 0 throughout),
/// and the total weight W.
fn column_scales<V: Vector>(
    rows: &[([f64; MAX_P], V)],
    p: usize,
    forgetting: f64,
) -> ([f64; MAX_P], f64) {
    let mut sum_sq = [0.0_f64; MAX_P];
    let (mut weight, mut total) = (1.0_f64, 0.0_f64);
    for (phi, _) in rows {
        for j in 0..p {
            sum_sq[j] += weight * phi[j] * phi[j];
        }
        total += weight;
        weight *= forgetting;
    }
    let mut scale = [1.0_f64; MAX_P];
    for j in 0..p {
        let s = (sum_sq[j] / total).sqrt();
        if s.is_finite() && s > 0.0 {
            scale[j] = s;
        }
    }
    (scale, total)
}

/// Folds the scaled, weighted data `rows` (newest first, weight `forgetting`^age) into the
/// triangular system (`r`, `z`); with `hold`, on the [1; u] columns alone, the state columns'
/// pivots set to 1.
fn fold_data<V: Vector>(
    r: &mut [[f64; MAX_P]; MAX_P],
    z: &mut [[f64; 4]; MAX_P],
    rows: &[([f64; MAX_P], V)],
    scale: &[f64; MAX_P],
    (hold, forgetting): (bool, f64),
) {
    let n = V::DIM;
    let p = n + 2;
    let mut weight = 1.0_f64;
    for (phi, d) in rows {
        let sw = weight.sqrt();
        let mut a = [0.0; MAX_P];
        for j in usize::from(hold) * n..p {
            a[j] = sw * phi[j] / scale[j];
        }
        let mut b = [0.0; 4];
        for i in 0..n {
            b[i] = sw * d[i];
        }
        givens_row(r, z, p, n, &mut a, &mut b);
        weight *= forgetting;
    }
    if hold {
        // The state columns' rows of R are untouched (their entries were 0): unit pivots, so
        // that the rank check and the back substitution pass; the [1; u] rows are solved
        // without them, and A_d is the prior's as it is (below).
        for j in 0..n {
            r[j][j] = 1.0;
        }
    }
}

/// Folds the ridge rows into (`r`, `z`): the prior's (weight `reg.prior_weight`), then the
/// sensor noise's (module docs, "Sensor noise", part 1), with the column scales and the total
/// weight W of the data.
fn fold_ridges<V: Vector>(
    r: &mut [[f64; MAX_P]; MAX_P],
    z: &mut [[f64; 4]; MAX_P],
    reg: &Regression,
    prior: &Fit<V>,
    (scale, total): (&[f64; MAX_P], f64),
    hold: bool,
) {
    let n = V::DIM;
    let p = n + 2;
    // Internal column j (order [z; 1; u]) as a column of M = [A_d - I | B_d | g].
    let column = |j: usize| match j {
        j if j < n => j,
        j if j == n => n + 1,
        _ => n,
    };
    // The prior's rows: sqrt(rho W) e_j^T (scaled coordinates) against sqrt(rho W) s_j P_j^T.
    let sq = (reg.prior_weight * total).sqrt();
    if sq > 0.0 {
        for j in usize::from(hold) * n..p {
            let mut a = [0.0; MAX_P];
            a[j] = sq;
            let mut b = [0.0; 4];
            for i in 0..n {
                b[i] = sq * scale[j] * prior.m(i, column(j));
            }
            givens_row(r, z, p, n, &mut a, &mut b);
        }
    }
    // Sensor noise, part 1 (module docs): the noise ridge, sqrt(mu W) sigma_j (e_j / s_j) against
    // sqrt(mu W) sigma_j P_j for each state column j.
    if reg.noise_weight > 0.0 && !hold {
        for j in 0..n {
            let sd = reg.noise_sd[j];
            if sd > 0.0 {
                let c = (reg.noise_weight * total).sqrt() * sd;
                let mut a = [0.0; MAX_P];
                a[j] = c / scale[j];
                let mut b = [0.0; 4];
                for i in 0..n {
                    b[i] = c * prior.m(i, j);
                }
                givens_row(r, z, p, n, &mut a, &mut b);
            }
        }
    }
}

/// The sensor noise's compensation in the right-hand sides `z` (module docs, "Sensor noise",
/// part 2), with the column scales and the total weight W of the data.
fn compensate_noise<V: Vector>(
    r: &[[f64; MAX_P]; MAX_P],
    z: &mut [[f64; 4]; MAX_P],
    reg: &Regression,
    prior: &Fit<V>,
    (scale, total): (&[f64; MAX_P], f64),
) {
    let n = V::DIM;
    let p = n + 2;
    // Sensor noise, part 2 (module docs): the normal equations R^T R theta = R^T Z + C, with
    // C's row j < n equal to W sigma_j^2 (row j of A_p^T) / s_j in scaled coordinates;
    // R^T Y = C by forward substitution, then Z + Y in place of Z.
    let mut c = [[0.0_f64; 4]; MAX_P];
    for (j, cj) in c.iter_mut().enumerate().take(n) {
        // (Only positive deviations count, as in the noise ridge.)
        let sd = reg.noise_sd[j];
        let var = if sd > 0.0 { sd * sd } else { 0.0 };
        for i in 0..n {
            cj[i] = total * var * prior.ad.get(i, j) / scale[j];
        }
    }
    for k in 0..p {
        for i in 0..n {
            let mut s = c[k][i];
            for j in 0..k {
                s -= r[j][k] * c[j][i];
            }
            c[k][i] = s / r[k][k];
            z[k][i] += c[k][i];
        }
    }
}

/// Back substitution: the solution theta (p x n) of R theta = Z for the triangular `r` (p x p)
/// and the `n` right-hand sides `z`.
fn back_substitute(
    r: &[[f64; MAX_P]; MAX_P],
    z: &[[f64; 4]; MAX_P],
    p: usize,
    n: usize,
) -> [[f64; 4]; MAX_P] {
    let mut theta = [[0.0_f64; 4]; MAX_P];
    for k in (0..p).rev() {
        for i in 0..n {
            let mut s = z[k][i];
            for j in k + 1..p {
                s -= r[k][j] * theta[j][i];
            }
            theta[k][i] = s / r[k][k];
        }
    }
    theta
}
