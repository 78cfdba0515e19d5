//! The presets: Table 1's experiments ([`ScenarioConfig::paper_preset`]), with the adaptive
//! plan ([`ScenarioConfig::preset`]), and the moving-target presets
//! ([`ScenarioConfig::preset_named`]).

use zonoreach_core::policy::{BrtBackend, ZonoReachSettings};

use super::{
    ModelConfig, PlantConfig, ScenarioConfig, SystemKind, TargetPathConfig, TargetPathKind,
};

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
        // Table 1's k and n_c, the intermediate radius of both backends `r_int`, the start-up
        // phase of an identified model and the planner thread's delay; the rest the defaults.
        let zr = |(k, n_c), r_int, startup_steps, plan_delay| {
            let mut z = ZonoReachSettings::paper(k, n_c);
            z.brt.intermediate_radius = r_int;
            z.brt.exact_intermediate_radius = r_int;
            z.identify.startup_steps = startup_steps;
            z.schedule.plan_delay = plan_delay;
            z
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
                // The exact backend's intermediate radius 0.005: mean excess over the minimum
                // time from fifteen starts 5.9 % against 6.9 % with 0.02 (book, "Exact vs grid
                // from fifteen starts"). Planner: an 81^2 replan takes 26-42 ms, so the delay
                // is n_c = 5 periods (50 ms).
                zonoreach: {
                    let mut z = zr((50, 5), 0.02, 4, 5);
                    z.brt.exact_intermediate_radius = 0.005;
                    z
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
                zonoreach: zr((15, 5), 0.01, 4, 3),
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
                zonoreach: zr((40, 10), 0.05, 5, 10),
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
                // Planner: an exact replan takes about 15 µs, so the next period.
                zonoreach: {
                    let mut z = zr((30, 3), 0.02, 6, 1);
                    z.brt.backend = BrtBackend::Exact;
                    z
                },
                plant: PlantConfig::default(),
                target_path: None,
            },
        }
    }

    /// The preset of a scenario name ([`SCENARIOS`]): a system's ([`ScenarioConfig::preset`])
    /// or a moving-target preset: `double-integrator-chase`, the double integrator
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
}
