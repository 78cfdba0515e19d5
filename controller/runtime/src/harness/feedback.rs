//! What the closed loop needs from a policy ([`Feedback`]) and what it gets back: the decision
//! at a state ([`Act`]), why there is none ([`ActError`]) and the identified models it logs
//! ([`FitRow`]).

use crate::closed_loop;
use crate::planner::PlannerStats;
use zonoreach_baselines::{BaselineError, SolveStats, SolveStatus};
use zonoreach_core::policy::{ControlSource, IdentifyStats, PolicyError};
use zonoreach_core::{Dynamics, Vector};

/// What a policy decided at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Act<V> {
    /// The command for the next period.
    pub u: f64,
    /// The intermediate target in force (the target itself for the baselines).
    pub x_int: V,
    /// V at the state (NaN where the policy has no value function).
    pub value: f64,
    /// Whether the policy replanned (ZonoReach) or re-solved (baselines) at this step.
    pub replanned: bool,
    /// How the command came about.
    pub source: ControlSource,
    /// The run must end after this step's row is logged (the policy gives up).
    pub unreachable: bool,
}

/// Why a policy could not act at a state: small and `Copy`, formatted once, at the end of the
/// run ([`ActError::message`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActError {
    /// ZonoReach failed (linearisation, discretisation, FRT, BRT).
    Policy(PolicyError),
    /// A baseline refused the state.
    Baseline {
        /// The `--policy` name.
        name: &'static str,
        /// Its error.
        error: BaselineError,
    },
    /// A baseline produced a NaN or infinite command.
    NonFiniteCommand {
        /// The `--policy` name.
        name: &'static str,
    },
    /// The planning thread stopped (it panicked): no plan will come.
    PlannerStopped,
    /// A plan is later than the FRT horizon (realtime), or lockstep waited for it longer than
    /// its source's bound (`planner::MAX_WAIT`): the planning thread is stuck.
    PlannerStuck {
        /// Steps late (realtime).
        late_steps: u64,
        /// How long lockstep waited (ms); `None` in realtime.
        waited_ms: Option<u64>,
    },
}

impl ActError {
    /// The run's `error` message for a failure at time `t` (s).
    #[must_use]
    pub fn message(&self, t: f64) -> String {
        match self {
            Self::Policy(e) => closed_loop::policy_error_message(e, t),
            Self::Baseline { name, error } => format!("{name} at t = {t:.2} s: {error}"),
            Self::NonFiniteCommand { name } => {
                format!("{name} produced a non-finite command at t = {t:.2} s")
            }
            Self::PlannerStopped => format!(
                "the planning thread stopped before t = {t:.2} s (it panicked); no plan can \
                 come, the run ends"
            ),
            Self::PlannerStuck {
                waited_ms: None,
                late_steps,
            } => format!(
                "the planning thread is stuck: its plan is {late_steps} steps late at t = \
                 {t:.2} s, later than the FRT horizon (zonoreach.k); the run ends"
            ),
            Self::PlannerStuck {
                waited_ms: Some(waited_ms),
                ..
            } => format!(
                "the planning thread is stuck: lockstep waited {waited_ms} ms for the plan due \
                 at t = {t:.2} s; the run ends"
            ),
        }
    }
}

/// A policy the closed loop can run: the control lifecycle (is the state in the target, what to
/// do at this state, the work after the command went out, why it gave up). What the policy
/// reports about itself is its [`Telemetry`].
pub trait Feedback<V: Vector>: Telemetry<V> {
    /// The `--policy` name.
    fn name(&self) -> &'static str;
    /// Whether `x` is inside the target ball at time `t` (s) (the loop ends there; a moving
    /// target's ball is where its path is at `t`).
    fn reached(&self, x: V, t: f64) -> bool;
    /// The decision at state `x` and time `t` (s).
    ///
    /// # Errors
    /// An [`ActError`]: the run ends with status `error`.
    fn act(&mut self, x: V, t: f64) -> Result<Act<V>, ActError>;
    /// Work for after the command was published, before the next state: off the control
    /// path (ZonoReach's planner schedule adopts and requests plans here). A failure is
    /// returned by the next [`Feedback::act`], or by [`Feedback::take_fault`] if the run ends
    /// first.
    fn after_publish(&mut self) {}
    /// A failure found by [`Feedback::after_publish`] that no act returned yet (the run ended
    /// first: the loop reports it unless the target was reached).
    fn take_fault(&mut self) -> Option<ActError> {
        None
    }
    /// Why the policy gave up, after [`Act::unreachable`] (allocates; end of run only).
    fn unreachable_message(&self, x: V, t: f64) -> String;
    /// After [`Act::unreachable`] at `x` and time `t`: a proof that the target is out of reach
    /// within the `time_left` seconds, if the scenario has one (allocates; end of run only).
    fn out_of_reach(&self, _x: V, _t: f64, _time_left: f64) -> Option<String> {
        None
    }
}

/// What a policy reports about itself, for the run's log and reports: read by the loop
/// between cycles and by the report writers after the run, never needed to decide a command.
/// Every figure has a default for a policy that has none of it.
pub trait Telemetry<V: Vector> {
    /// Replans (ZonoReach) or re-solves (baselines) so far.
    fn replans(&self) -> usize;
    /// Whether the step may allocate (measured; see the book).
    fn step_allocates(&self) -> bool;
    /// The FRS of the last replan on axes 0 and 1: writes the generators into `gens` and
    /// returns (centre, number of generators); `None` for policies without a tube.
    fn frs_2d(&self, _gens: &mut [[f64; 2]]) -> Option<([f64; 2], usize)> {
        None
    }
    /// The solver counters (baselines), for the summary.
    fn solver_stats(&self) -> Option<SolveStats> {
        None
    }
    /// Every re-solve of a baseline: (t, solver status, iterations); empty for ZonoReach.
    fn solves(&self) -> &[(f64, SolveStatus, u32)] {
        &[]
    }
    /// The planner schedule's figures (`schedule.replan = "planner"`); `None` otherwise.
    fn planner_stats(&self) -> Option<PlannerStats> {
        None
    }
    /// The identified model's counts and every replan's fit (`zonoreach.model =
    /// "identified"`); `None` otherwise.
    fn identification(&self) -> Option<(IdentifyStats, &[FitRow<V>])> {
        None
    }
}

/// One replan's identified model, as the run logs it (the accuracy figures compare it with the
/// model's Jacobian discretisation at the same state and input, where the model is known).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitRow<V: Vector> {
    /// The replan's state (the fit's centre).
    pub x: V,
    /// The command before the replan (the Jacobian model's linearisation input).
    pub u_prev: f64,
    /// The identified A_d.
    pub ad: V::Matrix,
    /// The identified B_d.
    pub bd: V,
    /// The fit's excitation.
    pub excitation: f64,
    /// Whether it was the replan's own fit (false: the previous one kept).
    pub trusted: bool,
}

/// A boxed policy for the states of `D`.
pub type BoxedFeedback<D> = Box<dyn Feedback<<D as Dynamics>::State>>;
