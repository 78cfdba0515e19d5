//! The paper's experiments run in-process from a [`ScenarioConfig`]: the compiled grid and FRT
//! sizes per system, the closed loop, and a dimension-free result for writing files.

use crate::baseline::{SolveStats, SolveStatus};
use crate::harness::{self, Feedback, PolicyChoice};
use crate::sim::{self, Outcome, Record};
use sha2::{Digest, Sha256};
use zonoreach_core::hj::{SolverSettings, TimeIntegrator, UpwindScheme};
use zonoreach_core::policy::{BrtBackend, Chattering, ZonoReachSettings};
use zonoreach_core::{ChainOfIntegrators4, DoubleIntegrator, DubinsCar, Dynamics, Vector};
use zonoreach_plant_sim::Plant;
use zonoreach_shared::scenario::{
    BrtBackendName, ChatteringMode, IntegratorName, MAX_FRT_STEPS, ScenarioConfig, SchemeName,
    SystemKind,
};

/// BRT grid nodes per axis for the double integrator (our choice; README).
pub const GRID_DOUBLE_INTEGRATOR: usize = 81;
/// BRT grid nodes per axis for the pendulum.
pub const GRID_PENDULUM: usize = 51;
/// BRT grid nodes per axis for the Dubins car.
pub const GRID_DUBINS: usize = 21;

/// One row of a trajectory, for any state dimension (n <= 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Time (s).
    pub t: f64,
    /// State (first `n` entries).
    pub x: [f64; 4],
    /// Command applied from t.
    pub u: f64,
    /// Intermediate target.
    pub x_int: [f64; 4],
    /// V at the state.
    pub value: f64,
    /// Replan flag.
    pub replan: bool,
    /// Whether a command was applied at this row (false on the final row).
    pub commanded: bool,
}

/// An FRS (the one holding x_int) at one replan, projected on the first two state axes.
#[derive(Debug, Clone, PartialEq)]
pub struct FrsSnapshot {
    /// Replan time (s).
    pub t: f64,
    /// Polygon vertices in order.
    pub polygon: Vec<[f64; 2]>,
}

/// The result of one experiment.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// The configuration that ran.
    pub config: ScenarioConfig,
    /// State dimension.
    pub dim: usize,
    /// The outcome.
    pub outcome: Outcome,
    /// The trajectory.
    pub rows: Vec<Row>,
    /// FRS snapshots at every replan.
    pub frs: Vec<FrsSnapshot>,
    /// BRT grid nodes per axis (0 with the exact backend).
    pub grid_nodes: usize,
    /// SHA-256 (hex) of the trajectory bytes ([`sim::trajectory_bytes`]).
    pub trajectory_sha256: String,
    /// The `--policy` name.
    pub policy: &'static str,
    /// A baseline's solver counters (None for ZonoReach).
    pub solver_stats: Option<SolveStats>,
    /// A baseline's re-solves: (t, status, iterations).
    pub solves: Vec<(f64, SolveStatus, u32)>,
    /// Whether the policy's step allocates (measured; README).
    pub step_allocates: bool,
}

/// The policy settings of a configuration.
#[must_use]
pub fn policy_settings(c: &ScenarioConfig) -> ZonoReachSettings {
    let z = &c.zonoreach;
    let mut s = ZonoReachSettings::paper(z.k, z.n_c, c.dt);
    s.intermediate_radius = z.intermediate_radius;
    s.exact_intermediate_radius = z.exact_intermediate_radius;
    s.box_margin = z.box_margin;
    s.min_box_extent = z.min_box_extent;
    s.brt_horizon_factor = z.brt_horizon_factor;
    s.brt_early_stop = z.brt_early_stop;
    s.brt = match z.brt {
        BrtBackendName::Grid => BrtBackend::Grid,
        BrtBackendName::Exact => BrtBackend::Exact,
    };
    s.solver = SolverSettings {
        scheme: match z.scheme {
            SchemeName::FirstOrder => UpwindScheme::FirstOrder,
            SchemeName::Eno2 => UpwindScheme::Eno2,
            SchemeName::Weno5 => UpwindScheme::Weno5,
        },
        integrator: match z.integrator {
            IntegratorName::Rk1 => TimeIntegrator::Rk1,
            IntegratorName::Rk2 => TimeIntegrator::Rk2,
            IntegratorName::Rk3 => TimeIntegrator::Rk3,
        },
        cfl: z.cfl,
    };
    s.chattering = match z.chattering {
        ChatteringMode::Off => Chattering::Off,
        ChatteringMode::LowPass => Chattering::LowPass {
            alpha: z.low_pass_alpha,
        },
        ChatteringMode::Hysteresis => Chattering::Hysteresis {
            band: z.hysteresis_band,
        },
    };
    s.unreachable_patience = z.unreachable_patience;
    s
}

/// Vertices of a zonotope projected on axes 0 and 1 (centre c, generators g), in order.
#[must_use]
pub fn polygon_2d(c: [f64; 2], gens: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut g: Vec<[f64; 2]> = gens
        .iter()
        .filter(|v| v[0] != 0.0 || v[1] != 0.0)
        .map(|&v| {
            if v[1] < 0.0 || (v[1] == 0.0 && v[0] < 0.0) {
                [-v[0], -v[1]]
            } else {
                v
            }
        })
        .collect();
    g.sort_by(|a, b| a[1].atan2(a[0]).total_cmp(&b[1].atan2(b[0])));
    let mut p = [c[0], c[1]];
    for v in &g {
        p[0] -= v[0];
        p[1] -= v[1];
    }
    let mut out = Vec::with_capacity(2 * g.len() + 1);
    out.push(p);
    for sign in [2.0, -2.0] {
        for v in &g {
            p[0] += sign * v[0];
            p[1] += sign * v[1];
            out.push(p);
        }
    }
    out
}

fn run_with<D: Dynamics>(
    dynamics: D,
    policy: &mut dyn Feedback<D::State>,
    config: &ScenarioConfig,
    grid_nodes: usize,
) -> Result<Experiment, String> {
    let n = D::State::DIM;
    let x0 = D::State::from_fn(|i| config.x0[i]);
    let mut plant = Plant::new(dynamics, x0, config.dt).map_err(|e| e.to_string())?;
    let capacity = (config.time_limit / config.dt).ceil() as usize + 2;
    let mut log: Vec<Record<D::State>> = Vec::with_capacity(capacity);
    let mut frs = Vec::new();
    let mut gens = vec![[0.0; 2]; MAX_FRT_STEPS];
    let outcome = sim::run(&mut plant, policy, config.time_limit, &mut log, |p, t| {
        if let Some((c, len)) = p.frs_2d(&mut gens) {
            frs.push(FrsSnapshot {
                t,
                polygon: polygon_2d(c, &gens[..len]),
            });
        }
    });
    let mut hasher = Sha256::new();
    hasher.update(sim::trajectory_bytes(&log));
    let trajectory_sha256 = hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let arr = |v: D::State| {
        let mut a = [0.0; 4];
        for i in 0..n {
            a[i] = v[i];
        }
        a
    };
    let rows = log
        .iter()
        .map(|r| Row {
            t: r.t,
            x: arr(r.x),
            u: r.u,
            x_int: arr(r.x_int),
            value: r.value,
            replan: r.replan,
            commanded: r.source.is_some(),
        })
        .collect();
    Ok(Experiment {
        config: config.clone(),
        dim: n,
        outcome,
        rows,
        frs,
        grid_nodes,
        trajectory_sha256,
        policy: policy.name(),
        solver_stats: policy.solver_stats(),
        solves: policy.solves().to_vec(),
        step_allocates: policy.step_allocates(),
    })
}

/// The BRT grid nodes per axis of a system's ZonoReach policy with the grid backend (0 for the
/// chain of four integrators, which only the exact backend runs).
#[must_use]
pub fn grid_nodes(system: SystemKind) -> usize {
    match system {
        SystemKind::DoubleIntegrator => GRID_DOUBLE_INTEGRATOR,
        SystemKind::Pendulum | SystemKind::PendulumAsPrinted => GRID_PENDULUM,
        SystemKind::Dubins => GRID_DUBINS,
        SystemKind::QuadIntegrator => 0,
    }
}

/// Runs the ZonoReach experiment of `config` in-process.
///
/// # Errors
/// A message if the model or the policy cannot be built from the (validated) configuration.
pub fn simulate(config: &ScenarioConfig) -> Result<Experiment, String> {
    simulate_policy(config, PolicyChoice::ZonoReach)
}

/// Runs the experiment of `config` in-process with the policy `choice`.
///
/// # Errors
/// A message if the configuration is invalid, the policy does not exist for the scenario, or
/// the model or the policy cannot be built.
pub fn simulate_policy(
    config: &ScenarioConfig,
    choice: PolicyChoice,
) -> Result<Experiment, String> {
    config.validate().map_err(|e| e.to_string())?;
    let m = &config.model;
    let nodes = match config.zonoreach.brt {
        BrtBackendName::Grid => grid_nodes(config.system),
        BrtBackendName::Exact => 0,
    };
    match config.system {
        SystemKind::DoubleIntegrator => {
            let d = DoubleIntegrator::new(m.u_max).map_err(|e| e.to_string())?;
            let mut p = harness::build_2d(config, choice)?;
            run_with(d, p.as_mut(), config, nodes)
        }
        SystemKind::Pendulum | SystemKind::PendulumAsPrinted => {
            let d = config.pendulum().map_err(|e| e.to_string())?;
            let mut p = harness::build_2d(config, choice)?;
            run_with(d, p.as_mut(), config, nodes)
        }
        SystemKind::Dubins => {
            let d = DubinsCar::new(m.speed, m.u_max).map_err(|e| e.to_string())?;
            let mut p = harness::build_3d(config, choice)?;
            run_with(d, p.as_mut(), config, nodes)
        }
        SystemKind::QuadIntegrator => {
            let d = ChainOfIntegrators4::new(m.u_max).map_err(|e| e.to_string())?;
            let mut p = harness::build_4d(config, choice)?;
            run_with(d, p.as_mut(), config, nodes)
        }
    }
}
