//! The paper's experiments run in-process from a [`ScenarioConfig`]: the system's model and
//! policy from the registry, the one closed loop with the plant in this process, and a
//! dimension-free result (rows, FRS polygons, the trajectory hash) for writing files.

use crate::closed_loop::{self, InProcess, Outcome, Record, RunLog, control_loop};
use crate::harness::{self, Feedback, FitRow, PolicyChoice};
use crate::planner::PlannerStats;
use crate::report::{IdentifyAccuracy, IdentifyFigures, SolverSummary};
use sha2::{Digest, Sha256};
use zonoreach_core::discretize::discretize;
use zonoreach_core::policy::BrtBackend;
use zonoreach_core::{Dynamics, Matrix, Vector};
use zonoreach_plant_sim::Plant;
use zonoreach_shared::scenario::{ScenarioConfig, SystemKind};
use zonoreach_shared::stats::Percentiles;
use zonoreach_shared::with_model;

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
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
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
    /// SHA-256 (hex) of the trajectory bytes ([`trajectory_bytes`]).
    pub trajectory_sha256: String,
    /// The `--policy` name.
    pub policy: &'static str,
    /// A baseline's solver figures (None for ZonoReach).
    pub solver: Option<SolverSummary>,
    /// The planner schedule's figures (`replan = "planner"`).
    pub planner: Option<PlannerStats>,
    /// The identified model's figures, with their accuracy against the scenario's model.
    pub identify: Option<IdentifyFigures>,
    /// Whether the policy's step allocates (measured; README).
    pub step_allocates: bool,
    /// The plant's true state at the end (the last row holds the published one, which differs
    /// under sensor noise).
    pub true_final_state: Vec<f64>,
}

impl Experiment {
    /// The sign changes of the applied command (a command of 0 is its own sign) and the control
    /// effort, the sum of |u| dt over the applied commands: the `switches` and `control_effort`
    /// of a summary and of a sweep's row.
    #[must_use]
    pub fn control_figures(&self) -> (usize, f64) {
        let applied: Vec<f64> = self
            .rows
            .iter()
            .filter(|r| r.commanded)
            .map(|r| r.u)
            .collect();
        let sgn = |u: f64| {
            if u > 0.0 {
                1
            } else if u < 0.0 {
                -1
            } else {
                0
            }
        };
        let switches = applied
            .windows(2)
            .filter(|w| sgn(w[0]) != sgn(w[1]))
            .count();
        let effort: f64 = applied.iter().map(|u| u.abs() * self.config.dt).sum();
        (switches, effort)
    }
}

/// The distance from `x` to the centre of the target of `config`, angles the short way round:
/// what the target ball's radius bounds.
#[must_use]
pub fn target_distance(config: &ScenarioConfig, x: &[f64]) -> f64 {
    let angles: &[usize] = match config.system {
        SystemKind::Pendulum | SystemKind::PendulumAsPrinted => &[0],
        SystemKind::Dubins => &[2],
        _ => &[],
    };
    x.iter()
        .zip(&config.target)
        .enumerate()
        .map(|(i, (a, b))| {
            let d = a - b;
            let d = if angles.contains(&i) {
                zonoreach_core::model::wrap_angle(d)
            } else {
                d
            };
            d * d
        })
        .sum::<f64>()
        .sqrt()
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

/// The dimension-free rows of a log.
#[must_use]
pub fn rows_of<V: Vector>(records: &[Record<V>]) -> Vec<Row> {
    let arr = |v: V| {
        let mut a = [0.0; 4];
        for i in 0..V::DIM {
            a[i] = v[i];
        }
        a
    };
    records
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
        .collect()
}

/// The trajectory's exact bytes, hashed as `trajectory_sha256`: for every row, in order, the
/// little-endian f64 bytes of t, the `n` state components, u, the `n` intermediate-target
/// components, V and the replan flag (1.0 or 0.0). NaN values hash as their bit patterns. One
/// definition for `simulate`, `run` in lockstep and `run` in realtime (the plant's rows).
#[must_use]
pub fn trajectory_bytes(rows: &[Row], n: usize) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(rows.len() * 8 * (4 + 2 * n));
    for r in rows {
        let mut put = |v: f64| bytes.extend_from_slice(&v.to_le_bytes());
        put(r.t);
        for &x in &r.x[..n] {
            put(x);
        }
        put(r.u);
        for &x in &r.x_int[..n] {
            put(x);
        }
        put(r.value);
        put(if r.replan { 1.0 } else { 0.0 });
    }
    bytes
}

/// SHA-256 (hex) of bytes.
#[must_use]
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The FRS snapshots of a log as polygons.
#[must_use]
pub fn frs_snapshots(frs: &[closed_loop::FrsRaw]) -> Vec<FrsSnapshot> {
    frs.iter()
        .map(|(t, c, g, len)| FrsSnapshot {
            t: *t,
            polygon: polygon_2d(*c, &g[..*len]),
        })
        .collect()
}

fn run_with<D: Dynamics + zonoreach_shared::scenario::FromModel>(
    dynamics: D,
    policy: &mut dyn Feedback<D::State>,
    config: &ScenarioConfig,
    grid_nodes: usize,
) -> Result<Experiment, String> {
    // `dynamics` is the scenario's model: the identified models' reference here (the plant
    // runs its own, `[plant.mismatch]`; an identified policy is not given it).
    let plant = Plant::<D>::for_scenario(config).map_err(|e| e.to_string())?;
    let mut port = InProcess::new(plant);
    let mut log = RunLog::for_run(config.time_limit, config.dt, config.zonoreach.n_c);
    let outcome = match control_loop(
        policy,
        &mut port,
        config.dt,
        config.time_limit,
        &mut log,
        &mut (),
    ) {
        Ok(o) => o,
        Err(never) => match never {},
    };
    let rows = rows_of(&log.records);
    Ok(Experiment {
        config: config.clone(),
        dim: D::State::DIM,
        outcome,
        trajectory_sha256: sha256_hex(&trajectory_bytes(&rows, D::State::DIM)),
        rows,
        frs: frs_snapshots(&log.frs),
        grid_nodes,
        policy: policy.name(),
        solver: SolverSummary::of(policy.solver_stats(), policy.solves()),
        planner: policy.planner_stats(),
        identify: policy.identification().map(|(stats, fits)| {
            IdentifyFigures::of(stats, fits, config.dt, accuracy(&dynamics, fits, config.dt))
        }),
        step_allocates: policy.step_allocates(),
        true_final_state: {
            let x = port.plant().state();
            (0..D::State::DIM).map(|i| x[i]).collect()
        },
    })
}

/// The relative errors of the trusted fits against `model`'s Jacobian discretisation at the
/// same state and input (`None` without a trusted fit, or where the model fails there).
fn accuracy<D: Dynamics>(
    model: &D,
    fits: &[FitRow<D::State>],
    dt: f64,
) -> Option<IdentifyAccuracy> {
    let frob = |m: <D::State as Vector>::Matrix| {
        let n = D::State::DIM;
        (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| m.get(i, j).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let id = <<D::State as Vector>::Matrix as Matrix<D::State>>::IDENTITY;
    let (mut a, mut ai, mut b) = (Vec::new(), Vec::new(), Vec::new());
    for f in fits.iter().filter(|f| f.trusted) {
        let lin = model.linearize(f.x, f.u_prev).ok()?;
        let truth = discretize(&lin, dt).ok()?;
        let err = frob(f.ad - truth.ad);
        a.push(err / frob(truth.ad));
        ai.push(err / frob(truth.ad - id));
        b.push((f.bd - truth.bd).length() / truth.bd.length());
    }
    (!a.is_empty()).then(|| IdentifyAccuracy {
        a_d: Percentiles::of(&mut a),
        a_d_minus_i: Percentiles::of(&mut ai),
        b_d: Percentiles::of(&mut b),
    })
}

/// The BRT grid nodes per axis that the run of `config` with `policy` uses: the system's grid
/// with ZonoReach's grid backend, else 0 (the exact backend, a baseline).
#[must_use]
pub fn grid_nodes_for(config: &ScenarioConfig, policy: PolicyChoice) -> usize {
    match (policy, config.zonoreach.brt) {
        (PolicyChoice::ZonoReach, BrtBackend::Grid) => config.system.grid_nodes(),
        _ => 0,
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
    let nodes = grid_nodes_for(config, choice);
    let model = config.model().map_err(|e| e.to_string())?;
    with_model!(model, d => {
        let mut p = harness::build(d, config, choice)?;
        run_with(d, p.as_mut(), config, nodes)
    })
}
