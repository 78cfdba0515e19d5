//! The presets: Table 1's experiments ([`ScenarioConfig::paper_preset`]), with the adaptive
//! plan ([`ScenarioConfig::preset`]), and the moving-target presets
//! ([`ScenarioConfig::preset_named`]).

use zonoreach_core::policy::{BrtBackend, ZonoReachSettings};

use super::{
    ModelConfig, PlantConfig, PresetSpec, SYSTEMS, ScenarioConfig, SystemKind, TargetPathConfig,
    TargetPathKind,
};

/// The scenarios `load` knows: the systems' presets, then the moving-target presets.
pub const SCENARIOS: [&str; SYSTEMS.len() + CHASES.len()] = scenarios();

/// The moving-target presets ([`ScenarioConfig::preset_named`]).
const CHASES: [&str; 2] = ["double-integrator-chase", "dubins-chase"];

const fn scenarios() -> [&'static str; SYSTEMS.len() + CHASES.len()] {
    let mut out = [""; SYSTEMS.len() + CHASES.len()];
    let mut i = 0;
    while i < SYSTEMS.len() {
        out[i] = SYSTEMS[i].name;
        i += 1;
    }
    while i < out.len() {
        out[i] = CHASES[i - SYSTEMS.len()];
        i += 1;
    }
    out
}

impl ScenarioConfig {
    /// Table 1's experiment for `system`, with our defaults for what the paper leaves open and,
    /// where its declaration says so ([`PresetSpec::adaptive`]), the adaptive plan
    /// ([`ZonoReachSettings::with_adaptive_plan`], ranked by time to go on a model that has
    /// one).
    #[must_use]
    pub fn preset(system: SystemKind) -> Self {
        let mut c = Self::paper_preset(system);
        if system.spec().preset.adaptive {
            let time_to_go = c.model().is_ok_and(|m| m.has_time_to_go());
            c.zonoreach = c.zonoreach.with_adaptive_plan(time_to_go);
        }
        c
    }

    /// Table 1's experiment for `system` ([`SystemSpec::preset`](super::SystemSpec)) with
    /// Algorithm 1's plan and every other setting at its default.
    #[must_use]
    pub fn paper_preset(system: SystemKind) -> Self {
        let p: &PresetSpec = &system.spec().preset;
        let mut z = ZonoReachSettings::paper(p.k_n_c.0, p.k_n_c.1);
        (z.brt.intermediate_radius, z.brt.exact_intermediate_radius) = p.intermediate_radius;
        if p.exact_only {
            z.brt.backend = BrtBackend::Exact;
        }
        z.identify.startup_steps = p.startup_steps;
        z.schedule.plan_delay = p.plan_delay;
        Self {
            system,
            x0: p.x0.to_vec(),
            target: p.target.to_vec(),
            target_radius: p.target_radius,
            dt: p.dt,
            time_limit: p.time_limit,
            model: ModelConfig {
                u_max: p.u_max,
                mass: 1.0,
                length: 1.0,
                damping: 0.05,
                gravity: 9.81,
                speed: 1.0,
            },
            zonoreach: z,
            plant: PlantConfig::default(),
            target_path: None,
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
