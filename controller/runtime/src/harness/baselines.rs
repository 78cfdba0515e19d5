//! The baselines as [`Feedback`]s: [`BaselineFeedback`] and, per system, the baselines it has
//! ([`Baselines`]).

use super::choice::PolicyChoice;
use super::error::BuildError;
use super::feedback::{Act, ActError, BoxedFeedback, Feedback, Telemetry};
use zonoreach_baselines::{
    Baseline, LinearMpc, MpcSettings, Nmpc, NmpcSettings, SolveStats, SolveStatus, TerminalCost,
    TimeOptimal, TimeOptimalAim,
};
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_core::policy::ControlSource;
use zonoreach_core::{
    ChainOfIntegrators4, DoubleIntegrator, DubinsCar, Dynamics, Pendulum, Vector,
};

/// A [`Baseline`] as a [`Feedback`]: the target ball of the scenario decides the end.
pub struct BaselineFeedback<D: Dynamics, B> {
    baseline: B,
    dynamics: D,
    target: D::State,
    radius: f64,
    name: &'static str,
    allocates: bool,
    /// Solver status and iterations of every re-solve: (t, status, iterations).
    solves: Vec<(f64, SolveStatus, u32)>,
    /// Steps that re-solved (the rows marked `replan`; the time-optimal law's evaluations
    /// included, which `SolveStats::solves` leaves out).
    resolved_steps: usize,
}

impl<D: Dynamics, B: Baseline<State = D::State>> BaselineFeedback<D, B> {
    /// Wraps `baseline` for the scenario `config` (target and radius), under the `--policy`
    /// name `name`; `allocates` says whether its step allocates (measured).
    #[must_use]
    pub fn new(
        baseline: B,
        dynamics: D,
        config: &ScenarioConfig,
        name: &'static str,
        allocates: bool,
    ) -> Self {
        let capacity = (config.time_limit / config.dt).ceil() as usize + 2;
        Self {
            baseline,
            dynamics,
            target: D::State::from_fn(|i| config.target[i]),
            radius: config.target_radius,
            name,
            allocates,
            solves: Vec::with_capacity(capacity),
            resolved_steps: 0,
        }
    }
}

impl<D: Dynamics, B: Baseline<State = D::State>> Feedback<D::State> for BaselineFeedback<D, B> {
    fn name(&self) -> &'static str {
        self.name
    }
    fn reached(&self, x: D::State, _t: f64) -> bool {
        // A static target: the baselines refuse a moving one (`build_with`).
        let mut e = x - self.target;
        for &i in self.dynamics.angle_axes() {
            e[i] = zonoreach_core::wrap_angle(e[i]);
        }
        e.length() <= self.radius
    }
    fn act(&mut self, x: D::State, t: f64) -> Result<Act<D::State>, ActError> {
        let s = self.baseline.step(x).map_err(|error| ActError::Baseline {
            name: self.name,
            error,
        })?;
        if !s.u.is_finite() {
            return Err(ActError::NonFiniteCommand { name: self.name });
        }
        if s.resolved {
            self.resolved_steps += 1;
            if self.solves.len() < self.solves.capacity() {
                self.solves.push((t, s.status, s.iterations));
            }
        }
        Ok(Act {
            u: s.u,
            x_int: self.target,
            value: f64::NAN,
            replanned: s.resolved,
            source: ControlSource::Baseline,
            unreachable: false,
        })
    }
    fn unreachable_message(&self, _x: D::State, t: f64) -> String {
        format!("{} gave up at t = {t:.2} s", self.name)
    }
}

impl<D: Dynamics, B: Baseline<State = D::State>> Telemetry<D::State> for BaselineFeedback<D, B> {
    fn replans(&self) -> usize {
        // As many as the rows marked `replan`.
        self.resolved_steps
    }
    fn solver_stats(&self) -> Option<SolveStats> {
        Some(self.baseline.stats())
    }
    fn step_allocates(&self) -> bool {
        self.allocates
    }
    fn solves(&self) -> &[(f64, SolveStatus, u32)] {
        &self.solves
    }
}

/// The baselines a system has (its model type decides which exist).
pub trait Baselines: Dynamics + Clone + Send + 'static
where
    Self::State: Send,
{
    /// The baseline `choice` for the scenario `config` (`choice` is not ZonoReach and is
    /// available for the system).
    ///
    /// # Errors
    /// [`BuildError::Baseline`], the baseline's construction error; [`BuildError::NoBaseline`]
    /// for a system without baselines.
    fn baseline(
        self,
        config: &ScenarioConfig,
        choice: PolicyChoice,
    ) -> Result<BoxedFeedback<Self>, BuildError>;
}

fn boxed<D: Dynamics + 'static, B: Baseline<State = D::State> + 'static>(
    b: B,
    d: D,
    config: &ScenarioConfig,
    choice: PolicyChoice,
    allocates: bool,
) -> BoxedFeedback<D> {
    Box::new(BaselineFeedback::new(
        b,
        d,
        config,
        choice.name(),
        allocates,
    ))
}

impl Baselines for DoubleIntegrator {
    fn baseline(
        self,
        config: &ScenarioConfig,
        choice: PolicyChoice,
    ) -> Result<BoxedFeedback<Self>, BuildError> {
        let settings = match choice {
            PolicyChoice::TimeOptimal => {
                let b = TimeOptimal::new(config, TimeOptimalAim::TargetBall)?;
                return Ok(boxed(b, self, config, choice, false));
            }
            PolicyChoice::MpcQDiag => MpcSettings::paper_q_diag(),
            PolicyChoice::MpcTuned => zonoreach_baselines::tuned::tuned_mpc(),
            PolicyChoice::MpcNoTerminal => MpcSettings {
                terminal: TerminalCost::None,
                ..MpcSettings::paper()
            },
            _ => MpcSettings::paper(),
        };
        let b = LinearMpc::new(config, settings)?;
        Ok(boxed(b, self, config, choice, true))
    }
}

impl Baselines for Pendulum {
    fn baseline(
        self,
        config: &ScenarioConfig,
        choice: PolicyChoice,
    ) -> Result<BoxedFeedback<Self>, BuildError> {
        let settings = match choice {
            PolicyChoice::Nmpc100 => NmpcSettings::pendulum(100),
            PolicyChoice::NmpcTuned => zonoreach_baselines::tuned::tuned_pendulum(),
            _ => NmpcSettings::pendulum(15),
        };
        let b = Nmpc::pendulum(config, settings)?;
        Ok(boxed(b, self, config, choice, true))
    }
}

impl Baselines for DubinsCar {
    fn baseline(
        self,
        config: &ScenarioConfig,
        choice: PolicyChoice,
    ) -> Result<BoxedFeedback<Self>, BuildError> {
        let settings = if choice == PolicyChoice::NmpcTuned {
            zonoreach_baselines::tuned::tuned_dubins()
        } else {
            NmpcSettings::dubins()
        };
        let b = Nmpc::dubins(config, settings)?;
        Ok(boxed(b, self, config, choice, true))
    }
}

impl Baselines for ChainOfIntegrators4 {
    fn baseline(
        self,
        _config: &ScenarioConfig,
        choice: PolicyChoice,
    ) -> Result<BoxedFeedback<Self>, BuildError> {
        Err(BuildError::NoBaseline { policy: choice })
    }
}
