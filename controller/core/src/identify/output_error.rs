//! The output-error refinement of an equation-error fit (module docs, "Output error"):
//! Gauss-Newton on the model's own simulation of the newest chained run of transitions.

#[cfg(doc)]
use super::fit::fit;
use super::fit::{Fit, Regression};
use super::matrix::givens_row;
use super::window::TransitionWindow;
use super::{IdentifyError, MAX_OE, MAX_P, diff};
#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;
use crate::{Matrix, Vector};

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
pub(super) fn refine<V: Vector, const W: usize>(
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
    let run = Run {
        data,
        len,
        x0,
        angles,
        reg,
        hold,
    };
    // The ridge's column scales: the RMS of each regressor column over the measured run.
    let scale = run.scales();
    // theta = (M row by row, delta).
    let init = init.recentred(x0, angles);
    let mut theta = [0.0_f64; MAX_OE];
    for i in 0..n {
        for j in 0..p {
            theta[i * p + j] = init.m(i, j);
        }
    }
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
        let cost = run.simulate(&theta, step, &mut rt, &mut q)?;
        let cost = run.fold_ridge(&theta, (&scale, step), &mut rt, &mut q, cost);
        if cost < best_cost {
            (best, best_cost) = (theta, cost);
        }
        if !step {
            break;
        }
        gauss_newton_step(&rt, &mut q, np, &mut theta)?;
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

/// The newest chained run of `len` transitions the refinement simulates (y_0 .. y_len the
/// measured states), with what every Gauss-Newton pass over it shares.
struct Run<'a, V: Vector, const W: usize> {
    data: &'a TransitionWindow<V, W>,
    len: usize,
    x0: V,
    angles: &'a [usize],
    reg: &'a Regression,
    /// Held state columns: their parameters keep `init`'s values (a unit row, d_a = 0).
    hold: bool,
}

impl<V: Vector, const W: usize> Run<'_, V, W> {
    /// Measured state k (0 the run's oldest, len the newest).
    fn y(&self, k: usize) -> V {
        if k < self.len {
            self.data.get(self.len - 1 - k).x
        } else {
            self.data.get(0).next
        }
    }

    /// Input k.
    fn input(&self, k: usize) -> f64 {
        self.data.get(self.len - 1 - k).u
    }

    /// The regressor [x - x0; u; 1] in M's column order.
    fn regressor(&self, x: V, u: f64) -> [f64; MAX_P] {
        let n = V::DIM;
        let z = diff(x, self.x0, self.angles);
        let mut phi = [0.0_f64; MAX_P];
        for j in 0..n {
            phi[j] = z[j];
        }
        phi[n] = u;
        phi[n + 1] = 1.0;
        phi
    }

    /// 1 / sigma_i^2 (1 for a component without a noise level).
    fn inv_var(&self, i: usize) -> f64 {
        let sd = self.reg.noise_sd[i];
        if sd > 0.0 { 1.0 / (sd * sd) } else { 1.0 }
    }

    /// Whether parameter `a` is a held state column's.
    fn pinned(&self, a: usize) -> bool {
        let n = V::DIM;
        let p = n + 2;
        self.hold && a < n * p && a % p < n
    }

    /// The ridge's column scales: the RMS of each regressor column over the measured run.
    fn scales(&self) -> [f64; MAX_P] {
        let p = V::DIM + 2;
        let mut scale = [0.0_f64; MAX_P];
        for k in 0..self.len {
            let phi = self.regressor(self.y(k), self.input(k));
            for j in 0..p {
                scale[j] += phi[j] * phi[j];
            }
        }
        for s in &mut scale[..p] {
            // (A column that is 0 throughout, e.g. no input: unit scale.)
            let rms = (*s / self.len as f64).sqrt();
            *s = if rms.is_finite() && rms > 0.0 {
                rms
            } else {
                1.0
            };
        }
        scale
    }

    /// The simulated run at the parameters `theta` against the measured one: the output error's
    /// part of the cost, and with `step` its rows (the residuals against the sensitivities
    /// S_k = d xh_k / d theta) folded into (`rt`, `q`).
    fn simulate(
        &self,
        theta: &[f64; MAX_OE],
        step: bool,
        rt: &mut [[f64; MAX_OE]; MAX_OE],
        q: &mut [[f64; 1]; MAX_OE],
    ) -> Result<f64, IdentifyError> {
        let n = V::DIM;
        let p = n + 2;
        let np = n * p + n;
        let mut cost = 0.0;
        let mut xh = self.y(0);
        for i in 0..n {
            xh[i] += theta[n * p + i];
        }
        let mut sens = [[0.0_f64; MAX_OE]; 4];
        for i in 0..n {
            sens[i][n * p + i] = 1.0;
        }
        for k in 0..=self.len {
            if !xh.is_finite() {
                return Err(IdentifyError::NonFinite);
            }
            let r = diff(self.y(k), xh, self.angles);
            // lambda^(L - k): the newest state weighs 1.
            let weight = self.reg.forgetting.powi((self.len - k) as i32);
            for i in 0..n {
                cost += weight * self.inv_var(i) * r[i] * r[i];
                if step {
                    let sw = (weight * self.inv_var(i)).sqrt();
                    let mut row = [0.0_f64; MAX_OE];
                    for a in (0..np).filter(|&a| !self.pinned(a)) {
                        row[a] = sw * sens[i][a];
                    }
                    givens_row(rt, q, np, 1, &mut row, &mut [sw * r[i]]);
                }
            }
            if k == self.len {
                break;
            }
            // xh_{k+1} = xh_k + M phi_k; S_{k+1} = S_k + M_z S_k + d(M phi_k)/dM.
            let phi = self.regressor(xh, self.input(k));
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
        Ok(cost)
    }

    /// The ridge towards M = 0 at the parameters `theta` (weights c_ij = sqrt(r L / sigma_i^2)
    /// s_j, with the column scales `scale`): `cost` plus its part, and with `step` its rows (a
    /// held parameter's: a unit row against 0) folded into (`rt`, `q`).
    fn fold_ridge(
        &self,
        theta: &[f64; MAX_OE],
        (scale, step): (&[f64; MAX_P], bool),
        rt: &mut [[f64; MAX_OE]; MAX_OE],
        q: &mut [[f64; 1]; MAX_OE],
        mut cost: f64,
    ) -> f64 {
        let n = V::DIM;
        let p = n + 2;
        let np = n * p + n;
        // The ridge rows' weights c_ij = sqrt(r L / sigma_i^2) s_j.
        let ridge = |i: usize, j: usize| {
            (self.reg.output_error_ridge * self.len as f64 * self.inv_var(i)).sqrt() * scale[j]
        };
        // The ridge towards M = 0: rows c e_a against -c theta_a.
        for i in 0..n {
            for j in 0..p {
                let (a, c) = (i * p + j, ridge(i, j));
                if self.pinned(a) {
                    if step {
                        let mut row = [0.0_f64; MAX_OE];
                        row[a] = 1.0;
                        givens_row(rt, q, np, 1, &mut row, &mut [0.0]);
                    }
                    continue;
                }
                cost += c * c * theta[a] * theta[a];
                if step && c > 0.0 {
                    let mut row = [0.0_f64; MAX_OE];
                    row[a] = c;
                    givens_row(rt, q, np, 1, &mut row, &mut [-c * theta[a]]);
                }
            }
        }
        cost
    }
}

/// One Gauss-Newton step: the step d from the triangular system R d = q (`rt`, `q`, of `np`
/// unknowns) by back substitution, added to `theta`.
fn gauss_newton_step(
    rt: &[[f64; MAX_OE]; MAX_OE],
    q: &mut [[f64; 1]; MAX_OE],
    np: usize,
    theta: &mut [f64; MAX_OE],
) -> Result<(), IdentifyError> {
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
    Ok(())
}
