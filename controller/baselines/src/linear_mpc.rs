//! Linear MPC for the double integrator (section 6.1's "MPC" baseline), on the exact discrete
//! model of eq. (22) (zero-order hold, [`zonoreach_core::discretize`]; exact for this linear plant).
//!
//! # The problem solved at each re-solve
//! With e_j = x_j - c the error to the target centre c and the prediction
//! e_{j+1} = A_d e_j + B_d u_j + (A_d c - c) (the offset vanishes for a target at rest),
//!
//! ```text
//! minimise   sum_{j=1}^{k-1} e_j^T Q e_j  +  e_k^T P e_k  +  r sum_{j=0}^{k-1} u_j^2
//! subject to u_lo <= u_j <= u_hi,  j = 0..k-1
//! ```
//!
//! with P = Q ([`TerminalCost::None`]: the plain stage cost up to step k) or the solution of the
//! discrete algebraic Riccati equation (DARE) for (A_d, B_d, Q, r) ([`TerminalCost::Lqr`]), and
//! r = 0 by default (the paper's "no control penalty"). The states are eliminated (condensed QP):
//! e_j = A_d^j e_0 + sum_{i<j} A_d^{j-1-i} (B_d u_i + offset), so the QP has k variables, a dense
//! Hessian H = 2 sum_j Gamma_j^T W_j Gamma_j + 2 r I (positive definite even with r = 0, since
//! each u_i moves e_{i+1} through B_d != 0 and W_j is positive definite) and 2k box rows. H and the
//! linear map e_0 -> gradient are built once in [`LinearMpc::new`]; a re-solve only overwrites the
//! linear term q (Clarabel's data update, no refactorisation of the problem structure).
//! The objective is scaled by 1 / max_i H_ii (the minimiser is unchanged) so that Clarabel sees
//! entries of order one although B_d is of order dt.
//!
//! # R = 0 in the Riccati equation
//! With r = 0 the DARE P = Q + A^T P A - A^T P B (B^T P B)^{-1} B^T P A is still well posed: the
//! division is by B^T P B >= B^T Q B > 0 (Q positive definite on the direction of B_d, checked at
//! construction). It is solved by fixed-point iteration from P = Q to a relative change of 1e-14
//! (at most [`RICCATI_MAX_ITER`] iterations); no small artificial R is added.
//!
//! # Control horizon
//! The QP is re-solved every n_c steps; the first n_c inputs of the plan are applied in turn.
//! A re-solve whose status is not `Solved`/`AlmostSolved`, or whose solution is not finite or
//! leaves the box by more than 1e-6, is not applied: the rest of the previous plan (shifted by
//! the steps already taken) goes on, the fallback is counted, and the next step tries again.
//! Past the end of a plan the last input of it is held. The plan before the first solve is all
//! zeros (the centre of the box).
//!
//! # Solver settings (Clarabel 0.11)
//! `verbose = false`, `presolve_enable = false` (so that data updates are always allowed),
//! `max_iter` = [`QpSettings::max_iter`] (default 200), `tol_gap_abs = tol_gap_rel = tol_feas =
//! 1e-8` (Clarabel's defaults), everything else at Clarabel's defaults (equilibration on, QDLDL
//! direct solver, static and dynamic regularisation on). Clarabel is an interior-point solver and
//! cannot be warm-started: each re-solve starts from its own initial point.
//!
//! # Allocation
//! [`LinearMpc::new`] allocates everything (condensed matrices, the solver and its KKT factors).
//! On steps that only follow the plan, `step` allocates nothing. On re-solve steps, Clarabel's
//! `solve` allocates internally: at most 2 allocations per solve (measured over a closed-loop run
//! in `tests/tests/baseline_alloc.rs`, which asserts that bound). Our own code allocates nothing
//! in `step`.

use super::{
    Baseline, BaselineError, BaselineStep, RecedingPlan, ScenarioConfig, SolveStats, SolveStatus,
    check_horizon, check_positive, check_weight, state_from,
};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus as ClarabelStatus,
};
use glam::{DMat2, DVec2};
use zonoreach_contract::scenario::SystemKind;
use zonoreach_core::discretize::discretize;
use zonoreach_core::{DoubleIntegrator, Dynamics, InputBox, Matrix, Vector};

/// The largest prediction horizon k accepted (steps).
pub const MPC_MAX_HORIZON: usize = 200;

/// Iteration cap of the Riccati fixed-point iteration.
pub const RICCATI_MAX_ITER: usize = 1_000_000;

/// The terminal cost on e_k.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TerminalCost {
    /// P = Q: the stage cost up to step k and nothing more.
    None,
    /// P from the discrete algebraic Riccati equation of (A_d, B_d, Q, r): the infinite-horizon
    /// LQR cost-to-go. The default: it reproduces the paper's 2.51 s (an independent
    /// implementation and this one: about 2.5 s; without it about 4.3 s).
    Lqr,
}

/// Settings of Clarabel (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpSettings {
    /// Iteration limit of one solve (Clarabel's default 200).
    pub max_iter: u32,
    /// Absolute and relative duality-gap tolerance and feasibility tolerance (default 1e-8).
    pub tolerance: f64,
}

impl Default for QpSettings {
    fn default() -> Self {
        Self {
            max_iter: 200,
            tolerance: 1e-8,
        }
    }
}

/// Settings of the linear MPC baseline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcSettings {
    /// Prediction horizon k (steps), 1..=[`MPC_MAX_HORIZON`].
    pub horizon: usize,
    /// Control horizon n_c (steps between re-solves), 1..=k.
    pub control_horizon: usize,
    /// The diagonal of the stage weight Q (finite, >= 0, not both zero).
    pub q: DVec2,
    /// The control weight r >= 0 (0: the paper's "no control penalty").
    pub control_weight: f64,
    /// The terminal cost.
    pub terminal: TerminalCost,
    /// The QP solver's settings.
    pub solver: QpSettings,
}

impl MpcSettings {
    /// The paper's setup (section 6.1, Table 1): k = 50, n_c = 5, Q = I, r = 0, LQR terminal cost.
    #[must_use]
    pub fn paper() -> Self {
        Self {
            horizon: 50,
            control_horizon: 5,
            q: DVec2::ONE,
            control_weight: 0.0,
            terminal: TerminalCost::Lqr,
            solver: QpSettings::default(),
        }
    }

    /// The paper's setup with Q = diag(1, 0.1).
    #[must_use]
    pub fn paper_q_diag() -> Self {
        Self {
            q: DVec2::new(1.0, 0.1),
            ..Self::paper()
        }
    }
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self::paper()
    }
}

/// The solution P of the DARE P = Q + A^T P A - A^T P B (B^T P B + r)^{-1} B^T P A by
/// fixed-point iteration from P = Q; returns P and the iterations taken.
///
/// # Errors
/// [`BaselineError::RiccatiNotConverged`] if the relative change does not fall below 1e-14
/// within [`RICCATI_MAX_ITER`] iterations or P stops being finite;
/// [`BaselineError::InvalidSetting`] if B^T Q B + r <= 0 (the equation is then ill-posed).
pub fn solve_dare<V: Vector>(
    a: V::Matrix,
    b: V,
    q: V::Matrix,
    r: f64,
) -> Result<(V::Matrix, usize), BaselineError> {
    if (q * b).dot(b) + r <= 0.0 {
        return Err(BaselineError::InvalidSetting {
            name: "q",
            value: (q * b).dot(b),
            allowed: "with control weight 0, Q must weigh the input direction B_d (B^T Q B > 0)",
        });
    }
    let at = a.transpose();
    let mut p = q;
    let mut residual = f64::INFINITY;
    for it in 1..=RICCATI_MAX_ITER {
        let pb = p * b;
        let atpb = at * pb;
        let denom = pb.dot(b) + r;
        let gain = <V::Matrix as Matrix<V>>::from_fn(|i, j| atpb[i] * atpb[j] / denom);
        let next = q + at * p * a - gain;
        let next = (next + next.transpose()) * 0.5;
        let mut change = 0.0_f64;
        let mut size = 0.0_f64;
        for i in 0..V::DIM {
            for j in 0..V::DIM {
                change = change.max((next.get(i, j) - p.get(i, j)).abs());
                size = size.max(next.get(i, j).abs());
            }
        }
        p = next;
        if !p.is_finite() {
            break;
        }
        residual = change / size.max(f64::MIN_POSITIVE);
        if residual <= 1e-14 {
            return Ok((p, it));
        }
    }
    Err(BaselineError::RiccatiNotConverged {
        iterations: RICCATI_MAX_ITER,
        residual,
    })
}

/// Checks the scenario's system and the settings; returns k and the control weight r.
fn check_settings(
    config: &ScenarioConfig,
    settings: &MpcSettings,
) -> Result<(usize, f64), BaselineError> {
    if config.system != SystemKind::DoubleIntegrator {
        return Err(BaselineError::WrongSystem {
            baseline: "linear-mpc",
            system: config.system,
        });
    }
    let k = check_horizon("horizon", settings.horizon, MPC_MAX_HORIZON)?;
    let n_c = check_horizon("control_horizon", settings.control_horizon, MPC_MAX_HORIZON)?;
    if n_c > k {
        return Err(BaselineError::ControlHorizonTooLong { n_c, k });
    }
    check_weight("q[0]", settings.q.x)?;
    check_weight("q[1]", settings.q.y)?;
    if settings.q.x + settings.q.y <= 0.0 {
        return Err(BaselineError::InvalidSetting {
            name: "q",
            value: 0.0,
            allowed: "at least one state weight must be > 0",
        });
    }
    let r = check_weight("control_weight", settings.control_weight)?;
    check_positive("solver.tolerance", settings.solver.tolerance)?;
    if settings.solver.max_iter == 0 {
        return Err(BaselineError::InvalidSetting {
            name: "solver.max_iter",
            value: 0.0,
            allowed: "at least 1 iteration",
        });
    }
    Ok((k, r))
}

/// The condensed QP: the scaled Hessian and the gradient map e_0 -> q (module docs).
struct CondensedQp {
    /// The scaled Hessian, dense row-major k x k.
    hessian: Vec<f64>,
    /// The gradient's e_0 coefficients.
    grad_e0: Vec<DVec2>,
    /// The gradient's constant term.
    grad_const: Vec<f64>,
    /// 1 / max_i H_ii.
    scale: f64,
}

/// Eliminates the states: the Hessian H and the gradient map for horizon `k`, scaled by
/// 1 / max_i H_ii.
fn condense(
    ad: DMat2,
    bd: DVec2,
    offset: DVec2,
    qm: DMat2,
    terminal_p: DMat2,
    r: f64,
    k: usize,
) -> Result<CondensedQp, BaselineError> {
    // Powers A^0..A^k and the free offset response g_j = sum_{i<j} A^{j-1-i} offset.
    let mut pow = vec![DMat2::IDENTITY; k + 1];
    for j in 1..=k {
        pow[j] = ad * pow[j - 1];
    }
    let mut g = vec![DVec2::ZERO; k + 1];
    for j in 1..=k {
        g[j] = ad * g[j - 1] + offset;
    }
    let w = |j: usize| if j == k { terminal_p } else { qm };
    // Gamma_{j,i} = A^{j-1-i} B for i < j.
    let gamma = |j: usize, i: usize| pow[j - 1 - i] * bd;
    let mut hessian = vec![0.0; k * k];
    let mut grad_e0 = vec![DVec2::ZERO; k];
    let mut grad_const = vec![0.0; k];
    for j in 1..=k {
        let wj = w(j);
        for i in 0..j {
            let wg = wj * gamma(j, i);
            for l in 0..=i {
                let v = 2.0 * wg.dot(gamma(j, l));
                hessian[i * k + l] += v;
            }
            // 2 Gamma^T W Phi_j (a row vector) and 2 Gamma^T W g_j.
            grad_e0[i] += pow[j].transpose() * wg * 2.0;
            grad_const[i] += 2.0 * wg.dot(g[j]);
        }
    }
    for i in 0..k {
        hessian[i * k + i] += 2.0 * r;
        for l in 0..i {
            hessian[l * k + i] = hessian[i * k + l];
        }
    }
    let diag_max = (0..k).map(|i| hessian[i * k + i]).fold(0.0, f64::max);
    if !(diag_max.is_finite() && diag_max > 0.0) {
        return Err(BaselineError::SolverSetup {
            reason: "the condensed Hessian is zero or not finite",
        });
    }
    let scale = 1.0 / diag_max;
    for v in &mut hessian {
        *v *= scale;
    }
    Ok(CondensedQp {
        hessian,
        grad_e0,
        grad_const,
        scale,
    })
}

/// Clarabel's solver for the QP with the scaled Hessian `hessian` (k x k), the box rows of
/// `input` and the linear term `q0`.
fn clarabel_solver(
    hessian: &[f64],
    k: usize,
    input: InputBox,
    q0: &[f64],
    qp: QpSettings,
) -> Result<DefaultSolver<f64>, BaselineError> {
    // Clarabel data: P = upper triangle of H (CSC, column by column), A = [I; -I], b = [hi; -lo].
    let mut colptr = Vec::with_capacity(k + 1);
    let mut rowval = Vec::with_capacity(k * (k + 1) / 2);
    let mut nzval = Vec::with_capacity(k * (k + 1) / 2);
    colptr.push(0);
    for c in 0..k {
        for rr in 0..=c {
            rowval.push(rr);
            nzval.push(hessian[rr * k + c]);
        }
        colptr.push(rowval.len());
    }
    let p_csc = CscMatrix::new(k, k, colptr, rowval, nzval);
    let mut a_col = Vec::with_capacity(k + 1);
    let mut a_row = Vec::with_capacity(2 * k);
    let mut a_val = Vec::with_capacity(2 * k);
    a_col.push(0);
    for c in 0..k {
        a_row.push(c);
        a_val.push(1.0);
        a_row.push(k + c);
        a_val.push(-1.0);
        a_col.push(a_row.len());
    }
    let a_csc = CscMatrix::new(2 * k, k, a_col, a_row, a_val);
    let mut b = vec![input.hi(); 2 * k];
    for v in &mut b[k..] {
        *v = -input.lo();
    }
    let cones = [NonnegativeConeT(2 * k)];
    let cl = DefaultSettings {
        verbose: false,
        presolve_enable: false,
        max_iter: qp.max_iter,
        tol_gap_abs: qp.tolerance,
        tol_gap_rel: qp.tolerance,
        tol_feas: qp.tolerance,
        ..DefaultSettings::default()
    };
    let solver = DefaultSolver::new(&p_csc, q0, &a_csc, &b, &cones, cl).map_err(|_| {
        BaselineError::SolverSetup {
            reason: "Clarabel rejected the QP data or settings",
        }
    })?;
    Ok(solver)
}

/// Linear MPC on the exact discrete double integrator (module docs).
pub struct LinearMpc {
    settings: MpcSettings,
    input: InputBox,
    center: DVec2,
    ad: DMat2,
    bd: DVec2,
    offset: DVec2,
    terminal_p: DMat2,
    /// Gradient map: q_i = scale * (grad_e0[i] . e0 + grad_const[i]).
    grad_e0: Vec<DVec2>,
    grad_const: Vec<f64>,
    /// The scaled Hessian, dense row-major k x k (kept for checks).
    hessian: Vec<f64>,
    scale: f64,
    solver: DefaultSolver<f64>,
    q_buf: Vec<f64>,
    plan: RecedingPlan,
}

impl core::fmt::Debug for LinearMpc {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LinearMpc")
            .field("settings", &self.settings)
            .field("terminal_p", &self.terminal_p)
            .field("stats", &self.plan.stats())
            .finish_non_exhaustive()
    }
}

impl LinearMpc {
    /// From a double-integrator scenario (u_max, dt, target) and the settings.
    ///
    /// # Errors
    /// [`BaselineError::WrongSystem`], [`BaselineError::WrongDimension`],
    /// [`BaselineError::HorizonOutOfRange`] (k = 0 or k > [`MPC_MAX_HORIZON`], n_c = 0),
    /// [`BaselineError::ControlHorizonTooLong`], [`BaselineError::InvalidSetting`] (weights,
    /// tolerance, iteration limit), [`BaselineError::Model`], [`BaselineError::Discretize`],
    /// [`BaselineError::RiccatiNotConverged`], [`BaselineError::SolverSetup`].
    pub fn new(config: &ScenarioConfig, settings: MpcSettings) -> Result<Self, BaselineError> {
        let (k, r) = check_settings(config, &settings)?;
        let di = DoubleIntegrator::new(config.model.u_max)?;
        let input = di.input_box();
        let center: DVec2 = state_from("target", &config.target)?;
        let lin = di.linearize(center, 0.0)?;
        let dm = discretize(&lin, config.dt)?;
        let (ad, bd) = (dm.ad, dm.bd);
        let offset = ad * center - center;
        let qm = DMat2::from_diagonal(settings.q);
        let terminal_p = match settings.terminal {
            TerminalCost::None => qm,
            TerminalCost::Lqr => solve_dare::<DVec2>(ad, bd, qm, r)?.0,
        };
        if (terminal_p * bd).dot(bd) + r <= 0.0 || (qm * bd).dot(bd) + r <= 0.0 {
            return Err(BaselineError::InvalidSetting {
                name: "q",
                value: (qm * bd).dot(bd),
                allowed: "with control weight 0, Q must weigh the input direction B_d (B^T Q B > 0)",
            });
        }

        let CondensedQp {
            hessian,
            grad_e0,
            grad_const,
            scale,
        } = condense(ad, bd, offset, qm, terminal_p, r, k)?;

        let q0 = vec![0.0; k];
        let solver = clarabel_solver(&hessian, k, input, &q0, settings.solver)?;
        Ok(Self {
            settings,
            input,
            center,
            ad,
            bd,
            offset,
            terminal_p,
            grad_e0,
            grad_const,
            hessian,
            scale,
            solver,
            q_buf: q0,
            plan: RecedingPlan::new(k, settings.control_horizon, input.center()),
        })
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// The terminal weight P (Q for [`TerminalCost::None`], the DARE solution for
    /// [`TerminalCost::Lqr`]).
    #[must_use]
    pub fn terminal_weight(&self) -> DMat2 {
        self.terminal_p
    }

    /// The discrete model (A_d, B_d).
    #[must_use]
    pub fn model(&self) -> (DMat2, DVec2) {
        (self.ad, self.bd)
    }

    /// The current plan (k inputs; the one applied next is at [`LinearMpc::plan_cursor`]).
    #[must_use]
    pub fn plan(&self) -> &[f64] {
        self.plan.plan()
    }

    /// Index of the next input of the plan.
    #[must_use]
    pub fn plan_cursor(&self) -> usize {
        self.plan.cursor()
    }

    /// The QP's cost (unscaled, without the constant term e_0-only terms) of the input sequence
    /// `u` from state `x`: 1/2 u^T H u + h(x)^T u.
    #[must_use]
    pub fn qp_cost(&self, x: DVec2, u: &[f64]) -> f64 {
        let k = self.settings.horizon;
        let e0 = x - self.center;
        let mut c = 0.0;
        for i in 0..k.min(u.len()) {
            let mut hu = 0.0;
            for l in 0..k.min(u.len()) {
                hu += self.hessian[i * k + l] * u[l];
            }
            c += 0.5 * u[i] * hu
                + (self.grad_e0[i].dot(e0) + self.grad_const[i]) * self.scale * u[i];
        }
        c / self.scale
    }

    /// The predicted errors e_1..e_k (written into `out`, which must hold k entries) under the
    /// inputs `u` from state `x`, by the recursion e_{j+1} = A_d e_j + B_d u_j + offset.
    pub fn predict(&self, x: DVec2, u: &[f64], out: &mut [DVec2]) {
        let mut e = x - self.center;
        for (o, &uj) in out.iter_mut().zip(u) {
            e = self.ad * e + self.bd * uj + self.offset;
            *o = e;
        }
    }

    fn solve(&mut self, x: DVec2) -> (SolveStatus, u32) {
        let e0 = x - self.center;
        for i in 0..self.settings.horizon {
            self.q_buf[i] = self.scale * (self.grad_e0[i].dot(e0) + self.grad_const[i]);
        }
        if self.solver.update_q(&self.q_buf).is_err() {
            return (SolveStatus::Failed, 0);
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        let status = match sol.status {
            ClarabelStatus::Solved => SolveStatus::Solved,
            ClarabelStatus::AlmostSolved => SolveStatus::AlmostSolved,
            ClarabelStatus::MaxIterations | ClarabelStatus::MaxTime => SolveStatus::NotConverged,
            _ => SolveStatus::Failed,
        };
        let tol = 1e-6 * (1.0 + self.input.radius());
        let admissible = sol
            .x
            .iter()
            .all(|&u| u.is_finite() && u >= self.input.lo() - tol && u <= self.input.hi() + tol);
        let status = if status.is_applied_solve() && !admissible {
            SolveStatus::Failed
        } else {
            status
        };
        if status.is_applied_solve() {
            let (lo, hi) = (self.input.lo(), self.input.hi());
            self.plan.adopt(sol.x.iter().map(|&u| u.clamp(lo, hi)));
        }
        (status, sol.iterations)
    }
}

impl Baseline for LinearMpc {
    type State = DVec2;

    fn name(&self) -> &'static str {
        "linear-mpc"
    }

    fn step(&mut self, x: DVec2) -> Result<BaselineStep, BaselineError> {
        if !x.is_finite() {
            return Err(BaselineError::NonFiniteState);
        }
        let resolve = self.plan.resolve_due();
        let (status, iterations) = if resolve {
            self.solve(x)
        } else {
            (SolveStatus::FollowingPlan, 0)
        };
        Ok(self.plan.advance(resolve, status, iterations))
    }

    fn stats(&self) -> SolveStats {
        self.plan.stats()
    }

    fn reset(&mut self) {
        self.plan.reset();
    }
}

#[cfg(test)]
mod tests;
