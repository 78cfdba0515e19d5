//! Identified local models: the affine model x_{k+1} ~ A_d x_k + B_d u_k + E_d of
//! eq. (16), estimated from the transitions the controller observed, in place of the model's
//! Jacobians (eqs. 13-15) and their discretisation (eq. 18).
//!
//! # The regression
//! From the last N transitions (x_i, u_i, x_{i+1}) (a [`TransitionWindow`], fixed capacity, no
//! allocation) and the current state x0, with angle components taken the short way round:
//!
//! ```text
//! d_i = x_{i+1} - x_i,   z_i = x_i - x0,   phi_i = [z_i; u_i; 1]          (p = n + 2 entries)
//! d_i ~ M phi_i,   M = [A_d - I | B_d | g]                                 (n x p)
//! min_M  sum_i lambda^age_i |d_i - M phi_i|^2  +  rho W sum_j s_j^2 |M_j - P_j|^2
//! ```
//!
//! with lambda the forgetting factor (age 0 the newest transition), W = sum_i lambda^age_i, s_j
//! the weighted RMS of regressor column j (so rho is a fraction of the data's own weight in every
//! direction, independent of units) and P the prior's M (the ridge term: [`Fit::persistence`],
//! the previous fit, or the Jacobian model). Regressing the increment d_i rather than x_{i+1}
//! and centring at x0 keeps the columns on comparable scales. In absolute coordinates the
//! model is A_d, B_d and E_d = g - (A_d - I) x0 ([`Fit::discrete`]).
//!
//! # Method
//! Square-root information form: the scaled, weighted rows are folded into an upper
//! triangular R (p x p) and its right-hand side Z (p x n) one at a time by Givens rotations
//! (orthogonal: no normal equations, so the condition of the problem is not squared), then the
//! prior's p rows, then R (s M^T) = Z is solved by back substitution. O(N p (p + n)) flops.
//!
//! # Excitation
//! [`Fit::excitation`] is the input's: with the columns ordered [z; 1; u], the last pivot of
//! the scaled data part of R (before the prior's rows) over the u column's norm, the sine of
//! the angle between the input's column and the span of the states' and the constant's. It is
//! 1 for an input uncorrelated with the states and 0 when the input over the window is a
//! combination of them: a constant input, as bang-bang control gives away from its switches,
//! is collinear with the constant column, and B_d is then not determined by the data. The
//! policy trusts a fit only at or above `identify.min_excitation` (its previous fit otherwise).
//! The states' own directions need not all be excited (the Dubins car's x and y move together
//! along any one path, and do not enter its dynamics): there the ridge keeps the prior's
//! columns. (The whole regressor's condition number would say "ill-conditioned" for the
//! Dubins car at every replan, for directions that do not matter.)
//!
//! # Sensor noise
//! When the measured states are y_i = x_i + e_i with white noise of covariance
//! S = diag(sigma^2) (`Regression::noise_sd`, the setting `identify.noise`), the plain fit is
//! biased (errors in variables): e_i enters both the regressor z_i and, with the opposite sign,
//! the increment d_i, so E[Phi^T Lambda Phi] = G0 + W S and E[Phi^T Lambda D] = G0 M^T - W S
//! (S padded with zeros for the input and constant columns; G0 the noise-free Gram matrix).
//! A_d is pulled towards zero, and all the way to zero in any state direction the window does
//! not move in beyond the noise (the noisy Dubins car's plain fits, in development: A_d's
//! position diagonal near 0.5 instead of 1, "the position decays"). The fit is then
//!
//! ```text
//! (Phi^T Lambda Phi + R + mu W S) M^T = Phi^T Lambda D + R P^T + mu W S P^T + W S A_p^T
//! ```
//!
//! with R the ridge above and P the prior's M (A_p its A_d). In expectation (A_p^T = I + the
//! state block of P^T) this is
//!
//! ```text
//! (G0 + R + (1 + mu) W S) M^T = G0 M^T + R P^T + (1 + mu) W S P^T
//! ```
//!
//! the bias-compensated least-squares estimate (whose Gram matrix would be G0 alone) with a
//! ridge (1 + mu) W S towards the prior: the noise no longer pulls A_d towards zero, and each
//! state column follows the data where its RMS variation over the window is well above
//! sqrt(1 + mu) sigma_j, the prior's column below (where the plain compensated estimate would
//! be the difference of two noise terms of equal mean and swing wildly). It is unbiased only
//! where the data's variation dominates, or where the prior is right. `noise_weight` mu is the
//! setting `identify.noise_weight` (64 by default). The expectations take the regressors'
//! noise independent of the inputs; in closed loop u_k is computed from the noisy x_k, which
//! biases B_d a little more. In square-root form the noise ridge is n more Givens rows, and
//! the compensation C = W S A_p^T (p x n, rows j < n: W sigma_j^2 A_p[:, j]^T / s_j in scaled
//! coordinates) enters the right-hand side as R^T Y = C (forward substitution), Z + Y.
//!
//! # Output error
//! The one-step rows above compare each increment with the model's prediction from the
//! *measured* state, so with sensor noise every row carries two noise samples against one
//! step's motion. The model's prediction over a whole run weighs the parameters differently: a
//! heading error of e moves the Dubins car's simulated position by about k dt V e after k
//! steps, against the same sensor noise. With `output_error_iterations` > 0 the
//! equation-error fit is refined ([`refine_output_error`]) on the newest chained run of L
//! transitions (each starting where the previous ended; y_0 .. y_L the measured states, u_k the
//! inputs) by Gauss-Newton on
//!
//! ```text
//! min over M, delta   sum_k lambda^(L - k) sum_i (y_k,i - xh_k,i)^2 / sigma_i^2
//!                   + r L sum_ij s_j^2 M_ij^2 / sigma_i^2
//! xh_0 = y_0 + delta,   xh_{k+1} = xh_k + M [xh_k - x0; u_k; 1]
//! ```
//!
//! (the output error of the model's own simulation from a fitted first state; sigma_i = 1 for
//! a component without a noise level; s_j the RMS of regressor column j over the run; the
//! ridge r, `output_error_ridge`, pulls towards M = 0, "no motion", with the same weight in
//! every direction relative to the data's scale). The sensitivities S_k = d xh_k / d(M, delta)
//! follow S_{k+1} = S_k + M_z S_k + d(M phi_k)/dM (M_z the state columns), and each step
//! solves the least-squares problem [J; ridge rows] d = [r; -ridge rows theta] in square-root
//! form (Givens rotations, as the equation-error fit: the normal equations would square the
//! condition number). Cost O(L n (n p + n)^2) a step, for three steps 21-31 times the
//! equation-error fit's (book, "Cost and allocation"). Gauss-Newton converges only linearly
//! here (the residuals are the noise, not small): a few steps refine the equation-error fit
//! rather than reach the optimum, and the iterate of least cost is kept (the start included:
//! a step may raise the cost). Fewer than p + 2 chained transitions (the first fits after the
//! start-up), or a refinement that fails: the equation-error fit as it is (the latter counted,
//! `refine_failures` in the summary).
//!
//! Measured (book, "The output-error refinement"): on the noisy Dubins car the refined fits
//! are the more accurate in closed loop, and more runs reach; the ridge's weight does not
//! follow the output error's curvature along the input's and the constant's columns (small for
//! a switching input), so on noise-free data and on the pendulum it pulls B_d far from the
//! truth. Off by default.
//!
//! # Held state columns
//! From n + 2 transitions (the start-up's) the fit has as many equations per component as
//! unknowns, and under sensor noise the state columns of A_d are then mostly noise. With
//! `hold_state_below` = T ([`Regression`], the setting `identify.state_after`), while the
//! window holds fewer than T transitions the fit keeps the prior's state columns (the
//! identity with no model: no coupling between the states) and fits only B_d and g, by the
//! same weighted ridge least squares on the increments less the prior's state part:
//!
//! ```text
//! d_i - (A_p - I) z_i ~ B_d u_i + g          (rows [u_i; 1]; no noise ridge or compensation:
//!                                             the regressors are noise-free)
//! ```
//!
//! and the output-error refinement then moves B_d, g and the first state only. The
//! excitation of a held fit is the input's column against the constant's alone (the states
//! are not regressors then). A model with A_d = I still has the offset's motion and the
//! input's effect on every component; what it lacks is how a state's change feeds into the
//! others, which the later fits add from a longer window. Measured (book, "Held state
//! columns"): on the noisy Dubins car the first plan decides most runs, and from five noisy
//! transitions it was a coin toss; with 8 start-up steps and T = 46, 91-95 % of the no-model
//! runs reach from either start (56-72 % without). The pendulum, whose fall needs gravity's
//! coupling at once, is lost with it.
//!
//! # Continuous time
//! The grid backend solves the HJ PDE of the continuous model x' = A x + B u + E (eq. 7), and
//! eq. (21) uses B. [`continuous`] inverts the zero-order hold: A = log(A_d) / dt (inverse
//! scaling and squaring: Denman-Beavers square roots until ||A_d^(1/2^s) - I||_1 <= 1/4, then
//! the series of log(I + X)), and B = Phi^-1 B_d, E = Phi^-1 E_d with Phi = integral_0^dt
//! e^{A s} ds (the same `exp_and_phi` as eq. 18), so that discretising the result gives the
//! identified model back.

mod continuous;
mod error;
mod fit;
mod matrix;
mod output_error;
mod window;

pub use continuous::continuous;
pub use error::IdentifyError;
pub use fit::{Fit, Regression, fit};
pub use output_error::refine_output_error;
pub use window::TransitionWindow;

use crate::{Vector, wrap_angle};

/// The largest window of transitions the policy keeps ([`TransitionWindow`]'s capacity there).
pub const MAX_WINDOW: usize = 64;

/// The largest regressor size p = n + 2 (states of dimension up to 4).
const MAX_P: usize = 6;

/// The output-error refinement's largest parameter count n p + n (n = 4, p = 6).
const MAX_OE: usize = 4 * MAX_P + 4;

/// `a - b` with the components in `angles` wrapped to [-pi, pi) (the short way round).
fn diff<V: Vector>(a: V, b: V, angles: &[usize]) -> V {
    let mut d = a - b;
    for &i in angles {
        d[i] = wrap_angle(d[i]);
    }
    d
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod closed_loop_tests;
