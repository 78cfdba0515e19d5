//! The policy's settings ([`ZonoReachSettings`], the `[zonoreach]` table), their presets and
//! the views of them the policy's parts take.

#[cfg(doc)]
use super::ZonoReach;
use super::{
    Approach, BrtBackend, Chattering, ChatteringMode, FrtModel, IdentifyPrior, ModelSource,
    PlanFrom, ReplanSchedule, TargetMetric, TargetSet,
};
#[cfg(doc)]
use crate::Dynamics;
use crate::Vector;
use crate::hj::{Precision, SolverSettings, TimeIntegrator, UpwindScheme};
use crate::identify::Regression;
#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;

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
    /// faster plans; book, "Single precision") or `"f64"` (grid backend): its arrays and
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
}
