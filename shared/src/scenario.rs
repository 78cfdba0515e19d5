//! Scenario configuration: the paper's experiments (Table 1) as presets, loadable from TOML,
//! overridable key by key, validated once before a run.
//!
//! A scenario file has the fields of [`ScenarioConfig`] (unknown keys are rejected); any field
//! may be omitted, and then the preset of the scenario named on the command line supplies it (a
//! file whose `system` names another scenario is refused).
//! Overrides use dotted paths: `zonoreach.k=60`, `x0=[0.4,0.2]`, `zonoreach.chattering="low-pass"`.

use core::fmt;
use serde::{Deserialize, Serialize};
use zonoreach_core::model::{
    ChainOfIntegrators4, DoubleIntegrator, DubinsCar, ModelError, Pendulum, PendulumGravity,
};
use zonoreach_core::policy::{BrtBackend, PolicyError, ZonoReachSettings};

pub use crate::uncertainty::PlantConfig;

/// The plant of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SystemKind {
    /// Eq. (22).
    DoubleIntegrator,
    /// Eq. (24) with gravity at the rod's centre of mass (the default pendulum;
    /// controller/core/DERIVATIONS.md, section 4).
    Pendulum,
    /// Eq. (24) exactly as printed.
    PendulumAsPrinted,
    /// Eq. (25).
    Dubins,
    /// A chain of four integrators (n = 4; not in the paper): the higher-dimensional linear
    /// system of the exact BRT backend (issue 8). The grid backend cannot run it.
    QuadIntegrator,
}

impl SystemKind {
    /// State dimension.
    #[must_use]
    pub fn dim(self) -> usize {
        match self {
            Self::Dubins => 3,
            Self::QuadIntegrator => 4,
            _ => 2,
        }
    }

    /// The scenario name (`double-integrator`, `pendulum`, `pendulum-as-printed`, `dubins`,
    /// `quad-integrator`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::DoubleIntegrator => "double-integrator",
            Self::Pendulum => "pendulum",
            Self::PendulumAsPrinted => "pendulum-as-printed",
            Self::Dubins => "dubins",
            Self::QuadIntegrator => "quad-integrator",
        }
    }

    /// Parses a scenario name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        [
            Self::DoubleIntegrator,
            Self::Pendulum,
            Self::PendulumAsPrinted,
            Self::Dubins,
            Self::QuadIntegrator,
        ]
        .into_iter()
        .find(|k| k.name() == name)
    }
}

impl SystemKind {
    /// The BRT grid nodes per axis of the system's ZonoReach policy with the grid backend (our
    /// choice; README), 0 for the chain of four integrators, which only the exact backend runs.
    /// With [`MAX_FRT_STEPS`] and [`ScenarioConfig::model`], the registry of the systems.
    #[must_use]
    pub fn grid_nodes(self) -> usize {
        match self {
            Self::DoubleIntegrator => 81,
            Self::Pendulum | Self::PendulumAsPrinted => 51,
            Self::Dubins => 21,
            Self::QuadIntegrator => 0,
        }
    }
}

/// A system's model, concrete: what [`ScenarioConfig::model`] makes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Model {
    /// Eq. (22).
    DoubleIntegrator(DoubleIntegrator),
    /// Eq. (24), either gravity model.
    Pendulum(Pendulum),
    /// Eq. (25).
    Dubins(DubinsCar),
    /// The chain of four integrators.
    QuadIntegrator(ChainOfIntegrators4),
}

impl Model {
    /// Whether the model has a closed-form time to go (`Dynamics::time_to_go`), which the
    /// `time-to-go` target metric needs.
    #[must_use]
    pub fn has_time_to_go(&self) -> bool {
        fn has<D: zonoreach_core::Dynamics>(d: &D) -> bool {
            let x = <D::State as zonoreach_core::Vector>::ZERO;
            d.time_to_go(x, x, 1.0, f64::INFINITY).is_some()
        }
        match self {
            Self::DoubleIntegrator(d) => has(d),
            Self::Pendulum(d) => has(d),
            Self::Dubins(d) => has(d),
            Self::QuadIntegrator(d) => has(d),
        }
    }

    /// The largest |eigenvalue| of the model's Jacobian df/dx over all states (1/s): what
    /// [`MAX_RATE_DT`] and [`MAX_RATE_HORIZON`] bound. The pendulum's
    /// ([`Pendulum::fastest_rate`]); 0 for the double integrator, the Dubins car and the chain of
    /// integrators, whose Jacobians are nilpotent at every state.
    #[must_use]
    pub fn fastest_rate(&self) -> f64 {
        match self {
            Self::Pendulum(p) => p.fastest_rate(),
            Self::DoubleIntegrator(_) | Self::Dubins(_) | Self::QuadIntegrator(_) => 0.0,
        }
    }
}

/// A concrete model type recovered from a [`Model`] of its system (what builds the plant's own,
/// mismatched, model with the controller's model's type).
pub trait FromModel: Sized {
    /// `Some` if `m` is this type's system.
    fn from_model(m: Model) -> Option<Self>;
}

macro_rules! from_model {
    ($($variant:ident => $ty:ty),*) => {$(
        impl FromModel for $ty {
            fn from_model(m: Model) -> Option<Self> {
                match m {
                    Model::$variant(d) => Some(d),
                    _ => None,
                }
            }
        }
    )*};
}

from_model!(DoubleIntegrator => DoubleIntegrator, Pendulum => Pendulum, Dubins => DubinsCar,
    QuadIntegrator => ChainOfIntegrators4);

/// Runs `$body` with `$d` bound to the concrete model inside a [`Model`] (one monomorphised
/// copy per system): `with_model!(config.model()?, d => run(d, &config))`.
#[macro_export]
macro_rules! with_model {
    ($model:expr, $d:ident => $body:expr) => {
        match $model {
            $crate::scenario::Model::DoubleIntegrator($d) => $body,
            $crate::scenario::Model::Pendulum($d) => $body,
            $crate::scenario::Model::Dubins($d) => $body,
            $crate::scenario::Model::QuadIntegrator($d) => $body,
        }
    };
}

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
    /// A moving target (issue 19): the path of the target ball's centre. Absent (the default):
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

/// The scenarios `load` knows: the systems' presets, then the moving-target presets.
pub const SCENARIOS: [&str; 7] = [
    "double-integrator",
    "pendulum",
    "pendulum-as-printed",
    "dubins",
    "quad-integrator",
    "double-integrator-chase",
    "dubins-chase",
];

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

fn err(field: &str, message: impl Into<String>) -> ConfigError {
    ConfigError {
        field: field.into(),
        message: message.into(),
    }
}

impl ScenarioConfig {
    /// Table 1's experiment for `system`, with our defaults for what the paper leaves open and
    /// the adaptive plan ([`ZonoReachSettings::with_adaptive_plan`]; the Dubins car's ranked by
    /// its time to go) on the paper's three systems; the chain of four integrators keeps
    /// [`ScenarioConfig::paper_preset`]'s.
    #[must_use]
    pub fn preset(system: SystemKind) -> Self {
        let mut c = Self::paper_preset(system);
        if system != SystemKind::QuadIntegrator {
            c.zonoreach = c.zonoreach.with_adaptive_plan(system == SystemKind::Dubins);
        }
        c
    }

    /// Table 1's experiment for `system` with Algorithm 1's plan
    /// ([`ZonoReachSettings::with_paper_plan`]) and our defaults for what the paper leaves open.
    #[must_use]
    pub fn paper_preset(system: SystemKind) -> Self {
        let zr = |k, n_c, r_int| ZonoReachSettings {
            intermediate_radius: r_int,
            exact_intermediate_radius: r_int,
            ..ZonoReachSettings::paper(k, n_c)
        };
        let model = |u_max| ModelConfig {
            u_max,
            mass: 1.0,
            length: 1.0,
            damping: 0.05,
            gravity: 9.81,
            speed: 1.0,
        };
        match system {
            SystemKind::DoubleIntegrator => Self {
                system,
                x0: vec![0.5, 0.25],
                target: vec![0.0, 0.0],
                target_radius: 0.1,
                dt: 0.01,
                time_limit: 10.0,
                model: model(1.0),
                zonoreach: ZonoReachSettings {
                    // Fifteen starts: mean excess over the minimum time 5.9 % with 0.005, 6.9 %
                    // with 0.02 (README, "Exact vs grid from fifteen starts"). Planner: an 81^2
                    // replan takes 26-42 ms, so plan_delay = n_c = 5 periods (50 ms; 3 and 4
                    // reach at 1.61 s in lockstep, 5 at 1.60 s).
                    exact_intermediate_radius: 0.005,
                    startup_steps: 4,
                    ..zr(50, 5, 0.02)
                },
                plant: PlantConfig::default(),
                target_path: None,
            },
            SystemKind::Pendulum | SystemKind::PendulumAsPrinted => Self {
                system,
                x0: vec![core::f64::consts::PI / 12.0, 0.0],
                target: vec![0.0, 0.0],
                target_radius: 0.05,
                dt: 0.01,
                time_limit: 10.0,
                model: model(2.0),
                // Planner: a 51^2 replan takes about 12 ms; 3 periods (30 ms) leave room for a
                // loaded machine (with 2, 15 of 20 realtime runs had a late plan) and still reach
                // at 0.56 s in lockstep (4 and 5: 0.62 and 0.60 s).
                zonoreach: ZonoReachSettings {
                    plan_delay: 3,
                    startup_steps: 4,
                    ..zr(15, 5, 0.01)
                },
                plant: PlantConfig::default(),
                target_path: None,
            },
            SystemKind::Dubins => Self {
                system,
                x0: vec![-2.0, 0.5, core::f64::consts::FRAC_PI_6],
                target: vec![0.0, 0.0, 0.0],
                target_radius: 0.5,
                dt: 0.01,
                time_limit: 20.0,
                model: model(1.0),
                // Planner: a 21^3 replan takes 40-50 ms at the median but up to 93 ms on this
                // machine; with 8 periods (80 ms) 2 of 20 realtime runs had a late plan, so all
                // 10 periods of n_c (8, 9 and 10 reach at 1.72, 1.72, 1.73 s in lockstep;
                // inline 1.73 s).
                zonoreach: ZonoReachSettings {
                    plan_delay: 10,
                    startup_steps: 5,
                    ..zr(40, 10, 0.05)
                },
                plant: PlantConfig::default(),
                target_path: None,
            },
            // Our choice (not in the paper): from rest at x1 = 1 to the ball of radius 0.1 around
            // the origin of the full 4-D state, |u| <= 1. dt = 0.04 with k = 30 gives 1.2 s of
            // look-ahead in 30 zonotopes (a 4-D FRS costs more GJK work than a 2-D one, and the
            // replan target is 50 us); n_c = 3 replans every 0.12 s. Exact backend only. Tried:
            // dt 0.02 / k 50 / n_c 5 reaches at 6.10 s with 113 us replans; dt 0.04 / k 25 at
            // 6.16-6.28 s; dt 0.04 / k 30 / n_c 3 at 4.52 s.
            SystemKind::QuadIntegrator => Self {
                system,
                x0: vec![1.0, 0.0, 0.0, 0.0],
                target: vec![0.0, 0.0, 0.0, 0.0],
                target_radius: 0.1,
                dt: 0.04,
                time_limit: 20.0,
                model: model(1.0),
                zonoreach: ZonoReachSettings {
                    brt: BrtBackend::Exact,
                    // Planner: an exact replan takes about 15 µs, so the next period.
                    plan_delay: 1,
                    startup_steps: 6,
                    ..zr(30, 3, 0.02)
                },
                plant: PlantConfig::default(),
                target_path: None,
            },
        }
    }

    /// The preset of a scenario name ([`SCENARIOS`]): a system's ([`ScenarioConfig::preset`])
    /// or a moving-target preset (issue 19): `double-integrator-chase`, the double integrator
    /// from rest chasing a ball whose centre moves at constant velocity (its position at 0.2 m/s,
    /// the velocity entry constant at 0.2 m/s, consistent); `dubins-chase`, the Dubins car
    /// catching up with a ball that moves along the x axis on waypoints (0.3 m/s for 5 s, then
    /// held), its heading entry constant at 0. The moving-target presets have Algorithm 1's
    /// plan (the rollout tube takes a static target).
    #[must_use]
    pub fn preset_named(name: &str) -> Option<Self> {
        if let Some(system) = SystemKind::from_name(name) {
            return Some(Self::preset(system));
        }
        match name {
            "double-integrator-chase" => Some(Self {
                x0: vec![0.0, 0.0],
                target: vec![0.5, 0.2],
                target_path: Some(TargetPathConfig {
                    kind: TargetPathKind::ConstantVelocity,
                    velocity: vec![0.2, 0.0],
                    times: Vec::new(),
                    points: Vec::new(),
                }),
                ..Self::paper_preset(SystemKind::DoubleIntegrator)
            }),
            "dubins-chase" => Some(Self {
                x0: vec![-2.0, 0.5, core::f64::consts::FRAC_PI_6],
                target: vec![0.5, 0.0, 0.0],
                target_path: Some(TargetPathConfig {
                    kind: TargetPathKind::Waypoints,
                    velocity: Vec::new(),
                    times: vec![0.0, 5.0],
                    points: vec![vec![0.5, 0.0, 0.0], vec![2.0, 0.0, 0.0]],
                }),
                ..Self::paper_preset(SystemKind::Dubins)
            }),
            _ => None,
        }
    }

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

    fn validate_target_path(&self) -> Result<(), ConfigError> {
        use zonoreach_core::target::MAX_WAYPOINTS;
        let Some(p) = &self.target_path else {
            return Ok(());
        };
        let n = self.system.dim();
        let finite_entries = |name: &str, v: &[f64], len: usize| -> Result<(), ConfigError> {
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
                return Err(err(name, format!("entry {x} is not finite")));
            }
            if let Some(x) = v.iter().find(|x| x.abs() > MAX_STATE_ABS) {
                return Err(err(
                    name,
                    format!("entry {x:e} is larger than {MAX_STATE_ABS:e} in magnitude"),
                ));
            }
            Ok(())
        };
        let unused = |name: &str, empty: bool| -> Result<(), ConfigError> {
            if empty {
                Ok(())
            } else {
                Err(err(
                    name,
                    format!(
                        "is not a key of target_path.kind = \"{}\"",
                        kind_name(p.kind)
                    ),
                ))
            }
        };
        match p.kind {
            TargetPathKind::ConstantVelocity => {
                unused("target_path.times", p.times.is_empty())?;
                unused("target_path.points", p.points.is_empty())?;
                finite_entries("target_path.velocity", &p.velocity, n)?;
                // The centre stays within the state bound over the whole run.
                if let Some(far) = self.target_at(self.time_limit)
                    && far.iter().any(|x| x.abs() > MAX_STATE_ABS)
                {
                    return Err(err(
                        "target_path.velocity",
                        format!(
                            "takes the centre beyond {MAX_STATE_ABS:e} in magnitude by \
                             time_limit = {} s",
                            self.time_limit
                        ),
                    ));
                }
            }
            TargetPathKind::Waypoints => {
                unused("target_path.velocity", p.velocity.is_empty())?;
                let m = p.times.len();
                if m == 0 || m > MAX_WAYPOINTS {
                    return Err(err(
                        "target_path.times",
                        format!("has {m} entries; a path has 1 to {MAX_WAYPOINTS} waypoints"),
                    ));
                }
                if let Some(t) = p.times.iter().find(|t| !t.is_finite()) {
                    return Err(err("target_path.times", format!("entry {t} is not finite")));
                }
                if let Some(w) = p.times.windows(2).find(|w| w[1] <= w[0]) {
                    return Err(err(
                        "target_path.times",
                        format!(
                            "are not strictly increasing ({} then {}); give the waypoints in \
                             time order",
                            w[0], w[1]
                        ),
                    ));
                }
                if p.times[0] > 0.0 {
                    return Err(err(
                        "target_path.times",
                        format!(
                            "starts at {} s; the first waypoint must be at or before t = 0",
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
                    finite_entries(&format!("target_path.points[{i}]"), pt, n)?;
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
            }
        }
        if self.zonoreach.robust {
            return Err(err(
                "target_path",
                "the robust variant (zonoreach.robust = true) takes a static target; remove \
                 [target_path] or set zonoreach.robust = false",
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

    /// The preset for `scenario`, then the TOML text `file` merged over it (fields present in
    /// the file win), then each `key=value` override (TOML values, dotted keys), then
    /// [`ScenarioConfig::validate`].
    ///
    /// # Errors
    /// A [`ConfigError`] naming the field: unknown scenario, unknown key, wrong type, value out
    /// of range.
    pub fn load(
        scenario: &str,
        file: Option<&str>,
        overrides: &[String],
    ) -> Result<Self, ConfigError> {
        let preset = Self::preset_named(scenario).ok_or_else(|| {
            err(
                "scenario",
                format!(
                    "unknown scenario '{scenario}'; use {}",
                    SCENARIOS.join(", ")
                ),
            )
        })?;
        let kind = preset.system;
        let system = kind.name();
        // The `[zonoreach]` keys the file and the overrides set (the plan's defaults depend on
        // them: `resolve_plan`).
        let mut set_keys: Vec<String> = Vec::new();
        let mut table =
            toml::Table::try_from(preset).map_err(|e| err("", format!("internal: {e}")))?;
        if let Some(text) = file {
            let t: toml::Table = text
                .parse()
                .map_err(|e: toml::de::Error| err("", format!("config file: {e}")))?;
            if let Some(toml::Value::String(s)) = t.get("system")
                && s != system
            {
                return Err(err(
                    "system",
                    format!("the file is for '{s}' but the scenario '{scenario}' is '{system}'"),
                ));
            }
            let mut t = t;
            if let Some(toml::Value::Table(z)) = t.get_mut("zonoreach") {
                // `plan = "paper" | "adaptive"` stands for the plan's four keys; the file's own
                // keys among them win.
                if let Some(v) = z.remove("plan") {
                    for (k, v) in plan_keys(&v, kind)? {
                        if !z.contains_key(k) {
                            z.insert(k.to_owned(), v);
                        }
                    }
                }
                set_keys.extend(z.keys().cloned());
            }
            merge(&mut table, t);
        }
        for o in overrides {
            let (key, value) = o
                .split_once('=')
                .ok_or_else(|| err(o, "an override is key=value, e.g. zonoreach.k=60"))?;
            let key = key.trim();
            if let Some(k) = key.strip_prefix("zonoreach.") {
                set_keys.push(k.to_owned());
            } else if key == "zonoreach" {
                set_keys.extend(ZonoReachSettings::PLAN_KEYS.map(str::to_owned));
            }
            let value: toml::Value = parse_value(value.trim())
                .map_err(|m| err(key, format!("cannot read the value '{value}': {m}")))?;
            if key == "zonoreach.plan" {
                for (k, v) in plan_keys(&value, kind)? {
                    set_keys.push(k.to_owned());
                    set_path(&mut table, &format!("zonoreach.{k}"), v)?;
                }
                continue;
            }
            set_path(&mut table, key, value)?;
        }
        crate::uncertainty::check_seed(&table).map_err(|m| err("plant.seed", m))?;
        let mut config: Self = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| err("", format!("configuration: {e}")))?;
        config.resolve_plan(&set_keys);
        config.validate()?;
        Ok(config)
    }

    /// Where the adaptive plan does not apply (an identified model, the robust variant, a
    /// moving target), the plan's settings not set explicitly (`set_keys`) take Algorithm 1's
    /// values ([`ZonoReachSettings::with_paper_plan`]); explicit ones stay, for the validation
    /// to judge.
    fn resolve_plan(&mut self, set_keys: &[String]) {
        if self.zonoreach.adaptive_plan_applies() && self.target_path.is_none() {
            return;
        }
        let paper = self.zonoreach.with_paper_plan();
        let z = &mut self.zonoreach;
        let unset = |k: &str| !set_keys.iter().any(|s| s == k);
        if unset("frt_model") {
            z.frt_model = paper.frt_model;
        }
        if unset("frt_stretch") {
            z.frt_stretch = paper.frt_stretch;
        }
        if unset("approach") {
            z.approach = paper.approach;
        }
        if unset("target_metric") {
            z.target_metric = paper.target_metric;
        }
    }

    /// Checks every field; the first problem is returned with the field's name.
    ///
    /// # Errors
    /// A [`ConfigError`] naming the field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let n = self.system.dim();
        let vec_ok = |name: &str, v: &[f64]| -> Result<(), ConfigError> {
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
        };
        vec_ok("x0", &self.x0)?;
        vec_ok("target", &self.target)?;
        self.validate_target_path()?;
        let pos = |name: &str, v: f64| -> Result<(), ConfigError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(err(name, format!("{v} must be a finite number > 0")))
            }
        };
        pos("target_radius", self.target_radius)?;
        if self.target_radius > MAX_STATE_ABS {
            return Err(err(
                "target_radius",
                format!("{:e} is larger than {MAX_STATE_ABS:e}", self.target_radius),
            ));
        }
        pos("dt", self.dt)?;
        pos("time_limit", self.time_limit)?;
        // Sizes derived from settings are bounded: the run's logs are allocated up front.
        if self.dt > MAX_DT {
            return Err(err(
                "dt",
                format!(
                    "{:e} s is longer than the longest sampling period, {MAX_DT} s",
                    self.dt
                ),
            ));
        }
        let steps = self.time_limit / self.dt;
        if steps > MAX_RUN_STEPS as f64 {
            return Err(err(
                "time_limit",
                format!(
                    "time_limit / dt = {} / {} = {steps:.3e} steps; a run has at most \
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
        pos("model.u_max", self.model.u_max)?;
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
                    "{} s is too long for this {system}: its fastest rate (from its [model] \
                     parameters) is {rate:.4e} 1/s, and dt times it must be at most \
                     {MAX_RATE_DT} (the plant integrates one RK4 step per dt); use dt <= \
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
                    "{} steps of dt = {} s are too long a look-ahead for this {system}: its \
                     fastest rate is {rate:.4e} 1/s, and the FRT horizon k dt times it is \
                     {growth:.3e}, more than {MAX_RATE_HORIZON} (the tube, the BRT box and the \
                     values on it would grow by e^{growth:.0}); use k <= {}",
                    self.zonoreach.k,
                    self.dt,
                    (MAX_RATE_HORIZON / (rate * self.dt)).floor()
                ),
            ));
        }
        self.plant
            .validate(n)
            .map_err(|(field, message)| err(&field, message))?;
        // A mismatch factor of a parameter this system does not have would do nothing.
        let f = &self.plant.mismatch;
        let has: &[&str] = match self.system {
            SystemKind::Pendulum | SystemKind::PendulumAsPrinted => &["mass", "length", "damping"],
            SystemKind::Dubins => &["speed"],
            SystemKind::DoubleIntegrator | SystemKind::QuadIntegrator => &[],
        };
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
                        "the scaled plant's fastest rate is {rate:.4e} 1/s, and dt = {} s times \
                         it is more than {MAX_RATE_DT} (one RK4 step per dt is unstable); scale \
                         the parameters less or lower dt",
                        self.dt
                    ),
                ));
            }
        }
        if let Err(e) = self.zonoreach.validate(MAX_FRT_STEPS, n) {
            return Err(match e {
                PolicyError::InvalidSetting { name, allowed } => {
                    let capacity = if matches!(name, "k" | "brt_horizon_factor") {
                        format!(" (the compiled FRT capacity is {MAX_FRT_STEPS} steps)")
                    } else {
                        String::new()
                    };
                    err(
                        &format!("zonoreach.{name}"),
                        format!("must be {allowed}{capacity}"),
                    )
                }
                other => err("zonoreach", other.to_string()),
            });
        }
        Ok(())
    }

    /// Realtime pacing: a state comes every dt, so a peer that waits `timeout_ms` for one must
    /// wait longer than dt.
    ///
    /// # Errors
    /// A message naming dt and `--timeout-ms`.
    pub fn check_realtime_timeout(&self, timeout_ms: u64) -> Result<(), String> {
        if self.dt * 1e3 >= timeout_ms as f64 {
            return Err(format!(
                "dt = {} s is not shorter than --timeout-ms {timeout_ms}: in realtime a state \
                 comes every dt, so the wait for one would time out; raise --timeout-ms or lower \
                 dt",
                self.dt
            ));
        }
        Ok(())
    }

    /// The system's model with this scenario's parameters: the one place a [`SystemKind`]
    /// becomes a concrete [`zonoreach_core::Dynamics`] (run generic code on it with
    /// [`with_model!`](crate::with_model)).
    ///
    /// # Errors
    /// A [`ModelError`] for bad parameters.
    pub fn model(&self) -> Result<Model, ModelError> {
        let m = &self.model;
        Ok(match self.system {
            SystemKind::DoubleIntegrator => {
                Model::DoubleIntegrator(DoubleIntegrator::new(m.u_max)?)
            }
            SystemKind::Pendulum | SystemKind::PendulumAsPrinted => {
                Model::Pendulum(self.pendulum()?)
            }
            SystemKind::Dubins => Model::Dubins(DubinsCar::new(m.speed, m.u_max)?),
            SystemKind::QuadIntegrator => Model::QuadIntegrator(ChainOfIntegrators4::new(m.u_max)?),
        })
    }

    /// The plant's model: [`ScenarioConfig::model`] with the parameters scaled by
    /// `[plant.mismatch]` (the actuator gain is the plant's, not the model's). The same as
    /// `model()` when there is no mismatch.
    ///
    /// # Errors
    /// A [`ModelError`] for bad parameters.
    pub fn plant_model(&self) -> Result<Model, ModelError> {
        let f = &self.plant.mismatch;
        let mut scaled = self.clone();
        scaled.model.mass *= f.mass;
        scaled.model.length *= f.length;
        scaled.model.damping *= f.damping;
        scaled.model.speed *= f.speed;
        scaled.model()
    }

    /// The pendulum of this scenario (for the pendulum systems).
    ///
    /// # Errors
    /// A [`ModelError`] for bad parameters.
    pub fn pendulum(&self) -> Result<Pendulum, ModelError> {
        let g = if self.system == SystemKind::PendulumAsPrinted {
            PendulumGravity::AsPrinted
        } else {
            PendulumGravity::CentreOfMass
        };
        Pendulum::new(
            self.model.mass,
            self.model.length,
            self.model.damping,
            self.model.gravity,
            self.model.u_max,
            g,
        )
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
pub const MAX_RATE_DT: f64 = 1.0;

/// The largest FRT horizon k dt times the model's fastest rate: the linearised tube grows by up
/// to e^(rate k dt) over the horizon, and with it the BRT box and the values on the grid (at 20,
/// 5e8 times the start's spread; an f32 grid overflows near e^80) ([`Model::fastest_rate`]).
pub const MAX_RATE_HORIZON: f64 = 20.0;

/// The FRT capacity compiled into the controller (steps).
pub const MAX_FRT_STEPS: usize = 128;

fn kind_name(k: TargetPathKind) -> &'static str {
    match k {
        TargetPathKind::ConstantVelocity => "constant-velocity",
        TargetPathKind::Waypoints => "waypoints",
    }
}

fn parse_value(text: &str) -> Result<toml::Value, String> {
    // A bare word that is not a TOML literal is taken as a string (e.g. chattering=low-pass).
    let doc = format!("v = {text}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").ok_or_else(|| "empty value".to_string()),
        // 1e400: a number, too large for an f64 (not a bare word).
        Err(_) if text.parse::<f64>().is_ok_and(f64::is_infinite) => Err(format!(
            "{text} is out of the range of a 64-bit float (about 1.8e308); give a finite number"
        )),
        Err(_)
            if !text.is_empty()
                && text
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') =>
        {
            Ok(toml::Value::String(text.to_string()))
        }
        Err(e) => Err(e.to_string()),
    }
}

fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// `zonoreach.plan`: `"paper"`, Algorithm 1's plan ([`ZonoReachSettings::with_paper_plan`]), or
/// `"adaptive"`, the presets' ([`ZonoReachSettings::with_adaptive_plan`], ranked by time to go
/// on the Dubins car), as the four keys it stands for.
fn plan_keys(
    value: &toml::Value,
    system: SystemKind,
) -> Result<[(&'static str, toml::Value); 4], ConfigError> {
    let base = ScenarioConfig::paper_preset(system).zonoreach;
    let z = match value.as_str() {
        Some("paper") => base.with_paper_plan(),
        Some("adaptive") => base.with_adaptive_plan(system == SystemKind::Dubins),
        _ => {
            return Err(err(
                "zonoreach.plan",
                format!("'{value}' is not a plan; use \"paper\" or \"adaptive\""),
            ));
        }
    };
    let value = |v: Result<toml::Value, toml::ser::Error>| {
        v.map_err(|e| err("zonoreach.plan", format!("internal: {e}")))
    };
    Ok([
        ("frt_model", value(toml::Value::try_from(z.frt_model))?),
        ("frt_stretch", value(toml::Value::try_from(z.frt_stretch))?),
        ("approach", value(toml::Value::try_from(z.approach))?),
        (
            "target_metric",
            value(toml::Value::try_from(z.target_metric))?,
        ),
    ])
}

fn set_path(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), ConfigError> {
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts.pop().unwrap_or_default();
    let mut t = table;
    for p in parts {
        t = match t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        {
            toml::Value::Table(inner) => inner,
            _ => return Err(err(key, format!("'{p}' is not a section"))),
        };
    }
    t.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_presets_plan_adaptively_and_fall_back_to_the_paper_where_that_cannot() {
        use zonoreach_core::policy::{Approach, FrtModel, TargetMetric};
        let plan = |name: &str, o: &[&str]| {
            let o: Vec<String> = o.iter().map(|s| (*s).to_owned()).collect();
            let z = ScenarioConfig::load(name, None, &o).unwrap().zonoreach;
            (z.frt_model, z.frt_stretch, z.approach, z.target_metric)
        };
        let paper = (FrtModel::Local, 1, Approach::Brt, TargetMetric::Distance);
        let followed = (
            FrtModel::Rollout,
            16,
            Approach::PlanOnly,
            TargetMetric::Distance,
        );
        assert_eq!(plan("double-integrator", &[]), followed);
        assert_eq!(plan("pendulum", &[]), followed);
        assert_eq!(
            plan("dubins", &[]),
            (
                FrtModel::Rollout,
                16,
                Approach::Plan,
                TargetMetric::TimeToGo
            )
        );
        assert_eq!(plan("quad-integrator", &[]), paper);
        // Where the rollout tube does not apply, the unset plan keys are the paper's.
        assert_eq!(plan("dubins", &["zonoreach.model=identified"]), paper);
        assert_eq!(plan("double-integrator-chase", &[]), paper);
        let robust = [
            "zonoreach.robust=true",
            "zonoreach.disturbance_lo=[0.0,-0.1]",
            "zonoreach.disturbance_hi=[0.0,0.1]",
        ];
        assert_eq!(plan("double-integrator", &robust), paper);
        // ... and an explicit one is judged by the validation.
        let e = ScenarioConfig::load(
            "double-integrator",
            None,
            &[
                "zonoreach.model=identified".to_owned(),
                "zonoreach.frt_model=rollout".to_owned(),
            ],
        )
        .unwrap_err();
        assert!(e.to_string().contains("frt_model"), "{e}");
        // `plan` stands for the four keys; a later key wins.
        assert_eq!(plan("pendulum", &["zonoreach.plan=paper"]), paper);
        assert_eq!(
            plan(
                "dubins",
                &["zonoreach.plan=paper", "zonoreach.plan=adaptive"]
            ),
            plan("dubins", &[])
        );
        assert_eq!(
            plan(
                "pendulum",
                &["zonoreach.plan=paper", "zonoreach.frt_stretch=4"]
            ),
            (FrtModel::Local, 4, Approach::Brt, TargetMetric::Distance)
        );
        let file = "[zonoreach]\nplan = \"paper\"\napproach = \"plan\"\n";
        let z = ScenarioConfig::load("pendulum", Some(file), &[])
            .unwrap()
            .zonoreach;
        assert_eq!((z.frt_model, z.approach), (FrtModel::Local, Approach::Plan));
        let e = ScenarioConfig::load("pendulum", None, &["zonoreach.plan=fast".to_owned()])
            .unwrap_err();
        assert!(
            e.to_string().contains("zonoreach.plan") && e.to_string().contains("\"paper\""),
            "{e}"
        );
    }

    #[test]
    fn only_the_dubins_car_has_a_time_to_go() {
        for (name, has) in [
            ("dubins", true),
            ("pendulum", false),
            ("double-integrator", false),
            ("quad-integrator", false),
        ] {
            let m = ScenarioConfig::load(name, None, &[])
                .unwrap()
                .model()
                .unwrap();
            assert_eq!(m.has_time_to_go(), has, "{name}");
        }
    }

    #[test]
    fn presets_are_table_1() {
        let di = ScenarioConfig::load("double-integrator", None, &[]).unwrap();
        assert_eq!(
            (di.zonoreach.k, di.zonoreach.n_c, di.target_radius),
            (50, 5, 0.1)
        );
        let p = ScenarioConfig::load("pendulum", None, &[]).unwrap();
        assert_eq!(
            (p.zonoreach.k, p.model.u_max, p.target_radius),
            (15, 2.0, 0.05)
        );
        assert_eq!(
            p.pendulum().unwrap().gravity_model(),
            PendulumGravity::CentreOfMass
        );
        let pp = ScenarioConfig::load("pendulum-as-printed", None, &[]).unwrap();
        assert_eq!(
            pp.pendulum().unwrap().gravity_model(),
            PendulumGravity::AsPrinted
        );
        assert_eq!(di.zonoreach.brt, BrtBackend::Grid, "grid is the default");
        let e = ScenarioConfig::load("double-integrator", None, &["zonoreach.brt=exact".into()])
            .unwrap();
        assert_eq!(e.zonoreach.brt, BrtBackend::Exact);
        let q = ScenarioConfig::load("quad-integrator", None, &[]).unwrap();
        assert_eq!((q.x0.len(), q.zonoreach.brt), (4, BrtBackend::Exact));
        let d = ScenarioConfig::load("dubins", None, &[]).unwrap();
        assert_eq!(
            (d.zonoreach.k, d.zonoreach.n_c, d.target_radius, d.x0.len()),
            (40, 10, 0.5, 3)
        );
    }

    #[test]
    fn the_chase_presets_load_and_bad_target_paths_name_the_field() {
        for name in SCENARIOS {
            let c = ScenarioConfig::load(name, None, &[]).unwrap();
            assert_eq!(c.target_path.is_some(), name.ends_with("-chase"), "{name}");
        }
        let di = ScenarioConfig::load("double-integrator-chase", None, &[]).unwrap();
        assert_eq!(di.target_at(1.0).unwrap(), vec![0.7, 0.2]);
        let du = ScenarioConfig::load("dubins-chase", None, &[]).unwrap();
        assert_eq!(du.target_at(9.0).unwrap(), vec![2.0, 0.0, 0.0]);
        let field = |scenario: &str, o: &[&str]| {
            let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
            ScenarioConfig::load(scenario, None, &o).unwrap_err()
        };
        let di = "double-integrator-chase";
        let du = "dubins-chase";
        let e = field(du, &["target_path.times=[0.0,-1.0]"]);
        assert_eq!(e.field, "target_path.times");
        assert!(e.message.contains("strictly increasing"), "{e}");
        for (scenario, set, want) in [
            (di, "target_path.velocity=[nan,0]", "target_path.velocity"),
            (di, "target_path.velocity=[1]", "target_path.velocity"),
            (di, "target_path.velocity=[1e300,0]", "target_path.velocity"),
            (di, "target_path.times=[0.0]", "target_path.times"),
            (du, "target_path.times=[0.0,inf]", "target_path.times"),
            (du, "target_path.times=[1.0,2.0]", "target_path.times"),
            (du, "target_path.times=[0.0,1.0,2.0]", "target_path.points"),
            (
                du,
                "target_path.points=[[0.5,0,0],[nan,0,0]]",
                "target_path.points[1]",
            ),
            (
                du,
                "target_path.points=[[0.5,0,0],[1,0]]",
                "target_path.points[1]",
            ),
        ] {
            assert_eq!(field(scenario, &[set]).field, want, "{set}");
        }
        assert_eq!(field(du, &["target=[0,0,0]"]).field, "target");
        assert_eq!(field(du, &["target_path.kind=bogus"]).field, "");
        assert_eq!(field(di, &["zonoreach.robust=true"]).field, "target_path");
        // A path on a static preset, from the command line.
        let c = ScenarioConfig::load(
            "double-integrator",
            None,
            &[
                "target_path.kind=constant-velocity".into(),
                "target_path.velocity=[0.1,0]".into(),
            ],
        )
        .unwrap();
        assert!(c.target_path.is_some());
        // A file for the chase preset's system is accepted.
        let c = ScenarioConfig::load(di, Some("system = \"double-integrator\"\n"), &[]).unwrap();
        assert_eq!(c.x0, vec![0.0, 0.0]);
    }

    #[test]
    fn the_example_file_is_the_default() {
        let text = include_str!("../scenarios/double-integrator.toml");
        let from_file = ScenarioConfig::load("double-integrator", Some(text), &[]).unwrap();
        assert_eq!(
            from_file,
            ScenarioConfig::preset(SystemKind::DoubleIntegrator)
        );
    }

    #[test]
    fn a_number_too_large_for_an_f64_and_a_negative_damping_say_so() {
        let e = ScenarioConfig::load("pendulum", None, &["time_limit=1e400".into()])
            .expect_err("out of range")
            .to_string();
        assert!(e.contains("out of the range of a 64-bit float"), "{e}");
        let e = ScenarioConfig::load("pendulum", None, &["model.damping=-5".into()])
            .expect_err("negative")
            .to_string();
        assert!(e.contains("must be zero or positive"), "{e}");
        assert!(ScenarioConfig::load("pendulum", None, &["model.damping=0".into()]).is_ok());
    }

    #[test]
    fn sizes_derived_from_settings_are_bounded_and_named() {
        let bad = |set: &[&str], field: &str, says: &str| {
            let set: Vec<String> = set.iter().map(|s| (*s).to_owned()).collect();
            let e = ScenarioConfig::load("double-integrator", None, &set)
                .expect_err("must be refused")
                .to_string();
            assert!(e.contains(field) && e.contains(says), "{set:?}: {e}");
        };
        // ~1e301 steps; 1e6 + 1 steps; a period of 1e300 s; n_c past the FRT horizon.
        bad(&["dt=1e-300"], "time_limit", "at most 1000000");
        bad(
            &["dt=1e-5", "time_limit=10.00001"],
            "time_limit",
            "at most 1000000",
        );
        bad(&["dt=1e300"], "dt", "longest sampling period");
        bad(
            &["zonoreach.n_c=1000000000"],
            "zonoreach.n_c",
            "FRT horizon",
        );
        bad(&["zonoreach.n_c=51"], "zonoreach.n_c", "zonoreach.k = 50");
        // The bounds themselves are allowed.
        let ok = [
            "dt=1e-5".to_owned(),
            "time_limit=10".to_owned(),
            "zonoreach.n_c=50".to_owned(),
        ];
        assert!(ScenarioConfig::load("double-integrator", None, &ok).is_ok());
        assert!(
            ScenarioConfig::load(
                "double-integrator",
                None,
                &["dt=60".into(), "time_limit=60".into()]
            )
            .is_ok()
        );
    }

    #[test]
    fn file_and_overrides_merge_over_the_preset() {
        let file = "[zonoreach]\nk = 30\nchattering = \"low-pass\"\n";
        let c = ScenarioConfig::load(
            "double-integrator",
            Some(file),
            &[
                "x0=[0.4, 0.1]".into(),
                "zonoreach.n_c=3".into(),
                "zonoreach.chattering=hysteresis".into(),
            ],
        )
        .unwrap();
        assert_eq!(c.zonoreach.k, 30);
        assert_eq!(c.zonoreach.n_c, 3);
        assert_eq!(
            c.zonoreach.chattering,
            zonoreach_core::policy::ChatteringMode::Hysteresis
        );
        assert_eq!(c.x0, vec![0.4, 0.1]);
        assert_eq!(c.target_radius, 0.1, "untouched fields keep the preset");
    }

    #[test]
    fn settings_that_would_fail_inside_the_loop_are_refused_with_their_limit() {
        // Each of these passed the validation once and then failed at the first replan (a grid
        // box of 1e308, 1e8 CFL steps, e^(A dt) overflowing) or in the plant (RK4 unstable).
        let e = |scenario: &str, o: &[&str]| {
            let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
            ScenarioConfig::load(scenario, None, &o)
                .unwrap_err()
                .to_string()
        };
        let di = "double-integrator";
        assert!(e(di, &["zonoreach.box_margin=1e308"]).contains("[0, 100]"));
        assert!(e(di, &["zonoreach.brt_horizon_factor=1e6"]).contains("(0, 10]"));
        assert!(e(di, &["zonoreach.cfl=1e-10"]).contains("[0.05, 1]"));
        assert!(e(di, &["zonoreach.min_box_extent=1e300"]).contains("(0, 1e6]"));
        assert!(e(di, &["zonoreach.intermediate_radius=1e300"]).contains("(0, 1e6]"));
        assert!(e(di, &["zonoreach.hysteresis_band=1e300"]).contains("[0, 1e6]"));
        assert!(e(di, &["x0=[1.7e308, 1e308]"]).contains("x0: entry 1.7e308"));
        assert!(e(di, &["target=[0, -2e6]"]).contains("target"));
        assert!(e(di, &["target_radius=1e7"]).contains("target_radius"));
        assert!(e(di, &["model.u_max=1e7"]).contains("model.u_max"));
        // The pendulum's fastest rate at Table 1's values: 3.9117 1/s, so dt <= 0.2556 s.
        let p = "pendulum";
        let g = e(p, &["model.gravity=5e5"]);
        assert!(g.starts_with("dt:") && g.contains("fastest rate"), "{g}");
        assert!(e(p, &["model.length=1.7e-5"]).contains("fastest rate"));
        assert!(e(p, &["model.mass=5.7e-11"]).contains("fastest rate"));
        assert!(e(p, &["dt=0.3"]).contains("use dt <= 2.556e-1 s"));
        assert!(ScenarioConfig::load(p, None, &["dt=0.25".into()]).is_ok());
        // The look-ahead: rate k dt <= 20, i.e. k <= 511 at dt = 0.01 (k is capped at 128 by the
        // FRT capacity anyway), k <= 20 at dt = 0.25.
        let k = e(p, &["dt=0.25", "zonoreach.k=21", "zonoreach.n_c=5"]);
        assert!(
            k.starts_with("zonoreach.k:") && k.contains("use k <= 20"),
            "{k}"
        );
        assert!(
            ScenarioConfig::load(p, None, &["dt=0.25".into(), "zonoreach.k=20".into()]).is_ok()
        );
        let c = ScenarioConfig::preset(SystemKind::Pendulum);
        let rate = c.pendulum().unwrap().fastest_rate();
        assert!((rate - (0.15 + (0.15f64.powi(2) + 4.0 * 14.715).sqrt()) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn bad_configurations_name_the_field() {
        let e = |file: Option<&str>, o: &[&str]| {
            let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
            ScenarioConfig::load("double-integrator", file, &o)
                .unwrap_err()
                .to_string()
        };
        assert!(e(None, &["target_radius=-1"]).contains("target_radius"));
        assert!(e(None, &["zonoreach.k=500"]).contains("zonoreach.k"));
        assert!(e(None, &["x0=[1.0]"]).contains("x0"));
        assert!(e(None, &["x0=[nan, 0.0]"]).contains("x0"));
        assert!(e(None, &["dt=0"]).contains("dt"));
        assert!(e(None, &["zonoreach.cfl=1.5"]).contains("zonoreach.cfl"));
        assert!(
            e(None, &["zonoreach.exact_intermediate_radius=0.0"])
                .contains("zonoreach.exact_intermediate_radius")
        );
        assert!(e(Some("bogus = 1\n"), &[]).contains("bogus"));
        assert!(e(Some("[zonoreach]\ngrid = 3\n"), &[]).contains("grid"));
        assert!(e(Some("system = \"dubins\"\n"), &[]).contains("system"));
        assert!(
            e(None, &["zonoreach.k=abc"]).contains("zonoreach.k")
                || e(None, &["zonoreach.k=abc"]).contains("invalid type")
        );
        assert!(e(Some("this is not toml"), &[]).contains("config file"));
        assert!(
            ScenarioConfig::load("cartpole", None, &[])
                .unwrap_err()
                .to_string()
                .contains("unknown scenario")
        );
        assert!(e(None, &["model.u_max=0"]).contains("model.u_max"));
        assert!(
            e(None, &["zonoreach.brt=hj"]).contains("brt")
                || e(None, &["zonoreach.brt=hj"]).contains("unknown variant")
        );
        assert!(
            e(
                None,
                &["zonoreach.brt=exact", "zonoreach.brt_horizon_factor=3"]
            )
            .contains("zonoreach.brt_horizon_factor")
        );
        let q = ScenarioConfig::load("quad-integrator", None, &["zonoreach.brt=grid".into()])
            .unwrap_err();
        assert_eq!(q.field, "zonoreach.brt");
        assert!(q.to_string().contains("exact"), "{q}");
    }

    #[test]
    fn bad_identification_settings_name_the_field() {
        let e = |o: &str| {
            let o = vec!["zonoreach.model=identified".to_string(), o.to_string()];
            ScenarioConfig::load("dubins", None, &o)
                .unwrap_err()
                .to_string()
        };
        // The Dubins car has n = 3: the regression has 5 unknowns per component.
        let forgetting = "zonoreach.identify_forgetting: must be a forgetting factor in (0, 1]";
        let noise_count = "zonoreach.identify_noise: must be one standard deviation per state";
        let noise_sd = "zonoreach.identify_noise: must be finite standard deviations";
        let noise_weight = "zonoreach.identify_noise_weight: must be a finite weight";
        let oe_ridge = "zonoreach.identify_output_error_ridge: must be a finite weight";
        let mut cases = vec![
            (
                "zonoreach.identify_output_error=21".to_string(),
                "zonoreach.identify_output_error: must be 0 (no output-error refinement) to 20",
            ),
            (
                "zonoreach.identify_window=4".to_string(),
                "zonoreach.identify_window: must be at least n + 2",
            ),
            (
                "zonoreach.identify_window=65".into(),
                "zonoreach.identify_window",
            ),
            (
                "zonoreach.identify_prior_weight=-1".into(),
                "zonoreach.identify_prior_weight",
            ),
            (
                "zonoreach.identify_prior_weight=inf".into(),
                "zonoreach.identify_prior_weight",
            ),
            (
                "zonoreach.identify_min_excitation=2".into(),
                "zonoreach.identify_min_excitation",
            ),
            (
                "zonoreach.startup_steps=4".into(),
                "zonoreach.startup_steps: must be at least n + 2",
            ),
            (
                "zonoreach.replan=planner".into(),
                "zonoreach.model: must be \"jacobian\" with replan = \"planner\"",
            ),
            (
                "zonoreach.identify_state_after=65".into(),
                "zonoreach.identify_state_after: must be 0 (fit the state columns from the first \
                 fit) to 64",
            ),
            ("zonoreach.identify_noise=[0.01,0.01]".into(), noise_count),
            (
                "zonoreach.identify_noise=[0.01,-0.01,0.02]".into(),
                noise_sd,
            ),
        ];
        for bad in ["0", "1.5", "nan", "-0.5"] {
            cases.push((format!("zonoreach.identify_forgetting={bad}"), forgetting));
        }
        for bad in ["-1", "nan", "inf"] {
            cases.push((
                format!("zonoreach.identify_noise_weight={bad}"),
                noise_weight,
            ));
            cases.push((
                format!("zonoreach.identify_noise=[0.01,0.01,{bad}]"),
                noise_sd,
            ));
            cases.push((
                format!("zonoreach.identify_output_error_ridge={bad}"),
                oe_ridge,
            ));
        }
        for (set, want) in &cases {
            let got = e(set);
            assert!(got.starts_with(want), "{set}: {got}");
        }
        assert!(e("zonoreach.identify_prior=bogus").contains("zonoreach.identify_prior"));
        assert!(e("zonoreach.model=bogus").contains("zonoreach.model"));
        // The Jacobian model ignores the identification settings; the same window is fine there.
        let ok = vec!["zonoreach.identify_window=4".to_string()];
        assert!(ScenarioConfig::load("dubins", None, &ok).is_ok());
    }

    #[test]
    fn bad_uncertainty_and_robust_settings_name_the_field() {
        let e = |o: &[&str]| {
            let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
            ScenarioConfig::load("double-integrator", None, &o)
                .unwrap_err()
                .to_string()
        };
        let state = "plant.disturbance.on=state";
        assert!(
            e(&[
                state,
                "plant.disturbance.lo=[0,1]",
                "plant.disturbance.hi=[0,-1]"
            ])
            .starts_with("plant.disturbance: is not a box")
        );
        assert!(
            e(&[
                state,
                "plant.disturbance.lo=[0]",
                "plant.disturbance.hi=[0]"
            ])
            .starts_with("plant.disturbance.lo: has 1 entries")
        );
        assert!(e(&["plant.disturbance.lo=[0,1]"]).starts_with("plant.disturbance.on"));
        assert!(
            e(&["plant.noise.kind=gaussian", "plant.noise.level=[-1,0]"])
                .starts_with("plant.noise.level: entry -1")
        );
        assert!(
            e(&["plant.noise.kind=uniform", "plant.noise.level=[inf,0]"])
                .starts_with("plant.noise.level")
        );
        assert!(e(&["plant.seed=-3"]).starts_with("plant.seed: -3 is not an unsigned integer"));
        assert!(e(&["plant.seed=1.5"]).starts_with("plant.seed"));
        assert!(e(&["plant.mismatch.gain=0"]).starts_with("plant.mismatch.gain"));
        assert!(e(&["plant.mismatch.mass=-1"]).starts_with("plant.mismatch.mass"));
        assert!(e(&["plant.bogus=1"]).contains("bogus"));
        assert!(
            e(&["plant.mismatch.speed=1.1"])
                .starts_with("plant.mismatch.speed: the double-integrator has no speed")
        );
        assert!(
            e(&["plant.disturbance.pattern=against-command"])
                .starts_with("plant.disturbance.pattern")
        );
        assert!(
            e(&[
                "zonoreach.robust=true",
                "zonoreach.disturbance_lo=[0,0]",
                "zonoreach.disturbance_hi=[0,inf]"
            ])
            .starts_with("zonoreach.disturbance_hi")
        );
        assert!(e(&["zonoreach.robust=true"]).starts_with("zonoreach.disturbance_lo"));
        assert!(
            e(&[
                "zonoreach.robust=true",
                "zonoreach.disturbance_lo=[0,0.1]",
                "zonoreach.disturbance_hi=[0,-0.1]"
            ])
            .contains("not a valid box")
        );
        assert!(e(&["zonoreach.disturbance_hi=[0,0.1]"]).starts_with("zonoreach.robust"));
        // A pendulum mismatch that makes the plant's RK4 step unstable is refused up front.
        let p = ScenarioConfig::load("pendulum", None, &["plant.mismatch.length=1e-6".into()])
            .unwrap_err();
        assert_eq!(p.field, "plant.mismatch");
        let ok = ScenarioConfig::load(
            "double-integrator",
            None,
            &[
                state.into(),
                "plant.disturbance.lo=[0,-0.1]".into(),
                "plant.disturbance.hi=[0,0.1]".into(),
                "plant.seed=9223372036854775807".into(),
            ],
        )
        .unwrap();
        assert_eq!(ok.plant.seed, i64::MAX as u64);
    }
}
