//! `zonoreach sweep --study horizon`: the horizon study's policies and starts, built in.
//!
//! One policy per horizon setting changed alone from the scenario's (the FRT horizon k halved
//! and doubled, the control horizon n_c, the BRT horizon factor, the intermediate-target
//! radius), then the adaptive plan's settings (`plan.frt_stretch`, `plan.target_set`,
//! `plan.approach`, `plan.frt_model`, and where the model has a time to go
//! `plan.target_metric`). The grid backend's runs are about a hundred times slower than the
//! exact backend's, so with `zonoreach.brt.backend = "grid"` the study runs a subset. The starts
//! default to the study's grid of the scenario, and the excess figures count the starts whose
//! minimum time is at least [`EXCESS_FLOOR_S`].

use zonoreach_contract::scenario::{MAX_FRT_STEPS, SystemKind};
use zonoreach_core::policy::BrtBackend;

/// A built-in study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Study {
    /// The horizon study: every horizon setting alone, then the adaptive plan's.
    Horizon,
}

/// The excess figures of a study leave out the starts this close to the target (s): their
/// relative excess measures a step or two, not the plan.
pub const EXCESS_FLOOR_S: f64 = 0.2;

/// The study's starts of `system` (a `--starts` value), if it has a grid.
#[must_use]
pub fn starts(system: SystemKind) -> Option<&'static str> {
    system.spec().study_starts
}

/// The study's `--policy` values for a scenario whose FRT horizon is `k`, with the backend
/// `brt` (the grid's subset), and with `time_to_go` (the model has one:
/// `zonoreach_contract::scenario::Model::has_time_to_go`) the rollout plan ranked by time to go
/// (`rollout16-plan-ttg`) last; the plan followed into the target (`rollout16-plan-only`)
/// before it.
#[must_use]
pub fn policies(study: Study, k: usize, brt: BrtBackend, time_to_go: bool) -> Vec<String> {
    let Study::Horizon = study;
    // Every setting is changed alone from Algorithm 1's plan (the presets' is the adaptive).
    let one = |label: &str, sets: &[String]| {
        let mut p = format!("{label}:zonoreach@zonoreach.plan.preset=paper");
        for s in sets {
            p.push_str("@zonoreach.");
            p.push_str(s);
        }
        p
    };
    let rollout = [
        "plan.frt_model=rollout".to_owned(),
        "plan.frt_stretch=16".to_owned(),
    ];
    let rollout_plan = [rollout.as_slice(), &["plan.approach=plan".to_owned()]].concat();
    let plan_only = [rollout.as_slice(), &["plan.approach=plan-only".to_owned()]].concat();
    let ttg = [
        rollout_plan.as_slice(),
        &["plan.target_metric=time-to-go".to_owned()],
    ]
    .concat();
    let mut p = vec![one("paper", &[])];
    if brt == BrtBackend::Grid {
        if 2 * k <= MAX_FRT_STEPS {
            p.push(one(&format!("k{}", 2 * k), &[format!("k={}", 2 * k)]));
        }
        p.push(one("nc10", &["n_c=10".to_owned()]));
        for s in [4, 16] {
            p.push(one(
                &format!("stretch{s}"),
                &[format!("plan.frt_stretch={s}")],
            ));
        }
        p.push(one("last", &["plan.target_set=last".to_owned()]));
        p.push(one("plan", &["plan.approach=plan".to_owned()]));
        p.push(one("rollout16-plan", &rollout_plan));
        p.push(one("rollout16-plan-only", &plan_only));
        if time_to_go {
            p.push(one("rollout16-plan-ttg", &ttg));
        }
        return p;
    }
    // Within the settings' limits (1 <= n_c <= k <= the capacity), each value once.
    for kk in [k / 2, 2 * k] {
        if (1..=MAX_FRT_STEPS).contains(&kk) && kk != k {
            p.push(one(&format!("k{kk}"), &[format!("k={kk}")]));
        }
    }
    let mut ncs = [1, 2, 10, k.min(20)].map(|nc| nc.min(k));
    ncs.sort_unstable();
    for (i, &nc) in ncs.iter().enumerate() {
        if i == 0 || ncs[i - 1] != nc {
            p.push(one(&format!("nc{nc}"), &[format!("n_c={nc}")]));
        }
    }
    p.push(one("brtf05", &["brt.horizon_factor=0.5".to_owned()]));
    p.push(one("brtf2", &["brt.horizon_factor=2".to_owned()]));
    for (label, r) in [("ir001", "0.01"), ("ir005", "0.05")] {
        let sets = [
            format!("brt.intermediate_radius={r}"),
            format!("brt.exact_intermediate_radius={r}"),
        ];
        p.push(one(label, &sets));
    }
    for s in [2, 4, 16, 64] {
        p.push(one(
            &format!("stretch{s}"),
            &[format!("plan.frt_stretch={s}")],
        ));
    }
    p.push(one("last", &["plan.target_set=last".to_owned()]));
    p.push(one("plan", &["plan.approach=plan".to_owned()]));
    let adaptive = [
        "plan.frt_stretch=16",
        "plan.target_set=last",
        "plan.approach=plan",
    ]
    .map(str::to_owned);
    p.push(one("stretch16-last-plan", &adaptive));
    p.push(one("rollout16", &rollout));
    p.push(one("rollout16-plan", &rollout_plan));
    let patient = [
        rollout_plan.as_slice(),
        &["unreachable_patience=1000000".to_owned()],
    ]
    .concat();
    p.push(one("rollout16-plan-patient", &patient));
    p.push(one("rollout16-plan-only", &plan_only));
    if time_to_go {
        p.push(one("rollout16-plan-ttg", &ttg));
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exact_study_changes_one_setting_at_a_time_and_the_grid_runs_a_subset() {
        let exact = policies(Study::Horizon, 50, BrtBackend::Exact, false);
        assert_eq!(exact.len(), 22);
        assert_eq!(exact[0], "paper:zonoreach@zonoreach.plan.preset=paper");
        assert!(
            exact.contains(&"k25:zonoreach@zonoreach.plan.preset=paper@zonoreach.k=25".to_owned())
        );
        assert!(
            exact.contains(
                &"nc20:zonoreach@zonoreach.plan.preset=paper@zonoreach.n_c=20".to_owned()
            )
        );
        let grid = policies(Study::Horizon, 50, BrtBackend::Grid, false);
        assert_eq!(grid.len(), 9);
        for g in &grid {
            let label = g.split(':').next().unwrap_or_default();
            assert!(
                exact.iter().any(|e| e.starts_with(&format!("{label}:"))),
                "{g}"
            );
        }
        // n_c never exceeds k (the pendulum's k is 15).
        let pendulum = policies(Study::Horizon, 15, BrtBackend::Exact, false);
        assert!(
            pendulum.contains(
                &"nc15:zonoreach@zonoreach.plan.preset=paper@zonoreach.n_c=15".to_owned()
            )
        );
        // Small and large k: no duplicate label, no setting out of its range.
        for k in [1, 2, 10, 100] {
            let p = policies(Study::Horizon, k, BrtBackend::Exact, true);
            let labels: Vec<&str> = p.iter().map(|s| s.split(':').next().unwrap()).collect();
            let mut unique = labels.clone();
            unique.sort_unstable();
            unique.dedup();
            assert_eq!(unique.len(), labels.len(), "k = {k}: {labels:?}");
            assert!(
                !labels.contains(&"k0") && !labels.contains(&"k200"),
                "{labels:?}"
            );
        }
        // The time-to-go plan only where the system has one.
        let ttg = |p: &[String]| p.iter().any(|s| s.starts_with("rollout16-plan-ttg:"));
        assert!(!ttg(&exact) && !ttg(&grid));
        assert!(ttg(&policies(Study::Horizon, 40, BrtBackend::Grid, true)));
        // Labels carry no '.', which a policy label may not contain.
        for p in exact.iter().chain(&grid) {
            assert!(
                !p.split(':').next().unwrap_or_default().contains('.'),
                "{p}"
            );
        }
    }
}
