//! Running a sweep: the minimum time of each start, then every run on a rayon pool, collected
//! in index order ([`SweepPlan::run`]), and the bit-for-bit comparison of two sweeps' rows.

use super::error::SweepError;
use super::plan::{SweepPlan, fmt_start};
use crate::experiment::{self, simulate_policy};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_runtime::closed_loop::Status;

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepRow {
    /// Index of the start in [`SweepPlan::starts`].
    pub start_index: usize,
    /// The start x0.
    pub start: Vec<f64>,
    /// The plant seed.
    pub seed: u64,
    /// Index of the policy in [`SweepPlan::policies`].
    pub policy_index: usize,
    /// The policy's label.
    pub policy: String,
    /// How the run ended (`error` also when the policy could not be built).
    pub status: Status,
    /// First time in the target (on the published state).
    pub time_to_reach_s: Option<f64>,
    /// The start's minimum time into the target set, if known ([`reference_min_time_s`]).
    pub min_time_s: Option<f64>,
    /// time_to_reach_s - min_time_s.
    pub excess_s: Option<f64>,
    /// Sign changes of the applied command.
    pub switches: usize,
    /// Sum of |u| dt.
    pub control_effort: f64,
    /// The true state's distance to the target centre at the end (a plant that is not nominal).
    pub true_final_distance: Option<f64>,
    /// Replans.
    pub replans: usize,
    /// Plant steps.
    pub steps: u64,
    /// SHA-256 of the trajectory (none for a run that could not start).
    pub trajectory_sha256: Option<String>,
    /// The run's message (`gave_up`, `unreachable`, `error`).
    pub message: Option<String>,
}

/// The rows of a sweep and how long they took.
#[derive(Debug, Clone)]
pub struct SweepResult {
    /// One row per run, in index order.
    pub rows: Vec<SweepRow>,
    /// Threads of the pool.
    pub threads: usize,
    /// Wall time of the minimum-time references (s).
    pub min_time_wall_s: f64,
    /// Wall time of the runs (s).
    pub runs_wall_s: f64,
}

impl SweepResult {
    /// Runs per second of wall time of the runs.
    #[must_use]
    pub fn runs_per_second(&self) -> f64 {
        self.rows.len() as f64 / self.runs_wall_s.max(1e-9)
    }
}

/// The minimum time into the target set from `c.x0`: the closed forms of the double integrator
/// and the Dubins car ([`zonoreach_baselines::closed_form_reference`], continuous time), the direct
/// search at dt of [`zonoreach_baselines::reference_min_time`] for the other systems; `None` where
/// there is none (the printed pendulum) or the search fails. The same reference as `zonoreach
/// simulate`'s summary.
#[must_use]
pub fn reference_min_time_s(c: &ScenarioConfig) -> Option<f64> {
    if c.target_path.is_some() {
        return zonoreach_baselines::intercept::reference(c)
            .ok()
            .flatten()
            .map(|(t, _)| t);
    }
    if c.system.spec().closed_form_min_time {
        return zonoreach_baselines::closed_form_reference(c).map(|(t, _)| t);
    }
    zonoreach_baselines::reference_min_time(c)
        .ok()
        .flatten()
        .map(|m| m.time_s)
}

impl SweepPlan {
    /// The minimum times of every start, per reference problem (`[reference][start]`), in
    /// parallel; all `None` without [`Self::min_time`].
    fn references(&self, progress: &(dyn Fn() + Sync)) -> Vec<Vec<Option<f64>>> {
        let n = self.starts.len();
        let flat: Vec<Option<f64>> = (0..self.reference_count())
            .into_par_iter()
            .map(|i| {
                let mut c = self.reference_configs[i / n].clone();
                c.x0.clone_from(&self.starts[i % n]);
                let t = reference_min_time_s(&c);
                progress();
                t
            })
            .collect();
        if flat.is_empty() {
            return vec![vec![None; n]; self.reference_configs.len()];
        }
        flat.chunks(n).map(<[Option<f64>]>::to_vec).collect()
    }

    /// Run `i`, as a row (a run that cannot start, or panics, is an `error` row).
    fn run_one(&self, i: usize, references: &[Vec<Option<f64>>]) -> SweepRow {
        let (s, k, p) = self.indices(i);
        let policy = &self.policies[p];
        let c = self.config(i);
        let min_time_s = references[policy.reference][s];
        let mut row = SweepRow {
            start_index: s,
            start: self.starts[s].clone(),
            seed: self.seeds[k],
            policy_index: p,
            policy: policy.spec.label.clone(),
            status: Status::Error,
            time_to_reach_s: None,
            min_time_s,
            excess_s: None,
            switches: 0,
            control_effort: 0.0,
            true_final_distance: None,
            replans: 0,
            steps: 0,
            trajectory_sha256: None,
            message: None,
        };
        let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            simulate_policy(&c, policy.spec.choice)
        }));
        let e = match ran {
            Ok(Ok(e)) => e,
            Ok(Err(m)) => {
                row.message = Some(m.to_string());
                return row;
            }
            Err(panic) => {
                let m = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_string()))
                    .unwrap_or_default();
                row.message = Some(format!("the run panicked: {m}"));
                return row;
            }
        };
        let (switches, control_effort) = e.control_figures();
        let o = e.outcome;
        row.status = o.status;
        row.time_to_reach_s = o.time_to_reach;
        row.excess_s = o.time_to_reach.zip(min_time_s).map(|(t, m)| t - m);
        row.switches = switches;
        row.control_effort = control_effort;
        row.true_final_distance =
            (!c.plant.is_nominal()).then(|| experiment::target_distance(&c, &e.true_final_state));
        row.replans = o.replans;
        row.steps = o.steps;
        row.trajectory_sha256 = Some(e.trajectory_sha256);
        row.message = o.message;
        row
    }

    /// Runs the sweep on `pool`: the minimum times of every start, then every run (in
    /// parallel, collected in index order); `progress` is called after each of the
    /// [`Self::steps`] (a minimum time or a run).
    pub fn run(&self, pool: &rayon::ThreadPool, progress: &(dyn Fn() + Sync)) -> SweepResult {
        pool.install(|| {
            let t0 = Instant::now();
            let references = self.references(progress);
            let min_time_wall_s = t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let rows: Vec<SweepRow> = (0..self.runs())
                .into_par_iter()
                .map(|i| {
                    let r = self.run_one(i, &references);
                    progress();
                    r
                })
                .collect();
            SweepResult {
                rows,
                threads: pool.current_num_threads(),
                min_time_wall_s,
                runs_wall_s: t1.elapsed().as_secs_f64(),
            }
        })
    }
}

/// `--threads` beyond this many per core is refused.
pub const MAX_THREADS_PER_CORE: usize = 4;

/// A rayon pool of `threads` threads (`None`: rayon's default, every core).
///
/// # Errors
/// [`SweepError::Threads`] for 0 or more than [`MAX_THREADS_PER_CORE`] per core,
/// [`SweepError::Pool`] if rayon cannot start it.
pub fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, SweepError> {
    if threads == Some(0) {
        return Err(SweepError::Threads("0 threads; give N >= 1".into()));
    }
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
    let most = MAX_THREADS_PER_CORE * cores;
    if let Some(n) = threads.filter(|n| *n > most) {
        return Err(SweepError::Threads(format!(
            "{n} threads on {cores} cores; give at most {most} ({MAX_THREADS_PER_CORE} per core: \
             more only adds threads that wait, the rows are the same on any number)"
        )));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| SweepError::Pool(e.to_string()))
}

fn same_f64(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

fn same_opt(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => same_f64(a, b),
        (None, None) => true,
        _ => false,
    }
}

/// Whether two rows are identical, every number bit for bit.
#[must_use]
pub fn row_identical(a: &SweepRow, b: &SweepRow) -> bool {
    a.start_index == b.start_index
        && a.start.len() == b.start.len()
        && a.start.iter().zip(&b.start).all(|(x, y)| same_f64(*x, *y))
        && a.seed == b.seed
        && a.policy_index == b.policy_index
        && a.policy == b.policy
        && a.status == b.status
        && same_opt(a.time_to_reach_s, b.time_to_reach_s)
        && same_opt(a.min_time_s, b.min_time_s)
        && same_opt(a.excess_s, b.excess_s)
        && a.switches == b.switches
        && same_f64(a.control_effort, b.control_effort)
        && same_opt(a.true_final_distance, b.true_final_distance)
        && a.replans == b.replans
        && a.steps == b.steps
        && a.trajectory_sha256 == b.trajectory_sha256
        && a.message == b.message
}

/// How two sweeps' rows differ ([`rows_identical`]): the sweep is not reproducible.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RowsDiffer {
    /// The sweeps have different numbers of rows.
    #[error("{left} rows against {right}")]
    Count {
        /// The first sweep's rows.
        left: usize,
        /// The second sweep's rows.
        right: usize,
    },
    /// The first row that differs, in both sweeps.
    #[error(
        "row {index} (start {}, seed {}, policy {}) differs: {left:?} against {right:?}",
        fmt_start(&.left.start),
        .left.seed,
        .left.policy
    )]
    Row {
        /// The row's index.
        index: usize,
        /// The first sweep's row.
        left: Box<SweepRow>,
        /// The second sweep's row.
        right: Box<SweepRow>,
    },
}

/// Checks that two sweeps' rows are identical, every number bit for bit.
///
/// # Errors
/// [`RowsDiffer`], the first difference.
pub fn rows_identical(a: &[SweepRow], b: &[SweepRow]) -> Result<(), RowsDiffer> {
    if a.len() != b.len() {
        return Err(RowsDiffer::Count {
            left: a.len(),
            right: b.len(),
        });
    }
    match a.iter().zip(b).position(|(x, y)| !row_identical(x, y)) {
        None => Ok(()),
        Some(i) => Err(RowsDiffer::Row {
            index: i,
            left: Box::new(a[i].clone()),
            right: Box::new(b[i].clone()),
        }),
    }
}
