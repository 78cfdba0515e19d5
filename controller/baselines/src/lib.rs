//! Baseline controllers for the paper's comparisons (section 6): the analytic time-optimal law of
//! the double integrator (eq. 23, ref. \[27\]), linear MPC on the exact discrete double integrator, and
//! NMPC with the true nonlinear model for the pendulum (eq. 24) and the Dubins car (eq. 25).
//!
//! Every baseline has the same shape ([`Baseline`]): it is built once from the scenario
//! configuration ([`ScenarioConfig`]) and its own settings (all buffers and solver workspaces are
//! allocated there), and [`Baseline::step`] maps the measured state to the command for the next
//! sampling period, with a [`BaselineStep`] saying whether it re-solved, how the solver ended
//! and how many iterations it took. A solve that fails or does not converge is never applied: the
//! policy keeps following the rest of its previous plan (shifted by the steps already applied)
//! and counts a fallback ([`SolveStats::fallbacks`]).
//!
//! | baseline | module | solver | `step` allocates? |
//! |---|---|---|---|
//! | time-optimal DI | [`time_optimal`] | closed form | no |
//! | linear MPC DI | [`linear_mpc`] | Clarabel (interior point) | not on plan-following steps; at most 2 allocations inside Clarabel's `solve` on re-solve steps |
//! | NMPC pendulum, Dubins | [`nmpc`] | PANOC (optimization_engine) | not on plan-following steps; 1 allocation inside PANOC's `solve` on re-solve steps |
//!
//! The allocation column is measured in `tests/tests/baseline_alloc.rs` with the counting
//! allocator of the `zonoreach-tests` crate.

pub mod dubins;
pub mod intercept;
pub mod linear_mpc;
pub mod min_time;
pub mod nmpc;
pub mod time_optimal;
pub mod tuned;

use core::fmt;
use glam::{DVec2, DVec3};
use zonoreach_contract::scenario::SystemKind;
use zonoreach_core::discretize::DiscretizeError;
use zonoreach_core::{DubinsCar, Dynamics, ModelError, Vector};

pub use linear_mpc::{LinearMpc, MpcSettings, QpSettings, TerminalCost};
pub use nmpc::{Nmpc, NmpcSettings, NmpcWeights, PanocSettings, TerminalWeight};
pub use time_optimal::{TimeOptimal, TimeOptimalAim};

pub use zonoreach_contract::scenario::ScenarioConfig;

/// How the command of one step came about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolveStatus {
    /// A closed-form law; no solver ran.
    Analytic,
    /// The solver converged to its stated tolerances; its plan is applied.
    Solved,
    /// Clarabel's `AlmostSolved` (the reduced tolerances were met but not the full ones); the plan
    /// is applied and the status reported so that it is visible.
    AlmostSolved,
    /// The solver hit its iteration limit: its result is not applied; the previous plan goes on
    /// (a fallback).
    NotConverged,
    /// The solver failed (numerical error, infeasibility certificate, non-finite result, a
    /// result outside the input box): its result is not applied; the previous plan goes on (a
    /// fallback).
    Failed,
    /// No re-solve at this step: the next input of the current plan (control horizon n_c).
    FollowingPlan,
}

impl SolveStatus {
    /// A stable name: `analytic`, `solved`, `almost_solved`, `not_converged`, `failed`,
    /// `following_plan`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Analytic => "analytic",
            Self::Solved => "solved",
            Self::AlmostSolved => "almost_solved",
            Self::NotConverged => "not_converged",
            Self::Failed => "failed",
            Self::FollowingPlan => "following_plan",
        }
    }

    /// Whether a solve at this step produced the plan that is applied.
    #[must_use]
    pub fn is_applied_solve(self) -> bool {
        matches!(self, Self::Solved | Self::AlmostSolved)
    }
}

/// The result of one [`Baseline::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselineStep {
    /// The command for the next sampling period: finite and inside the input box.
    pub u: f64,
    /// Whether the policy re-solved its problem at this step (the feedback law of the time-optimal
    /// baseline is evaluated at every step and counts as a re-solve).
    pub resolved: bool,
    /// Solver iterations of this step's solve (0 without a solve).
    pub iterations: u32,
    /// How the command came about.
    pub status: SolveStatus,
    /// Whether this step's solve was rejected and the previous plan was used instead.
    pub fallback: bool,
}

/// Counters over the life of a baseline (since construction or [`Baseline::reset`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SolveStats {
    /// Steps taken.
    pub steps: u64,
    /// Solves attempted.
    pub solves: u64,
    /// Solves whose result was rejected (not converged or failed).
    pub fallbacks: u64,
    /// Sum of the iterations of all solves.
    pub iterations_total: u64,
    /// The largest iteration count of one solve.
    pub iterations_max: u32,
}

impl SolveStats {
    pub(crate) fn record(&mut self, step: &BaselineStep) {
        self.steps += 1;
        if step.resolved && step.status != SolveStatus::Analytic {
            self.solves += 1;
            self.iterations_total += u64::from(step.iterations);
            self.iterations_max = self.iterations_max.max(step.iterations);
        }
        if step.fallback {
            self.fallbacks += 1;
        }
    }
}

/// The receding-horizon bookkeeping of the MPC baselines: the plan, the index of its next
/// input, the re-solve schedule (the first step, then every `control_horizon` steps) and the
/// solve statistics. Past the end of a plan its last input is held.
#[derive(Debug, Clone)]
pub(crate) struct RecedingPlan {
    plan: Vec<f64>,
    cursor: usize,
    since_solve: usize,
    solved_once: bool,
    control_horizon: usize,
    initial: f64,
    stats: SolveStats,
}

impl RecedingPlan {
    /// A plan of `len` inputs, all `initial` until the first accepted solve.
    pub(crate) fn new(len: usize, control_horizon: usize, initial: f64) -> Self {
        Self {
            plan: vec![initial; len],
            cursor: 0,
            since_solve: 0,
            solved_once: false,
            control_horizon,
            initial,
            stats: SolveStats::default(),
        }
    }

    pub(crate) fn plan(&self) -> &[f64] {
        &self.plan
    }

    pub(crate) fn cursor(&self) -> usize {
        self.cursor
    }

    pub(crate) fn stats(&self) -> SolveStats {
        self.stats
    }

    /// Whether this step re-solves; when it does, the schedule restarts here.
    pub(crate) fn resolve_due(&mut self) -> bool {
        let due = !self.solved_once || self.since_solve >= self.control_horizon;
        if due {
            self.solved_once = true;
            self.since_solve = 0;
        }
        due
    }

    /// An accepted solve: its inputs become the plan, applied from the first.
    pub(crate) fn adopt(&mut self, inputs: impl IntoIterator<Item = f64>) {
        for (p, u) in self.plan.iter_mut().zip(inputs) {
            *p = u;
        }
        self.cursor = 0;
    }

    /// The step's command (the plan's next input), counted in the statistics.
    pub(crate) fn advance(
        &mut self,
        resolved: bool,
        status: SolveStatus,
        iterations: u32,
    ) -> BaselineStep {
        let u = self.plan[self.cursor.min(self.plan.len() - 1)];
        self.cursor += 1;
        self.since_solve += 1;
        let s = BaselineStep {
            u,
            resolved,
            iterations,
            status,
            fallback: resolved && !status.is_applied_solve(),
        };
        self.stats.record(&s);
        s
    }

    /// Back to the state of [`RecedingPlan::new`].
    pub(crate) fn reset(&mut self) {
        self.plan.fill(self.initial);
        self.cursor = 0;
        self.since_solve = 0;
        self.solved_once = false;
        self.stats = SolveStats::default();
    }
}

/// Why a baseline could not be built or could not produce a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BaselineError {
    /// The baseline is for another system than the scenario's.
    WrongSystem {
        /// The baseline.
        baseline: &'static str,
        /// The scenario's system.
        system: SystemKind,
    },
    /// A vector of the scenario (x0 or target) has the wrong length for the system.
    WrongDimension {
        /// Which vector.
        what: &'static str,
        /// Its length.
        len: usize,
        /// The state dimension.
        dim: usize,
    },
    /// A setting is out of range (NaN, infinite, negative, zero where it must be positive).
    InvalidSetting {
        /// The setting's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// A horizon is 0 or beyond the compiled capacity.
    HorizonOutOfRange {
        /// The setting's name.
        name: &'static str,
        /// The value given.
        value: usize,
        /// The largest allowed value.
        max: usize,
    },
    /// The control horizon n_c is longer than the prediction horizon k.
    ControlHorizonTooLong {
        /// n_c.
        n_c: usize,
        /// k.
        k: usize,
    },
    /// The time-optimal law of eq. (23) steers to a point at rest; the target centre has a
    /// nonzero velocity.
    TargetNotAtRest {
        /// The target's velocity component.
        velocity: f64,
    },
    /// The state handed to `step` has a NaN or infinite entry.
    NonFiniteState,
    /// A model parameter of the scenario is invalid.
    Model(ModelError),
    /// The exact discretisation failed.
    Discretize(DiscretizeError),
    /// The discrete Riccati iteration for the LQR terminal cost did not converge.
    RiccatiNotConverged {
        /// Iterations run.
        iterations: usize,
        /// Relative change of P in the last iteration.
        residual: f64,
    },
    /// The QP solver refused the problem at set-up (a bug or an ill-posed problem).
    SolverSetup {
        /// The solver's own words.
        reason: &'static str,
    },
}

impl fmt::Display for BaselineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::WrongSystem { baseline, system } => write!(
                f,
                "the {baseline} baseline does not apply to the {} scenario; pick a baseline of \
                 that scenario",
                system.name()
            ),
            Self::WrongDimension { what, len, dim } => write!(
                f,
                "{what} has {len} entries but the state has {dim}; give {dim} entries"
            ),
            Self::InvalidSetting {
                name,
                value,
                allowed,
            } => write!(f, "setting {name} = {value:?} is invalid: {allowed}"),
            Self::HorizonOutOfRange { name, value, max } => write!(
                f,
                "setting {name} = {value} is out of range: give a number of steps from 1 to {max} \
                 (the compiled capacity)"
            ),
            Self::ControlHorizonTooLong { n_c, k } => write!(
                f,
                "control horizon n_c = {n_c} is longer than the prediction horizon k = {k}; \
                 choose n_c <= k"
            ),
            Self::TargetNotAtRest { velocity } => write!(
                f,
                "the time-optimal law to the origin (eq. 23) needs a target at rest, but the \
                 target velocity is {velocity:?}; use TimeOptimalAim::TargetBall"
            ),
            Self::NonFiniteState => write!(
                f,
                "the state is NaN or infinite; the baseline cannot compute a command (check the \
                 plant or the measurement)"
            ),
            Self::Model(e) => write!(f, "invalid model: {e}"),
            Self::Discretize(e) => write!(f, "discretisation failed: {e}"),
            Self::RiccatiNotConverged {
                iterations,
                residual,
            } => write!(
                f,
                "the discrete Riccati iteration did not converge in {iterations} iterations \
                 (relative change {residual:e}); use TerminalCost::None or a positive control weight"
            ),
            Self::SolverSetup { reason } => {
                write!(f, "the QP solver refused the problem at set-up: {reason}")
            }
        }
    }
}

impl core::error::Error for BaselineError {}

impl From<ModelError> for BaselineError {
    fn from(e: ModelError) -> Self {
        Self::Model(e)
    }
}

impl From<DiscretizeError> for BaselineError {
    fn from(e: DiscretizeError) -> Self {
        Self::Discretize(e)
    }
}

/// The common shape of the baselines.
pub trait Baseline {
    /// The state type of the plant.
    type State: Vector;

    /// A short stable name, e.g. `"linear-mpc"`.
    fn name(&self) -> &'static str;

    /// The command for the next sampling period at state `x`.
    ///
    /// # Errors
    /// [`BaselineError::NonFiniteState`] for a NaN or infinite state; the baseline's state is
    /// then unchanged.
    fn step(&mut self, x: Self::State) -> Result<BaselineStep, BaselineError>;

    /// The counters since construction or the last reset.
    fn stats(&self) -> SolveStats;

    /// Forgets the plan and the counters (a new run from a new state).
    fn reset(&mut self);
}

/// Reads a scenario vector into a state, checking its length.
pub(crate) fn state_from<V: Vector>(what: &'static str, v: &[f64]) -> Result<V, BaselineError> {
    if v.len() != V::DIM {
        return Err(BaselineError::WrongDimension {
            what,
            len: v.len(),
            dim: V::DIM,
        });
    }
    let s = V::from_fn(|i| v[i]);
    if !s.is_finite() {
        return Err(BaselineError::InvalidSetting {
            name: what,
            value: f64::NAN,
            allowed: "every entry must be finite",
        });
    }
    Ok(s)
}

/// Checks a horizon against 1..=max.
pub(crate) fn check_horizon(
    name: &'static str,
    value: usize,
    max: usize,
) -> Result<usize, BaselineError> {
    if value == 0 || value > max {
        return Err(BaselineError::HorizonOutOfRange { name, value, max });
    }
    Ok(value)
}

/// Checks a weight: finite and >= 0.
pub(crate) fn check_weight(name: &'static str, value: f64) -> Result<f64, BaselineError> {
    if !(value.is_finite() && value >= 0.0) {
        return Err(BaselineError::InvalidSetting {
            name,
            value,
            allowed: "a weight must be a finite number >= 0",
        });
    }
    Ok(value)
}

/// Checks a tolerance or other strictly positive number.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<f64, BaselineError> {
    if !(value.is_finite() && value > 0.0) {
        return Err(BaselineError::InvalidSetting {
            name,
            value,
            allowed: "must be a finite number > 0",
        });
    }
    Ok(value)
}

/// The state error x - target with angle components wrapped to [-pi, pi).
#[inline]
#[must_use]
pub fn state_error<D: Dynamics>(d: &D, x: D::State, target: D::State) -> D::State {
    let mut e = x - target;
    for &i in d.angle_axes() {
        e[i] = zonoreach_core::wrap_angle(e[i]);
    }
    e
}

/// The minimum time into the static target ball from `cfg.x0` where it has a closed form, in
/// continuous time, and how it was found: the double integrator (eq. 23,
/// [`time_optimal::min_time_to_ball`]) and the Dubins car (the shortest Dubins paths to the
/// ball's boundary, [`dubins::min_time_to_ball`]). `None` for the other systems, a moving
/// target, or a Dubins time above the time limit (not reachable within the run).
#[must_use]
pub fn closed_form_reference(cfg: &ScenarioConfig) -> Option<(f64, &'static str)> {
    if cfg.target_path.is_some() {
        return None;
    }
    let (x, c) = (&cfg.x0, &cfg.target);
    match cfg.system {
        SystemKind::DoubleIntegrator => Some((
            time_optimal::min_time_to_ball(
                DVec2::new(x[0], x[1]),
                DVec2::new(c[0], c[1]),
                cfg.target_radius,
                cfg.model.u_max,
            )
            .time,
            "closed form (eq. 23)",
        )),
        SystemKind::Dubins => dubins::min_time_to_ball(
            DVec3::new(x[0], x[1], x[2]),
            DVec3::new(c[0], c[1], c[2]),
            cfg.target_radius,
            cfg.model.speed,
            cfg.model.u_max,
        )
        .ok()
        .filter(|m| m.time_s <= cfg.time_limit)
        .map(|m| {
            (
                m.time_s,
                "closed form: the shortest Dubins paths to the target ball's boundary \
                 (continuous time)",
            )
        }),
        _ => None,
    }
}

/// The minimum time to the target set of `cfg`'s scenario for the pendulum (centre of mass),
/// the Dubins car and the chain of four integrators, by [`min_time::min_time`] at the
/// scenario's dt (the Dubins scan starts a period under the closed form's continuous minimum,
/// [`dubins::min_time_to_ball`], a lower bound); `None` for the double
/// integrator, whose reference is the closed form (eq. 23, `time_optimal`), and the printed
/// pendulum, which cannot reach the target (DERIVATIONS.md, section 4).
///
/// # Errors
/// [`ReferenceError::Model`] for a model that does not validate; [`ReferenceError::Search`] for
/// the search's error (a target no sequence of up to the time limit, at most 400 periods,
/// reaches).
pub fn reference_min_time(
    cfg: &ScenarioConfig,
) -> Result<Option<min_time::MinTime>, ReferenceError> {
    let max_steps = ((cfg.time_limit / cfg.dt).ceil() as usize).min(400);
    let c = &cfg.target;
    let found = match cfg.system {
        SystemKind::Pendulum => {
            let d = cfg.pendulum()?;
            let x0 = DVec2::new(cfg.x0[0], cfg.x0[1]);
            let b = d.input_box();
            min_time::min_time(
                &d,
                x0,
                DVec2::new(c[0], c[1]),
                cfg.target_radius,
                b.lo(),
                b.hi(),
                cfg.dt,
                1,
                max_steps,
            )
        }
        SystemKind::Dubins => {
            let d = DubinsCar::new(cfg.model.speed, cfg.model.u_max)?;
            let x0 = DVec3::new(cfg.x0[0], cfg.x0[1], cfg.x0[2]);
            let from = dubins::min_time_to_ball(
                x0,
                DVec3::new(c[0], c[1], c[2]),
                cfg.target_radius,
                cfg.model.speed,
                cfg.model.u_max,
            )
            .map_or(1, |m| {
                ((m.time_s / cfg.dt).floor() as usize).saturating_sub(1)
            });
            let b = d.input_box();
            min_time::min_time(
                &d,
                x0,
                DVec3::new(c[0], c[1], c[2]),
                cfg.target_radius,
                b.lo(),
                b.hi(),
                cfg.dt,
                from,
                max_steps,
            )
        }
        SystemKind::QuadIntegrator => {
            let d = zonoreach_core::ChainOfIntegrators4::new(cfg.model.u_max)?;
            let v = |x: &[f64]| glam::DVec4::new(x[0], x[1], x[2], x[3]);
            min_time::min_time(
                &d,
                v(&cfg.x0),
                v(c),
                cfg.target_radius,
                -cfg.model.u_max,
                cfg.model.u_max,
                cfg.dt,
                1,
                max_steps,
            )
        }
        SystemKind::DoubleIntegrator | SystemKind::PendulumAsPrinted => return Ok(None),
    };
    Ok(Some(found?))
}

/// Why a minimum-time or intercept reference could not be computed
/// ([`reference_min_time`], [`intercept::reference`]).
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    /// The scenario's target path does not give a centre at some time; fix the scenario's
    /// `target_path`.
    #[error("the target path does not validate")]
    TargetPath,
    /// The scenario's model parameters do not validate; fix the scenario's model.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The direct search failed (no input sequence reaches the target within the limit, or a bad
    /// dt, radius or input box); the scenario has no reference.
    #[error(transparent)]
    Search(#[from] min_time::MinTimeError),
}

#[cfg(test)]
pub(crate) mod testutil;
