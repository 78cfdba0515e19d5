//! Building the boxed policy of a scenario ([`build`], [`build_with`]) and the grid backend
//! ([`grid_brt`]).

use super::baselines::Baselines;
use super::choice::PolicyChoice;
use super::error::BuildError;
use super::feedback::BoxedFeedback;
use super::planning::PlanningMode;
use super::zonoreach::ZonoReachFeedback;
use zonoreach_contract::scenario::{MAX_FRT_STEPS, ScenarioConfig};
use zonoreach_core::brt::Brt;
use zonoreach_core::exact::ExactBrt;
use zonoreach_core::hj::{HjSolver, Precision, Real};
use zonoreach_core::policy::{BrtBackend, IdentifyPrior, ModelSource, PolicyError, ReplanSchedule};
use zonoreach_core::{Dynamics, Unknown, Vector};

/// The grid backend with its arrays on the heap (allocated once, at construction), in the real
/// type `T` (f64 by default, or f32).
pub type GridBrt<V, T = f64> = HjSolver<V, Box<[T]>, T>;

/// The f64 grid backend for `nodes` per axis on every axis of `V`.
///
/// # Errors
/// [`PolicyError::GridDimension`] for a state of more than 3 dimensions, or the grid's shape
/// error ([`PolicyError::Brt`]).
pub fn grid_brt<V: Vector>(nodes: usize) -> Result<GridBrt<V>, PolicyError> {
    grid_brt_in::<V, f64>(nodes)
}

/// [`grid_brt`] in the real type `T`.
///
/// # Errors
/// As [`grid_brt`].
pub fn grid_brt_in<V: Vector, T: Real>(nodes: usize) -> Result<GridBrt<V, T>, PolicyError> {
    if V::DIM > 3 {
        return Err(PolicyError::GridDimension { dim: V::DIM });
    }
    let shape = [nodes, nodes, if V::DIM == 3 { nodes } else { 1 }];
    HjSolver::with_buffers(shape, |len| vec![T::ZERO; len].into_boxed_slice())
        .map_err(PolicyError::Brt)
}

/// ZonoReach for `dynamics` with the system's grid, or without a grid when the scenario asks for
/// the exact backend.
fn zonoreach<D>(
    dynamics: D,
    config: &ScenarioConfig,
    mode: PlanningMode,
) -> Result<BoxedFeedback<D>, BuildError>
where
    D: Dynamics + Clone + Send + 'static,
    D::State: Send,
{
    if config.zonoreach.model == ModelSource::Identified
        && config.zonoreach.identify.prior == IdentifyPrior::None
    {
        // Identified models with no prior: the policy is given only what
        // `Unknown::like` keeps (name, input box, angle components); calling the model's f
        // or Jacobians would panic. Boxed as a feedback on the same state type.
        return zonoreach_inner(Unknown::like(&dynamics), config, mode);
    }
    zonoreach_inner(dynamics, config, mode)
}

/// [`zonoreach`] for the policy's model `dynamics` (the scenario's, or [`Unknown`]).
fn zonoreach_inner<D>(
    dynamics: D,
    config: &ScenarioConfig,
    mode: PlanningMode,
) -> Result<BoxedFeedback<D>, BuildError>
where
    D: Dynamics + Clone + Send + 'static,
    D::State: Send,
{
    fn with<D, B>(
        dynamics: D,
        config: &ScenarioConfig,
        mut make: impl FnMut() -> Result<B, BuildError>,
        mode: PlanningMode,
    ) -> Result<BoxedFeedback<D>, BuildError>
    where
        D: Dynamics + Clone + Send + 'static,
        D::State: Send,
        B: Brt<D::State> + Send + 'static,
    {
        Ok(match config.zonoreach.schedule.replan {
            ReplanSchedule::Inline => Box::new(ZonoReachFeedback::new(dynamics, config, make()?)?),
            ReplanSchedule::Planner => Box::new(ZonoReachFeedback::with_planner(
                dynamics,
                config,
                make()?,
                make()?,
                mode,
            )?),
        })
    }
    let nodes = config.system.grid_nodes();
    match (config.zonoreach.brt.backend, config.zonoreach.brt.precision) {
        (BrtBackend::Grid, Precision::F64) => with(
            dynamics,
            config,
            || Ok(grid_brt_in::<D::State, f64>(nodes)?),
            mode,
        ),
        (BrtBackend::Grid, Precision::F32) => with(
            dynamics,
            config,
            || Ok(grid_brt_in::<D::State, f32>(nodes)?),
            mode,
        ),
        (BrtBackend::Exact, _) => with(
            dynamics,
            config,
            || Ok(ExactBrt::<D::State, MAX_FRT_STEPS>::new()),
            mode,
        ),
    }
}

/// The policy `choice` for the scenario `config` with its model `dynamics` (from
/// [`ScenarioConfig::model`]); with the `with_model!` macro this is the one way any harness
/// builds a policy.
///
/// # Errors
/// [`BuildError::Choice`] if the policy does not exist for the scenario,
/// [`BuildError::MovingTarget`] for a baseline and a moving target, or the construction's error
/// (bad settings: [`BuildError::Policy`], [`BuildError::Baseline`]; the planner's start:
/// [`BuildError::FirstPlan`], [`BuildError::Planner`]).
pub fn build<D: Baselines>(
    dynamics: D,
    config: &ScenarioConfig,
    choice: PolicyChoice,
) -> Result<BoxedFeedback<D>, BuildError>
where
    D::State: Send,
{
    build_with(dynamics, config, choice, PlanningMode::InProcess)
}

/// [`build`], with the plans of `schedule.replan = "planner"` made by `mode`.
///
/// # Errors
/// As [`build`].
pub fn build_with<D: Baselines>(
    dynamics: D,
    config: &ScenarioConfig,
    choice: PolicyChoice,
    mode: PlanningMode,
) -> Result<BoxedFeedback<D>, BuildError>
where
    D::State: Send,
{
    choice.check(config.system)?;
    if config.target_path.is_some() && choice != PolicyChoice::ZonoReach {
        return Err(BuildError::MovingTarget { policy: choice });
    }
    match choice {
        PolicyChoice::ZonoReach => zonoreach(dynamics, config, mode),
        c => dynamics.baseline(config, c),
    }
}
