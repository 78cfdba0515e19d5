//! Why the policy could not produce a command ([`PolicyError`]).

use super::Limit;
#[cfg(doc)]
use super::ZonoReachSettings;
use crate::ModelError;
use crate::discretize::DiscretizeError;
use crate::exact::ExactError;
use crate::frt::FrtError;
use crate::hj::HjError;
use crate::rollout::RolloutError;
use core::fmt;

/// Why the policy could not produce a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PolicyError {
    /// A setting is out of range.
    InvalidSetting {
        /// The setting's name.
        name: &'static str,
        /// What is allowed.
        allowed: &'static str,
    },
    /// A setting is outside its limit in the settings' table ([`ZonoReachSettings::SECTIONS`]).
    OutOfRange {
        /// The setting's key below `zonoreach`.
        name: &'static str,
        /// Its limit.
        limit: Limit,
        /// The value given.
        value: f64,
    },
    /// The state handed to the policy is not finite.
    NonFiniteState,
    /// Linearisation failed.
    Model(ModelError),
    /// Discretisation failed.
    Discretize(DiscretizeError),
    /// The forward tube failed.
    Frt(FrtError),
    /// The forward tube along a nominal rollout failed.
    Rollout(RolloutError),
    /// The BRT solve failed.
    Brt(HjError),
    /// The grid backend cannot run a state of this dimension.
    GridDimension {
        /// The state dimension.
        dim: usize,
    },
    /// The exact backend failed.
    Exact(ExactError),
    /// A control step came before any plan was in force.
    NoPlan,
    /// A first plan was asked for after the first control step.
    AlreadyStarted,
    /// The robust variant's goal is empty: the disturbance's reachable set is wider than the
    /// goal ball at every step of the FRT.
    RobustGoalEmpty {
        /// The goal ball's radius.
        goal_radius: f64,
        /// The smallest radius of the disturbance's reachable set over the FRT's steps.
        disturbance_radius: f64,
    },
    /// The robust variant's disturbance overpowers the input on the input's own channel.
    DisturbanceExceedsInput {
        /// The state component the input drives.
        axis: usize,
        /// The disturbance's half-width there, in input units (|w| / |B|).
        disturbance: f64,
        /// The input box's half-width.
        input: f64,
    },
}

impl fmt::Display for PolicyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidSetting { name, allowed } => write!(f, "setting {name}: {allowed}"),
            Self::OutOfRange { name, limit, value } => {
                write!(
                    f,
                    "setting {name}: {} is outside its limit; use {limit}",
                    limit.given(*value)
                )
            }
            Self::NonFiniteState => write!(f, "the state is not finite"),
            Self::Model(e) => write!(f, "linearisation: {e}"),
            Self::Discretize(e) => write!(f, "discretisation: {e}"),
            Self::Frt(e) => write!(f, "forward reachable tube: {e}"),
            Self::Rollout(e) => write!(f, "forward reachable tube along a rollout: {e}"),
            Self::Brt(e) => write!(f, "backward reachable tube: {e}"),
            Self::GridDimension { dim } => write!(
                f,
                "the grid BRT backend supports states of dimension 2 and 3, this one has {dim}; \
                 use the exact backend (--brt exact, zonoreach.brt.backend = \"exact\")"
            ),
            Self::Exact(e) => write!(f, "exact backward reachable tube: {e}"),
            Self::AlreadyStarted => write!(
                f,
                "the first plan can be made only before the first control step"
            ),
            Self::RobustGoalEmpty {
                goal_radius,
                disturbance_radius,
            } => write!(
                f,
                "the robust goal is empty: the goal ball of radius {goal_radius:?} shrunk by the \
                 disturbance's reachable set (zonoreach.robust.disturbance_lo..disturbance_hi \
                 propagated through the FRT; radius at least {disturbance_radius:.4e} at every \
                 step) leaves nothing; use a smaller disturbance box, a shorter horizon k, or a \
                 larger target_radius"
            ),
            Self::DisturbanceExceedsInput {
                axis,
                disturbance,
                input,
            } => write!(
                f,
                "the robust disturbance box overpowers the input: on state component {axis}, \
                 which the input drives, it reaches {disturbance:.4e} in input units against \
                 the input box's half-width {input:.4e}; use a smaller \
                 zonoreach.robust.disturbance_lo..disturbance_hi"
            ),
            Self::NoPlan => write!(
                f,
                "no plan is in force yet: the first plan must be made (or adopted) before the \
                 first control step"
            ),
        }
    }
}

impl core::error::Error for PolicyError {}
