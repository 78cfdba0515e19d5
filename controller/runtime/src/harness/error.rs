//! Why a policy could not be built ([`BuildError`]).

use super::choice::{ChoiceError, PolicyChoice};
use crate::planner::PlannerStartError;
use zonoreach_baselines::BaselineError;
use zonoreach_contract::scenario::ConfigError;
use zonoreach_core::policy::PolicyError;

/// Why the policy of a scenario could not be built ([`super::build`], [`super::build_with`],
/// [`super::ZonoReachFeedback`]'s constructors, [`super::Baselines::baseline`]).
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The policy does not exist for the scenario's system; choose one that does.
    #[error(transparent)]
    Choice(#[from] ChoiceError),
    /// A baseline was asked for a moving target, which only ZonoReach follows; use
    /// `--policy zonoreach` or remove `[target_path]`.
    #[error(
        "--policy {}: the baselines aim at a static target; this scenario's target moves \
         ([target_path]), which only ZonoReach follows (use --policy zonoreach, or remove \
         [target_path])",
        .policy.name()
    )]
    MovingTarget {
        /// The baseline asked for.
        policy: PolicyChoice,
    },
    /// ZonoReach's construction (its settings, its grid) failed; fix the scenario's settings.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// The scenario's target path does not validate; fix `[target_path]`.
    #[error(transparent)]
    TargetPath(#[from] ConfigError),
    /// The first plan, made at start-up from x0, failed; the run cannot start.
    #[error("the first plan (from x0, at start-up) failed: {0}")]
    FirstPlan(#[source] PolicyError),
    /// The planning thread could not be started.
    #[error(transparent)]
    Planner(#[from] PlannerStartError),
    /// A baseline's construction failed (wrong system, bad settings).
    #[error(transparent)]
    Baseline(#[from] BaselineError),
    /// The system has no such baseline; the caller asked for one `check` refuses (a bug).
    #[error(
        "policy '{}' has no baseline for the chain of four integrators; this is a bug in the \
         caller",
        .policy.name()
    )]
    NoBaseline {
        /// The baseline asked for.
        policy: PolicyChoice,
    },
}
