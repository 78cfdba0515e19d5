//! Sweeps: many closed-loop runs of one scenario, in parallel, and their reports
//! (`zonoreach sweep`).
//!
//! A sweep is the product of a set of starts ([`StartsSpec`]: the scenario's x0, a grid, lists
//! per axis, or uniform draws in a box), a set of plant seeds ([`SeedsSpec`]) and a set of
//! policies ([`PolicySpec`]: a policy name with its own `--set` overrides). Every run is one
//! [`simulate_policy`] of the scenario's configuration with the sweep's `--set`s, the policy's
//! overrides, `x0 = start` and `plant.seed = seed`; [`SweepPlan::new`] checks every part before
//! any run starts. The runs go through a rayon pool and are collected in index order (start
//! slowest, then seed, then policy), so the rows do not depend on the number of threads
//! ([`rows_identical`] checks that bit for bit). The minimum time of each start
//! ([`reference_min_time_s`]) is computed once per start, not per seed or policy.
//!
//! [`SweepReport`] is `sweep.json` (counts, throughput, per-policy statistics), [`csv`] is
//! `sweep.csv` (one row per run) and [`figure::render`] is `sweep.svg`.
//!
//! The parts, by role: `spec` parses the start, seed and policy settings, `plan` checks a whole
//! sweep ([`SweepPlan::new`]), `exec` runs it ([`SweepPlan::run`]), `stats` makes the
//! per-policy figures, `output` writes the table, `sweep.json` and `sweep.csv`, and `error`
//! holds [`SweepError`] and the limits; every item is re-exported here.
//!
//! [`simulate_policy`]: crate::experiment::simulate_policy

pub mod figure;
pub mod study;

mod error;
mod exec;
mod output;
mod plan;
mod spec;
mod stats;
#[cfg(test)]
mod tests;

pub use error::{MAX_SEED, MAX_SWEEP_RUNS, SweepError};
pub use exec::{
    MAX_THREADS_PER_CORE, RowsDiffer, SweepResult, SweepRow, pool, reference_min_time_s,
    row_identical, rows_identical,
};
pub use output::{Counts, OneThread, PolicyEntry, SweepReport, counted, csv};
pub use plan::{PlannedPolicy, SweepInput, SweepPlan};
pub use spec::{PolicySpec, SeedsSpec, StartsSpec};
pub use stats::{PolicyStats, TimeStats};
