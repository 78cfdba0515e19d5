//! The controller process's report to the launcher and the run's `summary.json`, as Rust types
//! defined once (serde). The controller writes [`ControllerReport`], the launcher reads it
//! back (an unknown or renamed field, or a missing required one, is an error naming it; an
//! absent `Option` field reads as `None`) and writes [`Summary`],
//! the same type `zonoreach simulate` writes; the plant's report is
//! [`zonoreach_contract::report::PlantReport`].

use crate::closed_loop::Status;
use crate::planner::PlannerStats;
use crate::trajectory::{FrsSnapshot, Row};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use zonoreach_baselines::{SolveStats, SolveStatus};
use zonoreach_contract::ipc::Mode;
use zonoreach_contract::report::{PlantFigures, RejectedByReason};
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_contract::stats::Percentiles;

/// The identified model's figures (`zonoreach.model = "identified"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct IdentifyFigures {
    /// Replans with their own fit (excitation at or above `identify.min_excitation`).
    pub trusted_fits: usize,
    /// Replans that kept the previous trusted fit (excitation below the minimum, or no
    /// solution).
    pub fallbacks: usize,
    /// Fits tried before any was trusted: each one more step of the start-up excitation.
    pub startup_extensions: usize,
    /// Replans before any trusted fit planned with the Jacobian prior's model
    /// (`identify.prior = "jacobian"`, which has no start-up excitation).
    pub prior_models: usize,
    /// Steps of start-up excitation applied.
    pub excitation_steps: usize,
    /// Their time (s): the start-up phase's length.
    pub startup_time_s: f64,
    /// The excitation (the sine of the angle between the input's scaled column and the span of
    /// the states' and the constant's) of the replans' own, trusted, fits: percentiles.
    pub excitation: Percentiles,
    /// The least excitation of every fit made (trusted or not); 0 when none was made.
    pub excitation_min: f64,
    /// Fits refined by the output-error steps (`identify.output_error`; 0 without).
    pub refined_fits: usize,
    /// Output-error refinements that failed, where the equation-error fit was used as it is.
    pub refine_failures: usize,
    /// Against the scenario's model (its Jacobians at each replan's state and input, exact
    /// ZOH): `simulate` only (the controller process is not given the model; null in `run`).
    #[serde(default)]
    pub accuracy: Option<IdentifyAccuracy>,
}

/// The identified models' relative errors against the Jacobian discretisation, over the
/// replans' own (trusted) fits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct IdentifyAccuracy {
    /// ||A_d - A_d,J||_F / ||A_d,J||_F.
    pub a_d: Percentiles,
    /// ||A_d - A_d,J||_F / ||A_d,J - I||_F: the error in what A_d adds to the identity (the
    /// dynamics' part; A_d itself is within dt of I).
    pub a_d_minus_i: Percentiles,
    /// ||B_d - B_d,J|| / ||B_d,J||.
    pub b_d: Percentiles,
}

impl IdentifyFigures {
    /// The figures of a run's counts and fits; `accuracy` from the caller, who has the model.
    #[must_use]
    pub fn of<V: zonoreach_core::Vector>(
        stats: zonoreach_core::policy::IdentifyStats,
        fits: &[crate::harness::FitRow<V>],
        dt: f64,
        accuracy: Option<IdentifyAccuracy>,
    ) -> Self {
        Self {
            trusted_fits: stats.trusted,
            fallbacks: stats.fallbacks,
            startup_extensions: stats.startup_extensions,
            prior_models: stats.prior_models,
            excitation_steps: stats.excitation_steps,
            startup_time_s: stats.excitation_steps as f64 * dt,
            excitation: Percentiles::of(
                &mut fits
                    .iter()
                    .filter(|f| f.trusted)
                    .map(|f| f.excitation)
                    .collect::<Vec<f64>>(),
            ),
            excitation_min: if stats.excitation_max > 0.0 {
                stats.excitation_min
            } else {
                0.0
            },
            refined_fits: stats.refined,
            refine_failures: stats.refine_failures,
            accuracy,
        }
    }
}

/// One re-solve of a baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct SolveRecord {
    /// Time of the re-solve (s).
    pub t: f64,
    /// The solver's status name.
    pub status: String,
    /// Iterations.
    pub iterations: u32,
}

/// A baseline's solver figures (absent for ZonoReach): counters, iterations per re-solve (p50
/// and max), the count of each status, and every re-solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct SolverSummary {
    /// Solves attempted.
    pub solves: u64,
    /// Solves whose result was rejected.
    pub fallbacks: u64,
    /// Median iterations per re-solve (nearest rank, lower).
    pub iterations_p50: u32,
    /// Most iterations of one solve.
    pub iterations_max: u32,
    /// Re-solves per status name.
    pub status_counts: BTreeMap<String, u64>,
    /// Every re-solve.
    pub per_solve: Vec<SolveRecord>,
}

impl SolverSummary {
    /// The figures of a baseline's counters and re-solves; `None` without counters (ZonoReach).
    #[must_use]
    pub fn of(stats: Option<SolveStats>, solves: &[(f64, SolveStatus, u32)]) -> Option<Self> {
        let s = stats?;
        let mut iters: Vec<u32> = solves.iter().map(|x| x.2).collect();
        iters.sort_unstable();
        let p50 = iters
            .get(iters.len().saturating_sub(1) / 2)
            .copied()
            .unwrap_or(0);
        let mut status_counts = BTreeMap::new();
        for (_, st, _) in solves {
            *status_counts.entry(st.name().to_string()).or_insert(0) += 1;
        }
        Some(Self {
            solves: s.solves,
            fallbacks: s.fallbacks,
            iterations_p50: p50,
            iterations_max: s.iterations_max,
            status_counts,
            per_solve: solves
                .iter()
                .map(|(t, st, it)| SolveRecord {
                    t: *t,
                    status: st.name().to_string(),
                    iterations: *it,
                })
                .collect(),
        })
    }
}

/// One row of the controller's trajectory (non-finite values as `null`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerRow {
    /// The state's sequence number.
    pub seq: u64,
    /// Time (s).
    pub t: f64,
    /// State (first n entries).
    pub x: [f64; 4],
    /// Command.
    pub u: f64,
    /// Intermediate target.
    pub x_int: [f64; 4],
    /// V at the state (`null` where not finite).
    pub value: Option<f64>,
    /// Replan flag.
    pub replan: bool,
    /// Whether a command was applied at this row.
    pub commanded: bool,
}

impl ControllerRow {
    /// The trajectory row `r` with its state's sequence number `seq`.
    #[must_use]
    pub fn new(seq: u64, r: &Row) -> Self {
        Self {
            seq,
            t: r.t,
            x: r.x,
            u: r.u,
            x_int: r.x_int,
            value: r.value.is_finite().then_some(r.value),
            replan: r.replan,
            commanded: r.commanded,
        }
    }

    /// The dimension-free trajectory row.
    #[must_use]
    pub fn row(&self) -> Row {
        Row {
            t: self.t,
            x: self.x,
            u: self.u,
            x_int: self.x_int,
            value: self.value.unwrap_or(f64::NAN),
            replan: self.replan,
            commanded: self.commanded,
        }
    }
}

/// The controller's allocation figures over the steady-state cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct AllocFigures {
    /// Heap allocations after the first cycle, liveness checks excluded.
    pub allocations_after_init: u64,
    /// Allocations served by the fixed pool after the first cycle.
    pub pool_allocations_after_init: u64,
    /// Liveness checks (node listings) after the first cycle.
    pub liveness_checks_after_init: u64,
    /// Allocations of those checks (they run only while the plant is silent).
    pub liveness_check_allocations: u64,
    /// Pool requests that fell back to the heap.
    pub pool_fallbacks_after_init: u64,
    /// Of `allocations_after_init`, those of the control thread (the planning thread's are
    /// `planner.planner_thread_allocations`).
    pub control_thread_allocations_after_init: u64,
    /// Most pool blocks in use at once.
    pub pool_high_water: usize,
    /// Pool blocks.
    pub pool_capacity: usize,
    /// Steady-state cycles counted.
    pub cycles_after_init: u64,
}

/// The controller process's report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerReport {
    /// Pacing.
    pub mode: Mode,
    /// How the run ended.
    pub status: Status,
    /// Why (gave_up, unreachable, error).
    pub message: Option<String>,
    /// First time in the target ball (s).
    pub time_to_reach_s: Option<f64>,
    /// The last state's sequence number.
    pub steps: u64,
    /// Replans (baselines: re-solves).
    pub replans: usize,
    /// The `--policy` name.
    pub policy: String,
    /// Whether the policy's step allocates (measured).
    pub step_allocates: bool,
    /// A baseline's solver figures.
    pub solver: Option<SolverSummary>,
    /// The planner schedule's figures (`schedule.replan = "planner"`).
    pub planner: Option<PlannerStats>,
    /// The identified model's figures (`zonoreach.model = "identified"`).
    pub identify: Option<IdentifyFigures>,
    /// Wall time of each replan (µs).
    pub replan_us: Vec<f64>,
    /// Wall time of each step that did not replan (µs).
    pub step_us: Vec<f64>,
    /// Wall time of each cycle, state receipt to command publish (µs).
    pub cycle_us: Vec<f64>,
    /// SHA-256 of the trajectory bytes (same layout as `simulate`).
    pub trajectory_sha256: String,
    /// Allocation figures.
    pub alloc: AllocFigures,
    /// States rejected.
    pub rejected_messages: u64,
    /// States rejected, per reason.
    pub rejected_by_reason: RejectedByReason,
    /// Realtime: gaps in the accepted sequence numbers (states lost to a full subscriber queue,
    /// i.e. more than two states in one of the controller's cycles, or received and refused,
    /// which `rejected_by_reason` also counts). Always 0 in lockstep, where a gap is refused.
    pub states_lost: u64,
    /// The trajectory.
    pub rows: Vec<ControllerRow>,
    /// The FRS holding x_int at every replan.
    pub frs: Vec<FrsSnapshot>,
}

/// p50, p99 and max of the replan times (µs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ReplanTimes {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

/// Tail latency of a two-process run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct LatencyFigures {
    /// Replan time (controller).
    pub replan: Option<Percentiles>,
    /// Non-replan step time (controller).
    pub step: Option<Percentiles>,
    /// The control cycle, state receipt to command publish (controller).
    pub cycle: Option<Percentiles>,
}

/// What a two-process run adds to the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct RunFigures {
    /// Pacing.
    pub mode: Mode,
    /// Always 2.
    pub processes: u32,
    /// The run id.
    pub run_id: String,
    /// iceoryx2 files of the run left after it.
    pub shm_files_left: usize,
    /// The controller's allocation figures.
    #[serde(flatten)]
    pub alloc: AllocFigures,
    /// States the controller rejected.
    pub rejected_messages: u64,
    /// Per reason.
    pub rejected_by_reason: RejectedByReason,
    /// Realtime: states the controller never received (gaps in the sequence numbers).
    pub states_lost: u64,
    /// The plant's IPC figures (null if the plant wrote no report).
    pub ipc: Option<PlantFigures>,
    /// The controller's tail latencies (the IPC round trip is `ipc.rtt_us`).
    pub latency_us: LatencyFigures,
}

/// The layout version of [`Summary`] (`schema_version`): raised whenever a key is renamed,
/// removed or changes meaning.
pub const SUMMARY_SCHEMA_VERSION: u32 = 1;

/// `summary.json`: the run's result, written by `simulate`, `run` and (one per policy)
/// `compare`. Every key is present in every outcome, null where it does not apply.
/// (Flattened parts rule out serde's `deny_unknown_fields` here.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Summary {
    /// The version of this layout (`SUMMARY_SCHEMA_VERSION`, 1 for this one); a reader checks
    /// it first.
    pub schema_version: u32,
    /// The version of the zonoreach tools that wrote it.
    pub zonoreach_version: String,
    /// The git commit the tools were built at (HEAD at build time; changes in the work tree are
    /// not marked; null for a build outside a git checkout).
    pub git_commit: Option<String>,
    /// The scenario's name.
    pub scenario: String,
    /// The `--policy` name.
    pub policy: String,
    /// How the run ended.
    pub status: Status,
    /// Whether the target was reached.
    pub reached: bool,
    /// First time in the target ball (s).
    pub time_to_reach_s: Option<f64>,
    /// Plant steps.
    pub steps: u64,
    /// Replans.
    pub replans: usize,
    /// Sign changes of the applied command.
    pub switches: usize,
    /// Integral of |u| dt.
    pub control_effort: f64,
    /// Replan times (µs).
    pub replan_us: ReplanTimes,
    /// SHA-256 of the trajectory bytes.
    pub trajectory_sha256: String,
    /// What the hash covers.
    pub trajectory_hash_order: String,
    /// BRT grid nodes per axis (0 with the exact backend or a baseline without a grid).
    pub grid_nodes_per_axis: usize,
    /// Why the run ended as it did (gave_up, unreachable, error, interrupted).
    pub message: Option<String>,
    /// A baseline's solver figures.
    pub solver: Option<SolverSummary>,
    /// The planner schedule's figures (`schedule.replan = "planner"` only).
    pub planner: Option<PlannerStats>,
    /// The identified model's figures (`zonoreach.model = "identified"` only).
    pub identify: Option<IdentifyFigures>,
    /// Whether the policy's step allocates.
    pub step_allocates: bool,
    /// The scenario that ran: every key as `zonoreach scenario` prints it (the settings
    /// reference describes each).
    #[cfg_attr(feature = "schema", schemars(with = "serde_json::Value"))]
    pub settings: ScenarioConfig,
    /// The minimum time into the target ball from x0 (s), where the project knows it: the
    /// double integrator's closed form (eq. 23), the pendulum's and the Dubins car's smallest
    /// whole number of periods (`zonoreach_baselines::min_time`).
    pub reference_min_time_s: Option<f64>,
    /// How `reference_min_time_s` was found: `closed form (eq. 23)` or `direct search at dt`.
    pub reference_min_time_method: Option<String>,
    /// time_to_reach_s - reference_min_time_s (s); null unless both exist.
    pub excess_over_min_time_s: Option<f64>,
    /// Pendulum: `centre-of-mass` or `as-printed`.
    pub pendulum_model: Option<String>,
    /// The seed of the plant's random draws, when the `[plant]` table is not nominal (also under
    /// `settings.plant.seed`; null otherwise).
    pub plant_seed: Option<u64>,
    /// With a non-nominal plant (null otherwise): the true final state's distance from the target centre (the
    /// controller judged `reached` on the published, noisy, state; at most `target_radius`
    /// when the truth agrees).
    pub true_final_distance: Option<f64>,
    /// A two-process run's figures (`zonoreach run`): mode, run id, allocations, IPC; null for
    /// a run in one process (`simulate`, `compare`).
    pub run: Option<RunFigures>,
}

/// The trajectory hash's byte layout, as the summary states it.
pub const TRAJECTORY_HASH_ORDER: &str =
    "per row, little-endian f64: t, x[0..n], u, x_int[0..n], value, replan (1.0/0.0)";
