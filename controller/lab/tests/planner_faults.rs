//! Faults of the planner schedule (`zonoreach.schedule.replan = "planner"`): a planning thread that
//! stalls, one that panics, plans that fail. Each runs the one closed loop in this process
//! (`InProcess`) with a planning thread that misbehaves on purpose (`Threaded::start_with`),
//! or a source that never answers; nothing here depends on timing except the bounded lockstep
//! wait, which is set to 200 ms.

use glam::DVec2;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;
use zonoreach_contract::scenario::{MAX_FRT_STEPS, ScenarioConfig};
use zonoreach_core::exact::ExactBrt;
use zonoreach_core::model::DoubleIntegrator;
use zonoreach_core::policy::{Planner, PolicyError};
use zonoreach_lab::in_process::InProcess;
use zonoreach_plant_sim::Plant;
use zonoreach_runtime::closed_loop::{Outcome, RunLog, Status, control_loop};
use zonoreach_runtime::harness::{Telemetry, ZonoReachFeedback};
use zonoreach_runtime::planner::{BoxedPlan, MAX_WAIT, Made, PlanSource, Threaded};

type Brt = ExactBrt<DVec2, MAX_FRT_STEPS>;
type Policy = ZonoReachFeedback<DoubleIntegrator, Brt>;

fn config() -> ScenarioConfig {
    let set = [
        "zonoreach.schedule.replan=planner".to_owned(),
        "zonoreach.brt.backend=exact".to_owned(),
    ];
    ScenarioConfig::load("double-integrator", None, &set).expect("the scenario loads")
}

fn model(cfg: &ScenarioConfig) -> DoubleIntegrator {
    DoubleIntegrator::new(cfg.model.u_max).expect("the scenario's model")
}

/// The policy over a planning thread that runs `make` for each request; lockstep (`wait`)
/// waits at most `max_wait` for a plan.
fn threaded<F>(
    cfg: &ScenarioConfig,
    wait: bool,
    max_wait: Duration,
    make: impl FnOnce(Planner<DoubleIntegrator, MAX_FRT_STEPS>) -> F,
) -> Policy
where
    F: FnMut(
            &mut zonoreach_core::policy::Plan<DVec2, MAX_FRT_STEPS, Brt>,
            DVec2,
            f64,
            u64,
            u64,
        ) -> Result<(), PolicyError>
        + Send
        + 'static,
{
    ZonoReachFeedback::with_source(model(cfg), cfg, Brt::new(), Brt::new(), |planner| {
        let t = Threaded::start_with(make(planner), || {}, None)?.with_max_wait(max_wait);
        Ok((Box::new(t) as Box<dyn PlanSource<_, _>>, wait))
    })
    .expect("the policy starts")
}

fn run(policy: &mut Policy, cfg: &ScenarioConfig) -> Outcome {
    let x0 = DVec2::new(cfg.x0[0], cfg.x0[1]);
    let plant = Plant::new(model(cfg), x0, cfg.dt).expect("the plant");
    let mut port = InProcess::new(plant);
    let mut log = RunLog::for_run(cfg.time_limit, cfg.dt, cfg.zonoreach.n_c);
    let Ok(out) = control_loop(policy, &mut port, cfg.dt, cfg.time_limit, &mut log, &mut ());
    out
}

#[test]
fn a_planning_thread_that_stalls_ends_a_lockstep_run_naming_the_planner() {
    let cfg = config();
    let release = Arc::new(AtomicBool::new(false));
    let held = Arc::clone(&release);
    let mut policy = threaded(&cfg, true, Duration::from_millis(200), move |planner| {
        let mut n = 0;
        move |plan: &mut _, x, u, step, id| {
            n += 1;
            // The second request never finishes (until the test lets it go).
            while n == 2 && !held.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(1));
            }
            planner.plan(plan, x, u, step, id)
        }
    });
    let out = run(&mut policy, &cfg);
    assert_eq!(out.status, Status::Error, "{out:?}");
    let msg = out.message.clone().unwrap_or_default();
    assert!(
        msg.contains("planning thread is stuck") && msg.contains("waited 200 ms"),
        "{msg}"
    );
    // The first request was adopted, the second one never came.
    let stats = policy.planner_stats().expect("planner figures");
    assert_eq!((stats.plans_requested, stats.plans_adopted), (2, 1));
    // Dropping the policy does not wait for the stuck thread past its bound (the controller
    // must still write its report).
    let t0 = std::time::Instant::now();
    drop(policy);
    let took = t0.elapsed();
    release.store(true, Ordering::Relaxed);
    assert!(
        took < zonoreach_runtime::planner::JOIN_WAIT + Duration::from_secs(5),
        "drop took {took:?}"
    );
}

#[test]
fn a_planning_thread_that_panics_ends_the_run_naming_the_planner() {
    let cfg = config();
    // The thread's end is seen at once (its channel closes), however long its unwinding and
    // backtrace take: no bound of the wait is involved.
    let mut policy = threaded(&cfg, true, MAX_WAIT, |planner| {
        let mut n = 0;
        move |plan: &mut _, x, u, step, id| {
            n += 1;
            assert!(n < 3, "planner fault injected by the test");
            planner.plan(plan, x, u, step, id)
        }
    });
    let out = run(&mut policy, &cfg);
    assert_eq!(out.status, Status::Error, "{out:?}");
    let msg = out.message.clone().unwrap_or_default();
    assert!(msg.contains("planning thread stopped"), "{msg}");
    assert_eq!(policy.planner_stats().map(|s| s.plans_adopted), Some(2));
}

#[test]
fn failed_plans_keep_the_previous_plan_and_are_counted_by_reason() {
    let cfg = config();
    let failed = Arc::new(AtomicU64::new(0));
    let seen = Arc::clone(&failed);
    let mut policy = threaded(&cfg, true, MAX_WAIT, move |planner| {
        let mut n = 0;
        move |plan: &mut _, x, u, step, id| {
            n += 1;
            // Requests 2 and 3 fail as a non-finite state would.
            if n == 2 || n == 3 {
                seen.fetch_add(1, Ordering::Relaxed);
                return Err(PolicyError::NonFiniteState);
            }
            planner.plan(plan, x, u, step, id)
        }
    });
    let out = run(&mut policy, &cfg);
    assert_eq!(failed.load(Ordering::Relaxed), 2);
    let stats = policy.planner_stats().expect("planner figures");
    assert_eq!(stats.plans_failed, 2);
    assert_eq!(stats.failed_by_reason.non_finite_state, 2);
    // Every request came back but the one in flight when the target was reached.
    assert_eq!(
        stats.plans_adopted + stats.plans_failed + 1,
        stats.plans_requested
    );
    // The plan in force carried the run on: no error.
    assert_eq!(out.status, Status::Reached, "{out:?}");
}

/// A source whose plans never come and whose thread never ends (realtime: the control side
/// does not wait).
struct Silent;

impl PlanSource<DoubleIntegrator, Brt> for Silent {
    fn request(
        &mut self,
        plan: BoxedPlan<DoubleIntegrator, Brt>,
        _: DVec2,
        _: f64,
        _: u64,
        _: u64,
    ) {
        // Held as a planning thread would hold it.
        std::mem::forget(plan);
    }
    fn poll(&mut self, _wait: bool) -> Option<Made<DoubleIntegrator, Brt>> {
        None
    }
}

#[test]
fn a_plan_later_than_the_frt_horizon_ends_a_realtime_run() {
    let cfg = config();
    let mut policy =
        ZonoReachFeedback::with_source(model(&cfg), &cfg, Brt::new(), Brt::new(), |_| {
            Ok((Box::new(Silent) as Box<dyn PlanSource<_, _>>, false))
        })
        .expect("the policy starts");
    let out = run(&mut policy, &cfg);
    assert_eq!(out.status, Status::Error, "{out:?}");
    let msg = out.message.clone().unwrap_or_default();
    assert!(
        msg.contains("planning thread is stuck")
            && msg.contains(&format!("{} steps late", cfg.zonoreach.k + 1)),
        "{msg}"
    );
    // Until then the first plan (made at start-up) controlled every step.
    assert_eq!(
        out.steps,
        (cfg.zonoreach.schedule.plan_delay + cfg.zonoreach.k) as u64 + 1,
        "{out:?}"
    );
}
