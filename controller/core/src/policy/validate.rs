//! The one check of the settings ([`ZonoReachSettings::validate`]): every limit of the
//! settings' table, then the rules that join settings or depend on the state's dimension and
//! the build; the first bad setting, by its key in the `[zonoreach]` table.

use super::limits::MAX_LENGTH;
use super::{
    Approach, BrtBackend, FrtModel, ModelSource, PolicyError, ReplanSchedule, TargetMetric,
    ZonoReachSettings,
};

/// The error for the setting `name`: what is `allowed` ([`PolicyError::InvalidSetting`]).
fn bad(name: &'static str, allowed: &'static str) -> Result<(), PolicyError> {
    Err(PolicyError::InvalidSetting { name, allowed })
}

impl ZonoReachSettings {
    /// The one check of the settings, for a policy with FRT capacity `capacity` steps on a state
    /// of dimension `dim`: every limit of [`Self::SECTIONS`], then the rules joining settings.
    ///
    /// # Errors
    /// [`PolicyError::OutOfRange`] with the setting's key and its limit, or
    /// [`PolicyError::InvalidSetting`] with the key and what is allowed.
    pub fn validate(&self, capacity: usize, dim: usize) -> Result<(), PolicyError> {
        self.check_limits()?;
        if self.k > capacity {
            return bad("k", "between 1 and the compiled FRT capacity");
        }
        self.validate_plan()?;
        self.validate_disturbance(dim)?;
        if self.model == ModelSource::Identified {
            self.validate_identified(dim)?;
        }
        self.validate_backend(capacity, dim)
    }

    /// How a replan makes its tube and steers (`plan.*`) against the model and the robust
    /// variant, and the planner schedule's `schedule.plan_delay`.
    fn validate_plan(&self) -> Result<(), PolicyError> {
        let p = &self.plan;
        let identified = self.model == ModelSource::Identified;
        if p.frt_stretch > 1 && self.robust.enabled {
            return bad(
                "plan.frt_stretch",
                "1 with robust.enabled = true (the disturbance tube is made at the plant's period)",
            );
        }
        if p.frt_stretch > 1 && identified {
            return bad(
                "plan.frt_stretch",
                "1 with model = \"identified\" (an identified model is discrete at the plant's \
                 period)",
            );
        }
        if p.frt_model == FrtModel::Rollout && (self.robust.enabled || identified) {
            return bad(
                "plan.frt_model",
                "\"local\" with robust.enabled = true or model = \"identified\" (the rollout \
                 tube linearises the Jacobian model along its nominal)",
            );
        }
        if p.approach == Approach::PlanOnly && p.frt_model != FrtModel::Rollout {
            return bad(
                "plan.approach",
                "\"brt\" or \"plan\" unless plan.frt_model = \"rollout\" (\"plan-only\" aims at \
                 the rollout tube's first set within the target)",
            );
        }
        if p.target_metric == TargetMetric::TimeToGo && p.frt_model != FrtModel::Rollout {
            return bad(
                "plan.target_metric",
                "\"distance\" unless plan.frt_model = \"rollout\" (the time to go ranks the \
                 rollout tube's points)",
            );
        }
        let s = &self.schedule;
        if s.replan == ReplanSchedule::Planner && s.plan_delay > self.n_c.min(self.k) {
            return bad(
                "schedule.plan_delay",
                "between 1 and n_c (one plan in flight) and at most the FRT horizon k, with \
                 schedule.replan = \"planner\"",
            );
        }
        Ok(())
    }

    /// The robust variant's disturbance box.
    fn validate_disturbance(&self, dim: usize) -> Result<(), PolicyError> {
        let r = &self.robust;
        let (lo, hi) = (r.disturbance_lo.as_slice(), r.disturbance_hi.as_slice());
        if !r.enabled {
            if !(lo.is_empty() && hi.is_empty()) {
                return bad(
                    "robust.enabled",
                    "true when robust.disturbance_lo / disturbance_hi are given (or leave \
                     them [])",
                );
            }
            return Ok(());
        }
        if lo.len() != dim {
            return bad(
                "robust.disturbance_lo",
                "one entry per state component, with robust.enabled = true",
            );
        }
        if hi.len() != dim {
            return bad(
                "robust.disturbance_hi",
                "one entry per state component, with robust.enabled = true",
            );
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite() && x.abs() <= MAX_LENGTH);
        if !finite(lo) {
            return bad(
                "robust.disturbance_lo",
                "finite entries of magnitude at most 1e6",
            );
        }
        if !finite(hi) {
            return bad(
                "robust.disturbance_hi",
                "finite entries of magnitude at most 1e6",
            );
        }
        if lo.iter().zip(hi).any(|(a, b)| a > b) {
            return bad(
                "robust.disturbance_lo",
                "a box: every entry at most disturbance_hi's (the disturbance set is not a \
                 valid box)",
            );
        }
        Ok(())
    }

    /// With `model = "identified"`: the rules of `[zonoreach.identify]` that depend on the
    /// state's dimension, and the schedule.
    fn validate_identified(&self, dim: usize) -> Result<(), PolicyError> {
        let i = &self.identify;
        let need = dim + 2;
        if i.window < need {
            return bad(
                "identify.window",
                "at least n + 2 transitions (the regression's unknowns per state component: \
                 n state columns, the input and the offset) and at most 64",
            );
        }
        let noise = i.noise.as_slice();
        if !(noise.is_empty() || noise.len() == dim) {
            return bad(
                "identify.noise",
                "one standard deviation per state component (or [] for noise-free \
                 measurements)",
            );
        }
        if !noise.iter().all(|&sd| (0.0..=MAX_LENGTH).contains(&sd)) {
            return bad(
                "identify.noise",
                "finite standard deviations in [0, 1e6] (a noise level cannot be negative)",
            );
        }
        if i.startup_steps < need {
            return bad(
                "identify.startup_steps",
                "at least n + 2 steps (the first fit needs n + 2 transitions) and at most \
                 100000",
            );
        }
        if self.schedule.replan == ReplanSchedule::Planner {
            return bad(
                "model",
                "\"jacobian\" with schedule.replan = \"planner\": identified models are made on \
                 the control path (schedule.replan = \"inline\")",
            );
        }
        Ok(())
    }

    /// The BRT backend against the state's dimension and the FRT capacity.
    fn validate_backend(&self, capacity: usize, dim: usize) -> Result<(), PolicyError> {
        if self.brt.backend == BrtBackend::Grid && dim > 3 {
            return bad(
                "brt.backend",
                "\"exact\" (--brt exact) for a state of more than 3 dimensions: the grid \
                 backend supports 2 and 3",
            );
        }
        if self.brt.backend == BrtBackend::Exact && self.exact_steps(capacity).is_none() {
            return bad(
                "brt.horizon_factor",
                "round(brt.horizon_factor * k) between 1 and the compiled FRT capacity \
                 (exact backend)",
            );
        }
        Ok(())
    }
}
