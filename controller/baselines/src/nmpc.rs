//! Nonlinear MPC with the true model (section 6's "NMPC" baselines): the pendulum of eq. (24)
//! (either gravity model) and the Dubins car of eq. (25).
//!
//! # The problem solved at each re-solve
//! Single shooting over the N inputs u_0..u_{N-1}: the prediction is the plant's own integrator,
//! one classic RK4 step of the true f(x, u) per sampling period dt
//! ([`zonoreach_core::rk4_step`]), so the model is exact up to the plant's own rounding.
//! With e_j = x_j - c (angles wrapped to [-pi, pi)),
//!
//! ```text
//! J(u) = sum_{j=1}^{N} e_j^T Q e_j + e_N^T Q_N e_N
//!      + r sum_{j=0}^{N-1} u_j^2 + r_rate sum_{j=0}^{N-1} (u_j - u_{j-1})^2,
//!        u_{-1} = the input applied last (0 at the start),
//! subject to u_lo <= u_j <= u_hi.
//! ```
//!
//! The gradient is exact: a forward rollout keeps x_0..x_N, and the adjoint (costate)
//! lambda_N = 2 (Q + Q_N) e_N, lambda_j = J_x(j)^T lambda_{j+1} + 2 Q e_j runs backwards through
//! the Jacobians of each RK4 step (J_x = dx_{j+1}/dx_j, J_u = dx_{j+1}/du_j, from the analytic
//! Jacobians of f at the four stages); dJ/du_j = J_u(j)^T lambda_{j+1} + the input terms. A
//! test checks it against central finite differences.
//!
//! # Weights (our choice; the paper used MATLAB's `nlmpc` defaults without stating them)
//! The stage weights ([`NmpcWeights::matlab_defaults`]) are MATLAB's documented `nlmpc` defaults
//! with the states as outputs: output weight 1 on every state (Q = I), manipulated-variable
//! weight 0 (r = 0), manipulated-variable-rate weight 0.1 (r_rate = 0.1), no terminal weight.
//! They are the closest we can get to what the paper ran; they are not tuned to its figures.
//! For the pendulum we add one thing, the LQR terminal weight ([`TerminalWeight::Lqr`]): with
//! the stage weights alone the 15-step horizon (0.15 s) is too short to see the benefit of
//! moving, and NMPC(15) creeps towards the upright without entering the target ball within the
//! scenario's 10 s (reported by a test). It is the same terminal cost as the linear MPC's
//! default. The Dubins car keeps MATLAB's defaults (its target is not an equilibrium, so it has
//! no LQR cost-to-go). Angle errors are wrapped so that neither system is pushed the long way
//! round.
//!
//! # Solver: PANOC (optimization_engine 0.12)
//! Box constraints natively (projection), L-BFGS memory [`PanocSettings::lbfgs_memory`]
//! (default 10), tolerance on ||gamma * fixed-point residual|| [`PanocSettings::tolerance`]
//! (default 1e-6, in the units of u), iteration limit [`PanocSettings::max_iter`] (default 500),
//! no time limit (runs are deterministic). Each solve is warm-started from the previous plan
//! shifted by the steps applied since (the tail padded with its last input). A solve that ends
//! with `NotConvergedIterations`, an error, or a non-finite result is not applied: the rest of
//! the previous plan goes on and the fallback is counted. Past the end of a plan its last input
//! is held; the plan before the first solve is the centre of the box.
//!
//! # Control horizon
//! The problem is re-solved every n_c steps and the first n_c inputs of the plan are applied in
//! turn (as for the linear MPC).
//!
//! # Allocation
//! [`Nmpc::new`] allocates the PANOC cache and the plan buffers. The cost and gradient work on
//! stack arrays of capacity [`NMPC_MAX_HORIZON`]. On steps that follow the plan `step`
//! allocates nothing; on re-solve steps optimization_engine allocates inside `solve`: exactly one
//! allocation per solve (its local Lipschitz estimator makes a work vector of N entries on every
//! call; measured and bounded in `tests/tests/baseline_alloc.rs`).

use super::{
    Baseline, BaselineError, BaselineStep, RecedingPlan, ScenarioConfig, SolveStats, SolveStatus,
    check_horizon, check_positive, check_weight, state_error, state_from,
};
use glam::{DVec2, DVec3};
use optimization_engine::constraints::Rectangle;
use optimization_engine::core::ExitStatus;
use optimization_engine::core::panoc::{PANOCCache, PANOCOptimizer};
use optimization_engine::{Problem, SolverError};
use zonoreach_contract::scenario::SystemKind;
use zonoreach_core::{DubinsCar, Dynamics, InputBox, Matrix, Pendulum, Vector};

/// The largest prediction horizon N accepted (steps); the cost and gradient keep N + 1 states
/// on the stack.
pub const NMPC_MAX_HORIZON: usize = 200;

/// The terminal weight Q_N on e_N (added to the stage weight Q of step N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TerminalWeight<V> {
    /// No terminal weight (MATLAB `nlmpc`'s default).
    None,
    /// A diagonal Q_N (entries finite, >= 0).
    Diagonal(V),
    /// The LQR cost-to-go P of the model linearised and discretised (exact zero-order hold) at
    /// the target with u = 0, from the discrete Riccati equation with (Q, r) (see
    /// [`super::linear_mpc::solve_dare`]). Needs a target that is an equilibrium with a
    /// stabilisable linearisation (the pendulum's upright; not the Dubins car, whose forward
    /// drift makes the iteration diverge: a typed error).
    Lqr,
}

/// The weights of the NMPC cost (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NmpcWeights<V> {
    /// The diagonal of Q, the weight of e_j for j = 1..N.
    pub q: V,
    /// The extra weight on e_N.
    pub terminal: TerminalWeight<V>,
    /// r, the weight of u_j^2.
    pub r: f64,
    /// r_rate, the weight of (u_j - u_{j-1})^2.
    pub r_rate: f64,
}

impl<V: Vector> NmpcWeights<V> {
    /// MATLAB `nlmpc`'s documented defaults with the states as outputs: Q = I, r = 0,
    /// r_rate = 0.1, Q_N = 0.
    #[must_use]
    pub fn matlab_defaults() -> Self {
        Self {
            q: V::from_fn(|_| 1.0),
            terminal: TerminalWeight::None,
            r: 0.0,
            r_rate: 0.1,
        }
    }
}

/// The settings of PANOC (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PanocSettings {
    /// Tolerance on ||gamma * FPR|| (> 0).
    pub tolerance: f64,
    /// L-BFGS memory (1..=100).
    pub lbfgs_memory: usize,
    /// Iteration limit of one solve (>= 1).
    pub max_iter: usize,
}

impl Default for PanocSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-6,
            lbfgs_memory: 10,
            max_iter: 500,
        }
    }
}

/// The settings of the NMPC baseline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NmpcSettings<V> {
    /// Prediction horizon N (steps), 1..=[`NMPC_MAX_HORIZON`].
    pub horizon: usize,
    /// Control horizon n_c (steps between re-solves), 1..=N.
    pub control_horizon: usize,
    /// The cost weights.
    pub weights: NmpcWeights<V>,
    /// The solver's settings.
    pub solver: PanocSettings,
}

impl NmpcSettings<DVec2> {
    /// The pendulum experiment: horizon `horizon` (the paper ran 15 and 100), n_c = 5 (Table 1),
    /// MATLAB's default weights plus the LQR terminal weight ([`TerminalWeight::Lqr`]). Without
    /// the terminal weight the 15-step (0.15 s) horizon is myopic: the state error barely changes
    /// within it, and NMPC(15) creeps towards the upright without entering the target ball within
    /// the 10 s limit (a test reports it). The LQR terminal cost is the same choice that makes the
    /// linear MPC reproduce the paper's 2.51 s.
    #[must_use]
    pub fn pendulum(horizon: usize) -> Self {
        Self {
            horizon,
            control_horizon: 5,
            weights: NmpcWeights {
                terminal: TerminalWeight::Lqr,
                ..NmpcWeights::matlab_defaults()
            },
            solver: PanocSettings::default(),
        }
    }
}

impl NmpcSettings<DVec3> {
    /// The Dubins experiment: N = 40, n_c = 10 (Table 1), MATLAB's default weights (no terminal
    /// weight: the target is not an equilibrium of the car).
    #[must_use]
    pub fn dubins() -> Self {
        Self {
            horizon: 40,
            control_horizon: 10,
            weights: NmpcWeights::matlab_defaults(),
            solver: PanocSettings::default(),
        }
    }
}

/// What the cost needs besides the inputs.
#[derive(Debug, Clone, Copy)]
struct CostData<D: Dynamics> {
    dynamics: D,
    x0: D::State,
    target: D::State,
    weights: NmpcWeights<D::State>,
    terminal: <D::State as Vector>::Matrix,
    u_prev: f64,
    dt: f64,
}

#[inline]
fn weighted<V: Vector>(w: V, e: V) -> V {
    V::from_fn(|i| w[i] * e[i])
}

/// J(u) of the module docs.
fn cost<D: Dynamics>(c: &CostData<D>, u: &[f64]) -> f64 {
    let n = u.len();
    let w = &c.weights;
    let mut x = c.x0;
    let mut j = 0.0;
    let mut prev = c.u_prev;
    for (i, &ui) in u.iter().enumerate() {
        x = zonoreach_core::rk4_step(&c.dynamics, x, ui, c.dt);
        let e = state_error(&c.dynamics, x, c.target);
        j += weighted(w.q, e).dot(e);
        if i + 1 == n {
            j += (c.terminal * e).dot(e);
        }
        j += w.r * ui * ui + w.r_rate * (ui - prev) * (ui - prev);
        prev = ui;
    }
    j
}

/// The Jacobians (dx+/dx, dx+/du) of one classic RK4 step (the chain rule through the stages).
pub(crate) fn rk4_jacobians<D: Dynamics>(
    d: &D,
    x: D::State,
    u: f64,
    h: f64,
) -> (<D::State as Vector>::Matrix, D::State) {
    let id = <<D::State as Vector>::Matrix as Matrix<D::State>>::IDENTITY;
    let k1 = d.f(x, u);
    let y2 = x + k1 * (0.5 * h);
    let k2 = d.f(y2, u);
    let y3 = x + k2 * (0.5 * h);
    let k3 = d.f(y3, u);
    let y4 = x + k3 * h;
    let (a1, b1) = d.jacobians(x, u);
    let (a2, b2) = d.jacobians(y2, u);
    let (a3, b3) = d.jacobians(y3, u);
    let (a4, b4) = d.jacobians(y4, u);
    let dk1 = a1;
    let dk2 = a2 * (id + dk1 * (0.5 * h));
    let dk3 = a3 * (id + dk2 * (0.5 * h));
    let dk4 = a4 * (id + dk3 * h);
    let jx = id + (dk1 + dk2 * 2.0 + dk3 * 2.0 + dk4) * (h / 6.0);
    let du1 = b1;
    let du2 = a2 * du1 * (0.5 * h) + b2;
    let du3 = a3 * du2 * (0.5 * h) + b3;
    let du4 = a4 * du3 * h + b4;
    let ju = (du1 + du2 * 2.0 + du3 * 2.0 + du4) * (h / 6.0);
    (jx, ju)
}

/// dJ/du by the adjoint (module docs), written into `grad`; returns J.
fn cost_gradient<D: Dynamics>(c: &CostData<D>, u: &[f64], grad: &mut [f64]) -> f64 {
    let n = u.len().min(NMPC_MAX_HORIZON);
    let w = &c.weights;
    let mut xs = [<D::State as Vector>::ZERO; NMPC_MAX_HORIZON + 1];
    xs[0] = c.x0;
    let mut j = 0.0;
    let mut prev = c.u_prev;
    for i in 0..n {
        xs[i + 1] = zonoreach_core::rk4_step(&c.dynamics, xs[i], u[i], c.dt);
        let e = state_error(&c.dynamics, xs[i + 1], c.target);
        j += weighted(w.q, e).dot(e);
        if i + 1 == n {
            j += (c.terminal * e).dot(e);
        }
        j += w.r * u[i] * u[i] + w.r_rate * (u[i] - prev) * (u[i] - prev);
        prev = u[i];
    }
    // lambda_{i+1} = dJ/dx_{i+1} (total, through the later states).
    let e_n = state_error(&c.dynamics, xs[n], c.target);
    let mut lambda = (weighted(w.q, e_n) + c.terminal * e_n) * 2.0;
    for i in (0..n).rev() {
        let (jx, ju) = rk4_jacobians(&c.dynamics, xs[i], u[i], c.dt);
        let prev = if i == 0 { c.u_prev } else { u[i - 1] };
        let mut g = ju.dot(lambda) + 2.0 * w.r * u[i] + 2.0 * w.r_rate * (u[i] - prev);
        if i + 1 < n {
            g -= 2.0 * w.r_rate * (u[i + 1] - u[i]);
        }
        grad[i] = g;
        if i > 0 {
            let e = state_error(&c.dynamics, xs[i], c.target);
            lambda = jx.transpose() * lambda + weighted(w.q, e) * 2.0;
        }
    }
    j
}

/// NMPC with the true model and PANOC (module docs).
pub struct Nmpc<D: Dynamics> {
    dynamics: D,
    settings: NmpcSettings<D::State>,
    input: InputBox,
    terminal: <D::State as Vector>::Matrix,
    target: D::State,
    dt: f64,
    cache: PANOCCache<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    plan: RecedingPlan,
    work: Vec<f64>,
    u_prev: f64,
    last_cost: f64,
}

impl<D: Dynamics> core::fmt::Debug for Nmpc<D> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Nmpc")
            .field("system", &self.dynamics.name())
            .field("settings", &self.settings)
            .field("stats", &self.plan.stats())
            .finish_non_exhaustive()
    }
}

impl Nmpc<Pendulum> {
    /// From a pendulum scenario (either gravity model; the scenario's system decides).
    ///
    /// # Errors
    /// As [`Nmpc::new`]; [`BaselineError::WrongSystem`] for a non-pendulum scenario.
    pub fn pendulum(
        config: &ScenarioConfig,
        settings: NmpcSettings<DVec2>,
    ) -> Result<Self, BaselineError> {
        if !matches!(
            config.system,
            SystemKind::Pendulum | SystemKind::PendulumAsPrinted
        ) {
            return Err(BaselineError::WrongSystem {
                baseline: "nmpc (pendulum)",
                system: config.system,
            });
        }
        Self::new(config.pendulum()?, config, settings)
    }
}

impl Nmpc<DubinsCar> {
    /// From a Dubins scenario.
    ///
    /// # Errors
    /// As [`Nmpc::new`]; [`BaselineError::WrongSystem`] for another scenario.
    pub fn dubins(
        config: &ScenarioConfig,
        settings: NmpcSettings<DVec3>,
    ) -> Result<Self, BaselineError> {
        if config.system != SystemKind::Dubins {
            return Err(BaselineError::WrongSystem {
                baseline: "nmpc (dubins)",
                system: config.system,
            });
        }
        Self::new(
            DubinsCar::new(config.model.speed, config.model.u_max)?,
            config,
            settings,
        )
    }
}

impl<D: Dynamics + Clone> Nmpc<D> {
    /// With the model `dynamics` (the true plant), the scenario's target and dt, and the
    /// settings.
    ///
    /// # Errors
    /// [`BaselineError::WrongDimension`] for the target, [`BaselineError::HorizonOutOfRange`]
    /// (N = 0 or N > [`NMPC_MAX_HORIZON`], n_c = 0), [`BaselineError::ControlHorizonTooLong`],
    /// [`BaselineError::InvalidSetting`] (negative or non-finite weights, all state weights zero,
    /// solver settings, dt).
    pub fn new(
        dynamics: D,
        config: &ScenarioConfig,
        settings: NmpcSettings<D::State>,
    ) -> Result<Self, BaselineError> {
        let n = check_horizon("horizon", settings.horizon, NMPC_MAX_HORIZON)?;
        let n_c = check_horizon(
            "control_horizon",
            settings.control_horizon,
            NMPC_MAX_HORIZON,
        )?;
        if n_c > n {
            return Err(BaselineError::ControlHorizonTooLong { n_c, k: n });
        }
        let w = &settings.weights;
        let mut total = 0.0;
        for i in 0..<D::State as Vector>::DIM {
            check_weight("weights.q", w.q[i])?;
            total += w.q[i];
            if let TerminalWeight::Diagonal(t) = w.terminal {
                check_weight("weights.terminal", t[i])?;
                total += t[i];
            }
        }
        if total <= 0.0 {
            return Err(BaselineError::InvalidSetting {
                name: "weights.q",
                value: 0.0,
                allowed: "at least one state weight must be > 0",
            });
        }
        check_weight("weights.r", w.r)?;
        check_weight("weights.r_rate", w.r_rate)?;
        check_positive("solver.tolerance", settings.solver.tolerance)?;
        let s = &settings.solver;
        if s.max_iter == 0 {
            return Err(BaselineError::InvalidSetting {
                name: "solver.max_iter",
                value: 0.0,
                allowed: "at least 1 iteration",
            });
        }
        if s.lbfgs_memory == 0 || s.lbfgs_memory > 100 {
            return Err(BaselineError::InvalidSetting {
                name: "solver.lbfgs_memory",
                value: s.lbfgs_memory as f64,
                allowed: "an L-BFGS memory from 1 to 100",
            });
        }
        let dt = check_positive("dt", config.dt)?;
        let target: D::State = state_from("target", &config.target)?;
        let input = dynamics.input_box();
        let zero = <<D::State as Vector>::Matrix as Matrix<D::State>>::ZERO;
        let terminal = match w.terminal {
            TerminalWeight::None => zero,
            TerminalWeight::Diagonal(t) => {
                <<D::State as Vector>::Matrix as Matrix<D::State>>::from_fn(|i, j| {
                    if i == j { t[i] } else { 0.0 }
                })
            }
            TerminalWeight::Lqr => {
                let lin = dynamics.linearize(target, input.center())?;
                let dm = zonoreach_core::discretize::discretize(&lin, dt)?;
                let qm = <<D::State as Vector>::Matrix as Matrix<D::State>>::from_fn(|i, j| {
                    if i == j { w.q[i] } else { 0.0 }
                });
                super::linear_mpc::solve_dare::<D::State>(dm.ad, dm.bd, qm, w.r)?.0
            }
        };
        Ok(Self {
            dynamics,
            settings,
            input,
            terminal,
            target,
            dt,
            cache: PANOCCache::new(n, s.tolerance, s.lbfgs_memory),
            lower: vec![input.lo(); n],
            upper: vec![input.hi(); n],
            plan: RecedingPlan::new(n, settings.control_horizon, input.center()),
            work: vec![input.center(); n],
            u_prev: input.center(),
            last_cost: f64::NAN,
        })
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &NmpcSettings<D::State> {
        &self.settings
    }

    /// The current plan (N inputs; the one applied next is at index [`Nmpc::plan_cursor`]).
    #[must_use]
    pub fn plan(&self) -> &[f64] {
        self.plan.plan()
    }

    /// Index of the next input of the plan.
    #[must_use]
    pub fn plan_cursor(&self) -> usize {
        self.plan.cursor()
    }

    /// The cost of the last solve's result (NaN before the first).
    #[must_use]
    pub fn last_cost(&self) -> f64 {
        self.last_cost
    }

    fn cost_data(&self, x0: D::State) -> CostData<D> {
        CostData {
            dynamics: self.dynamics.clone(),
            x0,
            target: self.target,
            weights: self.settings.weights,
            terminal: self.terminal,
            u_prev: self.u_prev,
            dt: self.dt,
        }
    }

    /// J(u) from `x0` with the last applied input as u_{-1} (for checks).
    #[must_use]
    pub fn cost_of(&self, x0: D::State, u: &[f64]) -> f64 {
        cost(&self.cost_data(x0), u)
    }

    /// dJ/du from `x0` into `grad` (as long as `u`); returns J (for checks).
    pub fn gradient_of(&self, x0: D::State, u: &[f64], grad: &mut [f64]) -> f64 {
        cost_gradient(&self.cost_data(x0), u, grad)
    }

    fn solve(&mut self, x: D::State) -> (SolveStatus, u32) {
        let n = self.settings.horizon;
        // Warm start: the previous plan shifted by the steps applied since, tail held.
        let (plan, cursor) = (self.plan.plan(), self.plan.cursor());
        for i in 0..n {
            self.work[i] = plan[(cursor + i).min(n - 1)];
        }
        let data = self.cost_data(x);
        let bounds = Rectangle::new(Some(&self.lower), Some(&self.upper));
        let df = |u: &[f64], g: &mut [f64]| -> Result<(), SolverError> {
            cost_gradient(&data, u, g);
            Ok(())
        };
        let f = |u: &[f64], c: &mut f64| -> Result<(), SolverError> {
            *c = cost(&data, u);
            Ok(())
        };
        let problem = Problem::new(&bounds, df, f);
        let mut opt = PANOCOptimizer::new(problem, &mut self.cache)
            .with_max_iter(self.settings.solver.max_iter);
        let result = opt.solve(&mut self.work);
        let (status, iterations, cost_value) = match result {
            Ok(st) => {
                let it = u32::try_from(st.iterations()).unwrap_or(u32::MAX);
                match st.exit_status() {
                    ExitStatus::Converged => (SolveStatus::Solved, it, st.cost_value()),
                    _ => (SolveStatus::NotConverged, it, st.cost_value()),
                }
            }
            Err(_) => (SolveStatus::Failed, 0, f64::NAN),
        };
        let admissible = self
            .work
            .iter()
            .all(|&u| u.is_finite() && self.input.contains(u));
        let status = if status == SolveStatus::Solved && !admissible {
            SolveStatus::Failed
        } else {
            status
        };
        if status.is_applied_solve() {
            self.plan.adopt(self.work.iter().copied());
            self.last_cost = cost_value;
        }
        (status, iterations)
    }
}

impl<D: Dynamics + Clone> Baseline for Nmpc<D> {
    type State = D::State;

    fn name(&self) -> &'static str {
        "nmpc"
    }

    fn step(&mut self, x: D::State) -> Result<BaselineStep, BaselineError> {
        if !x.is_finite() {
            return Err(BaselineError::NonFiniteState);
        }
        let resolve = self.plan.resolve_due();
        let (status, iterations) = if resolve {
            self.solve(x)
        } else {
            (SolveStatus::FollowingPlan, 0)
        };
        let s = self.plan.advance(resolve, status, iterations);
        self.u_prev = s.u;
        Ok(s)
    }

    fn stats(&self) -> SolveStats {
        self.plan.stats()
    }

    fn reset(&mut self) {
        self.plan.reset();
        self.u_prev = self.input.center();
        self.last_cost = f64::NAN;
    }
}

#[cfg(test)]
mod tests;
