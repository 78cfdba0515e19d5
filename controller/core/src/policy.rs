//! The ZonoReach policy: Algorithm 1 of the paper, one control step at a time.
//!
//! ```text
//! Algorithm 1                                   here
//!  1 while not in the target set                the caller's loop (it checks the target ball)
//!  2   local (A, B, E) at the current state     Dynamics::linearize(x, u_prev)      [replan]
//!  3   discretise                               discretize (eq. 18, exact ZOH)
//!  4   FRT over k steps                         ForwardTube::compute (eq. 17)
//!  5-9 x_int = target if in FRT, else closest   ForwardTube::intermediate_target (eq. 19)
//! 10   BRT around x_int, model at x_int         HjSolver::solve (eqs. 7, 8, 20)
//!                                               or ExactBrt::prepare (grid-free backend)
//! 11   for i = 1..n_c                           `since_replan` counts the n_c steps
//! 12     grad V at the current state            HjSolver::query or ExactBrt::query
//! 13     u* by eq. (21)                         bang_bang, then the chattering filter
//! 14     apply u*, update the state             the caller applies the returned command
//! ```
//!
//! Everything the paper leaves open is a field of [`ZonoReachSettings`] (see its docs for the
//! defaults and why). [`ZonoReach::step`] allocates nothing.
//!
//! # Moving targets
//! With a [`TargetPath`] ([`ZonoReach::with_target_path`], issue 19) lines 5-9 compare FRS_j
//! (eq. 17) with the ball around the centre at t + j dt
//! ([`ForwardTube::moving_intermediate_target`], eq. 19 per step); at the first step j* that
//! meets it, line 10's BRT aims at the ball at the intercept point c(t + j* dt); line 1's test
//! is [`ZonoReach::reached_at`], the ball at the state's time. Without one, the arithmetic is
//! the static target's, unchanged.
//!
//! # BRT backends
//! [`BrtBackend::Grid`] is the paper's: the HJ grid solver on a box around x_int (n <= 3).
//! [`BrtBackend::Exact`] (issue 8) solves nothing on a grid: at each step it evaluates V and
//! grad V at the current state only, from the zonotopes of the same linear model (linearised at
//! x_int, discretised with dt, the same target ball, or `exact_intermediate_radius` around an
//! intermediate x_int), as the exact reach
//! value V(x) = min_j dist(x_int, FRS_j(x)) - r of the discretised model ([`crate::exact`]);
//! the brt_early_stop setting picks [`HorizonRule::FirstReach`] (the horizon truncated at the
//! first step that reaches, as the grid's early stop) and the horizon is
//! round(brt_horizon_factor k) steps. The command is eq. (21) with the same B as the grid's.

use crate::brt::{Brt, BrtRequest};
use crate::discretize::DiscreteModel;
use crate::discretize::{DiscretizeError, discretize};
use crate::disturbance::{DISTURBANCE_GENERATORS, DisturbanceTube};
use crate::exact::ExactError;
use crate::frt::{ForwardTube, FrtError, IntermediateTarget};
use crate::hj::{
    HjError, Precision, SolverSettings, TimeIntegrator, TubeMembership, UpwindScheme, bang_bang,
};
use crate::identify::{Fit, IdentifyError, MAX_WINDOW, Regression, TransitionWindow};
#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;
use crate::rollout::{Guide, RolloutError, RolloutTube};
use crate::target::TargetPath;
use crate::{Dynamics, ModelError, Vector};
use core::f64::consts::TAU;
use core::fmt;

/// The longest length a setting may give, in state units (radii, the smallest BRT box extent,
/// the hysteresis band): far beyond any experiment, and small enough that squares and sums of
/// such lengths stay finite.
pub const MAX_LENGTH: f64 = 1e6;

/// The largest `box_margin` (the BRT box is the FRT's extent grown by this fraction): beyond it
/// the grid's spacing is so coarse that no node is near the tube.
pub const MAX_BOX_MARGIN: f64 = 100.0;

/// The largest `brt_horizon_factor`: the local BRT's horizon is at most ten FRT horizons (it
/// needs to cover the tube, k steps). With [`MIN_CFL`] it keeps the grid solver's CFL step count
/// far from its limit (`hj::MAX_STEPS`) at the paper's scales; the count also depends on the
/// box each replan computes, so a combination of large settings can still reach the limit, a
/// typed error before any solve work (README, "Limits of the settings").
pub const MAX_BRT_HORIZON_FACTOR: f64 = 10.0;

/// The largest `frt_stretch`: the FRT's step is at most 64 plant periods.
pub const MAX_FRT_STRETCH: usize = 64;

/// The smallest CFL number: below it a solve takes more than 15 times the steps of the default
/// 0.75 for no accuracy the scheme can use.
pub const MIN_CFL: f64 = 0.05;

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

/// When plans are made (issue 13): as Algorithm 1 is written, or by a planner off the control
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
    /// adoption step, or the newest, `plan_from`) and adopted `plan_delay` steps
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
    /// The newest state, at the request (the plan is `plan_delay` steps old when adopted).
    Newest,
    /// The state predicted for the adoption step ([`ZonoReach::predict`]).
    Predicted,
}

/// Where a replan's local linear model comes from (issue 19).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum ModelSource {
    /// The model's Jacobians at the current state and at x_int (eqs. 13-15), discretised
    /// (eq. 18): the paper's "perfect access to local linear models".
    Jacobian,
    /// Estimated at each replan from the transitions the controller observed
    /// ([`crate::identify`]): the model's equations are not used.
    Identified,
}

/// What the identified model's ridge pulls towards (issue 19).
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
/// tube ([`ZonoReachSettings::target_set`]).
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

/// How the policy steers ([`ZonoReachSettings::approach`]).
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

/// The model a replan's forward tube is made from ([`ZonoReachSettings::frt_model`]).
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

/// How a replan ranks the points of its forward tube ([`ZonoReachSettings::target_metric`]).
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

/// The settings of the ZonoReach policy: the `[zonoreach]` table of a scenario file, field for
/// field (with the `serde` feature it deserialises from it). The paper fixes k and n_c (Table 1;
/// dt is the plant's period, given to [`ZonoReach::new`]); the rest are our choices, with their
/// defaults in [`ZonoReachSettings::paper`]. [`ZonoReachSettings::validate`] is the one check.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct ZonoReachSettings {
    /// FRT horizon k (steps; Table 1).
    pub k: usize,
    /// Control horizon n_c (steps between replans; Table 1).
    pub n_c: usize,
    /// Radius of the BRT's target ball around x_int while the goal is not yet in the FRT (grid
    /// backend: a ball the grid resolves).
    pub intermediate_radius: f64,
    /// The same radius for the exact backend, which has no grid to resolve the ball, so it can
    /// be smaller (closer to the paper's point x_int).
    pub exact_intermediate_radius: f64,
    /// Margin added on every side of the BRT box, as a fraction of the box's extent.
    pub box_margin: f64,
    /// The smallest extent of the BRT box on any axis (keeps a degenerate axis usable).
    pub min_box_extent: f64,
    /// BRT horizon as a multiple of the FRT horizon k dt.
    pub brt_horizon_factor: f64,
    /// Stop the BRT solve as soon as the current state is in the tube (then the state lies on
    /// the tube's boundary, where eq. (9) gives the time-optimal control).
    pub brt_early_stop: bool,
    /// The BRT backend: the HJ grid (the paper) or the grid-free exact value (`--brt`).
    pub brt: BrtBackend,
    /// BRT upwind scheme (grid backend).
    pub scheme: UpwindScheme,
    /// BRT time integrator (grid backend).
    pub integrator: TimeIntegrator,
    /// BRT CFL number in (0, 1] (grid backend).
    pub cfl: f64,
    /// The grid solver's real type, `"f32"` (the default: the same closed-loop results as f64,
    /// faster plans; README, "Single precision") or `"f64"` (grid backend): its arrays and
    /// kernel; geometry, the CFL step and the queries stay f64 (`hj::Real`).
    pub precision: Precision,
    /// Chattering mitigation (off by default).
    pub chattering: ChatteringMode,
    /// Low-pass gain per step in (0, 1] (with `chattering = "low-pass"`).
    pub low_pass_alpha: f64,
    /// Dead band on B^T grad V (with `chattering = "hysteresis"`).
    pub hysteresis_band: f64,
    /// Give up (status `gave_up`) after this many consecutive replans in which the FRT's
    /// closest approach to the target grew.
    pub unreachable_patience: usize,
    /// The adaptive FRT horizon: the largest stretch s (1, 2, 4, ... up to this, at most 64) of
    /// the FRT's step. A replan computes the tube with steps of dt, then of 2 dt, 4 dt, ...
    /// (each input held over s periods, exact ZOH at s dt, eq. 18), until the target is in the
    /// tube (Algorithm 1, line 5), and keeps the first stretch that holds it, or else the one
    /// of least closest approach; the BRT is solved at the same step. 1 (the default) is the
    /// paper's tube of k steps of dt. Jacobian models only, and not with `robust`.
    pub frt_stretch: usize,
    /// Where the intermediate target lies while the target is not in the FRT: `closest`, the
    /// point of the whole tube closest to the target (eq. 19, the paper), or `last`, the point
    /// of the tube's last set FRS_k closest to it (where the whole horizon's inputs can take the
    /// state; a state moving away from the target then aims at the best it can do at the
    /// horizon, not at a point of the first sets beside itself).
    pub target_set: TargetSet,
    /// How the policy steers while the target is not in the FRT: `brt`, eq. (21) from the BRT
    /// around x_int (the paper), or `plan`, the input sequence of the intermediate target (the
    /// FRS point's coefficients: an admissible sequence that takes the local model to x_int),
    /// held open loop until the next replan. Once the target is in the FRT both use the BRT
    /// (with `frt_model = "rollout"`, `plan` uses it only where it holds the state, V <= 0).
    /// `plan-only` (with `frt_model = "rollout"`) follows the plan into the target too: its
    /// intermediate target is then the point of the first set within the target's radius
    /// closest to the centre, and no BRT is solved (the `brt` backend is unused).
    pub approach: Approach,
    /// The forward tube's model: `local`, the plant linearised at the current state (the
    /// paper), or `rollout`, the plant linearised anew at every step of a nominal rollout (the
    /// plan this plan buffer held carried on, or the lowest, the middle or the highest input
    /// held), the tube of that time-varying model with every input in U; a replan keeps the
    /// nominal whose tube comes within the goal ball soonest (the carried-on plan first), or
    /// else comes closest to it (with `frt_stretch`, over every stretch too).
    /// Jacobian models only, a static target, not with `robust`.
    pub frt_model: FrtModel,
    /// How the intermediate target is chosen while the target is not in the FRT: `distance`,
    /// the point closest to the target (eq. 19, the paper), or `time-to-go`, the nominal
    /// rollout's state of least estimated arrival time, its step's time plus the model's
    /// closed-form estimate of the minimum time from it into the target ball
    /// ([`Dynamics::time_to_go`]; the Dubins car's shortest paths), the plan its inputs and then
    /// the middle input; the progress watch then watches that estimate. With
    /// `frt_model = "rollout"` only, on a model with a time to go.
    pub target_metric: TargetMetric,
    /// When plans are made: `inline` (Algorithm 1, the default) or `planner`.
    pub replan: ReplanSchedule,
    /// With `replan = "planner"`: the steps from a plan's request to its adoption, 1..=n_c.
    pub plan_delay: usize,
    /// With `replan = "planner"`: plan from the newest state or the one predicted for the
    /// adoption step.
    pub plan_from: PlanFrom,
    /// The robust variant: plan against the additive disturbance box
    /// [`disturbance_lo`](Self::disturbance_lo)..[`disturbance_hi`](Self::disturbance_hi) on the
    /// state derivative (x' = f(x, u) + w, w held over each period): the FRT carries the
    /// disturbance's reachable set, the intermediate target aims at the goal shifted by the
    /// disturbance's centre and the "goal in FRT" test uses its worst case, and the BRT is the game with the disturbance as the opponent
    /// (ARCHITECTURE.md, "The robust variant"). Off by default.
    pub robust: bool,
    /// The disturbance box's lower corner (n entries; `[]` when not robust).
    pub disturbance_lo: Entries,
    /// The disturbance box's upper corner.
    pub disturbance_hi: Entries,
    /// The replan's local model: `"jacobian"` (the default, the paper) or `"identified"`
    /// (estimated from the observed transitions, [`crate::identify`]; inline replans only).
    pub model: ModelSource,
    /// With `identified`: the transitions the regression uses (the newest), n + 2..=64.
    pub identify_window: usize,
    /// With `identified`: the forgetting factor lambda in (0, 1] (weight lambda^age).
    pub identify_forgetting: f64,
    /// With `identified`: what the ridge pulls towards.
    pub identify_prior: IdentifyPrior,
    /// With `identified`: the ridge weight rho >= 0, a fraction of the data's own weight in
    /// every direction.
    pub identify_prior_weight: f64,
    /// With `identified`: the least excitation (the sine of the angle between the input's
    /// scaled column and the span of the states' and the constant's, of the constant's alone
    /// while the state columns are held, in [0, 1];
    /// [`crate::identify::Fit::excitation`]) at which a fit is trusted; below it the previous
    /// trusted fit is kept (a counted fallback), or before the first one the start-up
    /// excitation goes on.
    pub identify_min_excitation: f64,
    /// With `identified`: the standard deviation of the sensor noise on each measured state
    /// component (n entries, `[]` for none, the default). Given, the fit compensates the bias
    /// the noisy regressors put on A_d and takes the prior's columns where the data's signal is
    /// below the noise ([`crate::identify`], "Sensor noise").
    pub identify_noise: Entries,
    /// With `identified` and `identify_noise`: the noise ridge's weight mu >= 0 (default 64): a
    /// state column of the fit follows the data where its RMS variation over the window is
    /// well above sqrt(1 + mu) times its noise's standard deviation, and the prior below
    /// ([`crate::identify`], "Sensor noise").
    pub identify_noise_weight: f64,
    /// With `identified`: Gauss-Newton steps of the output-error refinement of each fit, 0..=20
    /// (0, the default: none). It fits the model's own simulation of the window to the measured
    /// states; for noisy data only ([`crate::identify`], "Output error": it helps the noisy
    /// Dubins car and loses the pendulum).
    pub identify_output_error: usize,
    /// With `identified` and `identify_output_error`: the refinement's ridge weight r >= 0
    /// towards "no motion" (default 3).
    pub identify_output_error_ridge: f64,
    /// With `identified`: the fits keep the prior's state columns of A_d (the identity with
    /// no model: no coupling between the states) and fit only B_d and the offset until this
    /// many transitions have been observed, 0..=64 (0, the default: from the first fit).
    /// For noisy data: a few noisy transitions do not determine the state columns
    /// ([`crate::identify`], "Held state columns").
    pub identify_state_after: usize,
    /// With `identified` and no Jacobian prior: the start-up phase, in steps, before the first
    /// fit (with `identify_prior = "jacobian"` the prior's model plans until a fit is trusted,
    /// and there is no start-up): the excitation sequence u_c + u_r (+1, -1, -1, +1, -1, +1, +1, -1, ...) (Thue-Morse: the state returns
    /// near its start). At least n + 2.
    pub startup_steps: usize,
}

/// Up to four numbers, one per state component, `Copy` and allocation-free: a corner of the
/// robust variant's disturbance box. In a scenario file it is a list (`[0.0, -0.1]`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "heapless::Vec<f64, 4>", into = "heapless::Vec<f64, 4>")
)]
pub struct Entries {
    values: [f64; 4],
    len: usize,
}

impl Entries {
    /// No entries.
    pub const EMPTY: Self = Self {
        values: [0.0; 4],
        len: 0,
    };

    /// The entries of `v` (at most 4; `None` for more).
    #[must_use]
    pub fn new(v: &[f64]) -> Option<Self> {
        if v.len() > 4 {
            return None;
        }
        let mut values = [0.0; 4];
        values[..v.len()].copy_from_slice(v);
        Some(Self {
            values,
            len: v.len(),
        })
    }

    /// The entries.
    #[must_use]
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len]
    }

    /// The entries as a state vector (missing entries 0).
    #[must_use]
    pub fn vector<V: Vector>(&self) -> V {
        let p = self.padded();
        V::from_fn(|i| p[i])
    }

    /// The four entries, the missing ones 0.
    #[must_use]
    pub fn padded(&self) -> [f64; 4] {
        core::array::from_fn(|i| if i < self.len { self.values[i] } else { 0.0 })
    }
}

impl TryFrom<heapless::Vec<f64, 4>> for Entries {
    type Error = &'static str;
    fn try_from(v: heapless::Vec<f64, 4>) -> Result<Self, Self::Error> {
        Self::new(&v).ok_or("at most 4 entries")
    }
}

impl From<Entries> for heapless::Vec<f64, 4> {
    fn from(e: Entries) -> Self {
        // Cannot fail: at most 4 entries.
        heapless::Vec::from_slice(e.as_slice()).unwrap_or_default()
    }
}

impl ZonoReachSettings {
    /// Table 1's k and n_c and our defaults for the rest: intermediate radius 0.02 (both
    /// backends), box margin 25 %, minimum box extent 0.1, BRT horizon = FRT horizon, early
    /// stop on, the grid backend with WENO5 + RK3 and CFL 0.75, no chattering filter (low-pass
    /// gain 0.3, hysteresis band 0.05 when chosen), giving up after 10 replans of growing
    /// distance.
    #[must_use]
    pub fn paper(k: usize, n_c: usize) -> Self {
        Self {
            k,
            n_c,
            intermediate_radius: 0.02,
            exact_intermediate_radius: 0.02,
            box_margin: 0.25,
            min_box_extent: 0.1,
            brt_horizon_factor: 1.0,
            brt_early_stop: true,
            brt: BrtBackend::Grid,
            scheme: UpwindScheme::Weno5,
            integrator: TimeIntegrator::Rk3,
            cfl: 0.75,
            precision: Precision::F32,
            chattering: ChatteringMode::Off,
            low_pass_alpha: 0.3,
            hysteresis_band: 0.05,
            unreachable_patience: 10,
            frt_stretch: 1,
            target_set: TargetSet::Closest,
            approach: Approach::Brt,
            frt_model: FrtModel::Local,
            target_metric: TargetMetric::Distance,
            replan: ReplanSchedule::Inline,
            plan_delay: n_c,
            plan_from: PlanFrom::Predicted,
            robust: false,
            disturbance_lo: Entries::EMPTY,
            disturbance_hi: Entries::EMPTY,
            model: ModelSource::Jacobian,
            identify_window: 32,
            identify_forgetting: 1.0,
            identify_prior: IdentifyPrior::None,
            identify_prior_weight: 1e-3,
            identify_min_excitation: 1e-3,
            identify_noise: Entries::EMPTY,
            identify_noise_weight: 64.0,
            identify_output_error: 0,
            identify_output_error_ridge: 3.0,
            identify_state_after: 0,
            startup_steps: 6,
        }
    }

    /// The names of the settings [`Self::with_paper_plan`] and [`Self::with_adaptive_plan`]
    /// set: how a replan makes its tube and steers.
    pub const PLAN_KEYS: [&'static str; 4] =
        ["frt_model", "frt_stretch", "approach", "target_metric"];

    /// These settings with Algorithm 1's plan: the tube of the model linearised at the state
    /// (`frt_model = "local"`, `frt_stretch = 1`), eq. (21) from the BRT (`approach = "brt"`),
    /// the intermediate target by distance (eq. 19).
    #[must_use]
    pub fn with_paper_plan(self) -> Self {
        Self {
            frt_model: FrtModel::Local,
            frt_stretch: 1,
            approach: Approach::Brt,
            target_metric: TargetMetric::Distance,
            ..self
        }
    }

    /// These settings with the adaptive plan: the rollout tube stretched up to 16 periods per
    /// step, followed into the target (`approach = "plan-only"`), or with `time_to_go` (the
    /// model has a closed-form time to go) ranked by it and handed to the BRT once the target
    /// is in the tube (`approach = "plan"`).
    #[must_use]
    pub fn with_adaptive_plan(self, time_to_go: bool) -> Self {
        Self {
            frt_model: FrtModel::Rollout,
            frt_stretch: 16,
            approach: if time_to_go {
                Approach::Plan
            } else {
                Approach::PlanOnly
            },
            target_metric: if time_to_go {
                TargetMetric::TimeToGo
            } else {
                TargetMetric::Distance
            },
            ..self
        }
    }

    /// Whether the adaptive plan applies: a Jacobian model and not `robust` (the rollout tube
    /// linearises the model's equations along its nominal; a static target is the caller's to
    /// check).
    #[must_use]
    pub fn adaptive_plan_applies(&self) -> bool {
        self.model == ModelSource::Jacobian && !self.robust
    }

    /// The identified model's regression settings.
    #[must_use]
    pub fn regression(&self) -> Regression {
        Regression {
            window: self.identify_window,
            forgetting: self.identify_forgetting,
            prior_weight: self.identify_prior_weight,
            noise_sd: self.identify_noise.padded(),
            noise_weight: self.identify_noise_weight,
            output_error_iterations: self.identify_output_error,
            output_error_ridge: self.identify_output_error_ridge,
            hold_state_below: self.identify_state_after,
        }
    }

    /// The robust variant's disturbance box (lo, hi) on the state derivative, when `robust`.
    #[must_use]
    pub fn disturbance<V: Vector>(&self) -> Option<(V, V)> {
        self.robust
            .then(|| (self.disturbance_lo.vector(), self.disturbance_hi.vector()))
    }

    /// The grid solver's numerical settings.
    #[must_use]
    pub fn solver(&self) -> SolverSettings {
        SolverSettings {
            scheme: self.scheme,
            integrator: self.integrator,
            cfl: self.cfl,
        }
    }

    /// The chattering filter the policy applies.
    #[must_use]
    pub fn chattering_filter(&self) -> Chattering {
        match self.chattering {
            ChatteringMode::Off => Chattering::Off,
            ChatteringMode::LowPass => Chattering::LowPass {
                alpha: self.low_pass_alpha,
            },
            ChatteringMode::Hysteresis => Chattering::Hysteresis {
                band: self.hysteresis_band,
            },
        }
    }

    /// The exact backend's horizon round(brt_horizon_factor k) in steps, if it is a step count
    /// in 1..=`capacity`.
    #[must_use]
    pub fn exact_steps(&self, capacity: usize) -> Option<usize> {
        let steps = (self.brt_horizon_factor * self.k as f64).round();
        (steps >= 1.0 && steps <= capacity as f64).then_some(steps as usize)
    }

    /// The one check of the settings, for a policy with FRT capacity `capacity` steps on a state
    /// of dimension `dim`: the first bad setting, by its name in the `[zonoreach]` table.
    ///
    /// # Errors
    /// [`PolicyError::InvalidSetting`] with the setting's name and what is allowed.
    pub fn validate(&self, capacity: usize, dim: usize) -> Result<(), PolicyError> {
        let bad = |name, allowed| Err(PolicyError::InvalidSetting { name, allowed });
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if self.k == 0 || self.k > capacity {
            return bad("k", "between 1 and the compiled FRT capacity");
        }
        if self.n_c == 0 {
            return bad("n_c", "at least 1 step");
        }
        let length = |v: f64| pos(v) && v <= MAX_LENGTH;
        if !length(self.intermediate_radius) {
            return bad("intermediate_radius", "a radius in (0, 1e6]");
        }
        if !length(self.exact_intermediate_radius) {
            return bad("exact_intermediate_radius", "a radius in (0, 1e6]");
        }
        if !(self.box_margin >= 0.0 && self.box_margin <= MAX_BOX_MARGIN) {
            return bad("box_margin", "a fraction in [0, 100]");
        }
        if !length(self.min_box_extent) {
            return bad("min_box_extent", "an extent in (0, 1e6]");
        }
        if !(pos(self.brt_horizon_factor) && self.brt_horizon_factor <= MAX_BRT_HORIZON_FACTOR) {
            return bad("brt_horizon_factor", "a factor in (0, 10]");
        }
        if !(self.cfl >= MIN_CFL && self.cfl <= 1.0) {
            return bad("cfl", "in [0.05, 1]");
        }
        if !(self.low_pass_alpha > 0.0 && self.low_pass_alpha <= 1.0) {
            return bad("low_pass_alpha", "in (0, 1]");
        }
        if !(self.hysteresis_band >= 0.0 && self.hysteresis_band <= MAX_LENGTH) {
            return bad("hysteresis_band", "a band in [0, 1e6]");
        }
        if self.unreachable_patience == 0 {
            return bad("unreachable_patience", "at least 1 replan");
        }
        if !(1..=MAX_FRT_STRETCH).contains(&self.frt_stretch) {
            return bad(
                "frt_stretch",
                "a stretch of the FRT's step between 1 and 64",
            );
        }
        if self.frt_stretch > 1 && self.robust {
            return bad(
                "frt_stretch",
                "1 with robust = true (the disturbance tube is made at the plant's period)",
            );
        }
        if self.frt_stretch > 1 && self.model == ModelSource::Identified {
            return bad(
                "frt_stretch",
                "1 with model = \"identified\" (an identified model is discrete at the plant's \
                 period)",
            );
        }
        if self.frt_model == FrtModel::Rollout
            && (self.robust || self.model == ModelSource::Identified)
        {
            return bad(
                "frt_model",
                "\"local\" with robust = true or model = \"identified\" (the rollout tube \
                 linearises the Jacobian model along its nominal)",
            );
        }
        if self.approach == Approach::PlanOnly && self.frt_model != FrtModel::Rollout {
            return bad(
                "approach",
                "\"brt\" or \"plan\" unless frt_model = \"rollout\" (\"plan-only\" aims at the \
                 rollout tube's first set within the target)",
            );
        }
        if self.target_metric == TargetMetric::TimeToGo && self.frt_model != FrtModel::Rollout {
            return bad(
                "target_metric",
                "\"distance\" unless frt_model = \"rollout\" (the time to go ranks the rollout \
                 tube's points)",
            );
        }
        if self.replan == ReplanSchedule::Planner
            && !(1..=self.n_c.min(self.k)).contains(&self.plan_delay)
        {
            return bad(
                "plan_delay",
                "between 1 and n_c (one plan in flight) and at most the FRT horizon k, with \
                 replan = \"planner\"",
            );
        }
        let (lo, hi) = (
            self.disturbance_lo.as_slice(),
            self.disturbance_hi.as_slice(),
        );
        if self.robust {
            if lo.len() != dim {
                return bad(
                    "disturbance_lo",
                    "one entry per state component, with robust = true",
                );
            }
            if hi.len() != dim {
                return bad(
                    "disturbance_hi",
                    "one entry per state component, with robust = true",
                );
            }
            let finite = |v: &[f64]| v.iter().all(|x| x.is_finite() && x.abs() <= MAX_LENGTH);
            if !finite(lo) {
                return bad("disturbance_lo", "finite entries of magnitude at most 1e6");
            }
            if !finite(hi) {
                return bad("disturbance_hi", "finite entries of magnitude at most 1e6");
            }
            if lo.iter().zip(hi).any(|(a, b)| a > b) {
                return bad(
                    "disturbance_lo",
                    "a box: every entry at most disturbance_hi's (the disturbance set is not a \
                     valid box)",
                );
            }
        } else if !(lo.is_empty() && hi.is_empty()) {
            return bad(
                "robust",
                "true when disturbance_lo / disturbance_hi are given (or leave them [])",
            );
        }
        if self.model == ModelSource::Identified {
            let need = dim + 2;
            if !(need..=MAX_WINDOW).contains(&self.identify_window) {
                return bad(
                    "identify_window",
                    "at least n + 2 transitions (the regression's unknowns per state component: \
                     n state columns, the input and the offset) and at most 64",
                );
            }
            if !(self.identify_forgetting > 0.0 && self.identify_forgetting <= 1.0) {
                return bad("identify_forgetting", "a forgetting factor in (0, 1]");
            }
            if !(self.identify_prior_weight >= 0.0 && self.identify_prior_weight <= MAX_LENGTH) {
                return bad("identify_prior_weight", "a finite weight in [0, 1e6]");
            }
            if !(0.0..=1.0).contains(&self.identify_min_excitation) {
                return bad(
                    "identify_min_excitation",
                    "an excitation (the sine of the input's angle to the states' span) in [0, 1]",
                );
            }
            let noise = self.identify_noise.as_slice();
            if !(noise.is_empty() || noise.len() == dim) {
                return bad(
                    "identify_noise",
                    "one standard deviation per state component (or [] for noise-free \
                     measurements)",
                );
            }
            if !noise.iter().all(|&sd| (0.0..=MAX_LENGTH).contains(&sd)) {
                return bad(
                    "identify_noise",
                    "finite standard deviations in [0, 1e6] (a noise level cannot be negative)",
                );
            }
            if !(0.0..=MAX_LENGTH).contains(&self.identify_noise_weight) {
                return bad("identify_noise_weight", "a finite weight in [0, 1e6]");
            }
            if self.identify_output_error > 20 {
                return bad(
                    "identify_output_error",
                    "0 (no output-error refinement) to 20 Gauss-Newton steps",
                );
            }
            if !(0.0..=MAX_LENGTH).contains(&self.identify_output_error_ridge) {
                return bad("identify_output_error_ridge", "a finite weight in [0, 1e6]");
            }
            if self.identify_state_after > MAX_WINDOW {
                return bad(
                    "identify_state_after",
                    "0 (fit the state columns from the first fit) to 64 transitions (the \
                     policy keeps at most 64)",
                );
            }
            if !(need..=100_000).contains(&self.startup_steps) {
                return bad(
                    "startup_steps",
                    "at least n + 2 steps (the first fit needs n + 2 transitions) and at most \
                     100000",
                );
            }
            if self.replan == ReplanSchedule::Planner {
                return bad(
                    "model",
                    "\"jacobian\" with replan = \"planner\": identified models are made on the \
                     control path (replan = \"inline\")",
                );
            }
        }
        if self.brt == BrtBackend::Grid && dim > 3 {
            return bad(
                "brt",
                "\"exact\" (--brt exact) for a state of more than 3 dimensions: the grid \
                 backend supports 2 and 3",
            );
        }
        if self.brt == BrtBackend::Exact && self.exact_steps(capacity).is_none() {
            return bad(
                "brt_horizon_factor",
                "round(brt_horizon_factor * k) between 1 and the compiled FRT capacity \
                 (exact backend)",
            );
        }
        Ok(())
    }
}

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
            Self::NonFiniteState => write!(f, "the state is not finite"),
            Self::Model(e) => write!(f, "linearisation: {e}"),
            Self::Discretize(e) => write!(f, "discretisation: {e}"),
            Self::Frt(e) => write!(f, "forward reachable tube: {e}"),
            Self::Rollout(e) => write!(f, "forward reachable tube along a rollout: {e}"),
            Self::Brt(e) => write!(f, "backward reachable tube: {e}"),
            Self::GridDimension { dim } => write!(
                f,
                "the grid BRT backend supports states of dimension 2 and 3, this one has {dim}; \
                 use the exact backend (--brt exact, zonoreach.brt = \"exact\")"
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
                "the robust goal is empty: the goal ball of radius {goal_radius} shrunk by the \
                 disturbance's reachable set (zonoreach.disturbance_lo..disturbance_hi \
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
                 zonoreach.disturbance_lo..disturbance_hi"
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

/// How the command of a step was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlSource {
    /// Eq. (21) at a state inside the BRT.
    BrtInTube,
    /// Eq. (21) at a state in the box but outside the tube (V > 0): still the greedy descent.
    BrtNotInTube,
    /// The state left the BRT box: the FRT's admissible input sequence towards x_int
    /// (open loop), or the last command once that sequence is used up.
    FrtPlan,
    /// A baseline's command (time-optimal law, MPC, NMPC; `crate::harness`).
    Baseline,
    /// The identified model's start-up excitation: no model yet (`startup_steps`).
    Excitation,
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo<V> {
    /// The command to apply.
    pub u: f64,
    /// Whether this step replanned (lines 2–10).
    pub replanned: bool,
    /// The current intermediate target.
    pub x_int: V,
    /// V at the current state (NaN when the state is outside the box).
    pub value: f64,
    /// B^T grad V at the current state (NaN outside the box).
    pub switching: f64,
    /// Where the command came from.
    pub source: ControlSource,
    /// The FRS (1..=k) of the last replan that holds x_int.
    pub frs_step: usize,
    /// The FRT's closest approach to the target at the last replan (0 if inside).
    pub frt_distance: f64,
    /// Set when the policy gives up (the progress watch: the FRT moved away for
    /// `unreachable_patience` replans in a row), with the figures that explain it. Not a proof
    /// that the target is out of reach.
    pub unreachable: Option<Unreachable>,
}

/// The progress watch's verdict: the policy gives up (the FRT's closest approach grew for
/// `unreachable_patience` replans in a row). It proves nothing about the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unreachable {
    /// Replans done.
    pub replans: usize,
    /// The FRT's closest approach to the target when the growth started (with the
    /// `time-to-go` metric, the estimated arrival time in s).
    pub first_distance: f64,
    /// Its closest approach now (or the estimated arrival time).
    pub last_distance: f64,
    /// Whether the two figures are estimated arrival times (`target_metric = "time-to-go"`).
    pub by_time_to_go: bool,
}

/// The ZonoReach controller for plant `D`, with FRT capacity `K` steps and the BRT backend `B`
/// ([`crate::hj::HjSolver`], the paper's grid, or [`crate::exact::ExactBrt`]). Create once with
/// [`ZonoReach::new`]; [`ZonoReach::step`] never allocates.
#[derive(Debug)]
pub struct ZonoReach<D: Dynamics, const K: usize, B> {
    dynamics: D,
    settings: ZonoReachSettings,
    /// The sampling period (s).
    dt: f64,
    chattering: Chattering,
    goal_center: D::State,
    goal_radius: f64,
    /// The moving target's path (issue 19); `None`: the static ball around `goal_center`.
    path: Option<TargetPath<D::State>>,
    /// The plan in force (lines 2-10 of the last replan or the last adopted plan).
    plan: Plan<D::State, K, B>,
    /// Steps since the state the plan in force was made from (inline: modulo n_c).
    since_replan: usize,
    /// Whether a plan was adopted since the last control step.
    adopted: bool,
    steps: u64,
    last_u: f64,
    /// Whether `last_u` is a planned command (eq. 21), which the hysteresis filter may hold;
    /// false before the first control step and after a start-up excitation step.
    last_u_planned: bool,
    replans: usize,
    growth: usize,
    growth_start: f64,
    last_distance: f64,
    /// The identified model's data and state (issue 19; unused with the Jacobian model).
    identify: Identification<D::State>,
}

/// The identified model's side of the policy: the observed transitions, the last trusted fit,
/// the counts.
#[derive(Debug, Clone)]
struct Identification<V: Vector> {
    observed: TransitionWindow<V, MAX_WINDOW>,
    last_x: Option<V>,
    fit: Option<Fit<V>>,
    stats: IdentifyStats,
}

/// What the identified model did over a run (issue 19): the summary's `identify` figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifyStats {
    /// Replans with a fresh fit (excitation at or above the minimum).
    pub trusted: usize,
    /// Replans whose fit was not trusted (excitation below the minimum, or no solution): the
    /// previous trusted fit, moved to the current state, was used.
    pub fallbacks: usize,
    /// Fits tried after the start-up before any was trusted: each is one more step of the
    /// start-up excitation (the fit is tried again at the next step).
    pub startup_extensions: usize,
    /// Replans before any trusted fit that used the prior's model (`identify_prior =
    /// "jacobian"`: no start-up excitation).
    pub prior_models: usize,
    /// Steps of start-up excitation applied (`startup_steps` plus one per extension).
    pub excitation_steps: usize,
    /// The least excitation of the fits made (1 before any).
    pub excitation_min: f64,
    /// The largest.
    pub excitation_max: f64,
    /// Fits refined by the output-error steps (`identify_output_error`).
    pub refined: usize,
    /// Refinements that failed (the equation-error fit was used as it is).
    pub refine_failures: usize,
}

impl Default for IdentifyStats {
    fn default() -> Self {
        Self {
            trusted: 0,
            fallbacks: 0,
            startup_extensions: 0,
            prior_models: 0,
            excitation_steps: 0,
            excitation_min: 1.0,
            excitation_max: 0.0,
            refined: 0,
            refine_failures: 0,
        }
    }
}

/// An identified replan's model (issue 19): the fit, its discrete form (the FRT's and the exact
/// backend's, eq. 16) and its continuous form (the grid backend's, and eq. 21's B).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalModel<V: Vector> {
    /// The fit, centred at the replan's state.
    pub fit: Fit<V>,
    /// x_{k+1} = A_d x_k + B_d u_k + E_d.
    pub discrete: DiscreteModel<V>,
    /// x' = A x + B u + E whose exact ZOH is `discrete`.
    pub continuous: crate::LinearModel<V>,
    /// Whether the fit is this replan's own (false: the previous trusted fit, a fallback).
    pub trusted: bool,
}

/// The start-up excitation's coefficient at step `i` (`startup_steps`): u_c + u_r times the
/// Thue-Morse sequence in +-1 (+1 where i has an even number of one bits): +1 -1 -1 +1 -1 +1 +1
/// -1 ... Each block of 2^m steps sums to zero (the state returns near its start) and the
/// sequence is not periodic (a periodic one can be an exact combination of the states it drives:
/// a repeated doublet on the Dubins car is).
fn excitation(i: usize) -> f64 {
    if i.count_ones().is_multiple_of(2) {
        1.0
    } else {
        -1.0
    }
}

/// What a replan (lines 2-10 of Algorithm 1) produces: the FRT, the intermediate target, the
/// BRT around it and its box, with the step of the state it was made from. The policy controls
/// from one plan while another may be made (by a [`Planner`], on another thread) into a second
/// `Plan` allocated at start-up; [`ZonoReach::adopt`] swaps them.
#[derive(Debug)]
pub struct Plan<V: Vector, const K: usize, B> {
    tube: ForwardTube<V, K>,
    /// The rollout tube's buffers (`frt_model = "rollout"`; unused otherwise).
    rollout: RolloutTube<V, K>,
    /// The robust variant's disturbance tube (unused otherwise).
    disturbance: DisturbanceTube<V, K, DISTURBANCE_GENERATORS>,
    it: IntermediateTarget<V, K>,
    brt: B,
    x_int: V,
    box_lo: V,
    box_hi: V,
    from_step: u64,
    id: u64,
    valid: bool,
    /// The identified model the plan was made with (`None`: the Jacobian model).
    local: Option<LocalModel<V>>,
    /// The stretch of the tube's step (plant periods per FRT step; `frt_stretch`).
    stretch: usize,
    /// Whether the goal was in the FRT (Algorithm 1, line 5).
    goal_in_frt: bool,
    /// The intermediate target's estimated arrival time (s) with the `time-to-go` metric;
    /// infinite without it.
    arrival_s: f64,
}

impl<V: Vector, const K: usize, B> Plan<V, K, B> {
    /// An empty plan over the BRT backend `brt` (made, with its buffers, by the caller).
    pub fn new(brt: B) -> Self {
        Self {
            tube: ForwardTube::new(),
            rollout: RolloutTube::new(),
            disturbance: DisturbanceTube::new(),
            it: IntermediateTarget::new(),
            brt,
            x_int: V::ZERO,
            box_lo: V::ZERO,
            box_hi: V::ZERO,
            from_step: 0,
            id: 0,
            valid: false,
            local: None,
            stretch: 1,
            goal_in_frt: false,
            arrival_s: f64::INFINITY,
        }
    }

    /// Plant periods per step of the plan's tube and BRT (1 but with `frt_stretch`).
    #[must_use]
    pub fn stretch(&self) -> usize {
        self.stretch
    }

    /// The identified model the plan was made with (`None` with the Jacobian model).
    #[must_use]
    pub fn local_model(&self) -> Option<&LocalModel<V>> {
        self.local.as_ref()
    }

    /// The forward tube (empty with `frt_model = "rollout"`, whose sets are not stored).
    #[must_use]
    pub fn tube(&self) -> &ForwardTube<V, K> {
        &self.tube
    }

    /// The robust variant's disturbance tube D_1..D_k (empty when not robust): the robust FRT
    /// is FRS_j (+) D_j.
    #[must_use]
    pub fn disturbance(&self) -> &DisturbanceTube<V, K, DISTURBANCE_GENERATORS> {
        &self.disturbance
    }

    /// The BRT backend (its last solve).
    #[must_use]
    pub fn brt(&self) -> &B {
        &self.brt
    }

    /// The intermediate target x_int.
    #[must_use]
    pub fn x_int(&self) -> V {
        self.x_int
    }

    /// The BRT box.
    #[must_use]
    pub fn brt_box(&self) -> (V, V) {
        (self.box_lo, self.box_hi)
    }

    /// The step of the state the plan was made from.
    #[must_use]
    pub fn from_step(&self) -> u64 {
        self.from_step
    }

    /// The plan's id (given by whoever made it).
    #[must_use]
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Whether the plan was made completely (a failed replan leaves it invalid).
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.valid
    }
}

/// Makes plans (lines 2-10 of Algorithm 1) for a policy, without its control state: what a
/// planning thread owns. Its settings, model and goal are the policy's
/// ([`ZonoReach::planner`]).
#[derive(Debug, Clone)]
pub struct Planner<D: Dynamics, const K: usize> {
    dynamics: D,
    settings: ZonoReachSettings,
    dt: f64,
    goal_center: D::State,
    goal_radius: f64,
    path: Option<TargetPath<D::State>>,
}

impl<D: Dynamics, const K: usize> Planner<D, K> {
    /// Lines 2-10 from state `x` (step `from_step`) and the last command `u_prev`, into `plan`
    /// (which gets `id`). Never allocates.
    ///
    /// # Errors
    /// The replan's failure; `plan` is then invalid.
    pub fn plan<B: Brt<D::State>>(
        &self,
        plan: &mut Plan<D::State, K, B>,
        x: D::State,
        u_prev: f64,
        from_step: u64,
        id: u64,
    ) -> Result<(), PolicyError> {
        if !x.is_finite() {
            return Err(PolicyError::NonFiniteState);
        }
        replan(
            &self.dynamics,
            &self.settings,
            self.dt,
            Goal {
                center: self.goal_center,
                radius: self.goal_radius,
                path: self.path,
                t: from_step as f64 * self.dt,
            },
            plan,
            (x, u_prev, from_step),
            None,
        )?;
        plan.from_step = from_step;
        plan.id = id;
        Ok(())
    }
}

/// The goal's centre with its angle components moved by whole turns next to `x`, so that
/// distances are measured the short way round.
fn local_goal<D: Dynamics>(dynamics: &D, goal_center: D::State, x: D::State) -> D::State {
    let mut c = goal_center;
    for &i in dynamics.angle_axes() {
        c[i] += TAU * ((x[i] - c[i]) / TAU).round();
    }
    c
}

/// The robust variant's disturbance against the input: on the one state component the input
/// drives (B = b e_i), the box's half-width in input units must be below the input box's, or
/// the disturbance can cancel any command.
fn check_disturbance<V: Vector>(
    lin: &crate::LinearModel<V>,
    input: crate::InputBox,
    lo: V,
    hi: V,
) -> Result<(), PolicyError> {
    // An identified B is never exactly sparse (its first fits are off by up to a percent):
    // entries below 1 % of its largest count as 0 (a Jacobian B's zeros are exact, so its
    // check is unchanged).
    let largest = (0..V::DIM).fold(0.0_f64, |m, i| m.max(lin.b[i].abs()));
    let driven: heapless::Vec<usize, 4> = (0..V::DIM)
        .filter(|&i| lin.b[i].abs() > 1e-2 * largest)
        .collect();
    if let &[i] = driven.as_slice() {
        let w = 0.5 * (hi[i] - lo[i]) / lin.b[i].abs();
        if w >= input.radius() {
            return Err(PolicyError::DisturbanceExceedsInput {
                axis: i,
                disturbance: w,
                input: input.radius(),
            });
        }
    }
    Ok(())
}

/// The goal of a replan: the static ball (`center`, `radius`), or the moving ball of `path`
/// seen from time `t` (s), the time of the state the plan is made from.
#[derive(Debug, Clone, Copy)]
struct Goal<V> {
    center: V,
    radius: f64,
    path: Option<TargetPath<V>>,
    t: f64,
}

/// What a nominal tube and its intermediate target are computed from.
struct Frt<'a, D: Dynamics> {
    dynamics: &'a D,
    k: usize,
    target_set: TargetSet,
    metric: TargetMetric,
    x: D::State,
    goal: D::State,
    goal_radius: f64,
    /// With `approach = "plan-only"`: the first rollout set within this radius of the goal
    /// holds it.
    hold: Option<f64>,
    path: Option<TargetPath<D::State>>,
    t_plan: f64,
}

/// Lines 4-9 of Algorithm 1 for the nominal tube of `model` with steps of `h` seconds: FRS_1..k
/// (eq. 17) and the intermediate target (eq. 19) against the static goal, or against the moving
/// goal's ball at each step's time.
fn nominal_frt<D: Dynamics, const K: usize, B>(
    f: &Frt<'_, D>,
    model: &crate::discretize::DiscreteModel<D::State>,
    h: f64,
    plan: &mut Plan<D::State, K, B>,
) -> Result<(), PolicyError> {
    plan.tube
        .compute(model, f.x, f.dynamics.input_box(), f.k)
        .map_err(PolicyError::Frt)?;
    if let Some(path) = f.path {
        // A moving target: FRS_j (eq. 17) is compared with the ball around the target's centre
        // at the time of step j, t + j h (the per-step eq. 19), each centre's angles taken the
        // short way round from x. (Robust + moving is refused at construction.)
        plan.tube
            .moving_intermediate_target(
                |j| local_goal(f.dynamics, path.center_at(f.t_plan + j as f64 * h), f.x),
                f.goal_radius,
                &mut plan.it,
            )
            .map_err(PolicyError::Frt)
    } else {
        plan.tube
            .intermediate_target(f.goal, &mut plan.it)
            .map_err(PolicyError::Frt)
    }?;
    if f.target_set == TargetSet::Last && plan.it.distance > f.goal_radius {
        let goal = match f.path {
            Some(path) => local_goal(f.dynamics, path.center_at(f.t_plan + f.k as f64 * h), f.x),
            None => f.goal,
        };
        plan.tube
            .set_target(f.k, goal, &mut plan.it)
            .map_err(PolicyError::Frt)?;
    }
    Ok(())
}

/// The largest growth of a stretched tube's generators over its horizon, |g_(k-1)| / |g_0|:
/// e^20, the bound the scenario puts on the paper's tube (k dt times the model's fastest rate).
const MAX_STRETCHED_GROWTH: f64 = 4.85e8;

/// |g_(k-1)| / |g_0| of `tube` (the spread of its last set against its first).
fn tube_growth<V: Vector, const K: usize>(tube: &ForwardTube<V, K>) -> f64 {
    match tube.frs(tube.horizon()) {
        Some(z) if !z.generators.is_empty() => {
            let first = z.generators[0].length();
            let last = z.generators[z.generators.len() - 1].length();
            if first > 0.0 { last / first } else { 1.0 }
        }
        _ => 1.0,
    }
}

/// The adaptive FRT horizon (`frt_stretch`): the nominal tube with steps of s dt for
/// s = 1, 2, 4, ... up to `max_stretch`, stopping at the first s whose tube holds the goal
/// (Algorithm 1, line 5); else the s of least closest approach (the smallest on ties), among
/// the tubes whose generators grow by at most [`MAX_STRETCHED_GROWTH`]. Leaves
/// that tube and its intermediate target in `plan` and returns s. `model` is the tube's model
/// at the plant's period `dt`, `lin` the continuous model it came from.
fn stretched_frt<D: Dynamics, const K: usize, B>(
    f: &Frt<'_, D>,
    max_stretch: usize,
    lin: &crate::LinearModel<D::State>,
    (model, dt): (&crate::discretize::DiscreteModel<D::State>, f64),
    plan: &mut Plan<D::State, K, B>,
) -> Result<usize, PolicyError> {
    nominal_frt(f, model, dt, plan)?;
    let (mut best, mut best_distance) = (1, plan.it.distance);
    // The stretch of the tube in `plan` now.
    let mut computed = 1;
    while plan.it.distance > f.goal_radius && 2 * computed <= max_stretch {
        computed *= 2;
        let h = dt * computed as f64;
        let m = discretize(lin, h).map_err(PolicyError::Discretize)?;
        match nominal_frt(f, &m, h, plan) {
            Ok(()) if tube_growth(&plan.tube) <= MAX_STRETCHED_GROWTH => {}
            // A tube that grows too fast or overflows at this stretch (an unstable model over
            // a long horizon): the stretches before it decide.
            Ok(()) | Err(PolicyError::Frt(crate::frt::FrtError::NonFinite { .. })) => break,
            Err(e) => return Err(e),
        }
        if plan.it.distance <= f.goal_radius {
            return Ok(computed);
        }
        if plan.it.distance < best_distance {
            (best, best_distance) = (computed, plan.it.distance);
        }
    }
    if computed != best {
        // The last tube tried is not the one kept: compute that one again.
        let h = dt * best as f64;
        if best == 1 {
            nominal_frt(f, model, h, plan)?;
        } else {
            let m = discretize(lin, h).map_err(PolicyError::Discretize)?;
            nominal_frt(f, &m, h, plan)?;
        }
    }
    Ok(best)
}

/// How much sooner (s) another nominal must be estimated to arrive than the plan carried on
/// to replace it, with the `time-to-go` metric: without it, near-ties of the estimate (where
/// two shortest paths are equally long) switch the plan back and forth at every replan.
const COMMIT_MARGIN_S: f64 = 0.05;

/// Which of a replan's rollout tubes is kept: one that holds the goal, at the earliest time
/// (`arrival`, in plant periods), else the closest approach.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RolloutChoice {
    stretch: usize,
    nominal: usize,
    holds: bool,
    arrival: usize,
    distance: f64,
    /// The estimated arrival time with the `time-to-go` metric (infinite without).
    arrival_s: f64,
}

impl RolloutChoice {
    fn better_than(&self, other: &Self) -> bool {
        match (self.holds, other.holds) {
            (true, false) => true,
            (false, true) => false,
            // The warm start (nominal 0) holding the goal keeps the plan in force.
            (true, true) => {
                other.nominal != 0 && (self.nominal == 0 || self.arrival < other.arrival)
            }
            // The warm start (the plan carried on) is kept unless another tube is estimated
            // to arrive sooner by more than COMMIT_MARGIN_S.
            (false, false) if self.arrival_s.is_finite() || other.arrival_s.is_finite() => {
                // Also the warm start at a coarser stretch: the plan carried on at its finest
                // step is kept. A warm start replaces a held nominal when sooner at all.
                let margin = if other.nominal == 0 {
                    COMMIT_MARGIN_S
                } else {
                    1e-9
                };
                self.arrival_s < other.arrival_s - margin
            }
            (false, false) => self.distance < other.distance,
        }
    }
}

/// The input past the end of a plan's sequence, if fixed: with the time-to-go metric the middle
/// input (the plan's point is where its segment ends); `None`, the last command held.
fn input_after_plan(metric: TargetMetric, input: crate::InputBox) -> Option<f64> {
    (metric == TargetMetric::TimeToGo).then(|| input.center())
}

/// An earlier plan's input sequence, per plant period from the new plan's state: the rollout
/// tube's warm-start nominal (the plan carried on, its last input held past its end). It is
/// the plan the buffer being written held: inline, the plan before; with the planner schedule,
/// the one before that (the spare plan), or none when the new state is past its end.
struct Warm<const K: usize> {
    inputs: [f64; K],
    len: usize,
    /// The input past the plan's end ([`input_after_plan`]; `None`: its last held, as the
    /// policy holds its last command there).
    after: Option<f64>,
    stretch: usize,
    shift: usize,
}

impl<const K: usize> Warm<K> {
    fn of<V: Vector, B>(plan: &Plan<V, K, B>, from_step: u64, after: Option<f64>) -> Option<Self> {
        let len = plan.it.inputs.len();
        let shift = usize::try_from(from_step - plan.from_step).ok()?;
        if len == 0 || plan.local.is_some() || shift >= len * plan.stretch {
            return None;
        }
        let mut inputs = [0.0; K];
        inputs[..len].copy_from_slice(&plan.it.inputs);
        Some(Self {
            inputs,
            len,
            after,
            stretch: plan.stretch,
            shift,
        })
    }

    /// The nominal input of tube step t at `stretch` periods a step.
    fn at(&self, t: usize, stretch: usize) -> f64 {
        let i = (self.shift + t * stretch) / self.stretch;
        match self.after {
            Some(u) if i >= self.len => u,
            _ => self.inputs[i.min(self.len - 1)],
        }
    }
}

/// Lines 4-9 of Algorithm 1 with the rollout tube (`frt_model = "rollout"`): for the stretches
/// s = 1, 2, 4, ... up to `max_stretch` (stopping at the first whose tubes hold the goal) and
/// the nominals holding the middle, the lowest and the highest input, the tube of k steps of
/// s dt along the nominal ([`crate::rollout`]), among those whose generators grow by at most
/// [`MAX_STRETCHED_GROWTH`]. Keeps the tube that holds the goal soonest, else the one of least
/// closest approach (the first on ties), its intermediate target in `plan`; returns its s.
fn rollout_frt<D: Dynamics, const K: usize, B>(
    f: &Frt<'_, D>,
    max_stretch: usize,
    dt: f64,
    warm: Option<&Warm<K>>,
    plan: &mut Plan<D::State, K, B>,
) -> Result<usize, PolicyError> {
    let input = f.dynamics.input_box();
    // Nominal 0 is the warm start; the others hold one input.
    let held = [input.center(), input.lo(), input.hi()];
    let time_to_go = |p, cutoff| f.dynamics.time_to_go(p, f.goal, f.goal_radius, cutoff);
    let guide = |stretch: usize| {
        (f.metric == TargetMetric::TimeToGo).then_some(Guide {
            radius: f.goal_radius,
            first_ranked: if stretch == 1 { 1 } else { f.k / 2 + 1 },
            sets_hold: stretch == 1,
            time_to_go: &time_to_go,
        })
    };
    let run = |stretch: usize, nominal: usize, plan: &mut Plan<D::State, K, B>| {
        let mut inputs = [0.0; K];
        for (t, u) in inputs[..f.k].iter_mut().enumerate() {
            *u = match (nominal, warm) {
                (0, Some(w)) => w.at(t, stretch),
                _ => held[nominal.saturating_sub(1)],
            };
        }
        plan.rollout
            .target(
                f.dynamics,
                (f.x, dt * stretch as f64),
                &inputs[..f.k],
                f.goal,
                (f.target_set == TargetSet::Last, f.hold, guide(stretch)),
                &mut plan.it,
            )
            .map_err(PolicyError::Rollout)
    };
    let first = if warm.is_some() { 0 } else { 1 };
    let mut best: Option<RolloutChoice> = None;
    let mut last = None;
    let mut stretch = 1;
    while stretch <= max_stretch {
        let mut any = false;
        for nominal in first..=held.len() {
            // What `plan` holds now (a failed tube leaves it part-written).
            last = Some((stretch, nominal));
            let a = match run(stretch, nominal, plan) {
                Ok(a) => a,
                Err(PolicyError::Rollout(RolloutError::NonFinite { .. })) => continue,
                Err(e) => return Err(e),
            };
            if a.growth > MAX_STRETCHED_GROWTH && stretch > 1 {
                continue;
            }
            any = true;
            let c = RolloutChoice {
                stretch,
                nominal,
                holds: a.distance <= f.goal_radius,
                arrival: a.step * stretch,
                distance: a.distance,
                arrival_s: a.arrival_s,
            };
            if best.is_none_or(|b| c.better_than(&b)) {
                best = Some(c);
            }
        }
        if !any || best.is_some_and(|b| b.holds) {
            break;
        }
        stretch *= 2;
    }
    let Some(best) = best else {
        return Err(PolicyError::Rollout(RolloutError::NonFinite {
            what: "every rollout tube",
        }));
    };
    if last != Some((best.stretch, best.nominal)) {
        run(best.stretch, best.nominal, plan)?;
    }
    plan.arrival_s = best.arrival_s;
    Ok(best.stretch)
}

/// Lines 2–10 of Algorithm 1 into `plan`.
fn replan<D: Dynamics, const K: usize, B: Brt<D::State>>(
    dynamics: &D,
    s: &ZonoReachSettings,
    dt: f64,
    Goal {
        center: goal_center,
        radius: goal_radius,
        path,
        t: t_plan,
    }: Goal<D::State>,
    plan: &mut Plan<D::State, K, B>,
    (x, u_prev, from_step): (D::State, f64, u64),
    local: Option<&LocalModel<D::State>>,
) -> Result<(), PolicyError> {
    // The plan this buffer held: the rollout tube's warm start.
    let warm = (plan.valid && plan.from_step <= from_step)
        .then(|| {
            let after = input_after_plan(s.target_metric, dynamics.input_box());
            Warm::of(plan, from_step, after)
        })
        .flatten();
    plan.valid = false;
    plan.local = local.copied();
    plan.arrival_s = f64::INFINITY;
    let input = dynamics.input_box();
    // Lines 2-3: local model at the current state and input, exact ZOH; or the identified
    // model (issue 19), discrete as identified and its continuous counterpart.
    let (lin, model) = match local {
        Some(l) => (l.continuous, l.discrete),
        None => {
            let lin = dynamics.linearize(x, u_prev).map_err(PolicyError::Model)?;
            (lin, discretize(&lin, dt).map_err(PolicyError::Discretize)?)
        }
    };
    // Lines 4-9: FRT and the intermediate target.
    let goal = local_goal(dynamics, goal_center, x);
    let disturbance = s.disturbance::<D::State>();
    plan.stretch = 1;
    if let Some((w_lo, w_hi)) = disturbance {
        // The robust variant: the disturbance's reachable set along the tube (the robust FRT
        // is FRS_j (+) D_j), and the robust intermediate target. Checked at every replan, as
        // the model is linearised anew (on the pendulum a run can stop mid-way).
        plan.tube
            .compute(&model, x, input, s.k)
            .map_err(PolicyError::Frt)?;
        check_disturbance(&lin, input, w_lo, w_hi)?;
        plan.disturbance
            .compute(&lin, dt, w_lo, w_hi, s.k)
            .map_err(PolicyError::Frt)?;
        let spread = plan.disturbance.min_radius();
        if spread >= goal_radius {
            return Err(PolicyError::RobustGoalEmpty {
                goal_radius,
                disturbance_radius: spread,
            });
        }
        plan.tube
            .robust_intermediate_target(goal, &plan.disturbance, &mut plan.it)
            .map_err(PolicyError::Frt)?;
    } else {
        let frt = Frt {
            dynamics,
            k: s.k,
            target_set: s.target_set,
            metric: s.target_metric,
            x,
            goal,
            goal_radius,
            hold: (s.approach == Approach::PlanOnly).then_some(goal_radius),
            path,
            t_plan,
        };
        plan.stretch = match s.frt_model {
            FrtModel::Local => stretched_frt(&frt, s.frt_stretch, &lin, (&model, dt), plan)?,
            FrtModel::Rollout => rollout_frt(&frt, s.frt_stretch, dt, warm.as_ref(), plan)?,
        };
    }
    // The plan's step: the plant's period, stretched with `frt_stretch` (the BRT is solved at
    // the tube's step).
    let dt = dt * plan.stretch as f64;
    // Line 5: the target (a ball) is in the FRT when the FRT comes within its radius; then
    // line 6 sets x_int to the target and the BRT's target is the goal ball itself, so the
    // control is time-optimal to the goal set rather than to its centre. Otherwise x_int is
    // the closest point (line 8) with a ball of `intermediate_radius` around it (grid
    // backend) or of `exact_intermediate_radius` (exact backend).
    // The robust variant: the goal is in the FRT when the worst case lands in it.
    let goal_in_frt = if disturbance.is_some() {
        plan.it.robust_distance <= goal_radius
    } else {
        plan.it.distance <= goal_radius
    };
    plan.goal_in_frt = goal_in_frt;
    // A moving target met by FRS_j*: the BRT's target is the ball at the intercept point,
    // the target's centre at t + j* dt.
    let (x_int, radius) = if goal_in_frt && path.is_some() {
        (plan.it.goal, goal_radius)
    } else if goal_in_frt {
        (goal, goal_radius)
    } else {
        (plan.it.point, plan.brt.intermediate_radius(s))
    };
    plan.x_int = x_int;
    // Line 10: BRT around x_int with the model linearised at x_int, on a box holding the
    // whole FRT, the current state and the intermediate target ball, plus a margin.
    let mut lo = x;
    let mut hi = x;
    let rollout = s.frt_model == FrtModel::Rollout;
    let horizon = if rollout {
        plan.rollout.horizon()
    } else {
        plan.tube.horizon()
    };
    for j in 1..=horizon {
        let hull = if rollout {
            plan.rollout.hull(j)
        } else {
            plan.tube.frs(j).map(|z| z.interval_hull())
        };
        if let Some((mut a, mut b)) = hull {
            if disturbance.is_some() {
                // The robust FRT: FRS_j (+) D_j.
                let (da, db) = plan.disturbance.hull(j);
                a += da;
                b += db;
            }
            for i in 0..D::State::DIM {
                lo[i] = lo[i].min(a[i]);
                hi[i] = hi[i].max(b[i]);
            }
        }
    }
    for i in 0..D::State::DIM {
        lo[i] = lo[i].min(x_int[i] - radius);
        hi[i] = hi[i].max(x_int[i] + radius);
        let extent = (hi[i] - lo[i]).max(s.min_box_extent);
        let mid = 0.5 * (lo[i] + hi[i]);
        let half = 0.5 * extent * (1.0 + 2.0 * s.box_margin);
        lo[i] = mid - half;
        hi[i] = mid + half;
    }
    plan.box_lo = lo;
    plan.box_hi = hi;
    if s.approach == Approach::PlanOnly {
        // The plan steers all the way: no BRT.
        plan.valid = true;
        return Ok(());
    }
    // An identified model is local to the data around x: it is the BRT's model too (there is
    // no model at x_int to linearise).
    let brt_model = match local {
        Some(l) => l.continuous,
        None => dynamics
            .linearize(x_int, u_prev)
            .map_err(PolicyError::Model)?,
    };
    plan.brt.prepare(&BrtRequest {
        settings: s,
        dt,
        model: brt_model,
        discrete: local.map(|l| l.discrete),
        input,
        center: x_int,
        radius,
        lo,
        hi,
        state: x,
        disturbance,
    })?;
    plan.valid = true;
    Ok(())
}

impl<D: Dynamics, const K: usize, B: Brt<D::State>> ZonoReach<D, K, B> {
    /// A policy driving `dynamics` to the ball (`goal_center`, `goal_radius`) with the BRT
    /// backend `brt` (made, with its buffers, by the caller).
    ///
    /// # Errors
    /// [`PolicyError::InvalidSetting`] naming the first bad setting (including a `brt` setting
    /// that is not the backend given).
    pub fn new(
        dynamics: D,
        settings: ZonoReachSettings,
        dt: f64,
        goal_center: D::State,
        goal_radius: f64,
        brt: B,
    ) -> Result<Self, PolicyError> {
        let s = &settings;
        let bad = |name, allowed| Err(PolicyError::InvalidSetting { name, allowed });
        if !(dt.is_finite() && dt > 0.0) {
            return bad("dt", "a finite time step > 0");
        }
        s.validate(K, D::State::DIM)?;
        if s.brt != B::BACKEND {
            return bad("brt", "the backend the policy is built with");
        }
        brt.check(s)?;
        if !goal_center.is_finite() {
            return bad("target", "a finite state");
        }
        if !(goal_radius.is_finite() && goal_radius > 0.0) {
            return bad("target_radius", "a finite radius > 0");
        }
        if s.target_metric == TargetMetric::TimeToGo
            && dynamics
                .time_to_go(goal_center, goal_center, goal_radius, f64::INFINITY)
                .is_none()
        {
            return bad(
                "target_metric",
                "\"distance\" for this system (it has no closed-form time to go; the Dubins car \
                 has)",
            );
        }
        Ok(Self {
            dynamics,
            chattering: settings.chattering_filter(),
            settings,
            dt,
            goal_center,
            goal_radius,
            path: None,
            plan: Plan::new(brt),
            since_replan: 0,
            adopted: false,
            steps: 0,
            last_u: 0.0,
            last_u_planned: false,
            replans: 0,
            growth: 0,
            growth_start: f64::INFINITY,
            last_distance: f64::INFINITY,
            identify: Identification {
                observed: TransitionWindow::new(),
                last_x: None,
                fit: None,
                stats: IdentifyStats::default(),
            },
        })
    }

    /// Forgets the last observed state, so that the next step records no transition: for a
    /// caller that knows the step since it was not one period under the last command (a lost
    /// state in a realtime run).
    pub fn forget_transition(&mut self) {
        self.identify.last_x = None;
    }

    /// What the identified model did so far (all zero with the Jacobian model).
    #[must_use]
    pub fn identify_stats(&self) -> IdentifyStats {
        self.identify.stats
    }

    /// The BRT backend (its last solve, for plots and dumps).
    #[must_use]
    pub fn brt(&self) -> &B {
        &self.plan.brt
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &ZonoReachSettings {
        &self.settings
    }

    /// The forward tube of the last replan (for plots; empty with `frt_model = "rollout"`,
    /// whose sets are not stored).
    #[must_use]
    pub fn tube(&self) -> &ForwardTube<D::State, K> {
        &self.plan.tube
    }

    /// The BRT box of the last replan.
    #[must_use]
    pub fn brt_box(&self) -> (D::State, D::State) {
        self.plan.brt_box()
    }

    /// The plan in force.
    #[must_use]
    pub fn plan(&self) -> &Plan<D::State, K, B> {
        &self.plan
    }

    /// A planner with this policy's model, settings and goal (for a planning thread).
    #[must_use]
    pub fn planner(&self) -> Planner<D, K>
    where
        D: Clone,
    {
        Planner {
            dynamics: self.dynamics.clone(),
            settings: self.settings,
            dt: self.dt,
            goal_center: self.goal_center,
            goal_radius: self.goal_radius,
            path: self.path,
        }
    }

    /// Control steps taken.
    #[must_use]
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The last command (the linearisation input of the next plan).
    #[must_use]
    pub fn last_command(&self) -> f64 {
        self.last_u
    }

    /// Makes the first plan now, from `x` (e.g. the known initial state, at start-up, so the
    /// first control step need not wait for a replan); the next [`ZonoReach::control`] reports
    /// `replanned`. Only before the first control step.
    ///
    /// # Errors
    /// [`PolicyError::NonFiniteState`], [`PolicyError::AlreadyStarted`] after the first step,
    /// or the replan's failure.
    pub fn plan_now(&mut self, x: D::State) -> Result<(), PolicyError> {
        if !x.is_finite() {
            return Err(PolicyError::NonFiniteState);
        }
        if self.steps > 0 {
            return Err(PolicyError::AlreadyStarted);
        }
        if self.settings.model == ModelSource::Identified {
            return Err(PolicyError::InvalidSetting {
                name: "model",
                allowed: "\"jacobian\" for a plan before the first step: an identified model \
                          needs observed transitions",
            });
        }
        self.replan(x)?;
        self.adopted = true;
        self.since_replan = 0;
        Ok(())
    }

    /// Puts `plan` in force (swapping: `plan` gets the one it replaces, to be reused) and counts
    /// it as a replan; the next [`ZonoReach::control`] reports `replanned`. The FRT fallback's
    /// input sequence is indexed from the plan's own step.
    pub fn adopt(&mut self, plan: &mut Plan<D::State, K, B>) {
        core::mem::swap(&mut self.plan, plan);
        self.since_replan =
            usize::try_from(self.steps.saturating_sub(self.plan.from_step)).unwrap_or(usize::MAX);
        self.adopted = true;
        self.after_replan();
    }

    /// Whether `x` lies in the goal ball (angles measured the short way round); a moving ball
    /// at the time of the next control step, `steps() * dt` ([`ZonoReach::reached_at`]).
    #[must_use]
    pub fn reached(&self, x: D::State) -> bool {
        self.reached_at(x, self.steps as f64 * self.dt)
    }

    /// Whether `x` lies in the goal ball at time `t` (s): the static ball, or the moving ball
    /// around the path's centre at `t`.
    #[must_use]
    pub fn reached_at(&self, x: D::State, t: f64) -> bool {
        let c = self.goal_center_at(t);
        (x - local_goal(&self.dynamics, c, x)).length() <= self.goal_radius
    }

    /// The target's centre at time `t` (s): the static centre, or the path's.
    #[must_use]
    pub fn goal_center_at(&self, t: f64) -> D::State {
        match &self.path {
            None => self.goal_center,
            Some(p) => p.center_at(t),
        }
    }

    /// Makes the target move on `path` (issue 19) before the first plan: the FRT compares FRS_j
    /// with the ball at `path.center_at(t + j dt)`, the BRT aims at the intercept point, and
    /// [`ZonoReach::reached_at`] tests the ball at the given time. The static centre given to
    /// [`ZonoReach::new`] is then unused.
    ///
    /// # Errors
    /// [`PolicyError::InvalidSetting`] for the robust variant (its intermediate target takes a
    /// static goal), or after the first plan ([`PolicyError::AlreadyStarted`]).
    pub fn with_target_path(mut self, path: TargetPath<D::State>) -> Result<Self, PolicyError> {
        if self.settings.robust {
            return Err(PolicyError::InvalidSetting {
                name: "robust",
                allowed: "false with a moving target (target_path): the robust intermediate \
                          target takes a static goal",
            });
        }
        if self.settings.frt_model == FrtModel::Rollout {
            return Err(PolicyError::InvalidSetting {
                name: "frt_model",
                allowed: "\"local\" with a moving target (target_path): the rollout tube \
                          takes a static goal",
            });
        }
        if self.replans > 0 || self.steps > 0 {
            return Err(PolicyError::AlreadyStarted);
        }
        self.path = Some(path);
        Ok(self)
    }

    /// The moving target's path, if any.
    #[must_use]
    pub fn target_path(&self) -> Option<&TargetPath<D::State>> {
        self.path.as_ref()
    }

    /// Replans done so far.
    #[must_use]
    pub fn replans(&self) -> usize {
        self.replans
    }

    /// Lines 2–10 of Algorithm 1 into the plan in force.
    fn replan(&mut self, x: D::State) -> Result<(), PolicyError> {
        replan(
            &self.dynamics,
            &self.settings,
            self.dt,
            Goal {
                center: self.goal_center,
                radius: self.goal_radius,
                path: self.path,
                t: self.steps as f64 * self.dt,
            },
            &mut self.plan,
            (x, self.last_u, self.steps),
            None,
        )?;
        self.plan.from_step = self.steps;
        self.plan.id = self.replans as u64 + 1;
        self.after_replan();
        Ok(())
    }

    /// Bookkeeping after a replan: the count and the progress watch.
    fn after_replan(&mut self) {
        self.replans += 1;
        // Progress watch: the FRT's closest approach to the target, or with the `time-to-go`
        // metric the intermediate target's estimated arrival time.
        let d = if self.plan.arrival_s.is_finite() {
            self.plan.arrival_s
        } else {
            self.plan.it.distance
        };
        if d > self.last_distance + 1e-12 {
            if self.growth == 0 {
                self.growth_start = self.last_distance;
            }
            self.growth += 1;
        } else {
            self.growth = 0;
        }
        self.last_distance = d;
    }

    /// Eq. (21) at `x` from the plan in force, `age` steps after the plan's state, with `u_prev`
    /// the last command: (raw command, V, B^T grad V, source).
    fn raw_command(
        &self,
        x: D::State,
        age: usize,
        u_prev: f64,
    ) -> Result<(f64, f64, f64, ControlSource), PolicyError> {
        let input = self.dynamics.input_box();
        let planned = |u_prev| {
            // The plan's inputs are per tube step, `stretch` periods each.
            self.plan
                .it
                .inputs
                .get(age / self.plan.stretch)
                .copied()
                .unwrap_or_else(|| {
                    input_after_plan(self.settings.target_metric, input).unwrap_or(u_prev)
                })
        };
        let plan_steers = match self.settings.approach {
            Approach::Brt => false,
            Approach::Plan => !self.plan.goal_in_frt,
            Approach::PlanOnly => true,
        };
        if plan_steers {
            return Ok((planned(u_prev), f64::NAN, f64::NAN, ControlSource::FrtPlan));
        }
        Ok(match self.plan.brt.query(x)? {
            // Following the plan, the BRT takes over where it holds the state (V <= 0).
            Some(q)
                if self.settings.approach == Approach::Plan
                    && self.settings.frt_model == FrtModel::Rollout
                    && q.membership == TubeMembership::NotInTube =>
            {
                (planned(u_prev), f64::NAN, f64::NAN, ControlSource::FrtPlan)
            }
            Some(q) => {
                let b = match &self.plan.local {
                    Some(l) => l.continuous.b,
                    None => self.dynamics.jacobians(x, u_prev).1,
                };
                let source = match q.membership {
                    TubeMembership::InTube => ControlSource::BrtInTube,
                    TubeMembership::NotInTube => ControlSource::BrtNotInTube,
                };
                // Eq. (21) with B at the current state (the paper's B^T grad V).
                (bang_bang(b, q.grad, input), q.value, b.dot(q.grad), source)
            }
            None => (planned(u_prev), f64::NAN, f64::NAN, ControlSource::FrtPlan),
        })
    }

    /// Steps since the state of the plan in force (the index of the FRT plan's input the next
    /// [`ZonoReach::control`] falls back on); with [`ZonoReach::last_command`], what
    /// [`ZonoReach::predict`] starts from.
    #[must_use]
    pub fn since_replan(&self) -> usize {
        self.since_replan
    }

    /// The state `steps` steps after `x` as the policy expects it: eq. (16) of the model
    /// linearised at `x` (exact ZOH), driven by the commands the plan in force gives along the
    /// way (eq. 21, no chattering filter); and the last of those commands. `u_prev` and `age`
    /// are [`ZonoReach::last_command`] and [`ZonoReach::since_replan`] as they were before the
    /// control step at `x` (so the prediction can run after that step, off the control path).
    /// What the planner schedule plans from, so that a plan adopted `steps` later starts where
    /// the state is.
    ///
    /// # Errors
    /// [`PolicyError`] from the linearisation, the discretisation or a query.
    pub fn predict(
        &self,
        x: D::State,
        u_prev: f64,
        age: usize,
        steps: usize,
    ) -> Result<(D::State, f64), PolicyError> {
        if !x.is_finite() {
            return Err(PolicyError::NonFiniteState);
        }
        let model = match &self.plan.local {
            Some(l) => l
                .fit
                .recentred(x, self.dynamics.angle_axes())
                .discrete(self.dt),
            None => {
                let lin = self
                    .dynamics
                    .linearize(x, u_prev)
                    .map_err(PolicyError::Model)?;
                discretize(&lin, self.dt).map_err(PolicyError::Discretize)?
            }
        };
        let (mut xp, mut u) = (x, u_prev);
        for i in 0..steps {
            u = self.raw_command(xp, age + i, u)?.0;
            xp = self.dynamics.wrap_state(model.step(xp, u));
        }
        if !xp.is_finite() {
            return Err(PolicyError::NonFiniteState);
        }
        Ok((xp, u))
    }

    /// One control step at state `x`: replans every n_c steps (the first call replans), then
    /// the command of eq. (21) from the BRT's gradient at `x` (Algorithm 1 as written: the
    /// `inline` replan schedule).
    ///
    /// # Errors
    /// [`PolicyError`] if the state is not finite or a replan fails.
    pub fn step(&mut self, x: D::State) -> Result<StepInfo<D::State>, PolicyError> {
        if !x.is_finite() {
            return Err(PolicyError::NonFiniteState);
        }
        if self.settings.model == ModelSource::Identified {
            return self.step_identified(x);
        }
        if self.since_replan == 0 {
            self.replan(x)?;
            self.adopted = true;
        }
        let info = self.control(x)?;
        self.since_replan %= self.settings.n_c;
        Ok(info)
    }

    /// [`ZonoReach::step`] with identified models (issue 19): the transition into `x` is
    /// observed; the start-up excitation until `startup_steps` transitions exist (and on until a
    /// first fit is trusted); at each replan the model is fitted to the window, or the previous
    /// trusted fit is kept. The model's equations are not used (unless `identify_prior =
    /// "jacobian"`).
    fn step_identified(&mut self, x: D::State) -> Result<StepInfo<D::State>, PolicyError> {
        let id = &mut self.identify;
        if let Some(prev) = id.last_x {
            // Both states are finite (checked at their steps) and so is the command.
            let _ = id.observed.push(prev, self.last_u, x);
        }
        id.last_x = Some(x);
        if self.since_replan == 0 {
            match self.identify(x)? {
                Some(local) => {
                    replan(
                        &self.dynamics,
                        &self.settings,
                        self.dt,
                        Goal {
                            center: self.goal_center,
                            radius: self.goal_radius,
                            path: self.path,
                            t: self.steps as f64 * self.dt,
                        },
                        &mut self.plan,
                        (x, self.last_u, self.steps),
                        Some(&local),
                    )?;
                    self.plan.from_step = self.steps;
                    self.plan.id = self.replans as u64 + 1;
                    self.after_replan();
                    self.adopted = true;
                }
                None => return Ok(self.excite(x)),
            }
        }
        let info = self.control(x)?;
        self.since_replan %= self.settings.n_c;
        Ok(info)
    }

    /// The model of a replan at `x` with identified models: `None` while the start-up
    /// excitation goes on.
    fn identify(&mut self, x: D::State) -> Result<Option<LocalModel<D::State>>, PolicyError> {
        let s = &self.settings;
        let angles = self.dynamics.angle_axes();
        let id = &mut self.identify;
        let with_prior = s.identify_prior == IdentifyPrior::Jacobian;
        if !with_prior && id.stats.excitation_steps < s.startup_steps {
            return Ok(None);
        }
        let prior = match s.identify_prior {
            IdentifyPrior::Jacobian => {
                let lin = self
                    .dynamics
                    .linearize(x, self.last_u)
                    .map_err(PolicyError::Model)?;
                Fit::from_discrete(
                    &discretize(&lin, self.dt).map_err(PolicyError::Discretize)?,
                    x,
                )
            }
            IdentifyPrior::None => id.fit.unwrap_or_else(|| Fit::persistence(x)),
        };
        let reg = s.regression();
        let fresh = match crate::identify::fit(&id.observed, x, angles, &reg, &prior) {
            Ok(f) if reg.output_error_iterations > 0 => {
                match crate::identify::refine_output_error(&id.observed, x, angles, &reg, &f) {
                    Ok(refined) => {
                        id.stats.refined += 1;
                        Ok(refined)
                    }
                    // Too short a chained run (the first fits): the equation-error fit.
                    Err(IdentifyError::NotEnoughData { .. }) => Ok(f),
                    // A refinement that fails (rank deficient without a ridge, or a simulated
                    // run that overflows): the equation-error fit, counted.
                    Err(_) => {
                        id.stats.refine_failures += 1;
                        Ok(f)
                    }
                }
            }
            other => other,
        };
        if let Ok(f) = &fresh {
            let st = &mut id.stats;
            st.excitation_min = st.excitation_min.min(f.excitation);
            st.excitation_max = st.excitation_max.max(f.excitation);
        }
        let local = |fit: Fit<D::State>, trusted: bool| {
            let discrete = fit.discrete(self.dt);
            crate::identify::continuous(&discrete)
                .ok()
                .map(|continuous| LocalModel {
                    fit,
                    discrete,
                    continuous,
                    trusted,
                })
        };
        let trusted = fresh
            .ok()
            .filter(|f| f.excitation >= s.identify_min_excitation)
            .and_then(|f| local(f, true));
        if let Some(m) = trusted {
            id.fit = Some(m.fit);
            id.stats.trusted += 1;
            return Ok(Some(m));
        }
        // The fallback: the previous trusted fit, moved to x (its continuous form exists: only
        // the offset changed).
        if let Some(m) = id.fit.and_then(|f| local(f.recentred(x, angles), false)) {
            id.stats.fallbacks += 1;
            return Ok(Some(m));
        }
        // No trusted fit yet: the Jacobian prior's own model when there is one (no start-up
        // excitation), else the excitation goes on.
        if with_prior && let Some(m) = local(prior, false) {
            id.stats.prior_models += 1;
            return Ok(Some(m));
        }
        id.stats.startup_extensions += 1;
        Ok(None)
    }

    /// One step of the start-up excitation at `x`: no plan, the Thue-Morse sequence's next
    /// command.
    fn excite(&mut self, x: D::State) -> StepInfo<D::State> {
        let st = &mut self.identify.stats;
        let u = self
            .dynamics
            .input_box()
            .from_coefficient(excitation(st.excitation_steps));
        st.excitation_steps += 1;
        self.last_u = u;
        self.last_u_planned = false;
        self.steps += 1;
        StepInfo {
            u,
            replanned: false,
            x_int: x,
            value: f64::NAN,
            switching: f64::NAN,
            source: ControlSource::Excitation,
            frs_step: 0,
            frt_distance: f64::NAN,
            unreachable: None,
        }
    }

    /// Lines 12-13 only: the command of eq. (21) at `x` from the plan in force, without any
    /// replan (a plan comes from [`ZonoReach::adopt`]). `replanned` is set on the first step
    /// after a plan was put in force.
    ///
    /// # Errors
    /// [`PolicyError::NonFiniteState`], [`PolicyError::NoPlan`] before the first plan, or the
    /// backend's query failure.
    pub fn control(&mut self, x: D::State) -> Result<StepInfo<D::State>, PolicyError> {
        if !x.is_finite() {
            return Err(PolicyError::NonFiniteState);
        }
        if !self.plan.valid {
            return Err(PolicyError::NoPlan);
        }
        let replanned = core::mem::take(&mut self.adopted);
        let (raw, value, switching, source) =
            self.raw_command(x, self.since_replan, self.last_u)?;
        let plan = &self.plan;
        let u = match self.chattering {
            Chattering::Off => raw,
            Chattering::LowPass { alpha } => self.last_u + alpha * (raw - self.last_u),
            Chattering::Hysteresis { band } => {
                // Only a planned command is held: the start-up excitation's last symbol is
                // not a decision (it would steer whichever way the sequence ended).
                if self.last_u_planned && switching.is_finite() && switching.abs() < band {
                    self.last_u
                } else {
                    raw
                }
            }
        };
        self.last_u = u;
        self.last_u_planned = true;
        self.steps += 1;
        self.since_replan = self.since_replan.saturating_add(1);
        let unreachable =
            (self.growth >= self.settings.unreachable_patience).then_some(Unreachable {
                replans: self.replans,
                first_distance: self.growth_start,
                last_distance: self.last_distance,
                by_time_to_go: self.settings.target_metric == TargetMetric::TimeToGo,
            });
        Ok(StepInfo {
            u,
            replanned,
            x_int: plan.x_int,
            value,
            switching,
            source,
            frs_step: plan.it.step,
            frt_distance: plan.it.distance,
            unreachable,
        })
    }
}

#[cfg(test)]
mod tests;
