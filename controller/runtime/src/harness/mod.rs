//! One interface for every policy the harnesses run (`zonoreach simulate`, the controller
//! process of `zonoreach run`, `zonoreach compare`): ZonoReach and the baselines.
//!
//! [`Feedback`] is what a closed loop needs from a policy: is the state in the target, and what
//! to do at this state. [`ZonoReachFeedback`] wraps the ZonoReach policy without changing a bit
//! of what it does; [`BaselineFeedback`] wraps any [`Baseline`]. [`PolicyChoice`] is the
//! `--policy` setting and [`build`] / [`build_with`] make the boxed policy of a scenario from its
//! model (`ScenarioConfig::model`). With the exact BRT backend (`zonoreach.brt.backend = "exact"`) ZonoReach is built without
//! a grid ([`ExactBrt`] as its backend, no grid workspace).
//!
//! The parts, by role: `feedback` (the [`Feedback`] trait and what it returns), `zonoreach`
//! ([`ZonoReachFeedback`]) with its planner schedule (`planning`), `baselines`
//! ([`BaselineFeedback`], [`Baselines`]), `choice` ([`PolicyChoice`]) and `build` (the boxed
//! policy of a scenario); every item is re-exported here.
//!
//! [`Baseline`]: zonoreach_baselines::Baseline
//! [`ExactBrt`]: zonoreach_core::exact::ExactBrt

mod baselines;
mod build;
mod choice;
mod error;
mod feedback;
mod planning;
mod zonoreach;

pub use baselines::{BaselineFeedback, Baselines};
pub use build::{GridBrt, build, build_with, grid_brt, grid_brt_in};
pub use choice::{ChoiceError, PolicyChoice};
pub use error::BuildError;
pub use feedback::{Act, ActError, BoxedFeedback, Feedback, FitRow, Telemetry};
pub use planning::PlanningMode;
pub use zonoreach::ZonoReachFeedback;
