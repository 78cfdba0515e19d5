//! The outputs of a sweep: `sweep.json` ([`SweepReport`], with the table `zonoreach sweep`
//! prints) and `sweep.csv` ([`csv`]).

use super::exec::{SweepResult, SweepRow, rows_identical};
use super::plan::SweepPlan;
use super::stats::PolicyStats;
use serde::Serialize;
use zonoreach_contract::scenario::SystemKind;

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
    /// How `reference_min_time_s` is found.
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
            first_difference: check.err().map(|e| e.to_string()),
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
            "{:<w$}  {:>6}  {:>8}  {:>7}  {:>7}  {:>7}  {:>8}  {:>8}  {:>8}\n",
            "policy",
            "runs",
            "success",
            "p50 s",
            "p90 s",
            "max s",
            "excess s",
            "excess %",
            "worst %"
        );
        let opt =
            |v: Option<f64>, d: usize| v.map_or_else(|| "-".to_string(), |v| format!("{v:.d$}"));
        for p in &self.per_policy {
            let t = p.time_to_reach_s;
            s.push_str(&format!(
                "{:<w$}  {:>6}  {:>6.1} %  {:>7}  {:>7}  {:>7}  {:>8}  {:>8}  {:>8}\n",
                p.policy,
                p.runs,
                100.0 * p.success_rate,
                opt(t.map(|t| t.p50), 3),
                opt(t.map(|t| t.p90), 3),
                opt(t.map(|t| t.max), 3),
                opt(p.mean_excess_s, 3),
                opt(p.mean_excess_pct, 2),
                opt(p.worst_excess_pct, 2),
            ));
        }
        s.push_str(&format!(
            "{} ({} x {} x {}) in {:.2} s on {}: {:.1} runs/s (minimum times {:.3} s, runs \
             {:.2} s); excess: the mean over the reached runs, worst: the largest\n",
            counted(self.counts.runs, "run"),
            counted(self.counts.starts, "start"),
            counted(self.counts.seeds, "seed"),
            counted(self.counts.policies, "policy"),
            self.wall_s,
            counted(self.threads, "thread"),
            self.runs_per_second,
            self.min_time_wall_s,
            self.runs_wall_s,
        ));
        if self.excess_floor_s > 0.0 {
            s.push_str(&format!(
                "mean excess over the reached runs whose minimum time is at least {:?} s\n",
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
pub(super) fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `sweep.csv`: one line per run (start_x0.., seed, policy, status, time_to_reach_s,
/// reference_min_time_s, excess_over_min_time_s, switches, control_effort, true_final_distance, replans, steps,
/// trajectory_sha256, message); an unknown value is empty, numbers are written so that they
/// read back to the same bits.
#[must_use]
pub fn csv(plan: &SweepPlan, rows: &[SweepRow]) -> String {
    let n = plan.system.dim();
    let mut s = String::new();
    for i in 0..n {
        s.push_str(&format!("start_x{i},"));
    }
    s.push_str(
        "seed,policy,status,time_to_reach_s,reference_min_time_s,excess_over_min_time_s,switches,\
         control_effort,true_final_distance,replans,steps,trajectory_sha256,message\n",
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

/// "1 run", "36 runs", "2 policies", "3 searches".
#[must_use]
pub fn counted(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else if let Some(stem) = noun.strip_suffix('y') {
        format!("{n} {stem}ies")
    } else if noun.ends_with("ch") || noun.ends_with("sh") || noun.ends_with('s') {
        format!("{n} {noun}es")
    } else {
        format!("{n} {noun}s")
    }
}
