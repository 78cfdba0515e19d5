//! The settings' enumerated choices: the chattering filter, the replan schedule, the model
//! source, the BRT backend, and how a replan makes its tube, picks its target and steers.

#[cfg(doc)]
use super::{PlanSettings, ZonoReach, ZonoReachSettings};
#[cfg(doc)]
use crate::Dynamics;

/// Mitigation of bang-bang chattering (section 4.3: low-pass filter or hysteresis), as the
/// policy applies it (from [`ZonoReachSettings::chattering_filter`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Chattering {
    /// The paper's behaviour: the raw bang-bang command of eq. (21).
    Off,
    /// First-order low-pass filter u <- u + alpha (u* - u), alpha in (0, 1].
    LowPass {
        /// Filter gain per step.
        alpha: f64,
    },
    /// Keep the previous planned command while |B^T grad V| < band (a dead band around the
    /// switching surface); switch only outside it. The identified models' start-up excitation
    /// commands are not held: the first planned command is the raw one.
    Hysteresis {
        /// Half-width of the dead band on B^T grad V.
        band: f64,
    },
}

/// Which chattering filter (the setting; its gain and band are settings of their own).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum ChatteringMode {
    /// Raw bang-bang, as in the paper.
    Off,
    /// Low-pass filter on the command.
    LowPass,
    /// Dead band on B^T grad V.
    Hysteresis,
}

/// When plans are made: as Algorithm 1 is written, or by a planner off the control
/// path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum ReplanSchedule {
    /// Algorithm 1 as written: the control step that replans waits for lines 2-10.
    Inline,
    /// A plan is requested at step 0 and every n_c steps after (from the state predicted for its
    /// adoption step, or the newest, `schedule.plan_from`) and adopted `schedule.plan_delay` steps
    /// later; the control steps in between use the plan in force.
    Planner,
}

/// Which state a planner-schedule plan is made from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum PlanFrom {
    /// The newest state, at the request (the plan is `schedule.plan_delay` steps old when adopted).
    Newest,
    /// The state predicted for the adoption step ([`ZonoReach::predict`]).
    Predicted,
}

/// Where a replan's local linear model comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum ModelSource {
    /// The model's Jacobians at the current state and at x_int (eqs. 13-15), discretised
    /// (eq. 18): the paper's "perfect access to local linear models".
    #[default]
    Jacobian,
    /// Estimated at each replan from the transitions the controller observed
    /// ([`crate::identify`]): the model's equations are not used.
    Identified,
}

/// What the identified model's ridge pulls towards.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum IdentifyPrior {
    /// No model knowledge: the previous trusted fit (continuity along directions the window
    /// does not excite), or "no motion" before the first.
    None,
    /// The Jacobian model at the replan's state (uses the model's equations).
    Jacobian,
}

/// Which backend evaluates the BRT (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum BrtBackend {
    /// The HJ grid solver (the paper; states of dimension 2 and 3).
    Grid,
    /// The grid-free exact value of the linear model at the current state ([`crate::exact`]).
    Exact,
}

impl BrtBackend {
    /// The setting's name (`grid`, `exact`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Grid => "grid",
            Self::Exact => "exact",
        }
    }
}

/// Which sets of the FRT the intermediate target is chosen from while the target is not in the
/// tube ([`PlanSettings::target_set`], `zonoreach.plan.target_set`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum TargetSet {
    /// Every set: the point of the tube closest to the target (eq. 19).
    Closest,
    /// The last set FRS_k.
    Last,
}

/// How the policy steers ([`PlanSettings::approach`], `zonoreach.plan.approach`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum Approach {
    /// Eq. (21) from the BRT around the intermediate target.
    Brt,
    /// The intermediate target's input sequence while the target is not in the FRT, then the
    /// BRT.
    Plan,
    /// The intermediate target's input sequence all the way: once a set of the tube comes
    /// within the target's radius, its point closest to the target's centre (the first such
    /// set); no BRT is solved.
    PlanOnly,
}

/// The model a replan's forward tube is made from ([`PlanSettings::frt_model`],
/// `zonoreach.plan.frt_model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum FrtModel {
    /// The plant linearised once, at the current state (Algorithm 1, lines 2-3).
    Local,
    /// The plant linearised along nominal rollouts ([`crate::rollout`]).
    Rollout,
}

/// How a replan ranks the points of its forward tube ([`PlanSettings::target_metric`],
/// `zonoreach.plan.target_metric`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum TargetMetric {
    /// The Euclidean distance to the target (eq. 19, the paper).
    Distance,
    /// The estimated arrival time: the step's time plus the model's closed-form time to go
    /// from the point ([`Dynamics::time_to_go`]).
    TimeToGo,
}
