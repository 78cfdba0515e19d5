//! The `[plant]` table of a scenario: what makes the plant differ from the controller's model.
//! A bounded additive disturbance per step, sensor noise on the published state, the plant's
//! parameters scaled against the model's, and the seed of every random draw. The plant applies
//! all of it (`zonoreach_plant_sim::Plant`); the controller never reads this table, it sees only
//! the published (noisy) state. Everything is off by default, and a run with everything off is
//! bit for bit the nominal run.

use serde::{Deserialize, Serialize};

/// Where the additive disturbance enters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DisturbanceOn {
    /// No disturbance (the default).
    #[default]
    None,
    /// On the state derivative: x' = f(x, u) + w, w in the box `[lo, hi]` (n entries).
    State,
    /// On the input: x' = f(x, u + w), w in `[lo, hi]` (one entry each), after the input
    /// box's clamp (an actuator error).
    Input,
}

/// How the disturbance is chosen within its box at each step (held over the step).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DisturbancePattern {
    /// Independent uniform draws per component and step from the seeded generator.
    #[default]
    Uniform,
    /// No randomness: the corner of the box that makes the state's distance from the target
    /// centre grow fastest, i.e. that maximises (x - target) . (E w) (angles the short way round;
    /// E = I on the state, E = df/du on the input). Greedy for the Euclidean error, not the
    /// worst case for reaching: on the double integrator with a box on the acceleration it is
    /// w = hi sign(v), which also speeds an approach.
    AwayFromTarget,
    /// No randomness: bang-bang against the command, the corner opposing the applied input on
    /// every component the input drives (w_i = lo_i where (df/du)_i u > 0, hi_i where < 0: the
    /// input box shrinks by the disturbance, the worst case for a bang-bang controller), and
    /// `away-from-target` on the other components and when u = 0.
    AgainstCommand,
}

/// The disturbance of `[plant.disturbance]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceConfig {
    /// `none`, `state` or `input`.
    pub on: DisturbanceOn,
    /// The box's lower corner (n entries on the state, 1 on the input).
    pub lo: Vec<f64>,
    /// The box's upper corner.
    pub hi: Vec<f64>,
    /// `uniform`, `away-from-target` or `against-command`.
    pub pattern: DisturbancePattern,
}

/// The distribution of the sensor noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseKind {
    /// No noise (the default).
    #[default]
    None,
    /// Uniform in [-level_i, level_i] per component (bounded).
    Uniform,
    /// Gaussian with standard deviation level_i per component.
    Gaussian,
}

/// The sensor noise of `[plant.noise]`: added to every published state, the true state
/// untouched (angles wrapped after the noise).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// `none`, `uniform` or `gaussian`.
    pub kind: NoiseKind,
    /// Half-width (uniform) or standard deviation (Gaussian) per state component (n entries).
    pub level: Vec<f64>,
}

/// Model mismatch, `[plant.mismatch]`: the plant's parameters are the `[model]` table's times
/// these factors (1 = the model's value). The controller keeps the unscaled model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MismatchConfig {
    /// Pendulum mass.
    pub mass: f64,
    /// Pendulum length.
    pub length: f64,
    /// Pendulum damping.
    pub damping: f64,
    /// Dubins speed.
    pub speed: f64,
    /// Actuator gain, every system: the plant applies gain * u (u clamped to the input box
    /// first).
    pub gain: f64,
}

impl Default for MismatchConfig {
    fn default() -> Self {
        Self {
            mass: 1.0,
            length: 1.0,
            damping: 1.0,
            speed: 1.0,
            gain: 1.0,
        }
    }
}

impl MismatchConfig {
    /// Whether every factor is 1.
    #[must_use]
    pub fn is_nominal(&self) -> bool {
        *self == Self::default()
    }
}

/// The `[plant]` table.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// The seed of the plant's random draws (uniform disturbance, noise): one seed, one run, bit
    /// for bit, in `simulate` and in `run` alike. An unsigned integer (TOML integers reach
    /// 2^63 - 1).
    pub seed: u64,
    /// The additive disturbance.
    pub disturbance: DisturbanceConfig,
    /// The sensor noise.
    pub noise: NoiseConfig,
    /// The parameter mismatch.
    pub mismatch: MismatchConfig,
}

/// The largest disturbance bound, noise level or mismatch factor accepted (in the state's or
/// the parameter's units): far beyond an experiment, small enough that the RK4 step stays finite.
pub const MAX_UNCERTAINTY: f64 = 1e6;

impl PlantConfig {
    /// Whether the plant is the model exactly: no disturbance, no noise, no mismatch.
    #[must_use]
    pub fn is_nominal(&self) -> bool {
        self.disturbance.on == DisturbanceOn::None
            && self.noise.kind == NoiseKind::None
            && self.mismatch.is_nominal()
    }

    /// Checks the table for a state of dimension `n`: the first problem as (field, message).
    ///
    /// # Errors
    /// The field's dotted name under `plant.` and what is allowed.
    pub fn validate(&self, n: usize) -> Result<(), (String, String)> {
        validate_disturbance(&self.disturbance, n)?;
        validate_noise(&self.noise, n)?;
        validate_mismatch(&self.mismatch)
    }
}

/// The (field, message) of a fault in the field `f` under `plant.`.
fn bad(f: &str, m: String) -> Result<(), (String, String)> {
    Err((format!("plant.{f}"), m))
}

/// [`PlantConfig::validate`]'s check of `[plant.disturbance]` for a state of dimension `n`.
fn validate_disturbance(d: &DisturbanceConfig, n: usize) -> Result<(), (String, String)> {
    let want = match d.on {
        DisturbanceOn::None => None,
        DisturbanceOn::State => Some(n),
        DisturbanceOn::Input => Some(1),
    };
    match want {
        None if !(d.lo.is_empty() && d.hi.is_empty()) => {
            return bad(
                "disturbance.on",
                "is \"none\" but lo / hi are given; set on = \"state\" or \"input\"".into(),
            );
        }
        None if d.pattern != DisturbancePattern::Uniform => {
            return bad(
                "disturbance.pattern",
                "is set but on = \"none\"; set on = \"state\" or \"input\"".into(),
            );
        }
        None => {}
        Some(len) => {
            for (name, v) in [("lo", &d.lo), ("hi", &d.hi)] {
                if v.len() != len {
                    return bad(
                        &format!("disturbance.{name}"),
                        format!(
                            "has {} entries; a disturbance on the {} has {len}",
                            v.len(),
                            if d.on == DisturbanceOn::State {
                                "state"
                            } else {
                                "input"
                            }
                        ),
                    );
                }
                if let Some(x) = v
                    .iter()
                    .find(|x| !(x.is_finite() && x.abs() <= MAX_UNCERTAINTY))
                {
                    return bad(
                        &format!("disturbance.{name}"),
                        format!("entry {x:?} must be finite and at most {MAX_UNCERTAINTY:e}"),
                    );
                }
            }
            if let Some(i) = (0..len).find(|&i| d.lo[i] > d.hi[i]) {
                return bad(
                    "disturbance",
                    format!(
                        "is not a box: lo[{i}] = {:?} is above hi[{i}] = {:?}",
                        d.lo[i], d.hi[i]
                    ),
                );
            }
        }
    }
    Ok(())
}

/// [`PlantConfig::validate`]'s check of `[plant.noise]` for a state of dimension `n`.
fn validate_noise(z: &NoiseConfig, n: usize) -> Result<(), (String, String)> {
    match z.kind {
        NoiseKind::None if !z.level.is_empty() => {
            return bad(
                "noise.kind",
                "is \"none\" but a level is given; set kind = \"uniform\" or \"gaussian\"".into(),
            );
        }
        NoiseKind::None => {}
        NoiseKind::Uniform | NoiseKind::Gaussian => {
            if z.level.len() != n {
                return bad(
                    "noise.level",
                    format!("has {} entries; the state has {n}", z.level.len()),
                );
            }
            if let Some(x) = z
                .level
                .iter()
                .find(|x| !(x.is_finite() && **x >= 0.0 && **x <= MAX_UNCERTAINTY))
            {
                return bad(
                    "noise.level",
                    format!(
                        "entry {x:?} must be a finite level >= 0 and at most \
                         {MAX_UNCERTAINTY:e}"
                    ),
                );
            }
        }
    }
    Ok(())
}

/// [`PlantConfig::validate`]'s check of `[plant.mismatch]`: every factor in (0, max].
fn validate_mismatch(m: &MismatchConfig) -> Result<(), (String, String)> {
    for (name, v) in [
        ("mass", m.mass),
        ("length", m.length),
        ("damping", m.damping),
        ("speed", m.speed),
        ("gain", m.gain),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= MAX_UNCERTAINTY) {
            return bad(
                &format!("mismatch.{name}"),
                format!(
                    "{v:?} must be a factor > 0 (1 = the model's value) and at most \
                     {MAX_UNCERTAINTY:e}"
                ),
            );
        }
    }
    Ok(())
}

/// `plant.seed` is not an unsigned integer: give an integer from 0 to `i64::MAX`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{} is not an unsigned integer; a seed is an integer from 0 to {max}",
    spelled(.value),
    max = i64::MAX
)]
pub struct SeedError {
    /// The value given.
    pub value: toml::Value,
}

/// A TOML value as a message prints it: its floats as `{:?}` spells them (`1e300`, `-2.0`;
/// TOML's own `Display` writes 1e300 with 301 digits).
fn spelled(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) => format!("{x:?}"),
        toml::Value::Array(a) => {
            let items: Vec<String> = a.iter().map(spelled).collect();
            format!("[{}]", items.join(", "))
        }
        other => other.to_string(),
    }
}

/// Checks that `plant.seed`, where a table sets it, is an unsigned integer (before the table is
/// read into [`PlantConfig`], whose error would not name the key).
///
/// # Errors
/// [`SeedError`], the message for `plant.seed`.
pub fn check_seed(table: &toml::Table) -> Result<(), SeedError> {
    let Some(toml::Value::Table(plant)) = table.get("plant") else {
        return Ok(());
    };
    match plant.get("seed") {
        None => Ok(()),
        Some(toml::Value::Integer(i)) if *i >= 0 => Ok(()),
        Some(v) => Err(SeedError { value: v.clone() }),
    }
}
