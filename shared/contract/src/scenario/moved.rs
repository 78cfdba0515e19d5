//! The keys of the flat `[zonoreach]` table that moved into its sections: a file or an override
//! that still uses one is refused with a message naming the new key.

/// Each flat key and the key it moved to (below `zonoreach`).
pub const MOVED: [(&str, &str); 37] = [
    ("plan", "plan.preset"),
    ("frt_model", "plan.frt_model"),
    ("frt_stretch", "plan.frt_stretch"),
    ("approach", "plan.approach"),
    ("target_metric", "plan.target_metric"),
    ("target_set", "plan.target_set"),
    ("brt", "brt.backend"),
    ("intermediate_radius", "brt.intermediate_radius"),
    ("exact_intermediate_radius", "brt.exact_intermediate_radius"),
    ("box_margin", "brt.box_margin"),
    ("min_box_extent", "brt.min_box_extent"),
    ("brt_horizon_factor", "brt.horizon_factor"),
    ("brt_early_stop", "brt.early_stop"),
    ("scheme", "brt.scheme"),
    ("integrator", "brt.integrator"),
    ("cfl", "brt.cfl"),
    ("precision", "brt.precision"),
    ("replan", "schedule.replan"),
    ("plan_delay", "schedule.plan_delay"),
    ("plan_from", "schedule.plan_from"),
    ("chattering", "chattering.mode"),
    ("low_pass_alpha", "chattering.low_pass_alpha"),
    ("hysteresis_band", "chattering.hysteresis_band"),
    ("robust", "robust.enabled"),
    ("disturbance_lo", "robust.disturbance_lo"),
    ("disturbance_hi", "robust.disturbance_hi"),
    ("identify_window", "identify.window"),
    ("identify_forgetting", "identify.forgetting"),
    ("identify_prior", "identify.prior"),
    ("identify_prior_weight", "identify.prior_weight"),
    ("identify_min_excitation", "identify.min_excitation"),
    ("identify_noise", "identify.noise"),
    ("identify_noise_weight", "identify.noise_weight"),
    ("identify_output_error", "identify.output_error"),
    ("identify_output_error_ridge", "identify.output_error_ridge"),
    ("identify_state_after", "identify.state_after"),
    ("startup_steps", "identify.startup_steps"),
];

/// The new key of a flat key below `zonoreach` that moved, if `key` is one. A key that is now
/// a section (`plan`, `brt`, `chattering`, `robust`) moved only when it is given a value, not a
/// table (`is_table`).
#[must_use]
pub fn moved_to(key: &str, is_table: bool) -> Option<&'static str> {
    if is_table {
        return None;
    }
    MOVED
        .iter()
        .find(|(old, _)| *old == key)
        .map(|(_, new)| *new)
}
