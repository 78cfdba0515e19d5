//! The figures of each policy over its runs ([`PolicyStats`]).

use super::exec::SweepRow;
use serde::Serialize;
use std::collections::BTreeMap;
use zonoreach_contract::stats::Percentiles;
use zonoreach_runtime::closed_loop::Status;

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
