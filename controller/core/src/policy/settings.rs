//! The policy's settings ([`ZonoReachSettings`], the `[zonoreach]` table): the top-level keys,
//! the sections ([`super::sections`]), the table of every key ([`ZonoReachSettings::SECTIONS`])
//! and the views of them the policy's parts take.

#[cfg(doc)]
use super::ZonoReach;
use super::limits::{Limit, Section, Setting};
use super::{
    Approach, BrtSettings, Chattering, ChatteringMode, ChatteringSettings, FrtModel,
    IdentifySettings, ModelSource, PlanSettings, PolicyError, RobustSettings, ScheduleSettings,
    TargetMetric,
};
use crate::Vector;
use crate::hj::SolverSettings;
use crate::identify::Regression;
#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;

/// The settings of the ZonoReach policy: the `[zonoreach]` table of a scenario file, key for
/// key (with the `serde` feature it deserialises from it), its sections nested by concern. The
/// paper fixes k and n_c (Table 1; dt is the plant's period, given to [`ZonoReach::new`]); the
/// rest are our choices, each declared once with its default and limit ([`Self::SECTIONS`]).
/// [`ZonoReachSettings::validate`] is the one check.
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
    /// The replan's local model: `"jacobian"` (the paper) or `"identified"` (estimated from the
    /// observed transitions, [`crate::identify`], settings in [`Self::identify`]).
    #[cfg_attr(feature = "serde", serde(default))]
    pub model: ModelSource,
    /// Give up (status `gave_up`) after this many consecutive replans in which the FRT's
    /// closest approach to the target grew.
    #[cfg_attr(feature = "serde", serde(default = "default_patience"))]
    pub unreachable_patience: usize,
    /// `[zonoreach.plan]`: the forward tube and the intermediate target.
    #[cfg_attr(feature = "serde", serde(default))]
    pub plan: PlanSettings,
    /// `[zonoreach.brt]`: the backward reachable tube.
    #[cfg_attr(feature = "serde", serde(default))]
    pub brt: BrtSettings,
    /// `[zonoreach.schedule]`: inline replans or a planner thread.
    #[cfg_attr(feature = "serde", serde(default))]
    pub schedule: ScheduleSettings,
    /// `[zonoreach.chattering]`: the chattering filter.
    #[cfg_attr(feature = "serde", serde(default))]
    pub chattering: ChatteringSettings,
    /// `[zonoreach.robust]`: the robust variant.
    #[cfg_attr(feature = "serde", serde(default))]
    pub robust: RobustSettings,
    /// `[zonoreach.identify]`: the identified model.
    #[cfg_attr(feature = "serde", serde(default))]
    pub identify: IdentifySettings,
}

/// The default of [`ZonoReachSettings::unreachable_patience`].
pub const DEFAULT_PATIENCE: usize = 10;

#[cfg(feature = "serde")]
const fn default_patience() -> usize {
    DEFAULT_PATIENCE
}

/// The top-level keys of the `[zonoreach]` table.
const TOP: Section = Section {
    key: "",
    doc: " The horizons, the local model and the progress watch.\n",
    settings: &[
        Setting {
            key: "k",
            doc: " FRT horizon k (steps; Table 1).\n",
            limit: Limit::count(1, usize::MAX),
            also: "at most the compiled FRT capacity",
        },
        Setting {
            key: "n_c",
            doc: " Control horizon n_c (steps between replans; Table 1).\n",
            limit: Limit::count(1, usize::MAX),
            also: "",
        },
        Setting {
            key: "model",
            doc: " The replan's local model: `jacobian` (the paper) or `identified` (estimated \
                  from the observed transitions, `[zonoreach.identify]`).\n",
            limit: Limit::Any,
            also: "\"jacobian\" with schedule.replan = \"planner\"",
        },
        Setting {
            key: "unreachable_patience",
            doc: " Give up (status `gave_up`) after this many consecutive replans in which the \
                  FRT's closest approach to the target grew.\n",
            limit: Limit::count(1, usize::MAX),
            also: "",
        },
    ],
};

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
    /// Every key of the `[zonoreach]` table, section by section, with its documentation and
    /// limit: the one table the validation, its messages and the settings reference read.
    pub const SECTIONS: [Section; 7] = [
        TOP,
        PlanSettings::SECTION,
        BrtSettings::SECTION,
        ScheduleSettings::SECTION,
        ChatteringSettings::SECTION,
        RobustSettings::SECTION,
        IdentifySettings::SECTION,
    ];

    /// Table 1's k and n_c with every other setting at its default, and one plan in flight
    /// over the whole control horizon (`schedule.plan_delay = n_c`) when a planner thread is
    /// chosen.
    #[must_use]
    pub fn paper(k: usize, n_c: usize) -> Self {
        Self {
            k,
            n_c,
            model: ModelSource::Jacobian,
            unreachable_patience: DEFAULT_PATIENCE,
            plan: PlanSettings::default(),
            brt: BrtSettings::default(),
            schedule: ScheduleSettings {
                plan_delay: n_c,
                ..ScheduleSettings::default()
            },
            chattering: ChatteringSettings::default(),
            robust: RobustSettings::default(),
            identify: IdentifySettings::default(),
        }
    }

    /// The keys `zonoreach.plan.preset` stands for, which [`Self::with_paper_plan`] and
    /// [`Self::with_adaptive_plan`] set: how a replan makes its tube and steers.
    pub const PLAN_KEYS: [&'static str; 4] = [
        "plan.frt_model",
        "plan.frt_stretch",
        "plan.approach",
        "plan.target_metric",
    ];

    /// These settings with Algorithm 1's plan: the tube of the model linearised at the state
    /// (`plan.frt_model = "local"`, `plan.frt_stretch = 1`), eq. (21) from the BRT
    /// (`plan.approach = "brt"`), the intermediate target by distance (eq. 19).
    #[must_use]
    pub fn with_paper_plan(self) -> Self {
        let d = PlanSettings::default();
        let plan = PlanSettings {
            frt_model: d.frt_model,
            frt_stretch: d.frt_stretch,
            approach: d.approach,
            target_metric: d.target_metric,
            ..self.plan
        };
        Self { plan, ..self }
    }

    /// These settings with the adaptive plan: the rollout tube stretched up to 16 periods per
    /// step, followed into the target (`plan.approach = "plan-only"`), or with `time_to_go` (the
    /// model has a closed-form time to go) ranked by it and handed to the BRT once the target
    /// is in the tube (`plan.approach = "plan"`).
    #[must_use]
    pub fn with_adaptive_plan(self, time_to_go: bool) -> Self {
        let plan = PlanSettings {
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
            ..self.plan
        };
        Self { plan, ..self }
    }

    /// Whether the adaptive plan applies: a Jacobian model and not `robust.enabled` (the rollout
    /// tube linearises the model's equations along its nominal; a static target is the caller's to
    /// check).
    #[must_use]
    pub fn adaptive_plan_applies(&self) -> bool {
        self.model == ModelSource::Jacobian && !self.robust.enabled
    }

    /// The identified model's regression settings.
    #[must_use]
    pub fn regression(&self) -> Regression {
        let i = &self.identify;
        Regression {
            window: i.window,
            forgetting: i.forgetting,
            prior_weight: i.prior_weight,
            noise_sd: i.noise.padded(),
            noise_weight: i.noise_weight,
            output_error_iterations: i.output_error,
            output_error_ridge: i.output_error_ridge,
            hold_state_below: i.state_after,
        }
    }

    /// The robust variant's disturbance box (lo, hi) on the state derivative, when enabled.
    #[must_use]
    pub fn disturbance<V: Vector>(&self) -> Option<(V, V)> {
        let r = &self.robust;
        r.enabled
            .then(|| (r.disturbance_lo.vector(), r.disturbance_hi.vector()))
    }

    /// The grid solver's numerical settings.
    #[must_use]
    pub fn solver(&self) -> SolverSettings {
        SolverSettings {
            scheme: self.brt.scheme,
            integrator: self.brt.integrator,
            cfl: self.brt.cfl,
        }
    }

    /// The chattering filter the policy applies.
    #[must_use]
    pub fn chattering_filter(&self) -> Chattering {
        let c = &self.chattering;
        match c.mode {
            ChatteringMode::Off => Chattering::Off,
            ChatteringMode::LowPass => Chattering::LowPass {
                alpha: c.low_pass_alpha,
            },
            ChatteringMode::Hysteresis => Chattering::Hysteresis {
                band: c.hysteresis_band,
            },
        }
    }

    /// The exact backend's horizon round(brt.horizon_factor k) in steps, if it is a step count
    /// in 1..=`capacity`.
    #[must_use]
    pub fn exact_steps(&self, capacity: usize) -> Option<usize> {
        let steps = (self.brt.horizon_factor * self.k as f64).round();
        (steps >= 1.0 && steps <= capacity as f64).then_some(steps as usize)
    }

    /// Every limit of the table ([`Self::SECTIONS`]), in order.
    ///
    /// # Errors
    /// [`PolicyError::OutOfRange`] for the first setting outside its limit.
    #[allow(clippy::cast_precision_loss)]
    pub(super) fn check_limits(&self) -> Result<(), PolicyError> {
        // The top-level keys' values in TOP's order (the model is a choice: no limit).
        let values = [
            self.k as f64,
            self.n_c as f64,
            f64::NAN,
            self.unreachable_patience as f64,
        ];
        for (setting, value) in TOP.settings.iter().zip(values) {
            if setting.limit != Limit::Any {
                super::limits::check(setting.key, setting.limit, value)?;
            }
        }
        self.plan.check_limits()?;
        self.brt.check_limits()?;
        self.schedule.check_limits()?;
        self.chattering.check_limits()?;
        self.robust.check_limits()?;
        self.identify.check_limits()
    }
}
