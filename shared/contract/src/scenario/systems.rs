//! Every system, declared once: [`SYSTEMS`], one [`SystemSpec`] per [`SystemKind`], holds what
//! the rest of the project learns about a system: its name and wire id, the parameters it
//! reads, its grid, its preset (Table 1), its study grid, its plot labels and which references
//! and baselines apply. The model itself (its equations and Jacobians) is the core's
//! (`zonoreach_core::model`); [`Model`](super::Model) names it.
//!
//! Adding a system: its model in `zonoreach_core::model`; here a [`SystemKind`] variant and a
//! [`SYSTEMS`] row; its wire id in the contract's list ([`SystemId`]); and, for a new model
//! type, a [`Model`](super::Model) variant with its constructor (`registry.rs`). A closed-form
//! minimum time or a tuned baseline, if it has one, is the baselines' (`zonoreach-baselines`).

use serde::{Deserialize, Serialize};

use crate::ipc::SystemId;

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
    /// system of the exact BRT backend. The grid backend cannot run it.
    QuadIntegrator,
}

/// A physical parameter of `[model]` a system reads besides `u_max` (the handshake sends it;
/// `[plant.mismatch]` may scale it, except gravity).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parameter {
    /// Pendulum mass m (kg).
    Mass,
    /// Pendulum length l (m).
    Length,
    /// Pendulum viscous damping b.
    Damping,
    /// Gravitational acceleration g.
    Gravity,
    /// Dubins forward speed V.
    Speed,
}

impl Parameter {
    /// Its key in `[model]` and `[plant.mismatch]`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Mass => "mass",
            Self::Length => "length",
            Self::Damping => "damping",
            Self::Gravity => "gravity",
            Self::Speed => "speed",
        }
    }
}

/// A system's experiment (Table 1, with our choices where the paper leaves them open): what
/// [`ScenarioConfig::paper_preset`](super::ScenarioConfig::paper_preset) makes of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PresetSpec {
    /// Initial state x0.
    pub x0: &'static [f64],
    /// Target centre.
    pub target: &'static [f64],
    /// Target radius.
    pub target_radius: f64,
    /// Sampling period (s).
    pub dt: f64,
    /// Simulated time limit (s).
    pub time_limit: f64,
    /// Input bound.
    pub u_max: f64,
    /// FRT horizon k and control horizon n_c.
    pub k_n_c: (usize, usize),
    /// The intermediate radius of the grid and the exact backend.
    pub intermediate_radius: (f64, f64),
    /// The identified model's start-up steps.
    pub startup_steps: usize,
    /// The planner thread's delay (periods): a replan's time on this system, with room.
    pub plan_delay: usize,
    /// Whether only the exact BRT backend runs it (n > 3).
    pub exact_only: bool,
    /// Whether its preset plans adaptively (`zonoreach.plan.preset = "adaptive"`).
    pub adaptive: bool,
}

/// Everything the project knows of a system besides its model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SystemSpec {
    /// The system.
    pub kind: SystemKind,
    /// Its scenario name.
    pub name: &'static str,
    /// Its id on the wire (every message's header).
    pub wire: SystemId,
    /// State dimension n.
    pub dim: usize,
    /// The `[model]` parameters it reads besides `u_max`.
    pub parameters: &'static [Parameter],
    /// BRT grid nodes per axis with the grid backend (0: the exact backend only).
    pub grid_nodes: usize,
    /// Its experiment.
    pub preset: PresetSpec,
    /// The horizon study's starts (a `--starts` value), if it has one.
    pub study_starts: Option<&'static str>,
    /// Plot labels, a quantity and its unit: the state plane's x and y axes, the control (a
    /// plot puts the CSV column before each: `x0 = position (m)`).
    pub labels: [&'static str; 3],
    /// Whether its minimum time has a closed form (`zonoreach_baselines::closed_form_reference`):
    /// the sweep's reference and the controller's proof of `unreachable`.
    pub closed_form_min_time: bool,
    /// Whether the linear baselines (time-optimal bang-bang, linear MPC) apply.
    pub linear_baselines: bool,
    /// Whether the NMPC baselines apply.
    pub nmpc: bool,
}

const PENDULUM_PRESET: PresetSpec = PresetSpec {
    x0: &[core::f64::consts::PI / 12.0, 0.0],
    target: &[0.0, 0.0],
    target_radius: 0.05,
    dt: 0.01,
    time_limit: 10.0,
    u_max: 2.0,
    k_n_c: (15, 5),
    intermediate_radius: (0.01, 0.01),
    startup_steps: 4,
    // A 51^2 replan takes about 12 ms: 3 periods leave room for a loaded machine.
    plan_delay: 3,
    exact_only: false,
    adaptive: true,
};

const PENDULUM_PARAMETERS: &[Parameter] = &[
    Parameter::Mass,
    Parameter::Length,
    Parameter::Damping,
    Parameter::Gravity,
];

/// Every system, in [`SystemKind`]'s order.
pub const SYSTEMS: [SystemSpec; 5] = [
    SystemSpec {
        kind: SystemKind::DoubleIntegrator,
        name: "double-integrator",
        wire: SystemId::DoubleIntegrator,
        dim: 2,
        parameters: &[],
        grid_nodes: 81,
        preset: PresetSpec {
            x0: &[0.5, 0.25],
            target: &[0.0, 0.0],
            target_radius: 0.1,
            dt: 0.01,
            time_limit: 10.0,
            u_max: 1.0,
            k_n_c: (50, 5),
            // The exact backend's 0.005: mean excess over the minimum time from fifteen starts
            // 5.9 % against 6.9 % with 0.02 (book, "Exact vs grid from fifteen starts").
            intermediate_radius: (0.02, 0.005),
            startup_steps: 4,
            // An 81^2 replan takes 26-42 ms: n_c = 5 periods.
            plan_delay: 5,
            exact_only: false,
            adaptive: true,
        },
        study_starts: Some("grid:-1,1,20;-1,1,20"),
        labels: ["position (m)", "velocity (m/s)", "acceleration (m/s²)"],
        closed_form_min_time: true,
        linear_baselines: true,
        nmpc: false,
    },
    SystemSpec {
        kind: SystemKind::Pendulum,
        name: "pendulum",
        wire: SystemId::Pendulum,
        dim: 2,
        parameters: PENDULUM_PARAMETERS,
        grid_nodes: 51,
        preset: PENDULUM_PRESET,
        study_starts: Some("grid:-0.35,0.35,8;-0.6,0.6,5"),
        labels: [
            "angle theta (rad)",
            "angular velocity omega (rad/s)",
            "torque (N m)",
        ],
        closed_form_min_time: false,
        linear_baselines: false,
        nmpc: true,
    },
    SystemSpec {
        kind: SystemKind::PendulumAsPrinted,
        name: "pendulum-as-printed",
        wire: SystemId::PendulumAsPrinted,
        dim: 2,
        parameters: PENDULUM_PARAMETERS,
        grid_nodes: 51,
        preset: PENDULUM_PRESET,
        study_starts: None,
        labels: [
            "angle theta (rad)",
            "angular velocity omega (rad/s)",
            "torque (N m)",
        ],
        closed_form_min_time: false,
        linear_baselines: false,
        nmpc: true,
    },
    SystemSpec {
        kind: SystemKind::Dubins,
        name: "dubins",
        wire: SystemId::Dubins,
        dim: 3,
        parameters: &[Parameter::Speed],
        grid_nodes: 21,
        preset: PresetSpec {
            x0: &[-2.0, 0.5, core::f64::consts::FRAC_PI_6],
            target: &[0.0, 0.0, 0.0],
            target_radius: 0.5,
            dt: 0.01,
            time_limit: 20.0,
            u_max: 1.0,
            k_n_c: (40, 10),
            intermediate_radius: (0.05, 0.05),
            startup_steps: 5,
            // A 21^3 replan takes 40-50 ms at the median, up to 93 ms: all 10 periods of n_c.
            plan_delay: 10,
            exact_only: false,
            adaptive: true,
        },
        study_starts: Some("grid:-3,3,5;-3,3,5;-3.1416,1.5708,4"),
        labels: ["x (m)", "y (m)", "turn rate (rad/s)"],
        closed_form_min_time: true,
        linear_baselines: false,
        nmpc: true,
    },
    SystemSpec {
        kind: SystemKind::QuadIntegrator,
        name: "quad-integrator",
        wire: SystemId::QuadIntegrator,
        dim: 4,
        parameters: &[],
        grid_nodes: 0,
        // Our choice (not in the paper): from rest at x1 = 1 to the ball of radius 0.1 around
        // the origin of the full 4-D state. dt = 0.04 with k = 30 gives 1.2 s of look-ahead in
        // 30 zonotopes; n_c = 3 replans every 0.12 s; an exact replan takes about 15 µs, so
        // the planner's delay is one period.
        preset: PresetSpec {
            x0: &[1.0, 0.0, 0.0, 0.0],
            target: &[0.0, 0.0, 0.0, 0.0],
            target_radius: 0.1,
            dt: 0.04,
            time_limit: 20.0,
            u_max: 1.0,
            k_n_c: (30, 3),
            intermediate_radius: (0.02, 0.02),
            startup_steps: 6,
            plan_delay: 1,
            exact_only: true,
            adaptive: false,
        },
        study_starts: None,
        labels: ["position (m)", "velocity (m/s)", "snap (m/s⁴)"],
        closed_form_min_time: false,
        linear_baselines: false,
        nmpc: false,
    },
];

impl SystemKind {
    /// Every system, in order.
    pub const ALL: [Self; 5] = [
        Self::DoubleIntegrator,
        Self::Pendulum,
        Self::PendulumAsPrinted,
        Self::Dubins,
        Self::QuadIntegrator,
    ];

    /// Its declaration.
    #[must_use]
    pub fn spec(self) -> &'static SystemSpec {
        // SYSTEMS is in the enum's order (a test checks it).
        &SYSTEMS[self as usize]
    }

    /// State dimension.
    #[must_use]
    pub fn dim(self) -> usize {
        self.spec().dim
    }

    /// The scenario name (`double-integrator`, `pendulum`, `pendulum-as-printed`, `dubins`,
    /// `quad-integrator`).
    #[must_use]
    pub fn name(self) -> &'static str {
        self.spec().name
    }

    /// Parses a scenario name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        SYSTEMS.iter().find(|s| s.name == name).map(|s| s.kind)
    }

    /// The BRT grid nodes per axis of the system's ZonoReach policy with the grid backend (our
    /// choice; book), 0 for a system only the exact backend runs.
    #[must_use]
    pub fn grid_nodes(self) -> usize {
        self.spec().grid_nodes
    }
}
