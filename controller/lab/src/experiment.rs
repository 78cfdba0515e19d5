//! The paper's experiments run in-process from a [`ScenarioConfig`]: the system's model and
//! policy from the registry, the one closed loop with the plant in this process, and a
//! dimension-free result (rows, FRS polygons, the trajectory hash) for writing files.

use crate::in_process::InProcess;
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_contract::stats::Percentiles;
use zonoreach_contract::with_model;
use zonoreach_core::discretize::discretize;
use zonoreach_core::policy::BrtBackend;
use zonoreach_core::{Dynamics, Matrix, Vector};
use zonoreach_plant_sim::Plant;
use zonoreach_runtime::closed_loop::{Outcome, RunLog, control_loop};
use zonoreach_runtime::harness::{self, Feedback, FitRow, PolicyChoice};
use zonoreach_runtime::planner::PlannerStats;
use zonoreach_runtime::report::{IdentifyAccuracy, IdentifyFigures, SolverSummary};
use zonoreach_runtime::trajectory::{
    FrsSnapshot, Row, frs_snapshots, rows_of, sha256_hex, trajectory_bytes,
};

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
    /// The planner schedule's figures (`schedule.replan = "planner"`).
    pub planner: Option<PlannerStats>,
    /// The identified model's figures, with their accuracy against the scenario's model.
    pub identify: Option<IdentifyFigures>,
    /// Whether the policy's step allocates (measured; the book).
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
    let angles: &[usize] = config.model().map_or(
        &[],
        |m| zonoreach_contract::with_model!(m, d => d.angle_axes()),
    );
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

/// Why an in-process experiment could not run ([`simulate`], [`simulate_policy`]).
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The configuration does not validate; the message names the field.
    #[error(transparent)]
    Config(#[from] zonoreach_contract::scenario::ConfigError),
    /// The scenario's model refuses its parameters; fix the scenario's model.
    #[error(transparent)]
    Model(#[from] zonoreach_core::ModelError),
    /// The policy does not exist for the scenario, or its construction failed.
    #[error(transparent)]
    Build(#[from] harness::BuildError),
    /// The scenario's plant cannot be built (its model or x0).
    #[error(transparent)]
    Plant(#[from] zonoreach_plant_sim::PlantSetupError),
}

fn run_with<D: Dynamics + zonoreach_contract::scenario::FromModel>(
    dynamics: D,
    policy: &mut dyn Feedback<D::State>,
    config: &ScenarioConfig,
    grid_nodes: usize,
) -> Result<Experiment, ExperimentError> {
    // `dynamics` is the scenario's model: the identified models' reference here (the plant
    // runs its own, `[plant.mismatch]`; an identified policy is not given it).
    let plant = Plant::<D>::for_scenario(config)?;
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
    match (policy, config.zonoreach.brt.backend) {
        (PolicyChoice::ZonoReach, BrtBackend::Grid) => config.system.grid_nodes(),
        _ => 0,
    }
}

/// Runs the ZonoReach experiment of `config` in-process.
///
/// # Errors
/// An [`ExperimentError`] if the model or the policy cannot be built from the (validated)
/// configuration.
pub fn simulate(config: &ScenarioConfig) -> Result<Experiment, ExperimentError> {
    simulate_policy(config, PolicyChoice::ZonoReach)
}

/// Runs the experiment of `config` in-process with the policy `choice`.
///
/// # Errors
/// [`ExperimentError::Config`] if the configuration is invalid, [`ExperimentError::Build`] if
/// the policy does not exist for the scenario or cannot be built, [`ExperimentError::Model`] or
/// [`ExperimentError::Plant`] if the model or the plant cannot be built.
pub fn simulate_policy(
    config: &ScenarioConfig,
    choice: PolicyChoice,
) -> Result<Experiment, ExperimentError> {
    config.validate()?;
    let nodes = grid_nodes_for(config, choice);
    let model = config.model()?;
    with_model!(model, d => {
        let mut p = harness::build(d, config, choice)?;
        run_with(d, p.as_mut(), config, nodes)
    })
}
