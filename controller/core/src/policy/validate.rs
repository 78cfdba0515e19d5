//! The limits of the settings and their one check ([`ZonoReachSettings::validate`]): the
//! first bad setting, by its name in the `[zonoreach]` table.

use super::{
    Approach, BrtBackend, FrtModel, ModelSource, PolicyError, ReplanSchedule, TargetMetric,
    ZonoReachSettings,
};
use crate::identify::MAX_WINDOW;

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
/// typed error before any solve work (book, "Limits of the settings").
pub const MAX_BRT_HORIZON_FACTOR: f64 = 10.0;

/// The largest `frt_stretch`: the FRT's step is at most 64 plant periods.
pub const MAX_FRT_STRETCH: usize = 64;

/// The smallest CFL number: below it a solve takes more than 15 times the steps of the default
/// 0.75 for no accuracy the scheme can use.
pub const MIN_CFL: f64 = 0.05;

/// The error for the setting `name`: what is `allowed` ([`PolicyError::InvalidSetting`]).
fn bad(name: &'static str, allowed: &'static str) -> Result<(), PolicyError> {
    Err(PolicyError::InvalidSetting { name, allowed })
}

impl ZonoReachSettings {
    /// The one check of the settings, for a policy with FRT capacity `capacity` steps on a state
    /// of dimension `dim`: the first bad setting, by its name in the `[zonoreach]` table.
    ///
    /// # Errors
    /// [`PolicyError::InvalidSetting`] with the setting's name and what is allowed.
    pub fn validate(&self, capacity: usize, dim: usize) -> Result<(), PolicyError> {
        self.validate_numbers(capacity)?;
        self.validate_plan()?;
        self.validate_disturbance(dim)?;
        if self.model == ModelSource::Identified {
            self.validate_identified(dim)?;
        }
        self.validate_backend(capacity, dim)
    }

    /// [`Self::validate`]'s first part: the horizons, the radii and the box, the grid's CFL
    /// number, the chattering filters and the progress watch.
    fn validate_numbers(&self, capacity: usize) -> Result<(), PolicyError> {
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
        Ok(())
    }

    /// [`Self::validate`]'s second part: how a replan makes its tube and steers (`frt_stretch`,
    /// `frt_model`, `approach`, `target_metric`) and the planner schedule's `plan_delay`.
    fn validate_plan(&self) -> Result<(), PolicyError> {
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
        Ok(())
    }

    /// [`Self::validate`]'s third part: the robust variant's disturbance box.
    fn validate_disturbance(&self, dim: usize) -> Result<(), PolicyError> {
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
        Ok(())
    }

    /// [`Self::validate`]'s fourth part, with `model = "identified"`: the regression, the
    /// start-up and the schedule.
    fn validate_identified(&self, dim: usize) -> Result<(), PolicyError> {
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
        Ok(())
    }

    /// [`Self::validate`]'s last part: the BRT backend against the state's dimension and the
    /// FRT capacity.
    fn validate_backend(&self, capacity: usize, dim: usize) -> Result<(), PolicyError> {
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
