//! A checked sweep ([`SweepPlan`]) from what it is given ([`SweepInput`]): every part is
//! checked before any run starts.

use super::error::{MAX_SWEEP_RUNS, SweepError, starts_err};
use super::spec::{PolicySpec, SeedsSpec, StartsSpec};
use zonoreach_contract::scenario::{ScenarioConfig, SystemKind};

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
            spec.choice
                .check(base.system)
                .map_err(|e| bad(e.to_string()))?;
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
}

pub(super) fn fmt_start(s: &[f64]) -> String {
    let v: Vec<String> = s.iter().map(|x| format!("{x:?}")).collect();
    format!("({})", v.join(", "))
}
