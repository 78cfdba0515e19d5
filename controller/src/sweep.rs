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

pub mod figure;
pub mod study;

use crate::closed_loop::Status;
use crate::experiment::{self, simulate_policy};
use crate::harness::PolicyChoice;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;
use std::time::Instant;
use zonoreach_shared::scenario::{ScenarioConfig, SystemKind};
use zonoreach_shared::stats::Percentiles;

/// The most runs (starts x seeds x policies) one sweep may hold.
pub const MAX_SWEEP_RUNS: u64 = 100_000;

/// The largest seed: `plant.seed` is a TOML integer, at most 2^63 - 1.
pub const MAX_SEED: u64 = i64::MAX as u64;

/// What is wrong with a sweep, naming the flag.
#[derive(Debug, Clone, PartialEq)]
pub enum SweepError {
    /// A bad `--starts` (syntax, axis count, N = 0, LO > HI, a non-finite number, a start the
    /// scenario refuses).
    Starts(String),
    /// A bad `--seeds` (syntax, an empty set, a seed that is not an unsigned integer or is too
    /// large).
    Seeds(String),
    /// A bad `--policy`: the spec and what is wrong with it.
    Policy {
        /// The `--policy` value.
        spec: String,
        /// What is wrong.
        message: String,
    },
    /// A bad `--threads`.
    Threads(String),
    /// The scenario, `--config` or a `--set` does not load.
    Config(String),
    /// More runs than [`MAX_SWEEP_RUNS`].
    TooManyRuns {
        /// Starts.
        starts: u64,
        /// Seeds.
        seeds: u64,
        /// Policies.
        policies: u64,
    },
    /// The thread pool could not be made.
    Pool(String),
    /// `--compare-one-thread`: the one-thread rows differ from the parallel ones.
    NotIdentical(String),
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Starts(m) => write!(f, "--starts: {m}"),
            Self::Seeds(m) => write!(f, "--seeds: {m}"),
            Self::Policy { spec, message } => write!(f, "--policy '{spec}': {message}"),
            Self::Threads(m) => write!(f, "--threads: {m}"),
            Self::Config(m) => write!(f, "{m}"),
            Self::TooManyRuns {
                starts,
                seeds,
                policies,
            } => {
                let runs = starts
                    .checked_mul(*seeds)
                    .and_then(|r| r.checked_mul(*policies))
                    .map_or_else(|| "more than 2^64".to_string(), |r| r.to_string());
                write!(
                    f,
                    "more runs than a sweep can hold: {starts} starts (--starts) x {seeds} seeds \
                     (--seeds) x {policies} policies (--policy) = {runs} runs; a sweep holds at \
                     most {MAX_SWEEP_RUNS}"
                )
            }
            Self::Pool(m) => write!(f, "cannot start the thread pool: {m}"),
            Self::NotIdentical(m) => write!(
                f,
                "--compare-one-thread: the one-thread sweep differs from the parallel one: {m}"
            ),
        }
    }
}

impl std::error::Error for SweepError {}

fn starts_err(m: impl Into<String>) -> SweepError {
    SweepError::Starts(m.into())
}

fn seeds_err(m: impl Into<String>) -> SweepError {
    SweepError::Seeds(m.into())
}

/// A finite number of a `--starts` spec.
fn number(s: &str) -> Result<f64, SweepError> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| starts_err(format!("'{}' is not a number", s.trim())))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(starts_err(format!("'{}' is not finite", s.trim())))
    }
}

/// A count of a `--starts` spec (grid points, random starts): an integer >= 1.
fn count(s: &str, what: &str) -> Result<usize, SweepError> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| starts_err(format!("{what} '{}' is not an unsigned integer", s.trim())))?;
    if n == 0 {
        return Err(starts_err(format!("{what} is 0; it must be at least 1")));
    }
    Ok(n)
}

/// `LO,HI` of an axis (LO <= HI, both finite).
fn bounds(lo: &str, hi: &str, axis: usize) -> Result<(f64, f64), SweepError> {
    let (lo, hi) = (number(lo)?, number(hi)?);
    if lo > hi {
        return Err(starts_err(format!(
            "axis {axis}: LO {lo} is larger than HI {hi}"
        )));
    }
    Ok((lo, hi))
}

/// The axes of a spec, `;`-separated, none empty.
fn axes(rest: &str) -> Result<Vec<&str>, SweepError> {
    let axes: Vec<&str> = rest.split(';').collect();
    if let Some(i) = axes.iter().position(|a| a.trim().is_empty()) {
        return Err(starts_err(format!("axis {i} is empty")));
    }
    Ok(axes)
}

/// The `--starts` setting.
#[derive(Debug, Clone, PartialEq)]
pub enum StartsSpec {
    /// `x0`: the scenario's x0 (with the `--set`s) only.
    X0,
    /// `grid:LO,HI,N;...`: per axis N evenly spaced values from LO to HI inclusive (N = 1: LO).
    Grid(Vec<(f64, f64, usize)>),
    /// `values:a,b,c;d,e`: per axis a list.
    Values(Vec<Vec<f64>>),
    /// `random:N:LO,HI;...`: N starts uniform in the box (ChaCha8 seeded by `--start-seed`).
    Random {
        /// The number of starts.
        n: usize,
        /// Per axis (LO, HI).
        bounds: Vec<(f64, f64)>,
    },
}

impl StartsSpec {
    /// Parses a `--starts` value (syntax and numbers; the axis count is [`Self::check_dim`]'s).
    ///
    /// # Errors
    /// [`SweepError::Starts`] saying what is wrong.
    pub fn parse(spec: &str) -> Result<Self, SweepError> {
        let spec = spec.trim();
        if spec == "x0" {
            return Ok(Self::X0);
        }
        if let Some(rest) = spec.strip_prefix("grid:") {
            let mut out = Vec::new();
            for (i, a) in axes(rest)?.into_iter().enumerate() {
                let p: Vec<&str> = a.split(',').collect();
                let [lo, hi, n] = p[..] else {
                    return Err(starts_err(format!(
                        "grid axis {i} is '{a}'; a grid axis is LO,HI,N (three values)"
                    )));
                };
                let (lo, hi) = bounds(lo, hi, i)?;
                out.push((lo, hi, count(n, &format!("grid axis {i}: N"))?));
            }
            return Ok(Self::Grid(out));
        }
        if let Some(rest) = spec.strip_prefix("values:") {
            let mut out = Vec::new();
            for a in axes(rest)? {
                out.push(a.split(',').map(number).collect::<Result<Vec<_>, _>>()?);
            }
            return Ok(Self::Values(out));
        }
        if let Some(rest) = spec.strip_prefix("random:") {
            let Some((n, boxes)) = rest.split_once(':') else {
                return Err(starts_err(format!(
                    "'{spec}' has no box; use random:N:LO,HI;LO,HI"
                )));
            };
            let n = count(n, "random: N")?;
            let mut out = Vec::new();
            for (i, a) in axes(boxes)?.into_iter().enumerate() {
                let p: Vec<&str> = a.split(',').collect();
                let [lo, hi] = p[..] else {
                    return Err(starts_err(format!(
                        "random axis {i} is '{a}'; a box axis is LO,HI (two values)"
                    )));
                };
                out.push(bounds(lo, hi, i)?);
            }
            return Ok(Self::Random { n, bounds: out });
        }
        Err(starts_err(format!(
            "'{spec}' is not a start set; use x0, grid:LO,HI,N;LO,HI,N, values:a,b,c;d,e or \
             random:N:LO,HI;LO,HI (one ';'-separated part per state axis)"
        )))
    }

    /// The number of axes (`None` for `x0`).
    #[must_use]
    pub fn axes(&self) -> Option<usize> {
        match self {
            Self::X0 => None,
            Self::Grid(a) => Some(a.len()),
            Self::Values(a) => Some(a.len()),
            Self::Random { bounds, .. } => Some(bounds.len()),
        }
    }

    /// Checks that the spec has one axis per state dimension of `system`.
    ///
    /// # Errors
    /// [`SweepError::Starts`] naming both counts.
    pub fn check_dim(&self, system: SystemKind) -> Result<(), SweepError> {
        match self.axes() {
            Some(a) if a != system.dim() => Err(starts_err(format!(
                "{a} {} given but the {} state has {} (one ';'-separated part per axis)",
                if a == 1 { "axis" } else { "axes" },
                system.name(),
                system.dim()
            ))),
            _ => Ok(()),
        }
    }

    /// The number of starts (saturating).
    #[must_use]
    pub fn count(&self) -> u64 {
        let len = |n: usize| u64::try_from(n).unwrap_or(u64::MAX);
        match self {
            Self::X0 => 1,
            Self::Grid(a) => a
                .iter()
                .fold(1, |acc, &(_, _, n)| acc.saturating_mul(len(n))),
            Self::Values(a) => a.iter().fold(1, |acc, v| acc.saturating_mul(len(v.len()))),
            Self::Random { n, .. } => len(*n),
        }
    }

    /// The starts, in order (a product has its first axis slowest); `x0` is the scenario's
    /// x0, `seed` seeds the random draws.
    #[must_use]
    pub fn starts(&self, x0: &[f64], seed: u64) -> Vec<Vec<f64>> {
        match self {
            Self::X0 => vec![x0.to_vec()],
            Self::Grid(a) => product(
                &a.iter()
                    .map(|&(lo, hi, n)| {
                        if n == 1 {
                            return vec![lo];
                        }
                        (0..n)
                            .map(|i| {
                                // Exact at both ends: t = 0 gives LO, t = 1 gives HI.
                                let t = i as f64 / (n - 1) as f64;
                                lo * (1.0 - t) + hi * t
                            })
                            .collect()
                    })
                    .collect::<Vec<_>>(),
            ),
            Self::Values(a) => product(a),
            Self::Random { n, bounds } => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                (0..*n)
                    .map(|_| {
                        bounds
                            .iter()
                            .map(|&(lo, hi)| {
                                let t: f64 = rng.random();
                                lo + (hi - lo) * t
                            })
                            .collect()
                    })
                    .collect()
            }
        }
    }
}

/// The product of per-axis value lists, the first axis slowest.
fn product(axes: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = vec![Vec::new()];
    for values in axes {
        out = out
            .into_iter()
            .flat_map(|p| {
                values.iter().map(move |&v| {
                    let mut q = p.clone();
                    q.push(v);
                    q
                })
            })
            .collect();
    }
    out
}

/// The `--seeds` setting.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SeedsSpec {
    /// `N`: seeds 0..N-1.
    Count(u64),
    /// `A..B`: seeds A to B-1.
    Range(u64, u64),
    /// `3,7,11`: these seeds.
    List(Vec<u64>),
}

/// One seed of `--seeds`.
fn seed(s: &str) -> Result<u64, SweepError> {
    let s = s.trim();
    s.parse()
        .map_err(|_| seeds_err(format!("'{s}' is not an unsigned integer")))
}

fn check_seed_max(largest: u64) -> Result<(), SweepError> {
    if largest > MAX_SEED {
        return Err(seeds_err(format!(
            "seed {largest} is larger than {MAX_SEED}, the largest plant.seed (a TOML integer)"
        )));
    }
    Ok(())
}

impl SeedsSpec {
    /// Parses a `--seeds` value: `N`, `A..B` or a list `a,b,c`.
    ///
    /// # Errors
    /// [`SweepError::Seeds`] saying what is wrong.
    pub fn parse(spec: &str) -> Result<Self, SweepError> {
        let spec = spec.trim();
        if let Some((a, b)) = spec.split_once("..") {
            let (a, b) = (seed(a)?, seed(b)?);
            if a >= b {
                return Err(seeds_err(format!(
                    "the range {a}..{b} is empty (A..B is A to B-1)"
                )));
            }
            check_seed_max(b - 1)?;
            return Ok(Self::Range(a, b));
        }
        if spec.contains(',') {
            let list = spec.split(',').map(seed).collect::<Result<Vec<_>, _>>()?;
            check_seed_max(list.iter().copied().max().unwrap_or(0))?;
            return Ok(Self::List(list));
        }
        let n = seed(spec)?;
        if n == 0 {
            return Err(seeds_err(
                "0 seeds; give N >= 1 (seeds 0..N-1), A..B or a list a,b,c",
            ));
        }
        check_seed_max(n - 1)?;
        Ok(Self::Count(n))
    }

    /// The number of seeds.
    #[must_use]
    pub fn count(&self) -> u64 {
        match self {
            Self::Count(n) => *n,
            Self::Range(a, b) => b - a,
            Self::List(l) => u64::try_from(l.len()).unwrap_or(u64::MAX),
        }
    }

    /// The seeds, in order.
    #[must_use]
    pub fn seeds(&self) -> Vec<u64> {
        match self {
            Self::Count(n) => (0..*n).collect(),
            Self::Range(a, b) => (*a..*b).collect(),
            Self::List(l) => l.clone(),
        }
    }
}

/// One `--policy` value: a policy name and its own overrides, `name@key=value@key=value`,
/// optionally named: `LABEL:name@...` (a label of letters, digits, `-` and `_`).
#[derive(Debug, Clone, PartialEq)]
pub struct PolicySpec {
    /// The label given before a `:`, else the whole spec: the policy's name in every output.
    pub label: String,
    /// The policy.
    pub choice: PolicyChoice,
    /// Its overrides (`key=value`), applied after the sweep's `--set`s.
    pub overrides: Vec<String>,
}

impl PolicySpec {
    /// Parses a `--policy` value (the name must exist; each override must be `key=value`).
    ///
    /// # Errors
    /// [`SweepError::Policy`] naming the spec.
    pub fn parse(spec: &str) -> Result<Self, SweepError> {
        let bad = |message: String| SweepError::Policy {
            spec: spec.to_string(),
            message,
        };
        let whole = spec.trim();
        let (label, body) = match whole.split_once(':') {
            Some((l, rest))
                if !l.is_empty()
                    && l.chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') =>
            {
                (l, rest)
            }
            _ => (whole, whole),
        };
        let mut parts = body.split('@');
        let name = parts.next().unwrap_or("").trim();
        let choice = PolicyChoice::parse(name).map_err(bad)?;
        let mut overrides = Vec::new();
        for o in parts {
            let o = o.trim();
            match o.split_once('=') {
                Some((k, _)) if !k.trim().is_empty() => overrides.push(o.to_string()),
                _ => {
                    return Err(bad(format!(
                        "'{o}' is not an override; write NAME@key=value@key=value, e.g. \
                         zonoreach@zonoreach.brt=exact"
                    )));
                }
            }
        }
        Ok(Self {
            label: label.to_string(),
            choice,
            overrides,
        })
    }
}

/// A policy of a sweep with its loaded configuration (the scenario, the `--set`s, its
/// overrides).
#[derive(Debug, Clone)]
pub struct PlannedPolicy {
    /// The spec.
    pub spec: PolicySpec,
    /// The configuration every run of the policy starts from (x0 and plant.seed are the run's).
    pub config: ScenarioConfig,
    /// Index into [`SweepPlan::reference_configs`]: policies whose minimum-time problem is the
    /// same share one.
    pub reference: usize,
}

/// What a sweep is given (the command line, less the output options).
#[derive(Debug, Clone)]
pub struct SweepInput<'a> {
    /// The scenario name.
    pub scenario: &'a str,
    /// The text of `--config`, if any.
    pub file: Option<&'a str>,
    /// The `--set`s.
    pub set: &'a [String],
    /// `--starts`.
    pub starts: &'a str,
    /// `--start-seed`.
    pub start_seed: u64,
    /// `--seeds`.
    pub seeds: &'a str,
    /// `--policy` values (at least one).
    pub policies: &'a [String],
    /// Whether to find each start's minimum time (`--no-min-time` turns it off: the pendulum's
    /// and the Dubins car's direct search costs about a second per start).
    pub min_time: bool,
}

/// A checked sweep: its starts, seeds and policies, ready to run.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// The scenario name.
    pub scenario: String,
    /// The system.
    pub system: SystemKind,
    /// The `--set`s.
    pub set: Vec<String>,
    /// `--starts` as given.
    pub starts_spec: String,
    /// `--start-seed`.
    pub start_seed: u64,
    /// `--seeds` as given.
    pub seeds_spec: String,
    /// The starts.
    pub starts: Vec<Vec<f64>>,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// The policies.
    pub policies: Vec<PlannedPolicy>,
    /// The distinct minimum-time problems of the policies (their configurations with the policy
    /// settings and the plant table at their defaults).
    pub reference_configs: Vec<ScenarioConfig>,
    /// The scenario's target radius (the first policy's).
    pub target_radius: f64,
    /// Whether each start's minimum time is found.
    pub min_time: bool,
    /// The excess figures leave out the starts whose minimum time is below this (s; 0, the
    /// default of [`SweepPlan::new`]: every start with a minimum time).
    pub excess_floor_s: f64,
}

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
/// and the Dubins car ([`crate::baseline::closed_form_reference`], continuous time), the direct
/// search at dt of [`crate::baseline::reference_min_time`] for the other systems; `None` where
/// there is none (the printed pendulum) or the search fails. The same reference as `zonoreach
/// simulate`'s summary.
#[must_use]
pub fn reference_min_time_s(c: &ScenarioConfig) -> Option<f64> {
    if c.target_path.is_some() {
        return crate::baseline::intercept::reference(c)
            .ok()
            .flatten()
            .map(|(t, _)| t);
    }
    if matches!(c.system, SystemKind::DoubleIntegrator | SystemKind::Dubins) {
        return crate::baseline::closed_form_reference(c).map(|(t, _)| t);
    }
    crate::baseline::reference_min_time(c)
        .ok()
        .flatten()
        .map(|m| m.time_s)
}

/// `c` with what does not change a minimum-time problem at defaults (the policy's settings,
/// the plant's table) and x0 cleared: equal keys share their references.
fn reference_key(c: &ScenarioConfig) -> ScenarioConfig {
    let mut k = c.clone();
    k.zonoreach = ScenarioConfig::preset(c.system).zonoreach;
    k.plant = Default::default();
    k.x0.clear();
    k
}

impl SweepPlan {
    /// Checks every part of a sweep before any run: the scenario and `--set`s load, the start
    /// and seed specs parse, each policy exists for the scenario and its overrides load, every
    /// start is a valid x0, and the run count is within [`MAX_SWEEP_RUNS`].
    ///
    /// # Errors
    /// A [`SweepError`] naming the flag.
    pub fn new(input: &SweepInput<'_>) -> Result<Self, SweepError> {
        let base = ScenarioConfig::load(input.scenario, input.file, input.set)
            .map_err(|e| SweepError::Config(e.to_string()))?;
        let starts_spec = StartsSpec::parse(input.starts)?;
        starts_spec.check_dim(base.system)?;
        let seeds_spec = SeedsSpec::parse(input.seeds)?;
        if input.policies.is_empty() {
            return Err(SweepError::Policy {
                spec: String::new(),
                message: "no policy given".into(),
            });
        }
        let mut policies: Vec<PlannedPolicy> = Vec::new();
        let mut reference_configs: Vec<ScenarioConfig> = Vec::new();
        for p in input.policies {
            let spec = PolicySpec::parse(p)?;
            let bad = |message: String| SweepError::Policy {
                spec: p.clone(),
                message,
            };
            if policies.iter().any(|q| q.spec.label == spec.label) {
                return Err(bad("given twice (labels must differ)".into()));
            }
            spec.choice.check(base.system).map_err(bad)?;
            let set: Vec<String> = input.set.iter().chain(&spec.overrides).cloned().collect();
            let config = ScenarioConfig::load(input.scenario, input.file, &set)
                .map_err(|e| bad(e.to_string()))?;
            let key = reference_key(&config);
            let reference = reference_configs
                .iter()
                .position(|k| *k == key)
                .unwrap_or_else(|| {
                    reference_configs.push(key);
                    reference_configs.len() - 1
                });
            policies.push(PlannedPolicy {
                spec,
                config,
                reference,
            });
        }
        let (n_starts, n_seeds) = (starts_spec.count(), seeds_spec.count());
        let n_policies = u64::try_from(policies.len()).unwrap_or(u64::MAX);
        let runs = n_starts
            .checked_mul(n_seeds)
            .and_then(|r| r.checked_mul(n_policies));
        if runs.is_none_or(|r| r > MAX_SWEEP_RUNS) {
            return Err(SweepError::TooManyRuns {
                starts: n_starts,
                seeds: n_seeds,
                policies: n_policies,
            });
        }
        let starts = starts_spec.starts(&base.x0, input.start_seed);
        for s in &starts {
            for p in &policies {
                let mut c = p.config.clone();
                c.x0.clone_from(s);
                c.validate().map_err(|e| {
                    starts_err(format!("the start {} is refused: {e}", fmt_start(s)))
                })?;
            }
        }
        Ok(Self {
            scenario: input.scenario.to_string(),
            system: base.system,
            set: input.set.to_vec(),
            starts_spec: input.starts.to_string(),
            start_seed: input.start_seed,
            seeds_spec: input.seeds.to_string(),
            starts,
            seeds: seeds_spec.seeds(),
            target_radius: base.target_radius,
            policies,
            reference_configs,
            min_time: input.min_time,
            excess_floor_s: 0.0,
        })
    }

    /// The number of runs.
    #[must_use]
    pub fn runs(&self) -> usize {
        self.starts.len() * self.seeds.len() * self.policies.len()
    }

    /// (start, seed, policy) indices of run `i` (start slowest, policy fastest).
    #[must_use]
    pub fn indices(&self, i: usize) -> (usize, usize, usize) {
        let p = self.policies.len();
        let k = self.seeds.len();
        (i / (k * p), (i / p) % k, i % p)
    }

    /// The configuration of run `i`: the policy's (scenario, `--set`s, its overrides) with
    /// `x0 = start` and `plant.seed = seed`, as `ScenarioConfig::load` makes it from the
    /// overrides `x0=[start]` and `plant.seed=seed` appended.
    #[must_use]
    pub fn config(&self, i: usize) -> ScenarioConfig {
        let (s, k, p) = self.indices(i);
        let mut c = self.policies[p].config.clone();
        c.x0.clone_from(&self.starts[s]);
        c.plant.seed = self.seeds[k];
        c
    }

    /// The minimum-time problems to solve: one per start and distinct reference problem (none
    /// without [`Self::min_time`]).
    #[must_use]
    pub fn reference_count(&self) -> usize {
        if self.min_time {
            self.reference_configs.len() * self.starts.len()
        } else {
            0
        }
    }

    /// The work of [`Self::run`], in the calls of its `progress`: the minimum-time problems
    /// and the runs.
    #[must_use]
    pub fn steps(&self) -> usize {
        self.reference_count() + self.runs()
    }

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
                row.message = Some(m);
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

/// A rayon pool of `threads` threads (`None`: rayon's default, every core).
///
/// # Errors
/// [`SweepError::Threads`] for 0, [`SweepError::Pool`] if rayon cannot start it.
pub fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, SweepError> {
    if threads == Some(0) {
        return Err(SweepError::Threads("0 threads; give N >= 1".into()));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| SweepError::Pool(e.to_string()))
}

fn fmt_start(s: &[f64]) -> String {
    let v: Vec<String> = s.iter().map(|x| format!("{x:?}")).collect();
    format!("({})", v.join(", "))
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

/// Checks that two sweeps' rows are identical, every number bit for bit.
///
/// # Errors
/// The first difference, as text.
pub fn rows_identical(a: &[SweepRow], b: &[SweepRow]) -> Result<(), String> {
    if a.len() != b.len() {
        return Err(format!("{} rows against {}", a.len(), b.len()));
    }
    match a.iter().zip(b).position(|(x, y)| !row_identical(x, y)) {
        None => Ok(()),
        Some(i) => Err(format!(
            "row {i} (start {}, seed {}, policy {}) differs: {:?} against {:?}",
            fmt_start(&a[i].start),
            a[i].seed,
            a[i].policy,
            a[i],
            b[i]
        )),
    }
}

/// Time to reach over the reached runs of a policy (nearest rank).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimeStats {
    /// Median (s).
    pub p50: f64,
    /// 90th percentile (s).
    pub p90: f64,
    /// Maximum (s).
    pub max: f64,
}

/// The figures of one policy over its runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PolicyStats {
    /// The label.
    pub policy: String,
    /// Runs.
    pub runs: usize,
    /// Runs that reached the target.
    pub reached: usize,
    /// Runs per status (`reached`, `time_limit`, `gave_up`, `unreachable`, `error`, ...).
    pub statuses: BTreeMap<&'static str, usize>,
    /// reached / runs.
    pub success_rate: f64,
    /// Time to reach over the reached runs; none if no run reached.
    pub time_to_reach_s: Option<TimeStats>,
    /// Reached runs whose start has a known minimum time (> 0, at least the plan's excess
    /// floor): the runs of the excess figures.
    pub with_min_time: usize,
    /// Mean of time_to_reach - min_time over those runs (s).
    pub mean_excess_s: Option<f64>,
    /// Mean of (time_to_reach - min_time) / min_time * 100 over those runs.
    pub mean_excess_pct: Option<f64>,
    /// The largest such percentage.
    pub worst_excess_pct: Option<f64>,
    /// Mean sign changes of the command over the reached runs.
    pub mean_switches: Option<f64>,
    /// Mean control effort over the reached runs.
    pub mean_control_effort: Option<f64>,
    /// Among the reached runs of a plant that is not nominal, the share whose true final state
    /// is inside the target ball (true_final_distance <= target_radius); none for a nominal
    /// plant.
    pub true_in_target_rate: Option<f64>,
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

impl PolicyStats {
    /// The figures of the rows of policy `label` (`target_radius` for the true-state check;
    /// the excess figures over the starts whose minimum time is at least `excess_floor_s`).
    #[must_use]
    pub fn of(label: &str, rows: &[&SweepRow], target_radius: f64, excess_floor_s: f64) -> Self {
        let reached: Vec<&SweepRow> = rows
            .iter()
            .copied()
            .filter(|r| r.status == Status::Reached)
            .collect();
        let mut statuses = BTreeMap::new();
        for r in rows {
            *statuses.entry(r.status.name()).or_insert(0) += 1;
        }
        let mut times: Vec<f64> = reached.iter().filter_map(|r| r.time_to_reach_s).collect();
        let time_to_reach_s = (!times.is_empty()).then(|| {
            let p = Percentiles::of(&mut times);
            TimeStats {
                p50: p.p50,
                p90: p.p90,
                max: p.max,
            }
        });
        let with_min: Vec<(f64, f64)> = reached
            .iter()
            .filter_map(|r| r.time_to_reach_s.zip(r.min_time_s))
            .filter(|&(_, m)| m > 0.0 && m >= excess_floor_s)
            .collect();
        let excess: Vec<f64> = with_min.iter().map(|(t, m)| t - m).collect();
        let pct: Vec<f64> = with_min.iter().map(|(t, m)| (t - m) / m * 100.0).collect();
        let true_d: Vec<f64> = reached
            .iter()
            .filter_map(|r| r.true_final_distance)
            .collect();
        Self {
            policy: label.to_string(),
            runs: rows.len(),
            reached: reached.len(),
            statuses,
            success_rate: if rows.is_empty() {
                0.0
            } else {
                reached.len() as f64 / rows.len() as f64
            },
            time_to_reach_s,
            with_min_time: with_min.len(),
            mean_excess_s: mean(&excess),
            mean_excess_pct: mean(&pct),
            worst_excess_pct: pct.iter().copied().reduce(f64::max),
            mean_switches: mean(
                &reached
                    .iter()
                    .map(|r| r.switches as f64)
                    .collect::<Vec<_>>(),
            ),
            mean_control_effort: mean(
                &reached.iter().map(|r| r.control_effort).collect::<Vec<_>>(),
            ),
            true_in_target_rate: (!true_d.is_empty()).then(|| {
                true_d.iter().filter(|&&d| d <= target_radius).count() as f64 / true_d.len() as f64
            }),
        }
    }
}

/// The counts of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Counts {
    /// Starts.
    pub starts: usize,
    /// Seeds.
    pub seeds: usize,
    /// Policies.
    pub policies: usize,
    /// starts x seeds x policies.
    pub runs: usize,
}

/// `--compare-one-thread`: the same sweep on one thread.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OneThread {
    /// Wall time of the runs on one thread (s).
    pub runs_wall_s: f64,
    /// Wall time of the minimum times on one thread (s).
    pub min_time_wall_s: f64,
    /// Runs per second on one thread.
    pub runs_per_second: f64,
    /// One-thread runs wall time / parallel runs wall time.
    pub speedup: f64,
    /// Whether every row is identical, bit for bit.
    pub identical: bool,
    /// The first difference, if any.
    pub first_difference: Option<String>,
}

/// A policy of the sweep as `sweep.json` lists it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PolicyEntry {
    /// The label (the `--policy` value).
    pub label: String,
    /// The policy's name.
    pub name: &'static str,
    /// Its overrides.
    pub overrides: Vec<String>,
}

/// `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepReport {
    /// The scenario.
    pub scenario: String,
    /// `--config`, if given.
    pub config_file: Option<String>,
    /// The `--set`s (with `--brt` / `--replan`).
    pub set: Vec<String>,
    /// `--starts`.
    pub starts: String,
    /// `--start-seed`.
    pub start_seed: u64,
    /// `--seeds`.
    pub seeds: String,
    /// The policies.
    pub policies: Vec<PolicyEntry>,
    /// Counts.
    pub counts: Counts,
    /// Threads of the pool.
    pub threads: usize,
    /// Wall time of the whole sweep (minimum times and runs, s).
    pub wall_s: f64,
    /// Wall time of the minimum-time references (once per start, s).
    pub min_time_wall_s: f64,
    /// Wall time of the runs (s).
    pub runs_wall_s: f64,
    /// Runs per second of wall time of the runs.
    pub runs_per_second: f64,
    /// `--compare-one-thread`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub one_thread: Option<OneThread>,
    /// The target radius.
    pub target_radius: f64,
    /// How `min_time_s` is found.
    pub min_time_method: &'static str,
    /// The excess figures leave out the starts whose minimum time is below this (s).
    pub excess_floor_s: f64,
    /// Per policy, in `--policy` order.
    pub per_policy: Vec<PolicyStats>,
}

impl SweepReport {
    /// The report of `result`, a run of `plan` (`config_file`: the `--config` path).
    #[must_use]
    pub fn new(plan: &SweepPlan, result: &SweepResult, config_file: Option<String>) -> Self {
        let per_policy = plan
            .policies
            .iter()
            .enumerate()
            .map(|(p, pol)| {
                let rows: Vec<&SweepRow> =
                    result.rows.iter().filter(|r| r.policy_index == p).collect();
                PolicyStats::of(
                    &pol.spec.label,
                    &rows,
                    pol.config.target_radius,
                    plan.excess_floor_s,
                )
            })
            .collect();
        Self {
            scenario: plan.scenario.clone(),
            config_file,
            set: plan.set.clone(),
            starts: plan.starts_spec.clone(),
            start_seed: plan.start_seed,
            seeds: plan.seeds_spec.clone(),
            policies: plan
                .policies
                .iter()
                .map(|p| PolicyEntry {
                    label: p.spec.label.clone(),
                    name: p.spec.choice.name(),
                    overrides: p.spec.overrides.clone(),
                })
                .collect(),
            counts: Counts {
                starts: plan.starts.len(),
                seeds: plan.seeds.len(),
                policies: plan.policies.len(),
                runs: result.rows.len(),
            },
            threads: result.threads,
            wall_s: result.min_time_wall_s + result.runs_wall_s,
            min_time_wall_s: result.min_time_wall_s,
            runs_wall_s: result.runs_wall_s,
            runs_per_second: result.runs_per_second(),
            one_thread: None,
            target_radius: plan.target_radius,
            excess_floor_s: plan.excess_floor_s,
            min_time_method: match plan.system {
                _ if !plan.min_time => "not computed (--no-min-time)",
                SystemKind::DoubleIntegrator => {
                    "closed form (eq. 23): time_optimal::min_time_to_ball, continuous time"
                }
                SystemKind::PendulumAsPrinted => "none (the printed pendulum cannot reach)",
                _ => {
                    "direct search at dt: the fewest periods after which some admissible input \
                     sequence puts the state in the target set"
                }
            },
            per_policy,
        }
    }

    /// Adds the one-thread sweep of `--compare-one-thread` (`result` is the parallel one).
    pub fn set_one_thread(&mut self, result: &SweepResult, one: &SweepResult) {
        let check = rows_identical(&result.rows, &one.rows);
        self.one_thread = Some(OneThread {
            runs_wall_s: one.runs_wall_s,
            min_time_wall_s: one.min_time_wall_s,
            runs_per_second: one.runs_per_second(),
            speedup: one.runs_wall_s / result.runs_wall_s.max(1e-9),
            identical: check.is_ok(),
            first_difference: check.err(),
        });
    }

    /// The table printed by `zonoreach sweep`.
    #[must_use]
    pub fn table(&self) -> String {
        let w = self
            .per_policy
            .iter()
            .map(|p| p.policy.chars().count())
            .max()
            .unwrap_or(6)
            .max(6);
        let mut s = format!(
            "{:<w$}  {:>6}  {:>8}  {:>7}  {:>7}  {:>7}  {:>17}  {:>7}\n",
            "policy", "runs", "success", "p50 s", "p90 s", "max s", "mean excess", "worst"
        );
        let opt =
            |v: Option<f64>, d: usize| v.map_or_else(|| "-".to_string(), |v| format!("{v:.d$}"));
        for p in &self.per_policy {
            let t = p.time_to_reach_s;
            let excess = match (p.mean_excess_s, p.mean_excess_pct) {
                (Some(e), Some(pc)) => format!("{e:.3} s {pc:5.2} %"),
                _ => "-".into(),
            };
            s.push_str(&format!(
                "{:<w$}  {:>6}  {:>6.1} %  {:>7}  {:>7}  {:>7}  {:>17}  {:>7}\n",
                p.policy,
                p.runs,
                100.0 * p.success_rate,
                opt(t.map(|t| t.p50), 3),
                opt(t.map(|t| t.p90), 3),
                opt(t.map(|t| t.max), 3),
                excess,
                p.worst_excess_pct
                    .map_or_else(|| "-".to_string(), |v| format!("{v:.2} %")),
            ));
        }
        s.push_str(&format!(
            "{} runs ({} starts x {} seeds x {} policies) in {:.2} s on {} thread{}: {:.1} runs/s \
             (minimum times {:.3} s, runs {:.2} s)\n",
            self.counts.runs,
            self.counts.starts,
            self.counts.seeds,
            self.counts.policies,
            self.wall_s,
            self.threads,
            if self.threads == 1 { "" } else { "s" },
            self.runs_per_second,
            self.min_time_wall_s,
            self.runs_wall_s,
        ));
        if self.excess_floor_s > 0.0 {
            s.push_str(&format!(
                "mean excess over the reached runs whose minimum time is at least {} s\n",
                self.excess_floor_s
            ));
        }
        if let Some(o) = &self.one_thread {
            s.push_str(&format!(
                "one thread: runs {:.2} s, {:.1} runs/s; speed-up {:.2}x; rows {}\n",
                o.runs_wall_s,
                o.runs_per_second,
                o.speedup,
                if o.identical {
                    "identical (bit for bit)"
                } else {
                    "DIFFER"
                }
            ));
        }
        s
    }
}

/// Quotes a CSV field when it holds a comma, a quote or a line break (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `sweep.csv`: one line per run (x0_0.., seed, policy, status, time_to_reach_s, min_time_s,
/// excess_s, switches, control_effort, true_final_distance, replans, steps,
/// trajectory_sha256, message); an unknown value is empty, numbers are written so that they
/// read back to the same bits.
#[must_use]
pub fn csv(plan: &SweepPlan, rows: &[SweepRow]) -> String {
    let n = plan.system.dim();
    let mut s = String::new();
    for i in 0..n {
        s.push_str(&format!("x0_{i},"));
    }
    s.push_str(
        "seed,policy,status,time_to_reach_s,min_time_s,excess_s,switches,control_effort,\
         true_final_distance,replans,steps,trajectory_sha256,message\n",
    );
    let opt = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v}"));
    for r in rows {
        for x in &r.start {
            s.push_str(&format!("{x},"));
        }
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.seed,
            csv_field(&r.policy),
            r.status.name(),
            opt(r.time_to_reach_s),
            opt(r.min_time_s),
            opt(r.excess_s),
            r.switches,
            r.control_effort,
            opt(r.true_final_distance),
            r.replans,
            r.steps,
            r.trajectory_sha256.as_deref().unwrap_or(""),
            csv_field(r.message.as_deref().unwrap_or("")),
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| (*s).to_string()).collect()
    }

    /// The error of a sweep that must be refused (a plan is not printed: it can be large).
    fn refused(input: &SweepInput<'_>) -> SweepError {
        match SweepPlan::new(input) {
            Ok(p) => panic!("a sweep of {} runs was accepted", p.runs()),
            Err(e) => e,
        }
    }

    #[test]
    fn starts_specs_parse() {
        assert_eq!(StartsSpec::parse("x0"), Ok(StartsSpec::X0));
        let g = StartsSpec::parse("grid:-1,1,3;0,2,1").unwrap();
        assert_eq!(g.count(), 3);
        assert_eq!(
            g.starts(&[], 0),
            vec![vec![-1.0, 0.0], vec![0.0, 0.0], vec![1.0, 0.0]]
        );
        let g = StartsSpec::parse("grid:-1,1,20;-1,1,20").unwrap();
        let s = g.starts(&[], 0);
        assert_eq!(s.len(), 400);
        assert_eq!(
            (s[0].clone(), s[399].clone()),
            (vec![-1.0, -1.0], vec![1.0, 1.0])
        );
        // The first axis is the slowest.
        assert_eq!(s[1][0], -1.0);
        let v = StartsSpec::parse("values:1,2;3,4,5").unwrap();
        assert_eq!(v.count(), 6);
        assert_eq!(
            v.starts(&[], 0)[..4],
            [
                vec![1.0, 3.0],
                vec![1.0, 4.0],
                vec![1.0, 5.0],
                vec![2.0, 3.0]
            ]
        );
        let r = StartsSpec::parse("random:5:-1,1;2,2").unwrap();
        let a = r.starts(&[], 7);
        assert_eq!(a, r.starts(&[], 7));
        assert_ne!(a, r.starts(&[], 8));
        assert_eq!(a.len(), 5);
        assert!(
            a.iter()
                .all(|s| (-1.0..=1.0).contains(&s[0]) && s[1] == 2.0)
        );
        assert_eq!(
            StartsSpec::X0.starts(&[0.5, 0.25], 0),
            vec![vec![0.5, 0.25]]
        );
    }

    #[test]
    fn bad_starts_name_the_flag_and_the_problem() {
        for (spec, what) in [
            ("grid:-1,1,0;0,1,2", "N is 0"),
            ("grid:1,-1,3;0,1,2", "larger than HI"),
            ("grid:-1,1;0,1,2", "LO,HI,N"),
            ("grid:-1,x,3;0,1,2", "'x' is not a number"),
            ("values:1,nan;2", "not finite"),
            ("values:1,inf;2", "not finite"),
            ("values:1,2;", "axis 1 is empty"),
            ("random:0:-1,1;0,1", "N is 0"),
            ("random:3", "no box"),
            ("random:3:-1,1,2;0,1", "LO,HI"),
            ("random:-3:-1,1;0,1", "not an unsigned integer"),
            ("lattice:1,2", "not a start set"),
        ] {
            let e = StartsSpec::parse(spec).unwrap_err().to_string();
            assert!(e.starts_with("--starts: "), "{spec}: {e}");
            assert!(e.contains(what), "{spec}: {e}");
        }
        let e = StartsSpec::parse("grid:-1,1,2;0,1,2;0,1,2")
            .unwrap()
            .check_dim(SystemKind::DoubleIntegrator)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("--starts: 3 axes"), "{e}");
        assert!(e.contains("has 2"), "{e}");
    }

    #[test]
    fn seeds_specs_parse_and_bad_ones_name_the_flag() {
        assert_eq!(SeedsSpec::parse("1").unwrap().seeds(), vec![0]);
        assert_eq!(SeedsSpec::parse("3").unwrap().seeds(), vec![0, 1, 2]);
        assert_eq!(SeedsSpec::parse("5..8").unwrap().seeds(), vec![5, 6, 7]);
        assert_eq!(SeedsSpec::parse("3,7,11").unwrap().seeds(), vec![3, 7, 11]);
        assert_eq!(
            SeedsSpec::parse("9223372036854775807,0").unwrap().count(),
            2
        );
        for (spec, what) in [
            ("0", "0 seeds"),
            ("-1", "'-1' is not an unsigned integer"),
            ("1.5", "not an unsigned integer"),
            ("a", "not an unsigned integer"),
            ("3,x", "'x' is not an unsigned integer"),
            ("5..5", "empty"),
            ("9..2", "empty"),
            ("9223372036854775808,1", "larger than 9223372036854775807"),
            ("18446744073709551616", "not an unsigned integer"),
        ] {
            let e = SeedsSpec::parse(spec).unwrap_err().to_string();
            assert!(e.starts_with("--seeds: "), "{spec}: {e}");
            assert!(e.contains(what), "{spec}: {e}");
        }
    }

    #[test]
    fn policy_specs_parse_and_are_checked_before_any_run() {
        let p = PolicySpec::parse("zonoreach@zonoreach.brt=exact@zonoreach.k=60").unwrap();
        assert_eq!(p.choice, PolicyChoice::ZonoReach);
        assert_eq!(
            p.overrides,
            strings(&["zonoreach.brt=exact", "zonoreach.k=60"])
        );
        assert_eq!(p.label, "zonoreach@zonoreach.brt=exact@zonoreach.k=60");
        let named =
            PolicySpec::parse("exact-k60:zonoreach@zonoreach.brt=exact@zonoreach.k=60").unwrap();
        assert_eq!(
            (named.label.as_str(), named.overrides),
            ("exact-k60", p.overrides.clone())
        );
        for (spec, what) in [
            ("nope", "unknown policy 'nope'"),
            ("zonoreach@k", "'k' is not an override"),
            ("zonoreach@=3", "'=3' is not an override"),
        ] {
            let e = PolicySpec::parse(spec).unwrap_err().to_string();
            assert!(e.starts_with(&format!("--policy '{spec}'")), "{e}");
            assert!(e.contains(what), "{spec}: {e}");
        }
        let plan = |policies: &[&str]| {
            SweepPlan::new(&SweepInput {
                scenario: "double-integrator",
                file: None,
                set: &[],
                starts: "x0",
                start_seed: 0,
                seeds: "1",
                policies: &strings(policies),
                min_time: true,
            })
        };
        let e = plan(&["nmpc"]).unwrap_err().to_string();
        assert!(
            e.contains("--policy 'nmpc'") && e.contains("not defined"),
            "{e}"
        );
        let e = plan(&["zonoreach@zonoreach.k=-3"]).unwrap_err().to_string();
        assert!(e.contains("--policy 'zonoreach@zonoreach.k=-3'"), "{e}");
        assert!(e.contains("zonoreach.k"), "{e}");
        let e = plan(&["zonoreach@zonoreach.nope=1"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("zonoreach.nope"), "{e}");
        let e = plan(&["mpc", "mpc"]).unwrap_err().to_string();
        assert!(e.contains("given twice"), "{e}");
        assert!(plan(&["mpc", "zonoreach@zonoreach.brt=exact"]).is_ok());
        let e = refused(&SweepInput {
            scenario: "double-integrator",
            file: None,
            set: &[],
            starts: "values:1e300;0",
            start_seed: 0,
            seeds: "1",
            policies: &strings(&["zonoreach"]),
            min_time: true,
        })
        .to_string();
        assert!(e.starts_with("--starts: the start (1e300, 0.0)"), "{e}");
    }

    #[test]
    fn the_cap_names_the_counts() {
        let e = refused(&SweepInput {
            scenario: "double-integrator",
            file: None,
            set: &[],
            starts: "grid:-1,1,100;-1,1,100",
            start_seed: 0,
            seeds: "6",
            policies: &strings(&["zonoreach", "mpc"]),
            min_time: true,
        });
        assert_eq!(
            e,
            SweepError::TooManyRuns {
                starts: 10_000,
                seeds: 6,
                policies: 2
            }
        );
        let m = e.to_string();
        assert!(m.contains("more runs than a sweep can hold"), "{m}");
        assert!(m.contains("10000 starts") && m.contains("6 seeds"), "{m}");
        assert!(m.contains("2 policies") && m.contains("120000 runs"), "{m}");
        // Counts that overflow are refused before anything is made.
        let e = refused(&SweepInput {
            scenario: "double-integrator",
            file: None,
            set: &[],
            starts: "grid:0,1,18446744073709551615;0,1,18446744073709551615",
            start_seed: 0,
            seeds: "0..9223372036854775807",
            policies: &strings(&["zonoreach"]),
            min_time: true,
        })
        .to_string();
        assert!(e.contains("more than 2^64"), "{e}");
        assert_eq!(
            pool(Some(0)).unwrap_err().to_string().get(..10),
            Some("--threads:")
        );
    }

    #[test]
    fn csv_quotes_what_needs_it() {
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(csv_field("plain"), "plain");
    }
}
