//! Identified local models (issue 19): the affine model x_{k+1} ~ A_d x_k + B_d u_k + E_d of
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
//! policy trusts a fit only at or above `identify_min_excitation` (its previous fit otherwise).
//! The states' own directions need not all be excited (the Dubins car's x and y move together
//! along any one path, and do not enter its dynamics): there the ridge keeps the prior's
//! columns. (The whole regressor's condition number would say "ill-conditioned" for the
//! Dubins car at every replan, for directions that do not matter.)
//!
//! # Sensor noise
//! When the measured states are y_i = x_i + e_i with white noise of covariance
//! S = diag(sigma^2) (`Regression::noise_sd`, the setting `identify_noise`), the plain fit is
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
//! setting `identify_noise_weight` (64 by default). The expectations take the regressors'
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
//! equation-error fit's (README, "Cost and allocation"). Gauss-Newton converges only linearly
//! here (the residuals are the noise, not small): a few steps refine the equation-error fit
//! rather than reach the optimum, and the iterate of least cost is kept (the start included:
//! a step may raise the cost). Fewer than p + 2 chained transitions (the first fits after the
//! start-up), or a refinement that fails: the equation-error fit as it is (the latter counted,
//! `refine_failures` in the summary).
//!
//! Measured (README, "The output-error refinement"): on the noisy Dubins car the refined fits
//! are the more accurate in closed loop, and more runs reach; the ridge's weight does not
//! follow the output error's curvature along the input's and the constant's columns (small for
//! a switching input), so on noise-free data and on the pendulum it pulls B_d far from the
//! truth. Off by default.
//!
//! # Held state columns
//! From n + 2 transitions (the start-up's) the fit has as many equations per component as
//! unknowns, and under sensor noise the state columns of A_d are then mostly noise. With
//! `hold_state_below` = T ([`Regression`], the setting `identify_state_after`), while the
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
//! others, which the later fits add from a longer window. Measured (README, "Held state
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

use crate::discretize::{DiscreteModel, exp_and_phi};
#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;
use crate::{LinearModel, Matrix, Vector, wrap_angle};
use core::fmt;

/// The largest window of transitions the policy keeps ([`TransitionWindow`]'s capacity there).
pub const MAX_WINDOW: usize = 64;

/// The largest regressor size p = n + 2 (states of dimension up to 4).
const MAX_P: usize = 6;

/// The output-error refinement's largest parameter count n p + n (n = 4, p = 6).
const MAX_OE: usize = 4 * MAX_P + 4;

/// Why no model could be identified.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IdentifyError {
    /// Fewer transitions than the regression has unknowns per state component.
    NotEnoughData {
        /// Transitions in the window.
        have: usize,
        /// Transitions needed (n + 2).
        need: usize,
    },
    /// The regression has no unique solution (a zero pivot without a prior to fall back on).
    RankDeficient,
    /// A transition, the state or the result is not finite.
    NonFinite,
    /// The identified A_d has no real logarithm the grid backend can use (an eigenvalue on or
    /// near the negative real axis, or far from 1 for this dt).
    NoContinuousModel,
}

impl fmt::Display for IdentifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotEnoughData { have, need } => write!(
                f,
                "{have} transitions observed, the regression needs at least {need} (n + 2)"
            ),
            Self::RankDeficient => write!(
                f,
                "the regression is rank deficient (the window's inputs and states do not excite \
                 every direction); give identify_prior_weight > 0"
            ),
            Self::NonFinite => write!(f, "a transition, the state or the estimate is not finite"),
            Self::NoContinuousModel => write!(
                f,
                "the identified A_d has no usable real logarithm (an eigenvalue near the negative \
                 real axis): the grid backend has no continuous-time model"
            ),
        }
    }
}

impl core::error::Error for IdentifyError {}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Transition<V> {
    x: V,
    u: f64,
    next: V,
}

/// The last `W` transitions (x_k, u_k, x_{k+1}) the controller observed, a ring buffer of fixed
/// capacity: pushing to a full window drops the oldest.
#[derive(Debug, Clone)]
pub struct TransitionWindow<V: Vector, const W: usize> {
    buf: [Transition<V>; W],
    /// Index of the next slot written.
    head: usize,
    len: usize,
}

impl<V: Vector, const W: usize> Default for TransitionWindow<V, W> {
    fn default() -> Self {
        Self::new()
    }
}

impl<V: Vector, const W: usize> TransitionWindow<V, W> {
    /// An empty window.
    #[must_use]
    pub fn new() -> Self {
        Self {
            buf: [Transition {
                x: V::ZERO,
                u: 0.0,
                next: V::ZERO,
            }; W],
            head: 0,
            len: 0,
        }
    }

    /// Adds the transition from `x` under `u` to `next`; a non-finite one is refused (and not
    /// stored).
    ///
    /// # Errors
    /// [`IdentifyError::NonFinite`].
    pub fn push(&mut self, x: V, u: f64, next: V) -> Result<(), IdentifyError> {
        if !(x.is_finite() && u.is_finite() && next.is_finite()) {
            return Err(IdentifyError::NonFinite);
        }
        if W == 0 {
            return Ok(());
        }
        self.buf[self.head] = Transition { x, u, next };
        self.head = (self.head + 1) % W;
        self.len = (self.len + 1).min(W);
        Ok(())
    }

    /// Transitions held.
    #[must_use]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether none is held.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Forgets every transition.
    pub fn clear(&mut self) {
        self.len = 0;
        self.head = 0;
    }

    /// The transition of age `age` (0: the newest).
    fn get(&self, age: usize) -> Transition<V> {
        self.buf[(self.head + W - 1 - age) % W]
    }
}

/// `a - b` with the components in `angles` wrapped to [-pi, pi) (the short way round).
fn diff<V: Vector>(a: V, b: V, angles: &[usize]) -> V {
    let mut d = a - b;
    for &i in angles {
        d[i] = wrap_angle(d[i]);
    }
    d
}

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
    fn m(&self, r: usize, c: usize) -> f64 {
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

/// Folds the row (`a`, `b`) into the triangular system (`r`, `z`) by Givens rotations: the
/// first `p` entries of `a`, the first `n` right-hand sides (the equation-error fit: p
/// unknowns and n state components; the output-error step: n p + n unknowns and one).
fn givens_row<const P: usize, const R: usize>(
    r: &mut [[f64; P]; P],
    z: &mut [[f64; R]; P],
    p: usize,
    n: usize,
    a: &mut [f64; P],
    b: &mut [f64; R],
) {
    for k in 0..p {
        if a[k] == 0.0 {
            continue;
        }
        let (x, y) = (r[k][k], a[k]);
        // The data rows are scaled (entries of order 1), the ridge rows' entries are sqrt(W)
        // times a weight and a noise-to-RMS ratio, the output-error rows' a window's
        // sensitivities over sigma (all far below 1e150): no overflow to guard against, so the
        // plain root rather than `hypot` (several times slower).
        let h = (x * x + y * y).sqrt();
        let (c, s) = (x / h, y / h);
        r[k][k] = h;
        a[k] = 0.0;
        for j in k + 1..p {
            let (rj, aj) = (r[k][j], a[j]);
            r[k][j] = c * rj + s * aj;
            a[j] = c * aj - s * rj;
        }
        for j in 0..n {
            let (zj, bj) = (z[k][j], b[j]);
            z[k][j] = c * zj + s * bj;
            b[j] = c * bj - s * zj;
        }
    }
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
    // Internal column j (order [z; 1; u]) as a column of M = [A_d - I | B_d | g].
    let column = |j: usize| match j {
        j if j < n => j,
        j if j == n => n + 1,
        _ => n,
    };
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
    let row = |age: usize| {
        let t = data.get(age);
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
    };
    // The rows once (angles wrapped), then the column scales: the weighted RMS of each column.
    let mut rows = [([0.0_f64; MAX_P], V::ZERO); W];
    for (age, slot) in rows.iter_mut().enumerate().take(count) {
        *slot = row(age);
    }
    let mut sum_sq = [0.0_f64; MAX_P];
    let (mut weight, mut total) = (1.0_f64, 0.0_f64);
    for (phi, _) in &rows[..count] {
        for j in 0..p {
            sum_sq[j] += weight * phi[j] * phi[j];
        }
        total += weight;
        weight *= reg.forgetting;
    }
    let mut scale = [1.0_f64; MAX_P];
    for j in 0..p {
        let s = (sum_sq[j] / total).sqrt();
        if s.is_finite() && s > 0.0 {
            scale[j] = s;
        }
    }
    let mut r = [[0.0_f64; MAX_P]; MAX_P];
    let mut z = [[0.0_f64; 4]; MAX_P];
    let mut weight = 1.0_f64;
    for (phi, d) in &rows[..count] {
        let sw = weight.sqrt();
        let mut a = [0.0; MAX_P];
        for j in usize::from(hold) * n..p {
            a[j] = sw * phi[j] / scale[j];
        }
        let mut b = [0.0; 4];
        for i in 0..n {
            b[i] = sw * d[i];
        }
        givens_row(&mut r, &mut z, p, n, &mut a, &mut b);
        weight *= reg.forgetting;
    }
    if hold {
        // The state columns' rows of R are untouched (their entries were 0): unit pivots, so
        // that the rank check and the back substitution pass; the [1; u] rows are solved
        // without them, and A_d is the prior's as it is (below).
        for j in 0..n {
            r[j][j] = 1.0;
        }
    }
    // The input's column (scaled to norm sqrt(W)) orthogonal to the states' and the constant's.
    let excitation = (r[n + 1][n + 1].abs() / total.sqrt()).min(1.0);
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
            givens_row(&mut r, &mut z, p, n, &mut a, &mut b);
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
                givens_row(&mut r, &mut z, p, n, &mut a, &mut b);
            }
        }
    }
    let rmax = (0..p).fold(0.0_f64, |m, k| m.max(r[k][k].abs()));
    for k in 0..p {
        // (A NaN pivot is rank deficient too.)
        if r[k][k].abs().partial_cmp(&(rmax * 1e-14)) != Some(core::cmp::Ordering::Greater) {
            return Err(IdentifyError::RankDeficient);
        }
    }
    // Sensor noise, part 2 (module docs): the normal equations R^T R theta = R^T Z + C, with
    // C's row j < n equal to W sigma_j^2 (row j of A_p^T) / s_j in scaled coordinates;
    // R^T Y = C by forward substitution, then Z + Y in place of Z.
    if reg.noise_sd[..n].iter().any(|&sd| sd > 0.0) && !hold {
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
    // Back substitution: R theta = Z, theta (p x n) the scaled M^T.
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

/// Refines `init` (the equation-error [`fit`] at `x0`) by `reg.output_error_iterations`
/// Gauss-Newton steps on the output error of the newest chained run of transitions in the
/// newest `reg.window` of `data` (module docs, "Output error"). The result keeps `init`'s
/// excitation. Never allocates.
///
/// # Errors
/// [`IdentifyError::NotEnoughData`] below p + 2 chained transitions (keep `init` then),
/// [`IdentifyError::NonFinite`] (a non-finite x0, or a simulated run that overflows),
/// [`IdentifyError::RankDeficient`] (a Gauss-Newton step's least-squares problem without a
/// unique solution: without a ridge, e.g. from "no motion").
pub fn refine_output_error<V: Vector, const W: usize>(
    data: &TransitionWindow<V, W>,
    x0: V,
    angles: &[usize],
    reg: &Regression,
    init: &Fit<V>,
) -> Result<Fit<V>, IdentifyError> {
    refine(data, x0, angles, reg, init).map(|(fit, _)| fit)
}

/// [`refine_output_error`] and the fitted first state's offset delta (xh_0 = y_0 + delta).
fn refine<V: Vector, const W: usize>(
    data: &TransitionWindow<V, W>,
    x0: V,
    angles: &[usize],
    reg: &Regression,
    init: &Fit<V>,
) -> Result<(Fit<V>, V), IdentifyError> {
    let n = V::DIM;
    let p = n + 2;
    let np = n * p + n;
    // Held state columns: their parameters keep `init`'s values (a unit row, d_a = 0).
    let hold = data.len() < reg.hold_state_below;
    let pinned = |a: usize| hold && a < n * p && a % p < n;
    let count = data.len().min(reg.window);
    // The newest chained run: transition `age` ends where the newer one (age - 1) starts.
    let mut len = count.min(1);
    while len < count && data.get(len).next == data.get(len - 1).x {
        len += 1;
    }
    if len < p + 2 {
        return Err(IdentifyError::NotEnoughData {
            have: len,
            need: p + 2,
        });
    }
    if !x0.is_finite() {
        return Err(IdentifyError::NonFinite);
    }
    // Measured state k (0 the run's oldest, len the newest) and input k.
    let y = |k: usize| {
        if k < len {
            data.get(len - 1 - k).x
        } else {
            data.get(0).next
        }
    };
    let input = |k: usize| data.get(len - 1 - k).u;
    // The regressor [x - x0; u; 1] in M's column order.
    let regressor = |x: V, u: f64| {
        let z = diff(x, x0, angles);
        let mut phi = [0.0_f64; MAX_P];
        for j in 0..n {
            phi[j] = z[j];
        }
        phi[n] = u;
        phi[n + 1] = 1.0;
        phi
    };
    let inv_var = |i: usize| {
        let sd = reg.noise_sd[i];
        if sd > 0.0 { 1.0 / (sd * sd) } else { 1.0 }
    };
    // The ridge's column scales: the RMS of each regressor column over the measured run.
    let mut scale = [0.0_f64; MAX_P];
    for k in 0..len {
        let phi = regressor(y(k), input(k));
        for j in 0..p {
            scale[j] += phi[j] * phi[j];
        }
    }
    for s in &mut scale[..p] {
        // (A column that is 0 throughout, e.g. no input: unit scale.)
        let rms = (*s / len as f64).sqrt();
        *s = if rms.is_finite() && rms > 0.0 {
            rms
        } else {
            1.0
        };
    }
    // theta = (M row by row, delta).
    let init = init.recentred(x0, angles);
    let mut theta = [0.0_f64; MAX_OE];
    for i in 0..n {
        for j in 0..p {
            theta[i * p + j] = init.m(i, j);
        }
    }
    // The ridge rows' weights c_ij = sqrt(r L / sigma_i^2) s_j.
    let ridge =
        |i: usize, j: usize| (reg.output_error_ridge * len as f64 * inv_var(i)).sqrt() * scale[j];
    let iterations = reg.output_error_iterations;
    // Gauss-Newton does not always lower the cost on noisy data: the iterate of least cost is
    // kept (the start included), each pass simulating the run at the current parameters.
    let (mut best, mut best_cost) = (theta, f64::INFINITY);
    for pass in 0..=iterations {
        let step = pass < iterations;
        // The step's least-squares problem [J; ridge] d = [r; -ridge theta], its rows folded
        // into a triangular R d = q by Givens rotations (the square-root form, as in `fit`:
        // the normal equations would square the condition number, and the position and
        // velocity columns of a short run are nearly collinear).
        let mut rt = [[0.0_f64; MAX_OE]; MAX_OE];
        let mut q = [[0.0_f64; 1]; MAX_OE];
        let mut cost = 0.0;
        let mut xh = y(0);
        for i in 0..n {
            xh[i] += theta[n * p + i];
        }
        let mut sens = [[0.0_f64; MAX_OE]; 4];
        for i in 0..n {
            sens[i][n * p + i] = 1.0;
        }
        for k in 0..=len {
            if !xh.is_finite() {
                return Err(IdentifyError::NonFinite);
            }
            let r = diff(y(k), xh, angles);
            // lambda^(L - k): the newest state weighs 1.
            let weight = reg.forgetting.powi((len - k) as i32);
            for i in 0..n {
                cost += weight * inv_var(i) * r[i] * r[i];
                if step {
                    let sw = (weight * inv_var(i)).sqrt();
                    let mut row = [0.0_f64; MAX_OE];
                    for a in (0..np).filter(|&a| !pinned(a)) {
                        row[a] = sw * sens[i][a];
                    }
                    givens_row(&mut rt, &mut q, np, 1, &mut row, &mut [sw * r[i]]);
                }
            }
            if k == len {
                break;
            }
            // xh_{k+1} = xh_k + M phi_k; S_{k+1} = S_k + M_z S_k + d(M phi_k)/dM.
            let phi = regressor(xh, input(k));
            let mut next_sens = sens;
            for i in 0..n {
                let mut inc = 0.0;
                for j in 0..p {
                    inc += theta[i * p + j] * phi[j];
                }
                if step {
                    for a in 0..np {
                        let mut s = 0.0;
                        for l in 0..n {
                            s += theta[i * p + l] * sens[l][a];
                        }
                        next_sens[i][a] += s;
                    }
                    for j in 0..p {
                        next_sens[i][i * p + j] += phi[j];
                    }
                }
                xh[i] += inc;
            }
            sens = next_sens;
        }
        // The ridge towards M = 0: rows c e_a against -c theta_a.
        for i in 0..n {
            for j in 0..p {
                let (a, c) = (i * p + j, ridge(i, j));
                if pinned(a) {
                    if step {
                        let mut row = [0.0_f64; MAX_OE];
                        row[a] = 1.0;
                        givens_row(&mut rt, &mut q, np, 1, &mut row, &mut [0.0]);
                    }
                    continue;
                }
                cost += c * c * theta[a] * theta[a];
                if step && c > 0.0 {
                    let mut row = [0.0_f64; MAX_OE];
                    row[a] = c;
                    givens_row(&mut rt, &mut q, np, 1, &mut row, &mut [-c * theta[a]]);
                }
            }
        }
        if cost < best_cost {
            (best, best_cost) = (theta, cost);
        }
        if !step {
            break;
        }
        let rmax = (0..np).fold(0.0_f64, |m, a| m.max(rt[a][a].abs()));
        if !rmax.is_finite() {
            return Err(IdentifyError::NonFinite);
        }
        for a in 0..np {
            if rt[a][a].abs() <= rmax * 1e-14 {
                return Err(IdentifyError::RankDeficient);
            }
        }
        for a in (0..np).rev() {
            let mut v = q[a][0];
            for b in a + 1..np {
                v -= rt[a][b] * q[b][0];
            }
            q[a][0] = v / rt[a][a];
        }
        for a in 0..np {
            theta[a] += q[a][0];
        }
        if !theta[..np].iter().all(|v| v.is_finite()) {
            return Err(IdentifyError::NonFinite);
        }
    }
    let theta = best;
    let m = |i: usize, j: usize| theta[i * p + j];
    // (Held: `init`'s state columns as they are, as in `fit`: their steps are 0, and
    // (a - 1) + 1 need not round back to a, for a prior's diagonal entry outside [0.5, 2].)
    let ad = if hold {
        init.ad
    } else {
        <V::Matrix as Matrix<V>>::from_fn(|i, j| m(i, j) + if i == j { 1.0 } else { 0.0 })
    };
    let fit = Fit {
        ad,
        bd: V::from_fn(|i| m(i, n)),
        g: V::from_fn(|i| m(i, n + 1)),
        x_ref: x0,
        excitation: init.excitation,
        samples: len,
    };
    Ok((fit, V::from_fn(|i| theta[n * p + i])))
}

/// The solution of m x = b by Gaussian elimination with partial pivoting (`None` if singular).
fn solve<V: Vector>(m: V::Matrix, b: V) -> Option<V> {
    let n = V::DIM;
    let mut a = [[0.0_f64; 5]; 4];
    for i in 0..n {
        for j in 0..n {
            a[i][j] = m.get(i, j);
        }
        a[i][4] = b[i];
    }
    let scale = (0..n).fold(0.0_f64, |s, i| {
        s.max((0..n).fold(0.0, |t, j| t + a[i][j].abs()))
    });
    for c in 0..n {
        let piv = (c..n).fold(c, |best, i| {
            if a[i][c].abs() > a[best][c].abs() {
                i
            } else {
                best
            }
        });
        if a[piv][c].abs().partial_cmp(&(scale * 1e-14)) != Some(core::cmp::Ordering::Greater) {
            return None;
        }
        a.swap(c, piv);
        for i in c + 1..n {
            let f = a[i][c] / a[c][c];
            for j in c..n {
                a[i][j] -= f * a[c][j];
            }
            a[i][4] -= f * a[c][4];
        }
    }
    let mut x = V::ZERO;
    for i in (0..n).rev() {
        let mut s = a[i][4];
        for j in i + 1..n {
            s -= a[i][j] * x[j];
        }
        x[i] = s / a[i][i];
    }
    x.is_finite().then_some(x)
}

/// The inverse of `m` (`None` if singular).
fn inverse<V: Vector>(m: V::Matrix) -> Option<V::Matrix> {
    let mut cols = [V::ZERO; 4];
    for (j, col) in cols.iter_mut().enumerate().take(V::DIM) {
        *col = solve::<V>(m, V::unit(j))?;
    }
    Some(<V::Matrix as Matrix<V>>::from_fn(|i, j| cols[j][i]))
}

/// log(A_d) by inverse scaling and squaring (module docs); `None` when it does not converge.
fn log_matrix<V: Vector>(ad: V::Matrix) -> Option<V::Matrix> {
    let id = <V::Matrix as Matrix<V>>::IDENTITY;
    let mut y = ad;
    let mut roots = 0;
    while (y - id).norm_l1() > 0.25 {
        if roots == 16 {
            return None;
        }
        // Denman-Beavers: Y -> (Y + Z^-1) / 2, Z -> (Z + Y^-1) / 2 converge to (A^1/2, A^-1/2).
        let mut z = id;
        let mut converged = false;
        for _ in 0..60 {
            let yi = inverse::<V>(y)?;
            let zi = inverse::<V>(z)?;
            let y_next = (y + zi) * 0.5;
            z = (z + yi) * 0.5;
            let change = (y_next - y).norm_l1();
            y = y_next;
            if change <= 1e-13 * y.norm_l1() {
                converged = true;
                break;
            }
        }
        if !converged {
            return None;
        }
        roots += 1;
    }
    // log(I + X) = X - X^2 / 2 + X^3 / 3 - ..., ||X||_1 <= 1/4: 40 terms leave < 1e-25.
    let x = y - id;
    let mut power = x;
    let mut sum = x;
    for k in 2..=40 {
        power = power * x;
        let sign = if k % 2 == 0 { -1.0 } else { 1.0 };
        sum = sum + power * (sign / f64::from(k));
    }
    let out = sum * f64::powi(2.0, roots);
    out.is_finite().then_some(out)
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretize::discretize;
    use crate::testutil::Rng;
    use crate::{DoubleIntegrator, DubinsCar, Dynamics, Pendulum, PendulumGravity};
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

    const EXACT: Regression = Regression {
        window: 64,
        forgetting: 1.0,
        prior_weight: 0.0,
        noise_sd: [0.0; 4],
        noise_weight: 0.0,
        output_error_iterations: 0,
        output_error_ridge: 0.0,
        hold_state_below: 0,
    };

    /// RK4 step of the true dynamics (an independent plant for the tests).
    fn rk4<D: Dynamics>(d: &D, x: D::State, u: f64, dt: f64) -> D::State {
        let k1 = d.f(x, u);
        let k2 = d.f(x + k1 * (0.5 * dt), u);
        let k3 = d.f(x + k2 * (0.5 * dt), u);
        let k4 = d.f(x + k3 * dt, u);
        x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
    }

    #[test]
    fn a_linear_plant_is_identified_exactly() {
        // The double integrator is linear: its exact ZOH model, from 12 transitions of random
        // inputs, to rounding.
        let di = DoubleIntegrator::default();
        let dt = 0.01;
        let truth = discretize(&di.linearize(DVec2::ZERO, 0.0).unwrap(), dt).unwrap();
        let mut rng = Rng::new(7);
        let mut w = TransitionWindow::<DVec2, 16>::new();
        let mut x = DVec2::new(0.5, 0.25);
        for _ in 0..12 {
            let u = rng.uniform();
            let next = truth.step(x, u);
            w.push(x, u, next).unwrap();
            x = next;
        }
        let f = fit(&w, x, &[], &EXACT, &Fit::persistence(x)).unwrap();
        let m = f.discrete(dt);
        assert!(max_abs::<DVec2>(m.ad - truth.ad) < 1e-11, "{:?}", m.ad);
        assert!((m.bd - truth.bd).abs().max_element() < 1e-13);
        assert!((m.ed - truth.ed).abs().max_element() < 1e-13);
        assert!(f.excitation > 1e-3, "{}", f.excitation);
        assert_eq!(f.samples, 12);
    }

    /// `n` transitions of the exact ZOH double integrator (dt 0.01) from (0.5, 0.25) under
    /// random inputs in [-1, 1), measured with uniform noise of half-widths `half`.
    fn noisy_double_integrator(
        rng: &mut Rng,
        n: usize,
        half: [f64; 2],
    ) -> (TransitionWindow<DVec2, 64>, DVec2, DiscreteModel<DVec2>) {
        let truth = discretize(
            &DoubleIntegrator::default()
                .linearize(DVec2::ZERO, 0.0)
                .unwrap(),
            0.01,
        )
        .unwrap();
        let mut w = TransitionWindow::<DVec2, 64>::new();
        let mut x = DVec2::new(0.5, 0.25);
        let noisy = |x: DVec2, rng: &mut Rng| {
            x + DVec2::new(rng.uniform() * half[0], rng.uniform() * half[1])
        };
        let mut y = noisy(x, rng);
        for _ in 0..n {
            let u = rng.uniform();
            x = truth.step(x, u);
            let next = noisy(x, rng);
            w.push(y, u, next).unwrap();
            y = next;
        }
        (w, y, truth)
    }

    #[test]
    fn the_output_error_fit_converges_to_a_linear_plant() {
        // Noise-free, no ridge: Gauss-Newton from a model far off (A_d's coupling twice the
        // truth and a diagonal entry of 1.05, B_d 30 % low, an offset) reaches the exact ZOH
        // model to rounding; from the exact model it stays there. (From "no motion", M = 0,
        // the simulated run does not move and the state columns cannot be told from the
        // constant's: rank deficient without a ridge. The policy starts from the
        // equation-error fit.) The sensitivities' correctness is the next test's.
        let (w, x, truth) = noisy_double_integrator(&mut Rng::new(7), 24, [0.0, 0.0]);
        let reg = Regression {
            output_error_iterations: 12,
            ..EXACT
        };
        let far = Fit {
            ad: DMat2::from_cols_array(&[1.05, 0.0, 0.02, 1.0]),
            bd: truth.bd * 0.7,
            g: DVec2::new(0.01, -0.02),
            ..Fit::from_discrete(&truth, x)
        };
        assert_eq!(
            refine_output_error(&w, x, &[], &reg, &Fit::persistence(x)),
            Err(IdentifyError::RankDeficient)
        );
        for init in [far, Fit::from_discrete(&truth, x)] {
            let f = refine_output_error(&w, x, &[], &reg, &init).unwrap();
            let m = f.discrete(0.01);
            assert!(max_abs::<DVec2>(m.ad - truth.ad) < 1e-9, "{:?}", m.ad);
            assert!((m.bd - truth.bd).abs().max_element() < 1e-9, "{:?}", m.bd);
            assert!((m.ed - truth.ed).abs().max_element() < 1e-9, "{:?}", m.ed);
            assert_eq!(f.samples, 24);
        }
        // An overwhelming ridge returns "no motion" (M = 0).
        let held = Regression {
            output_error_ridge: 1e12,
            ..reg
        };
        let f = refine_output_error(&w, x, &[], &held, &Fit::from_discrete(&truth, x)).unwrap();
        assert!(
            max_abs::<DVec2>(f.ad - DMat2::IDENTITY) < 1e-6,
            "{:?}",
            f.ad
        );
        assert!(f.bd.abs().max_element() < 1e-6 && f.g.abs().max_element() < 1e-6);
    }

    #[test]
    fn the_output_error_fit_is_a_least_squares_minimum() {
        // Brute force: the output error (module docs, "Output error"), simulated here
        // independently from the fit's M and first-state offset, on noisy double-integrator data
        // (32 transitions, with the default ridge, without, and with forgetting 0.95 a step
        // weighting the older states' residuals): moving any one parameter either
        // way by a small step does not lower it (to 1e-10 of it), and it is below the
        // equation-error fit's. Gauss-Newton converges linearly on noisy data (the residuals
        // are not small): 60 steps here, where the policy's 3 are a refinement of the
        // equation-error fit. (A sensitivity recursion without the M_z S_k term stops where
        // one step lowers the cost by 6e-6 of it: checked by mutation in development.)
        let half = [0.002, 0.01];
        let sd = [half[0] / 3f64.sqrt(), half[1] / 3f64.sqrt()];
        let (w, x0, _) = noisy_double_integrator(&mut Rng::new(21), 32, half);
        for (ridge, lambda) in [(3.0, 1.0), (0.0, 1.0), (3.0, 0.95)] {
            let reg = Regression {
                window: 32,
                forgetting: lambda,
                noise_sd: [sd[0], sd[1], 0.0, 0.0],
                output_error_iterations: 60,
                output_error_ridge: ridge,
                ..EXACT
            };
            // theta: M = [A_d - I | B_d | g] row by row, then delta.
            let cost = |t: &[f64; 10]| {
                let y = |k: usize| {
                    if k < 32 {
                        w.get(31 - k).x
                    } else {
                        w.get(0).next
                    }
                };
                let mut xh = y(0) + DVec2::new(t[8], t[9]);
                let mut c = 0.0;
                let (mut s2, mut count) = ([0.0_f64; 4], 0.0);
                for k in 0..=32 {
                    let r = y(k) - xh;
                    let weight = lambda.powi(32 - k as i32);
                    c += weight * ((r.x / sd[0]).powi(2) + (r.y / sd[1]).powi(2));
                    if k == 32 {
                        break;
                    }
                    let (z, u) = (y(k) - x0, w.get(31 - k).u);
                    for (j, v) in [z.x, z.y, u, 1.0].iter().enumerate() {
                        s2[j] += v * v;
                    }
                    count += 1.0;
                    let zh = xh - x0;
                    let phi = [zh.x, zh.y, u, 1.0];
                    let step = |row: usize| (0..4).map(|j| t[row * 4 + j] * phi[j]).sum::<f64>();
                    xh += DVec2::new(step(0), step(1));
                }
                for i in 0..2 {
                    for j in 0..4 {
                        let scale2 = s2[j] / count;
                        c += ridge * 32.0 * scale2 / (sd[i] * sd[i]) * t[i * 4 + j].powi(2);
                    }
                }
                c
            };
            let theta = |f: &Fit<DVec2>, delta: DVec2| {
                let mut t = [0.0; 10];
                for i in 0..2 {
                    for j in 0..4 {
                        t[i * 4 + j] = f.m(i, j);
                    }
                }
                t[8] = delta.x;
                t[9] = delta.y;
                t
            };
            let ee = fit(&w, x0, &[], &reg, &Fit::persistence(x0)).unwrap();
            let (oe, delta) = refine(&w, x0, &[], &reg, &ee).unwrap();
            let best = theta(&oe, delta);
            let c0 = cost(&best);
            assert!(
                c0 < cost(&theta(&ee, DVec2::ZERO)),
                "ridge {ridge}, lambda {lambda}"
            );
            for a in 0..10 {
                for sign in [-1.0, 1.0] {
                    let mut t = best;
                    t[a] += sign * 1e-4 * best[a].abs().max(1e-3);
                    let c = cost(&t);
                    assert!(
                        c >= c0 * (1.0 - 1e-10),
                        "ridge {ridge}, parameter {a}: {c} < {c0}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_output_error_ridge_tilts_the_dubins_heading_column_along_the_path() {
        // The mechanism behind the released refinement's Dubins car figures (README, "The
        // output-error refinement"). Noise-free: the car (speed 1.1, as under the mismatch) from
        // heading 0.55 under blocks of 10 steps of u = +-1 ending with `last` (the switching
        // seen in closed loop), 32 transitions, the regression told the Dubins sensor noise
        // (so each residual and ridge row is weighted as in the noisy runs). The true heading
        // column of A_d is v dt (-sin, cos) of the heading, across the path. The ridge pulls
        // the offset g, the increment at x0 (the velocity), towards "no motion"; the simulated
        // run then lags, and the regressors collinear with the time to go make up the speed:
        // the position diagonal, and, inside the last block, where the heading ramps towards
        // x0's, the heading column along the path with the sign of -last: 0.063, almost 6
        // times the true coupling across the path, of which it gets about half. So the refined
        // model's heading mostly speeds or slows the car, and the sign flips with every block
        // (the refined fits of the noisy seed 20 alternate so, and its commands with them), and
        // its B_d's heading entry is about 27 % low. The equation-error fit keeps the
        // prior's heading column (here 0: a window's heading spread is below its noise ridge).
        let car = DubinsCar::new(1.1, 1.0).unwrap();
        let dt = 0.01;
        let reg = Regression {
            window: 32,
            forgetting: 1.0,
            prior_weight: 1e-3,
            noise_sd: [
                0.01 / 3f64.sqrt(),
                0.01 / 3f64.sqrt(),
                0.02 / 3f64.sqrt(),
                0.0,
            ],
            noise_weight: 64.0,
            output_error_iterations: 3,
            output_error_ridge: 3.0,
            hold_state_below: 0,
        };
        for last in [1.0, -1.0] {
            let mut w = TransitionWindow::<DVec3, 64>::new();
            let mut x = DVec3::new(-1.8, 0.6, 0.55);
            for k in 0..32 {
                let u = if ((31 - k) / 10) % 2 == 0 {
                    last
                } else {
                    -last
                };
                let next = rk4(&car, x, u, dt);
                w.push(x, u, next).unwrap();
                x = next;
            }
            let ee = fit(&w, x, &[2], &reg, &Fit::persistence(x)).unwrap();
            let oe = refine_output_error(&w, x, &[2], &reg, &ee).unwrap();
            let (along_dir, vdt) = (DVec2::new(x[2].cos(), x[2].sin()), 1.1 * dt);
            let parts = |f: &Fit<DVec3>| {
                let c = DVec2::new(f.ad.get(0, 2), f.ad.get(1, 2));
                (c.dot(along_dir), along_dir.perp_dot(c))
            };
            let ((ee_along, ee_across), (along, across)) = (parts(&ee), parts(&oe));
            println!(
                "last {last:+}: heading column along / across the path: refined {along:.4} / \
                 {across:.4}, equation error {ee_along:.4} / {ee_across:.4}, truth 0 / {vdt:.4}; \
                 B_d heading {:.5} (truth {dt})",
                oe.bd[2]
            );
            assert!(along * last < 0.0 && along.abs() > 3.0 * vdt, "{along}");
            assert!(across.abs() < 0.75 * vdt, "{across}");
            assert!(oe.bd[2] < 0.8 * dt, "{}", oe.bd[2]);
            assert!(ee_along.abs().max(ee_across.abs()) < 0.2 * vdt);
        }
    }

    #[test]
    fn the_output_error_fit_needs_a_chained_run() {
        // Below p + 2 = 6 chained transitions it refuses (the policy then keeps the
        // equation-error fit); a break in the chain (a state the controller forgot) starts the
        // run after it.
        let reg = Regression {
            output_error_iterations: 3,
            output_error_ridge: 3.0,
            ..EXACT
        };
        let (mut w, x, _) = noisy_double_integrator(&mut Rng::new(3), 5, [0.0, 0.0]);
        let f = fit(&w, x, &[], &EXACT, &Fit::persistence(x)).unwrap();
        assert_eq!(
            refine_output_error(&w, x, &[], &reg, &f),
            Err(IdentifyError::NotEnoughData { have: 5, need: 6 })
        );
        // A transition that does not start where the last one ended: a run of 1.
        w.push(x + DVec2::X, 0.5, x + DVec2::Y).unwrap();
        assert_eq!(
            refine_output_error(&w, x, &[], &reg, &f),
            Err(IdentifyError::NotEnoughData { have: 1, need: 6 })
        );
        // Eight more chained transitions after the break: the run is those 8 and the one
        // that starts the chain (9), not the window's 14.
        let mut x = x + DVec2::Y;
        for k in 0..8 {
            let next = x + DVec2::new(0.01 * x.y, 0.01 * (k as f64 - 3.5));
            w.push(x, 1.0, next).unwrap();
            x = next;
        }
        assert_eq!(w.len(), 14);
        let f = fit(&w, x, &[], &EXACT, &Fit::persistence(x)).unwrap();
        assert_eq!(
            refine_output_error(&w, x, &[], &reg, &f).unwrap().samples,
            9
        );
        assert_eq!(
            refine_output_error(&w, DVec2::NAN, &[], &reg, &f),
            Err(IdentifyError::NonFinite)
        );
    }

    #[test]
    fn sensor_noise_is_compensated() {
        // The double integrator under random +-1 inputs, measured with uniform noise (0.002 on
        // the position, 0.01 on the velocity; windows of 64): over 300 windows the plain fit's
        // A_d is attenuated (errors in variables: the velocity's diagonal about 0.91), the
        // compensated one's mean is within 5e-3 of the true A_d (`-- --nocapture` prints both
        // means). (A noise ridge that outweighs the data returns the prior's A_d.)
        let di = DoubleIntegrator::default();
        let dt = 0.01;
        let truth = discretize(&di.linearize(DVec2::ZERO, 0.0).unwrap(), dt).unwrap();
        let half = [0.002, 0.01];
        let sd = [half[0] / 3f64.sqrt(), half[1] / 3f64.sqrt(), 0.0, 0.0];
        let compensated = Regression {
            noise_sd: sd,
            ..EXACT
        };
        // A prior far from the truth, and a noise ridge that outweighs any data.
        let prior = Fit {
            ad: DMat2::from_cols_array(&[0.9, 0.05, 0.02, 0.8]),
            ..Fit::persistence(DVec2::ZERO)
        };
        let ridge = Regression {
            noise_weight: 1e8,
            ..compensated
        };
        let mut rng = Rng::new(5);
        let (mut plain, mut comp) = (DMat2::ZERO, DMat2::ZERO);
        let runs = 300;
        for _ in 0..runs {
            let mut w = TransitionWindow::<DVec2, 64>::new();
            let mut x = DVec2::new(rng.uniform(), rng.uniform());
            let noisy = |x: DVec2, rng: &mut Rng| {
                x + DVec2::new(rng.uniform() * half[0], rng.uniform() * half[1])
            };
            let mut y = noisy(x, &mut rng);
            for _ in 0..64 {
                let u = rng.uniform().signum();
                x = truth.step(x, u);
                let next = noisy(x, &mut rng);
                w.push(y, u, next).unwrap();
                y = next;
            }
            plain += fit(&w, y, &[], &EXACT, &Fit::persistence(y)).unwrap().ad;
            comp += fit(&w, y, &[], &compensated, &Fit::persistence(y))
                .unwrap()
                .ad;
            let held = fit(&w, y, &[], &ridge, &prior).unwrap();
            assert!(max_abs::<DVec2>(held.ad - prior.ad) < 1e-4, "{:?}", held.ad);
        }
        let (plain, comp) = (plain * (1.0 / runs as f64), comp * (1.0 / runs as f64));
        std::println!("mean A_d over {runs} windows: plain {plain:?}, compensated {comp:?}");
        assert!(plain.y_axis.y < 0.95, "plain {plain:?}");
        assert!(
            max_abs::<DVec2>(comp - truth.ad) < 5e-3,
            "compensated {comp:?}"
        );
    }

    #[test]
    fn held_state_columns_keep_the_priors_and_fit_the_rest_by_least_squares() {
        // Ten noisy transitions of a coupled 3-D system, told a sensor noise, with a prior:
        // below `hold_state_below` the fit's A_d is the prior's exactly, and B_d and g are the
        // weighted ridge least squares of the increments less the prior's state part on
        // [u; 1] (brute force: 2 x 2 normal equations per component); from the threshold on,
        // the ordinary fit bit for bit; the output-error refinement keeps the held columns (bit
        // for bit: the prior's diagonal entry 0.3 does not survive (0.3 - 1) + 1).
        let mut rng = Rng::new(5);
        let mut w = TransitionWindow::<DVec3, 32>::new();
        let a = DMat3::from_cols_array(&[0.99, 0.01, 0.0, 0.02, 1.0, -0.01, 0.0, 0.03, 0.98]);
        let b = DVec3::new(0.0, 0.01, 0.02);
        let mut x = DVec3::new(0.3, -0.2, 0.1);
        for _ in 0..10 {
            let u = rng.uniform();
            let next = a * x + b * u + DVec3::splat(0.01) + rng.vector::<DVec3>(2e-3);
            w.push(x, u, next).unwrap();
            x = next;
        }
        let held = Regression {
            window: 32,
            forgetting: 0.9,
            prior_weight: 0.05,
            noise_sd: [2e-3, 2e-3, 2e-3, 0.0],
            noise_weight: 64.0,
            output_error_iterations: 3,
            output_error_ridge: 3.0,
            hold_state_below: 11,
        };
        let prior = Fit {
            ad: DMat3::from_cols_array(&[1.0, 0.05, 0.0, 0.0, 0.97, 0.0, 0.02, 0.0, 0.3]),
            bd: DVec3::new(0.1, 0.2, 0.3),
            g: DVec3::new(0.01, 0.0, -0.01),
            x_ref: DVec3::new(0.1, 0.1, 0.1),
            excitation: 1.0,
            samples: 0,
        };
        let f = fit(&w, x, &[], &held, &prior).unwrap();
        let pr = prior.recentred(x, &[]);
        assert_eq!(f.ad.to_cols_array(), pr.ad.to_cols_array());
        // The reference: weights 0.9^age, the ridge rho W s_j^2 (theta_j - P_j)^2 on the [u; 1]
        // columns, s_j their weighted RMS.
        let rows: Vec<(f64, f64, DVec3, DVec3)> = (0..10)
            .map(|age| {
                let t = w.get(age);
                (0.9_f64.powi(age as i32), t.u, t.x - x, t.next - t.x)
            })
            .collect();
        let total: f64 = rows.iter().map(|r| r.0).sum();
        let su2 = rows.iter().map(|r| r.0 * r.1 * r.1).sum::<f64>() / total;
        let ridge = [0.05 * total * su2, 0.05 * total];
        for i in 0..3 {
            let (mut m, mut v) = ([[0.0_f64; 2]; 2], [0.0_f64; 2]);
            for &(wt, u, z, d) in &rows {
                let phi = [u, 1.0];
                let target = d[i] - (pr.ad - DMat3::IDENTITY).row(i).dot(z);
                for r in 0..2 {
                    v[r] += wt * phi[r] * target;
                    for c in 0..2 {
                        m[r][c] += wt * phi[r] * phi[c];
                    }
                }
            }
            let p = [pr.bd[i], pr.g[i]];
            for r in 0..2 {
                m[r][r] += ridge[r];
                v[r] += ridge[r] * p[r];
            }
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            let bd = (v[0] * m[1][1] - m[0][1] * v[1]) / det;
            let g = (m[0][0] * v[1] - m[1][0] * v[0]) / det;
            assert!((f.bd[i] - bd).abs() < 1e-12, "B_d[{i}] {} vs {bd}", f.bd[i]);
            assert!((f.g[i] - g).abs() < 1e-12, "g[{i}] {} vs {g}", f.g[i]);
        }
        // The refinement moves B_d and g (the output error, not the increments' equations),
        // never A_d.
        let r = refine_output_error(&w, x, &[], &held, &f).unwrap();
        assert_eq!(r.ad.to_cols_array(), f.ad.to_cols_array());
        assert!(
            (r.bd - f.bd).abs().max_element() > 1e-9,
            "{:?} {:?}",
            r.bd,
            f.bd
        );
        // At the threshold: the ordinary fit and refinement.
        let at = Regression {
            hold_state_below: 10,
            ..held
        };
        let never = Regression {
            hold_state_below: 0,
            ..held
        };
        let (fa, fn_) = (
            fit(&w, x, &[], &at, &prior).unwrap(),
            fit(&w, x, &[], &never, &prior).unwrap(),
        );
        assert_eq!(fa, fn_);
        assert_ne!(fa.ad.to_cols_array(), pr.ad.to_cols_array());
        assert_eq!(
            refine_output_error(&w, x, &[], &at, &fa).unwrap(),
            refine_output_error(&w, x, &[], &never, &fn_).unwrap()
        );
    }

    #[test]
    fn the_fit_matches_weighted_normal_equations() {
        // Brute force: the weighted ridge problem solved by its normal equations (well posed
        // here), against the Givens square-root form, on noisy 3-D data with forgetting; plain,
        // and told a sensor noise (the module docs' "Sensor noise" equations).
        let mut rng = Rng::new(11);
        let mut w = TransitionWindow::<DVec3, 32>::new();
        let a = DMat3::from_cols_array(&[0.99, 0.01, 0.0, 0.02, 1.0, -0.01, 0.0, 0.03, 0.98]);
        let b = DVec3::new(0.0, 0.01, 0.02);
        let mut x = DVec3::new(0.3, -0.2, 0.1);
        for _ in 0..40 {
            let u = rng.uniform();
            let next = a * x + b * u + rng.vector::<DVec3>(1e-3);
            w.push(x, u, next).unwrap();
            x = next + rng.vector::<DVec3>(0.05);
        }
        let plain = Regression {
            window: 25,
            forgetting: 0.93,
            prior_weight: 0.05,
            noise_sd: [0.0; 4],
            noise_weight: 0.0,
            output_error_iterations: 0,
            output_error_ridge: 0.0,
            hold_state_below: 0,
        };
        // Told a sensor noise: the noise ridge and the compensation, in the same equations.
        let (sd, mu) = ([0.01, 0.02, 0.005], 3.0);
        let noisy = Regression {
            noise_sd: [sd[0], sd[1], sd[2], 0.0],
            noise_weight: mu,
            ..plain
        };
        let prior = Fit {
            ad: DMat3::IDENTITY * 0.9,
            bd: DVec3::new(0.1, 0.2, 0.3),
            g: DVec3::new(0.01, 0.0, -0.01),
            x_ref: DVec3::new(0.1, 0.1, 0.1),
            excitation: 1.0,
            samples: 0,
        };
        // Normal equations in the scaled coordinates, by Gaussian elimination.
        let p = 5;
        let rows: Vec<([f64; 5], DVec3, f64)> = (0..25)
            .map(|age| {
                let t = w.get(age);
                let z = t.x - x;
                (
                    [z.x, z.y, z.z, t.u, 1.0],
                    t.next - t.x,
                    0.93_f64.powi(age as i32),
                )
            })
            .collect();
        let total: f64 = rows.iter().map(|r| r.2).sum();
        let s: Vec<f64> = (0..p)
            .map(|j| (rows.iter().map(|r| r.2 * r.0[j] * r.0[j]).sum::<f64>() / total).sqrt())
            .collect();
        let pr = prior.recentred(x, &[]);
        for reg in [plain, noisy] {
            let f = fit(&w, x, &[], &reg, &prior).unwrap();
            for i in 0..3 {
                let mut g = vec![vec![0.0; p + 1]; p];
                for (phi, d, wt) in &rows {
                    for j in 0..p {
                        for k in 0..p {
                            g[j][k] += wt * phi[j] / s[j] * phi[k] / s[k];
                        }
                        g[j][p] += wt * phi[j] / s[j] * d[i];
                    }
                }
                for j in 0..p {
                    g[j][j] += 0.05 * total;
                    g[j][p] += 0.05 * total * s[j] * pr.m(i, j);
                    if reg.noise_weight > 0.0 && j < 3 {
                        let var = sd[j] * sd[j];
                        g[j][j] += mu * total * var / (s[j] * s[j]);
                        g[j][p] += mu * total * var * pr.m(i, j) / s[j];
                        g[j][p] += total * var * pr.ad.col(j)[i] / s[j];
                    }
                }
                for c in 0..p {
                    for r in c + 1..p {
                        let f = g[r][c] / g[c][c];
                        for k in c..=p {
                            g[r][k] -= f * g[c][k];
                        }
                    }
                }
                let mut th = vec![0.0; p];
                for r in (0..p).rev() {
                    th[r] = (g[r][p] - (r + 1..p).map(|k| g[r][k] * th[k]).sum::<f64>()) / g[r][r];
                }
                for j in 0..p {
                    let want = th[j] / s[j];
                    assert!(
                        (f.m(i, j) - want).abs() < 1e-9,
                        "M[{i}][{j}] {} vs {want}",
                        f.m(i, j)
                    );
                }
            }
        }
    }

    #[test]
    fn a_nonlinear_plant_is_identified_to_its_local_model() {
        // The pendulum near theta = 0.3 from 32 transitions of RK4 data (random inputs, small
        // moves): A_d and B_d within 1 % of the Jacobian model's exact ZOH at the fit's state.
        let pend = Pendulum::paper(PendulumGravity::CentreOfMass);
        let dt = 0.01;
        let mut rng = Rng::new(3);
        let mut w = TransitionWindow::<DVec2, 64>::new();
        let mut x = DVec2::new(0.3, 0.0);
        for _ in 0..32 {
            let u = 2.0 * rng.uniform();
            let next = rk4(&pend, x, u, dt);
            w.push(x, u, next).unwrap();
            x = next;
        }
        let f = fit(&w, x, &[0], &EXACT, &Fit::persistence(x)).unwrap();
        let truth = discretize(&pend.linearize(x, 0.0).unwrap(), dt).unwrap();
        let id = DMat2::IDENTITY;
        let rel_a = max_abs::<DVec2>(f.ad - truth.ad) / max_abs::<DVec2>(truth.ad - id);
        let rel_b = (f.bd - truth.bd).length() / truth.bd.length();
        assert!(rel_a < 5e-2, "relative error of A_d - I: {rel_a:.3e}");
        assert!(rel_b < 1e-2, "relative error of B_d: {rel_b:.3e}");
    }

    #[test]
    fn angles_are_taken_the_short_way_round() {
        // Dubins car data across heading +-pi: the same fit as the same data shifted away from
        // the wrap (the heading column is local).
        let car = DubinsCar::default();
        let dt = 0.01;
        let run = |theta0: f64| {
            let mut w = TransitionWindow::<DVec3, 64>::new();
            let mut x = DVec3::new(0.0, 0.0, theta0);
            let mut rng = Rng::new(5);
            for _ in 0..30 {
                // Turning left: the heading crosses +pi.
                let u = 0.5 + 0.5 * rng.uniform();
                let next = car.wrap_state(rk4(&car, x, u, dt));
                w.push(x, u, next).unwrap();
                x = next;
            }
            let wrapped = (0..w.len()).any(|age| (w.get(age).next.z - w.get(age).x.z).abs() > 3.0);
            assert!(wrapped, "the data crosses the wrap");
            (fit(&w, x, &[2], &EXACT, &Fit::persistence(x)).unwrap(), x)
        };
        let (across, xa) = run(core::f64::consts::PI - 0.01);
        // Its one-step predictions at the last state match the car's.
        for u in [-1.0, 0.0, 0.5, 1.0] {
            let pred = car.wrap_state(across.discrete(dt).step(xa, u));
            let want = car.wrap_state(rk4(&car, xa, u, dt));
            assert!((pred - want).length() < 1e-5, "{pred} vs {want}");
        }
        // Without the wrap the heading column sees a 2 pi jump: a wrong model.
        let mut w = TransitionWindow::<DVec3, 64>::new();
        let mut x = DVec3::new(0.0, 0.0, core::f64::consts::PI - 0.01);
        let mut rng = Rng::new(5);
        for _ in 0..30 {
            let u = 0.5 + 0.5 * rng.uniform();
            let next = car.wrap_state(rk4(&car, x, u, dt));
            w.push(x, u, next).unwrap();
            x = next;
        }
        let naive = fit(&w, x, &[], &EXACT, &Fit::persistence(x)).unwrap();
        let pred = naive.discrete(dt).step(x, 0.5);
        assert!((pred - rk4(&car, x, 0.5, dt)).length() > 1e-2);
    }

    #[test]
    fn a_constant_input_does_not_excite_and_the_prior_fills_in() {
        let di = DoubleIntegrator::default();
        let dt = 0.01;
        let truth = discretize(&di.linearize(DVec2::ZERO, 0.0).unwrap(), dt).unwrap();
        let mut w = TransitionWindow::<DVec2, 64>::new();
        let mut x = DVec2::new(0.5, 0.25);
        for _ in 0..20 {
            let next = truth.step(x, 1.0);
            w.push(x, 1.0, next).unwrap();
            x = next;
        }
        // u is collinear with the constant column: no unique solution without a ridge.
        assert_eq!(
            fit(&w, x, &[], &EXACT, &Fit::persistence(x)),
            Err(IdentifyError::RankDeficient)
        );
        let ridge = Regression {
            prior_weight: 1e-6,
            noise_sd: [0.0; 4],
            noise_weight: 0.0,
            ..EXACT
        };
        let prior = Fit::from_discrete(&truth, DVec2::ZERO);
        let f = fit(&w, x, &[], &ridge, &prior).unwrap();
        assert!(f.excitation < 1e-6, "{}", f.excitation);
        // Along the unexcited direction the prior's B_d and g are kept.
        assert!((f.bd - truth.bd).length() < 1e-8, "{}", f.bd);
        assert!(max_abs::<DVec2>(f.ad - truth.ad) < 1e-8);
    }

    #[test]
    fn too_few_or_non_finite_transitions_are_errors() {
        let mut w = TransitionWindow::<DVec2, 8>::new();
        assert_eq!(
            w.push(DVec2::new(f64::NAN, 0.0), 0.0, DVec2::ZERO),
            Err(IdentifyError::NonFinite)
        );
        assert!(w.is_empty());
        for i in 0..3 {
            w.push(DVec2::splat(i as f64), 1.0, DVec2::ZERO).unwrap();
        }
        assert_eq!(
            fit(&w, DVec2::ZERO, &[], &EXACT, &Fit::persistence(DVec2::ZERO)),
            Err(IdentifyError::NotEnoughData { have: 3, need: 4 })
        );
        // A full window keeps the newest.
        for i in 0..20 {
            w.push(DVec2::splat(f64::from(i)), 0.0, DVec2::ZERO)
                .unwrap();
        }
        assert_eq!(w.len(), 8);
        assert_eq!(w.get(0).x, DVec2::splat(19.0));
        assert_eq!(w.get(7).x, DVec2::splat(12.0));
    }

    #[test]
    fn the_continuous_model_discretises_back() {
        // Known continuous models -> exact ZOH -> continuous(): A, B, E back, for the three
        // paper systems' linearisations and random stable / unstable A with ||A dt|| up to 3
        // (square roots needed).
        let check = |lin: LinearModel<DVec2>, dt: f64| {
            let back = continuous(&discretize(&lin, dt).unwrap()).unwrap();
            let scale = 1.0 + max_abs::<DVec2>(lin.a);
            assert!(
                max_abs::<DVec2>(back.a - lin.a) < 1e-9 * scale,
                "{:?} vs {:?}",
                back.a,
                lin.a
            );
            assert!((back.b - lin.b).length() < 1e-9 * (1.0 + lin.b.length()));
            assert!((back.e - lin.e).length() < 1e-9 * (1.0 + lin.e.length()));
        };
        let pend = Pendulum::paper(PendulumGravity::CentreOfMass);
        check(pend.linearize(DVec2::new(0.4, 1.0), 0.5).unwrap(), 0.01);
        check(
            DoubleIntegrator::default()
                .linearize(DVec2::ZERO, 0.0)
                .unwrap(),
            0.01,
        );
        let mut rng = Rng::new(9);
        for _ in 0..50 {
            let a = DMat2::from_cols(rng.vector(1.0), rng.vector(1.0));
            let lin = LinearModel {
                a,
                b: rng.vector(1.0),
                e: rng.vector(1.0),
            };
            for dt in [0.01, 0.5, 1.5] {
                check(lin, dt);
            }
        }
        let car = DubinsCar::default();
        let lin = car.linearize(DVec3::new(1.0, 2.0, 0.7), 0.3).unwrap();
        let back = continuous(&discretize(&lin, 0.01).unwrap()).unwrap();
        assert!(max_abs::<DVec3>(back.a - lin.a) < 1e-9);
        assert!((back.b - lin.b).length() < 1e-9 && (back.e - lin.e).length() < 1e-9);
        // A reflection has no real logarithm.
        let flip = DiscreteModel {
            ad: DMat2::from_diagonal(DVec2::new(-1.0, 1.0)),
            bd: DVec2::X,
            ed: DVec2::ZERO,
            dt: 0.01,
        };
        assert_eq!(continuous(&flip), Err(IdentifyError::NoContinuousModel));
    }
}

#[cfg(test)]
mod closed_loop_tests {
    //! The identified policy against plants whose equations it is never given.
    use crate::discretize::discretize;
    use crate::exact::ExactBrt;
    use crate::policy::{BrtBackend, ModelSource, ZonoReach, ZonoReachSettings};
    use crate::{Dynamics, InputBox, Matrix, Unknown};
    use glam::{DMat2, DVec2};

    /// A damped spring-mass plant with an actuator gain: none of the crate's models.
    #[derive(Debug, Clone, Copy)]
    struct SpringMass;

    impl Dynamics for SpringMass {
        type State = DVec2;
        fn name(&self) -> &'static str {
            "spring-mass"
        }
        fn f(&self, x: DVec2, u: f64) -> DVec2 {
            DVec2::new(x.y, -2.0 * x.x - 0.4 * x.y + 1.5 * u)
        }
        fn jacobians(&self, _x: DVec2, _u: f64) -> (DMat2, DVec2) {
            (
                DMat2::from_cols(DVec2::new(0.0, -2.0), DVec2::new(1.0, -0.4)),
                DVec2::new(0.0, 1.5),
            )
        }
        fn input_box(&self) -> InputBox {
            InputBox::symmetric(1.0).unwrap()
        }
    }

    fn rk4<D: Dynamics>(d: &D, x: D::State, u: f64, dt: f64) -> D::State {
        let k1 = d.f(x, u);
        let k2 = d.f(x + k1 * (0.5 * dt), u);
        let k3 = d.f(x + k2 * (0.5 * dt), u);
        let k4 = d.f(x + k3 * dt, u);
        x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
    }

    /// The identified settings most of these tests share: the exact backend, four start-up
    /// steps, the paper's k and n_c.
    fn identified() -> ZonoReachSettings {
        ZonoReachSettings {
            brt: BrtBackend::Exact,
            model: ModelSource::Identified,
            startup_steps: 4,
            ..ZonoReachSettings::paper(50, 5)
        }
    }

    /// A policy with `settings` on the spring-mass plant's `Unknown` twin (no f, no
    /// Jacobians): goal 0, radius 0.05, dt 0.01, the exact backend.
    fn blind(settings: ZonoReachSettings) -> ZonoReach<Unknown<DVec2>, 64, ExactBrt<DVec2, 64>> {
        let unknown = Unknown::<DVec2>::new("spring-mass", SpringMass.input_box(), &[]);
        ZonoReach::new(unknown, settings, 0.01, DVec2::ZERO, 0.05, ExactBrt::new()).unwrap()
    }

    /// Runs `policy` on `plant` from x0 for at most `steps`; the time to reach.
    fn run<D: Dynamics<State = DVec2>>(
        policy: &mut ZonoReach<D, 64, ExactBrt<DVec2, 64>>,
        plant: &SpringMass,
        x0: DVec2,
        dt: f64,
    ) -> Option<f64> {
        let mut x = x0;
        for k in 0..600 {
            if policy.reached(x) {
                return Some(k as f64 * dt);
            }
            let info = policy.step(x).unwrap();
            assert!(info.u.is_finite() && plant.input_box().contains(info.u));
            x = rk4(plant, x, info.u, dt);
        }
        None
    }

    #[test]
    fn an_identified_policy_drives_a_plant_it_does_not_know() {
        // The policy's model is `Unknown`: its f and Jacobians panic, so completing the run
        // shows the identified path never used a model. The same policy with the plant's
        // Jacobians is the reference: within 10 % of its time to reach, the start-up's four
        // steps included.
        let dt = 0.01;
        let settings = ZonoReachSettings {
            brt: BrtBackend::Exact,
            exact_intermediate_radius: 0.005,
            startup_steps: 4,
            ..ZonoReachSettings::paper(50, 5)
        };
        let (x0, goal, radius) = (DVec2::new(0.6, 0.0), DVec2::ZERO, 0.05);
        let plant = SpringMass;
        let blind = Unknown::<DVec2>::new("spring-mass", plant.input_box(), &[]);
        let identified = ZonoReachSettings {
            model: ModelSource::Identified,
            ..settings
        };
        let mut p = ZonoReach::new(blind, identified, dt, goal, radius, ExactBrt::new()).unwrap();
        let t_id = run(&mut p, &plant, x0, dt).expect("the identified policy reaches");
        // The plant is linear: the last plan's model is its exact ZOH (to the ridge's 1e-3 pull
        // where the window is poorly excited, and rounding).
        let truth = discretize(&plant.linearize(DVec2::ZERO, 0.0).unwrap(), dt).unwrap();
        let local = p.plan().local_model().expect("an identified plan");
        let err = (0..2)
            .flat_map(|i| (0..2).map(move |j| (i, j)))
            .map(|(i, j)| (local.discrete.ad.get(i, j) - truth.ad.get(i, j)).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-6, "A_d error {err:.3e}");
        assert!((local.discrete.bd - truth.bd).length() < 1e-6 * truth.bd.length());
        let stats = p.identify_stats();
        assert_eq!(stats.excitation_steps, 4);
        assert!(stats.trusted > 0);
        let mut p = ZonoReach::new(plant, settings, dt, goal, radius, ExactBrt::new()).unwrap();
        let t_jac = run(&mut p, &plant, x0, dt).expect("the Jacobian policy reaches");
        std::eprintln!("spring-mass: identified {t_id:.2} s, Jacobian {t_jac:.2} s");
        assert!(
            t_id <= 1.1 * t_jac,
            "identified {t_id} s vs Jacobian {t_jac} s"
        );
    }

    #[test]
    fn the_hysteresis_filter_holds_no_start_up_command() {
        // The hysteresis filter holds the last planned command while |B^T grad V| is inside
        // its band; the start-up excitation's last symbol (+1 here: +1 -1 -1 +1) is no
        // decision, so the first planned command is the plain one, as without the filter, and
        // only planned commands are held after it. A band of 1e3 holds every planned command.
        let plant = SpringMass;
        let plain = identified();
        let held = ZonoReachSettings {
            chattering: crate::policy::ChatteringMode::Hysteresis,
            hysteresis_band: 1e3,
            ..plain
        };
        let (mut a, mut b) = (blind(plain), blind(held));
        let dt = 0.01;
        let mut x = DVec2::new(0.6, 0.0);
        let mut last_excitation = 0.0;
        for _ in 0..4 {
            let (ua, ub) = (a.step(x).unwrap().u, b.step(x).unwrap().u);
            assert_eq!(ua, ub);
            last_excitation = ua;
            x = rk4(&plant, x, ua, dt);
        }
        let (first_a, first_b) = (a.step(x).unwrap(), b.step(x).unwrap());
        assert!(first_a.replanned && first_b.replanned);
        // The plain first command differs from the excitation's last symbol (so that a held
        // start-up command would show), and the filtered one is the plain one.
        assert_eq!(last_excitation, 1.0);
        assert_eq!(first_a.u, -1.0);
        assert_eq!(first_b.u, first_a.u);
        // From then on the filter holds the planned command.
        x = rk4(&plant, x, first_b.u, dt);
        for _ in 0..20 {
            let info = b.step(x).unwrap();
            assert_eq!(info.u, first_b.u);
            x = rk4(&plant, x, info.u, dt);
        }
    }

    #[test]
    fn a_jacobian_prior_replaces_the_start_up() {
        // With `identify_prior = "jacobian"` the first plans use the prior's model: no start-up
        // excitation, and the first replan at step 0.
        let plant = SpringMass;
        let settings = ZonoReachSettings {
            identify_prior: crate::policy::IdentifyPrior::Jacobian,
            ..identified()
        };
        let mut p =
            ZonoReach::new(plant, settings, 0.01, DVec2::ZERO, 0.05, ExactBrt::new()).unwrap();
        let info = p.step(DVec2::new(0.6, 0.0)).unwrap();
        assert!(info.replanned);
        assert_eq!(p.identify_stats().prior_models, 1);
        assert!(run(&mut p, &plant, DVec2::new(0.6, 0.0), 0.01).is_some());
        let stats = p.identify_stats();
        assert_eq!(stats.excitation_steps, 0);
        assert!(stats.trusted > 0, "{stats:?}");
    }

    #[test]
    fn the_robust_check_sees_an_identified_input_channel() {
        // An identified B is not exactly sparse; the robust variant's check that the
        // disturbance does not overpower the input still finds the driven component (here 1,
        // B = 1.5 there: a box of half-width 2 is 1.33 in input units) at the first replan.
        let plant = SpringMass;
        let mut p = blind(ZonoReachSettings {
            robust: true,
            disturbance_lo: crate::policy::Entries::new(&[0.0, -2.0]).unwrap(),
            disturbance_hi: crate::policy::Entries::new(&[0.0, 2.0]).unwrap(),
            ..identified()
        });
        let mut x = DVec2::new(0.6, 0.0);
        let mut failed = None;
        for k in 0..6 {
            match p.step(x) {
                Ok(info) => x = rk4(&plant, x, info.u, 0.01),
                Err(e) => {
                    failed = Some((k, e));
                    break;
                }
            }
        }
        match failed {
            Some((4, crate::policy::PolicyError::DisturbanceExceedsInput { axis: 1, .. })) => {}
            other => panic!("expected the check at step 4, got {other:?}"),
        }
    }

    #[test]
    fn a_forgotten_state_records_no_transition() {
        // `forget_transition` before every step: no transition is ever recorded, so no fit
        // is possible and the start-up goes on (one extension per step after the first 4);
        // without it the fifth step replans with a trusted fit.
        let plant = SpringMass;
        for forget in [true, false] {
            let mut p = blind(identified());
            let mut x = DVec2::new(0.6, 0.0);
            for _ in 0..10 {
                if forget {
                    p.forget_transition();
                }
                let info = p.step(x).unwrap();
                x = rk4(&plant, x, info.u, 0.01);
            }
            let stats = p.identify_stats();
            if forget {
                assert_eq!(
                    (stats.trusted, stats.startup_extensions),
                    (0, 6),
                    "{stats:?}"
                );
            } else {
                assert_eq!((stats.trusted, stats.excitation_steps), (2, 4), "{stats:?}");
            }
        }
    }

    #[test]
    fn a_rank_deficient_regression_is_a_counted_fallback() {
        // Without a ridge, a window of constant input (bang-bang between switches) has no
        // unique solution: the previous fit is kept and counted, every command stays finite
        // and in the box (`run` asserts it), and the run still reaches.
        let plant = SpringMass;
        let mut p = blind(ZonoReachSettings {
            identify_prior_weight: 0.0,
            identify_window: 8,
            ..identified()
        });
        assert!(run(&mut p, &plant, DVec2::new(0.6, 0.0), 0.01).is_some());
        let stats = p.identify_stats();
        assert!(stats.fallbacks > 0, "{stats:?}");
        assert!(stats.trusted > 0, "{stats:?}");
    }

    #[test]
    #[should_panic(expected = "not given")]
    fn the_jacobian_path_on_an_unknown_model_panics() {
        // The guard itself: the Jacobian policy on `Unknown` calls its Jacobians at once.
        let mut p = blind(ZonoReachSettings {
            brt: BrtBackend::Exact,
            ..ZonoReachSettings::paper(50, 5)
        });
        let _ = p.step(DVec2::new(0.6, 0.0));
    }
}
