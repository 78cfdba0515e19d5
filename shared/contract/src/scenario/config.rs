//! The configuration's types: [`ScenarioConfig`] and its sections, the moving target's path,
//! and [`ConfigError`].

use core::fmt;
use serde::{Deserialize, Serialize};
use zonoreach_core::policy::ZonoReachSettings;

use super::SystemKind;
use crate::uncertainty::PlantConfig;

/// Physical parameters (Table 1 and section 5 by default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Input bound: |u| <= u_max (double integrator: acceleration; pendulum: torque, N m;
    /// Dubins: turn rate, rad/s).
    pub u_max: f64,
    /// Pendulum mass m (kg).
    pub mass: f64,
    /// Pendulum length l (m).
    pub length: f64,
    /// Pendulum viscous damping b (kg m^2 / s).
    pub damping: f64,
    /// Gravitational acceleration g (m/s^2).
    pub gravity: f64,
    /// Dubins forward speed V (m/s).
    pub speed: f64,
}

/// One closed-loop experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// The plant.
    pub system: SystemKind,
    /// Initial state x0.
    pub x0: Vec<f64>,
    /// Target centre.
    pub target: Vec<f64>,
    /// Target radius (a Euclidean ball in the full state).
    pub target_radius: f64,
    /// Sampling period dt (s), also the plant's integration step.
    pub dt: f64,
    /// The run ends with `time_limit` status after this simulated time (s).
    pub time_limit: f64,
    /// Physical parameters.
    pub model: ModelConfig,
    /// Policy settings (the core's own type: one list of fields, one validation).
    pub zonoreach: ZonoReachSettings,
    /// What makes the plant differ from the model: disturbance, sensor noise, mismatch and the
    /// seed of the plant's draws (all off by default; read by the plant only).
    #[serde(default)]
    pub plant: PlantConfig,
    /// A moving target: the path of the target ball's centre. Absent (the default):
    /// the ball stays at `target`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_path: Option<TargetPathConfig>,
}

/// How the target's centre moves (`[target_path]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TargetPathKind {
    /// c(t) = target + velocity t.
    ConstantVelocity,
    /// Linear between `points[i]` at `times[i]`, held before the first and after the last.
    Waypoints,
}

/// `[target_path]`: the moving target's centre c(t) in the state space (one entry per state
/// component). For a consistent chase the centre's velocity entries should be the rate of its
/// position entries (the double integrator: `velocity = [s, 0]` with `target = [p0, s]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetPathConfig {
    /// `constant-velocity` or `waypoints`.
    pub kind: TargetPathKind,
    /// `constant-velocity`: dc/dt (state units per second), n entries.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub velocity: Vec<f64>,
    /// `waypoints`: the times (s), strictly increasing, the first at or before 0.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub times: Vec<f64>,
    /// `waypoints`: the centres at those times, n entries each; `target` must be the centre at
    /// t = 0.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub points: Vec<Vec<f64>>,
}

/// A configuration error naming the field.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The field (dotted path), or `""` for a file-level problem.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.field, self.message)
        }
    }
}

impl core::error::Error for ConfigError {}

pub(super) fn err(field: &str, message: impl Into<String>) -> ConfigError {
    ConfigError {
        field: field.into(),
        message: message.into(),
    }
}

impl ScenarioConfig {
    /// The target's centre at time `t` (s): `target`, or the path's centre
    /// ([`ScenarioConfig::target_path`]); `None` for a path that does not validate.
    #[must_use]
    pub fn target_at(&self, t: f64) -> Option<Vec<f64>> {
        match &self.target_path {
            None => Some(self.target.clone()),
            Some(p) => match p.kind {
                TargetPathKind::ConstantVelocity => Some(
                    self.target
                        .iter()
                        .zip(&p.velocity)
                        .map(|(c, v)| c + v * t)
                        .collect(),
                ),
                TargetPathKind::Waypoints => {
                    let first = p.points.first()?;
                    if t <= p.times[0] {
                        return Some(first.clone());
                    }
                    for i in 1..p.times.len().min(p.points.len()) {
                        if t < p.times[i] {
                            let s = (t - p.times[i - 1]) / (p.times[i] - p.times[i - 1]);
                            let (a, b) = (&p.points[i - 1], &p.points[i]);
                            return Some(a.iter().zip(b).map(|(a, b)| a + (b - a) * s).collect());
                        }
                    }
                    p.points.last().cloned()
                }
            },
        }
    }

    /// The moving target's path as the core's type (`None`: a static target).
    ///
    /// # Errors
    /// A [`ConfigError`] naming the field (what [`ScenarioConfig::validate`] refuses).
    pub fn target_path<V: zonoreach_core::Vector>(
        &self,
    ) -> Result<Option<zonoreach_core::target::TargetPath<V>>, ConfigError> {
        use zonoreach_core::target::TargetPath;
        let Some(p) = &self.target_path else {
            return Ok(None);
        };
        let v = |x: &[f64]| V::from_fn(|i| x.get(i).copied().unwrap_or(f64::NAN));
        let path = match p.kind {
            TargetPathKind::ConstantVelocity => {
                TargetPath::constant_velocity(v(&self.target), v(&p.velocity))
                    .map_err(|e| err("target_path.velocity", e.to_string()))?
            }
            TargetPathKind::Waypoints => {
                let points: Vec<V> = p.points.iter().map(|x| v(x)).collect();
                TargetPath::waypoints(&p.times, &points)
                    .map_err(|e| err("target_path.times", e.to_string()))?
            }
        };
        Ok(Some(path))
    }
}
