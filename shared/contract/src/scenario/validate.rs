//! The validation: [`ScenarioConfig::validate`] and the limits it applies.

use zonoreach_core::policy::PolicyError;

use super::Parameter;
use super::config::err;
use super::{ConfigError, ScenarioConfig, TargetPathConfig, TargetPathKind};

/// Realtime pacing with a silence timeout not longer than dt: a state comes every dt, so the wait
/// for one would time out. Raise `--timeout-ms` or lower dt.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "dt = {dt:?} s is not shorter than --timeout-ms {timeout_ms}: in realtime a state comes every \
     dt, so the wait for one would time out; raise --timeout-ms or lower dt"
)]
pub struct TimeoutTooShort {
    /// The scenario's dt (s).
    pub dt: f64,
    /// The `--timeout-ms` given.
    pub timeout_ms: u64,
}

impl ScenarioConfig {
    /// Checks every field; the first problem is returned with the field's name.
    ///
    /// # Errors
    /// A [`ConfigError`] naming the field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let n = self.system.dim();
        self.check_state_vector("x0", &self.x0)?;
        self.check_state_vector("target", &self.target)?;
        self.validate_target_path()?;
        self.validate_run()?;
        self.validate_model()?;
        self.validate_plant(n)?;
        self.validate_policy(n)
    }

    /// `x0` or `target`: one finite entry per state component, each within [`MAX_STATE_ABS`].
    fn check_state_vector(&self, name: &str, v: &[f64]) -> Result<(), ConfigError> {
        let n = self.system.dim();
        if v.len() != n {
            return Err(err(
                name,
                format!(
                    "has {} entries; the {} state has {n}",
                    v.len(),
                    self.system.name()
                ),
            ));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(err(name, "must be finite"));
        }
        if let Some(x) = v.iter().find(|x| x.abs() > MAX_STATE_ABS) {
            return Err(err(
                name,
                format!("entry {x:e} is larger than {MAX_STATE_ABS:e} in magnitude"),
            ));
        }
        Ok(())
    }

    /// The target radius, the sampling period, the time limit and the sizes derived from them.
    fn validate_run(&self) -> Result<(), ConfigError> {
        positive("target_radius", self.target_radius)?;
        if self.target_radius > MAX_STATE_ABS {
            return Err(err(
                "target_radius",
                format!("{:e} is larger than {MAX_STATE_ABS:e}", self.target_radius),
            ));
        }
        positive("dt", self.dt)?;
        positive("time_limit", self.time_limit)?;
        // Sizes derived from settings are bounded: the run's logs are allocated up front.
        if self.dt > MAX_DT {
            return Err(err(
                "dt",
                format!(
                    "{:e} s is longer than the longest sampling period, {MAX_DT:?} s",
                    self.dt
                ),
            ));
        }
        let steps = self.time_limit / self.dt;
        if steps > MAX_RUN_STEPS as f64 {
            return Err(err(
                "time_limit",
                format!(
                    "time_limit / dt = {:?} / {:?} = {steps:.3e} steps; a run has at most \
                 {MAX_RUN_STEPS} (raise dt or lower time_limit)",
                    self.time_limit, self.dt
                ),
            ));
        }
        if self.zonoreach.n_c > self.zonoreach.k {
            return Err(err(
                "zonoreach.n_c",
                format!(
                    "{} is longer than the FRT horizon zonoreach.k = {}: a plan would be used \
                 past the tube it was made from",
                    self.zonoreach.n_c, self.zonoreach.k
                ),
            ));
        }
        Ok(())
    }

    /// `[model]`: the parameters' bounds, and dt and the FRT horizon against the model's
    /// fastest rate.
    fn validate_model(&self) -> Result<(), ConfigError> {
        positive("model.u_max", self.model.u_max)?;
        let m = &self.model;
        for (name, v) in [
            ("model.u_max", m.u_max),
            ("model.mass", m.mass),
            ("model.length", m.length),
            ("model.damping", m.damping),
            ("model.gravity", m.gravity),
            ("model.speed", m.speed),
        ] {
            if v.abs() > MAX_PARAMETER {
                return Err(err(
                    name,
                    format!("{v:e} is larger than {MAX_PARAMETER:e} in magnitude"),
                ));
            }
        }
        let rate = self
            .model()
            .map_err(|e| err("model", e.to_string()))?
            .fastest_rate();
        let system = self.system.name();
        if rate * self.dt > MAX_RATE_DT {
            return Err(err(
                "dt",
                format!(
                    "{:?} s is too long for this {system}: its fastest rate (from its [model] \
                 parameters) is {rate:.4e} 1/s, and dt times it must be at most \
                 {MAX_RATE_DT:?} (the plant integrates one RK4 step per dt); use dt <= \
                 {:.3e} s",
                    self.dt,
                    MAX_RATE_DT / rate
                ),
            ));
        }
        let growth = rate * self.zonoreach.k as f64 * self.dt;
        if growth > MAX_RATE_HORIZON {
            return Err(err(
                "zonoreach.k",
                format!(
                    "{} steps of dt = {:?} s are too long a look-ahead for this {system}: its \
                 fastest rate is {rate:.4e} 1/s, and the FRT horizon k dt times it is \
                 {growth:.3e}, more than {MAX_RATE_HORIZON:?} (the tube, the BRT box and the \
                 values on it would grow by e^{growth:.0}); use k <= {:.0}",
                    self.zonoreach.k,
                    self.dt,
                    (MAX_RATE_HORIZON / (rate * self.dt)).floor()
                ),
            ));
        }
        Ok(())
    }

    /// `[plant]`: its own validation, mismatch factors only of parameters the system has, and
    /// the scaled plant's fastest rate against dt.
    fn validate_plant(&self, n: usize) -> Result<(), ConfigError> {
        self.plant
            .validate(n)
            .map_err(|(field, message)| err(&field, message))?;
        // A mismatch factor of a parameter this system does not have would do nothing.
        let f = &self.plant.mismatch;
        let has: Vec<&str> = self
            .system
            .spec()
            .parameters
            .iter()
            .filter(|p| **p != Parameter::Gravity)
            .map(|p| p.name())
            .collect();
        for (name, v) in [
            ("mass", f.mass),
            ("length", f.length),
            ("damping", f.damping),
            ("speed", f.speed),
        ] {
            if v != 1.0 && !has.contains(&name) {
                return Err(err(
                    &format!("plant.mismatch.{name}"),
                    format!(
                        "the {} has no {name}; its mismatch factors are {}gain",
                        self.system.name(),
                        has.iter().map(|h| format!("{h}, ")).collect::<String>()
                    ),
                ));
            }
        }
        if !self.plant.mismatch.is_nominal() {
            let rate = self
                .plant_model()
                .map_err(|e| err("plant.mismatch", e.to_string()))?
                .fastest_rate();
            if rate * self.dt > MAX_RATE_DT {
                return Err(err(
                    "plant.mismatch",
                    format!(
                        "the scaled plant's fastest rate is {rate:.4e} 1/s, and dt = {:?} s times \
                     it is more than {MAX_RATE_DT:?} (one RK4 step per dt is unstable); scale \
                     the parameters less or lower dt",
                        self.dt
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `[zonoreach]`: the core's validation, its errors named by their field.
    fn validate_policy(&self, n: usize) -> Result<(), ConfigError> {
        if let Err(e) = self.zonoreach.validate(MAX_FRT_STEPS, n) {
            return Err(match e {
                PolicyError::InvalidSetting { name, allowed } => {
                    let capacity = if matches!(name, "k" | "brt.horizon_factor") {
                        format!(" (the compiled FRT capacity is {MAX_FRT_STEPS} steps)")
                    } else {
                        String::new()
                    };
                    err(
                        &format!("zonoreach.{name}"),
                        format!("must be {allowed}{capacity}"),
                    )
                }
                PolicyError::OutOfRange { name, limit, value } => err(
                    &format!("zonoreach.{name}"),
                    format!("{} is outside its limit: use {limit}", limit.given(value)),
                ),
                other => err("zonoreach", other.to_string()),
            });
        }
        Ok(())
    }

    fn validate_target_path(&self) -> Result<(), ConfigError> {
        let Some(p) = &self.target_path else {
            return Ok(());
        };
        match p.kind {
            TargetPathKind::ConstantVelocity => self.validate_constant_velocity(p)?,
            TargetPathKind::Waypoints => self.validate_waypoints(p)?,
        }
        if self.zonoreach.robust.enabled {
            return Err(err(
                "target_path",
                "the robust variant (zonoreach.robust.enabled = true) takes a static target; remove \
                 [target_path] or set zonoreach.robust.enabled = false",
            ));
        }
        if self.plant.disturbance.on != crate::uncertainty::DisturbanceOn::None
            && self.plant.disturbance.pattern != crate::uncertainty::DisturbancePattern::Uniform
        {
            return Err(err(
                "target_path",
                "plant.disturbance.pattern aims at a static target; with a moving target use \
                 pattern = \"uniform\"",
            ));
        }
        Ok(())
    }

    /// `target_path.kind = "constant-velocity"`: a velocity and no waypoints, the centre within
    /// [`MAX_STATE_ABS`] over the whole run.
    fn validate_constant_velocity(&self, p: &TargetPathConfig) -> Result<(), ConfigError> {
        let n = self.system.dim();
        unused_key("target_path.times", p.times.is_empty(), p.kind)?;
        unused_key("target_path.points", p.points.is_empty(), p.kind)?;
        self.check_path_entries("target_path.velocity", &p.velocity, n)?;
        // The centre stays within the state bound over the whole run.
        if let Some(far) = self.target_at(self.time_limit)
            && far.iter().any(|x| x.abs() > MAX_STATE_ABS)
        {
            return Err(err(
                "target_path.velocity",
                format!(
                    "takes the centre beyond {MAX_STATE_ABS:e} in magnitude by \
                     time_limit = {:?} s",
                    self.time_limit
                ),
            ));
        }
        Ok(())
    }

    /// `target_path.kind = "waypoints"`: increasing times from at or before 0, one point of n
    /// entries per time, `target` the centre at t = 0, and no velocity.
    fn validate_waypoints(&self, p: &TargetPathConfig) -> Result<(), ConfigError> {
        use zonoreach_core::target::MAX_WAYPOINTS;
        let n = self.system.dim();
        unused_key("target_path.velocity", p.velocity.is_empty(), p.kind)?;
        let m = p.times.len();
        if m == 0 || m > MAX_WAYPOINTS {
            return Err(err(
                "target_path.times",
                format!("has {m} entries; a path has 1 to {MAX_WAYPOINTS} waypoints"),
            ));
        }
        if let Some(t) = p.times.iter().find(|t| !t.is_finite()) {
            return Err(err(
                "target_path.times",
                format!("entry {t:?} is not finite"),
            ));
        }
        if let Some(w) = p.times.windows(2).find(|w| w[1] <= w[0]) {
            return Err(err(
                "target_path.times",
                format!(
                    "are not strictly increasing ({:?} then {:?}); give the waypoints in \
                     time order",
                    w[0], w[1]
                ),
            ));
        }
        if p.times[0] > 0.0 {
            return Err(err(
                "target_path.times",
                format!(
                    "starts at {:?} s; the first waypoint must be at or before t = 0",
                    p.times[0]
                ),
            ));
        }
        if p.points.len() != m {
            return Err(err(
                "target_path.points",
                format!(
                    "has {} points; target_path.times has {m} times",
                    p.points.len()
                ),
            ));
        }
        for (i, pt) in p.points.iter().enumerate() {
            self.check_path_entries(&format!("target_path.points[{i}]"), pt, n)?;
        }
        let c0 = self.target_at(0.0).unwrap_or_default();
        if c0 != self.target {
            return Err(err(
                "target",
                format!(
                    "is {:?}, but the waypoint path's centre at t = 0 is {c0:?}; with \
                     target_path.kind = \"waypoints\" target must be that centre",
                    self.target
                ),
            ));
        }
        Ok(())
    }

    /// A path's vector: `len` finite entries, each within [`MAX_STATE_ABS`].
    fn check_path_entries(&self, name: &str, v: &[f64], len: usize) -> Result<(), ConfigError> {
        if v.len() != len {
            return Err(err(
                name,
                format!(
                    "has {} entries; the {} state has {len}",
                    v.len(),
                    self.system.name()
                ),
            ));
        }
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(err(name, format!("entry {x:?} is not finite")));
        }
        if let Some(x) = v.iter().find(|x| x.abs() > MAX_STATE_ABS) {
            return Err(err(
                name,
                format!("entry {x:e} is larger than {MAX_STATE_ABS:e} in magnitude"),
            ));
        }
        Ok(())
    }

    /// Realtime pacing: a state comes every dt, so a peer that waits `timeout_ms` for one must
    /// wait longer than dt.
    ///
    /// # Errors
    /// [`TimeoutTooShort`], naming dt and `--timeout-ms`.
    pub fn check_realtime_timeout(&self, timeout_ms: u64) -> Result<(), TimeoutTooShort> {
        if self.dt * 1e3 >= timeout_ms as f64 {
            return Err(TimeoutTooShort {
                dt: self.dt,
                timeout_ms,
            });
        }
        Ok(())
    }
}

/// `v` is a finite number > 0.
fn positive(name: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(err(name, format!("{v:?} must be a finite number > 0")))
    }
}

/// A key of `target_path` that the path's kind does not use must be empty.
fn unused_key(name: &str, empty: bool, kind: TargetPathKind) -> Result<(), ConfigError> {
    if empty {
        Ok(())
    } else {
        Err(err(
            name,
            format!("is not a key of target_path.kind = \"{}\"", kind_name(kind)),
        ))
    }
}

/// The most steps a run may have (`time_limit / dt`): its logs are allocated before the first
/// step (about 100 bytes a step).
pub const MAX_RUN_STEPS: u64 = 1_000_000;

/// The longest sampling period (s).
pub const MAX_DT: f64 = 60.0;

/// The largest magnitude of an entry of `x0` or `target`, and of `target_radius` (state units):
/// far beyond any experiment, small enough that the FRT's extents and their squares stay finite.
pub const MAX_STATE_ABS: f64 = 1e6;

/// The largest magnitude of a physical parameter under `[model]`.
pub const MAX_PARAMETER: f64 = 1e6;

/// The largest dt times the model's fastest rate (its Jacobian's largest |eigenvalue|): the
/// plant's one RK4 step per dt is unstable beyond about 2.8, and the linearisation at a state
/// is used for k steps ([`Model::fastest_rate`]; 0 for the systems with nilpotent Jacobians).
///
/// [`Model::fastest_rate`]: super::Model::fastest_rate
pub const MAX_RATE_DT: f64 = 1.0;

/// The largest FRT horizon k dt times the model's fastest rate: the linearised tube grows by up
/// to e^(rate k dt) over the horizon, and with it the BRT box and the values on the grid (at 20,
/// 5e8 times the start's spread; an f32 grid overflows near e^80) ([`Model::fastest_rate`]).
///
/// [`Model::fastest_rate`]: super::Model::fastest_rate
pub const MAX_RATE_HORIZON: f64 = 20.0;

/// The FRT capacity compiled into the controller (steps).
pub const MAX_FRT_STEPS: usize = 128;

fn kind_name(k: TargetPathKind) -> &'static str {
    match k {
        TargetPathKind::ConstantVelocity => "constant-velocity",
        TargetPathKind::Waypoints => "waypoints",
    }
}
