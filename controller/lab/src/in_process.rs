//! The plant in this process: the loop's [`PlantPort`] over the plant library, for
//! `zonoreach simulate`, the sweeps, the tuner and the tests, and a baseline run against it
//! ([`run_to_target`]). The real-time controller process talks to a plant process instead
//! (`zonoreach_runtime::node`), so the plant library is not linked into it.

use core::fmt;
use zonoreach_baselines::{Baseline, BaselineError, BaselineStep, SolveStats, state_error};
use zonoreach_contract::ipc::CommandKind;
use zonoreach_core::policy::ControlSource;
use zonoreach_core::{Dynamics, Vector};
use zonoreach_plant_sim::{Plant, PlantError};
use zonoreach_runtime::closed_loop::{Incoming, PlantPort, RunLog, control_loop};
use zonoreach_runtime::harness::{Act, ActError, Feedback, Telemetry};

/// The plant in this process: [`PlantPort`] over the plant library (RK4 under zero-order
/// hold), for `zonoreach simulate` and the tests.
#[derive(Debug)]
pub struct InProcess<D: Dynamics> {
    plant: Plant<D>,
    failure: Option<PlantError>,
}

impl<D: Dynamics> InProcess<D> {
    /// The port over `plant`.
    #[must_use]
    pub fn new(plant: Plant<D>) -> Self {
        Self {
            plant,
            failure: None,
        }
    }

    /// The plant's failure, if a command was refused or the integration blew up.
    #[must_use]
    pub fn failure(&self) -> Option<PlantError> {
        self.failure
    }

    /// The plant.
    #[must_use]
    pub fn plant(&self) -> &Plant<D> {
        &self.plant
    }
}

impl<D: Dynamics> PlantPort<D::State> for InProcess<D> {
    type Error = core::convert::Infallible;
    type Failure = PlantError;

    fn receive(&mut self) -> Result<Incoming<D::State, PlantError>, Self::Error> {
        if let Some(e) = self.failure {
            return Ok(Incoming::PlantFailed(e));
        }
        Ok(Incoming::State {
            seq: self.plant.steps(),
            x: self.plant.measured(),
        })
    }

    fn publish(&mut self, _seq: u64, kind: CommandKind, u: f64) -> Result<(), Self::Error> {
        if kind == CommandKind::Apply
            && let Err(e) = self.plant.step(u)
        {
            self.failure = Some(e);
        }
        Ok(())
    }
}

/// A closed-loop run of a baseline against the plant library (RK4 of the true model at dt).
#[derive(Debug, Clone, PartialEq)]
pub struct BaselineRun {
    /// First time the state was inside the target ball (checked at the sampling instants).
    pub time_to_reach: Option<f64>,
    /// Plant steps taken.
    pub steps: u64,
    /// Every step's result, in order.
    pub log: Vec<BaselineStep>,
    /// The baseline's counters at the end.
    pub stats: SolveStats,
}

/// Why a closed-loop run stopped with an error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunError {
    /// The baseline refused a state.
    Baseline(BaselineError),
    /// The plant refused a command or blew up.
    Plant(PlantError),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Baseline(e) => write!(f, "baseline: {e}"),
            Self::Plant(e) => write!(f, "plant: {e}"),
        }
    }
}

impl core::error::Error for RunError {}

/// A baseline as a [`Feedback`] that keeps every step's result (for [`run_to_target`]).
struct Recording<'a, D: Dynamics, B> {
    baseline: &'a mut B,
    dynamics: D,
    target: D::State,
    radius: f64,
    log: Vec<BaselineStep>,
    error: Option<BaselineError>,
}

impl<D: Dynamics, B: Baseline<State = D::State>> Feedback<D::State> for Recording<'_, D, B> {
    fn name(&self) -> &'static str {
        "baseline"
    }
    fn reached(&self, x: D::State, _t: f64) -> bool {
        state_error(&self.dynamics, x, self.target).length() <= self.radius
    }
    fn act(&mut self, x: D::State, _t: f64) -> Result<Act<D::State>, ActError> {
        let s = self.baseline.step(x).map_err(|error| {
            self.error = Some(error);
            ActError::Baseline {
                name: "baseline",
                error,
            }
        })?;
        self.log.push(s);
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
        format!("baseline gave up at t = {t:.2} s")
    }
}

impl<D: Dynamics, B: Baseline<State = D::State>> Telemetry<D::State> for Recording<'_, D, B> {
    fn replans(&self) -> usize {
        self.baseline.stats().solves as usize
    }
    fn solver_stats(&self) -> Option<SolveStats> {
        Some(self.baseline.stats())
    }
    fn step_allocates(&self) -> bool {
        true
    }
}

/// Runs `baseline` against `plant` until the state is within `radius` of `target` (the
/// Euclidean ball in the full state, angles wrapped) or `time_limit` (s) passes: the one closed
/// loop ([`control_loop`]) with the plant in this process. Returns the run and the final state.
///
/// # Errors
/// The first [`RunError`].
pub fn run_to_target<D, B>(
    plant: Plant<D>,
    baseline: &mut B,
    target: D::State,
    radius: f64,
    time_limit: f64,
) -> Result<(BaselineRun, D::State), RunError>
where
    D: Dynamics + Clone,
    B: Baseline<State = D::State>,
{
    let dt = plant.dt();
    let mut feedback = Recording {
        dynamics: plant.dynamics().clone(),
        baseline,
        target,
        radius,
        log: Vec::new(),
        error: None,
    };
    let mut port = InProcess::new(plant);
    let mut log = RunLog::for_run(time_limit, dt, 1);
    let outcome = match control_loop(&mut feedback, &mut port, dt, time_limit, &mut log, &mut ()) {
        Ok(o) => o,
        Err(never) => match never {},
    };
    if let Some(e) = feedback.error {
        return Err(RunError::Baseline(e));
    }
    if let Some(e) = port.failure() {
        return Err(RunError::Plant(e));
    }
    let stats = feedback.baseline.stats();
    Ok((
        BaselineRun {
            time_to_reach: outcome.time_to_reach,
            steps: outcome.steps,
            log: feedback.log,
            stats,
        },
        port.plant().state(),
    ))
}

#[cfg(test)]
mod tests;
