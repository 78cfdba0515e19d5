//! The ZonoReach policy's step allocates nothing over whole closed-loop runs (after
//! construction), for every scenario: every replan (linearise, discretise, FRT, intermediate
//! target, BRT solve) and every non-replan step (gradient query and eq. 21).

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use glam::{DVec2, DVec3};
use zonoreach_contract::scenario::{ScenarioConfig, SystemKind};
use zonoreach_core::brt::Brt;
use zonoreach_core::exact::ExactBrt;
use zonoreach_core::hj::Real;
use zonoreach_core::policy::BrtBackend;
use zonoreach_core::policy::ZonoReach;
use zonoreach_core::{ChainOfIntegrators4, DoubleIntegrator, DubinsCar, Dynamics, Vector};
use zonoreach_plant_sim::Plant;
use zonoreach_runtime::harness::grid_brt_in;
use zonoreach_tests::{CountingAlloc, count_allocations};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

fn run<D: Dynamics + Clone, B: Brt<D::State>>(
    d: D,
    c: &ScenarioConfig,
    brt: B,
) -> (u64, usize, bool) {
    run_on(d.clone(), d, c, brt)
}

/// [`run`] with the policy given `model` (e.g. `Unknown`) and the plant `d`.
fn run_on<M: Dynamics<State = D::State>, D: Dynamics, B: Brt<D::State>>(
    model: M,
    d: D,
    c: &ScenarioConfig,
    brt: B,
) -> (u64, usize, bool) {
    let x0 = <D::State as Vector>::try_from_slice(&c.x0).unwrap();
    let goal = <D::State as Vector>::try_from_slice(&c.target).unwrap();
    let mut policy =
        ZonoReach::<M, 128, B>::new(model, c.zonoreach, c.dt, goal, c.target_radius, brt).unwrap();
    // A moving target: the policy follows the path.
    if let Some(path) = c.target_path::<D::State>().unwrap() {
        policy = policy.with_target_path(path).unwrap();
    }
    // The scenario's plant, with its `[plant]` disturbance and noise (the controller sees the
    // published state).
    let target = <D::State as Vector>::try_from_slice(&c.target).unwrap();
    let mut plant = Plant::with_uncertainty(d, x0, c.dt, &c.plant, target).unwrap();
    let mut steps = 0;
    let mut reached = false;
    let (_, n) = count_allocations(|| {
        while steps < 300 {
            let x = plant.measured();
            if policy.reached(x) {
                reached = true;
                break;
            }
            let info = policy.step(x).unwrap();
            if info.unreachable.is_some() {
                break;
            }
            plant.step(info.u).unwrap();
            steps += 1;
        }
    });
    (n, steps, reached)
}

fn every_grid_scenario<T: Real>() {
    let preset = |system| {
        let mut c = ScenarioConfig::preset(system);
        c.zonoreach.brt.precision = T::PRECISION;
        c
    };
    let p = T::PRECISION.name();
    let c = preset(SystemKind::DoubleIntegrator);
    let (n, steps, reached) = run(
        DoubleIntegrator::default(),
        &c,
        grid_brt_in::<_, T>(81).unwrap(),
    );
    assert!(reached && steps > 100);
    assert_eq!(
        n, 0,
        "double integrator ({p}): {n} allocations in {steps} steps"
    );
    for system in [SystemKind::Pendulum, SystemKind::PendulumAsPrinted] {
        let c = preset(system);
        let (n, steps, _) = run(c.pendulum().unwrap(), &c, grid_brt_in::<_, T>(51).unwrap());
        assert!(steps > 30);
        assert_eq!(n, 0, "{system:?} ({p}): {n} allocations in {steps} steps");
    }
    let c = preset(SystemKind::Dubins);
    let (n, steps, reached) = run(DubinsCar::default(), &c, grid_brt_in::<_, T>(21).unwrap());
    assert!(reached && steps > 100);
    assert_eq!(n, 0, "Dubins ({p}): {n} allocations in {steps} steps");
    let _ = (DVec2::ZERO, DVec3::ZERO);
}

#[test]
fn a_whole_run_of_every_scenario_allocates_nothing() {
    every_grid_scenario::<f64>();
    every_grid_scenario::<f32>();
}

#[test]
fn a_whole_run_with_a_moving_target_allocates_nothing() {
    // The per-step goal c(t + j dt) of the FRT search, the intercept ball of the BRT and the
    // termination test at the current time: both chase presets, each backend once.
    let chase = |name: &str, brt: BrtBackend| {
        let mut c = ScenarioConfig::preset_named(name).unwrap();
        c.zonoreach.brt.backend = brt;
        c
    };
    let mut c = chase("double-integrator-chase", BrtBackend::Grid);
    c.zonoreach.brt.precision = <f64 as Real>::PRECISION;
    let (n, steps, reached) = run(
        DoubleIntegrator::default(),
        &c,
        grid_brt_in::<_, f64>(81).unwrap(),
    );
    assert!(reached && steps > 100, "{steps}");
    assert_eq!(
        n, 0,
        "double integrator chase: {n} allocations in {steps} steps"
    );
    let c = chase("dubins-chase", BrtBackend::Exact);
    let (n, steps, _) = run(DubinsCar::default(), &c, ExactBrt::<_, 128>::new());
    assert!(steps > 100, "{steps}");
    assert_eq!(n, 0, "Dubins chase: {n} allocations in {steps} steps");
}

#[test]
fn a_whole_run_with_the_adaptive_plan_allocates_nothing() {
    // The adaptive FRT horizon (tubes at 1, 2, 4, ... periods per step, each discretised at its
    // step), the last-set intermediate target and the plan-following approach, on both backends,
    // from a start that moves away from the target.
    let adaptive = |mut c: ScenarioConfig, brt| {
        c.zonoreach.brt.backend = brt;
        c.zonoreach.plan.frt_stretch = 16;
        c.zonoreach.plan.target_set = zonoreach_core::policy::TargetSet::Last;
        c.zonoreach.plan.approach = zonoreach_core::policy::Approach::Plan;
        c.x0 = vec![-1.0, -1.0];
        c
    };
    let base = ScenarioConfig::preset(SystemKind::DoubleIntegrator);
    let c = adaptive(base.clone(), BrtBackend::Exact);
    let (n, steps, _) = run(DoubleIntegrator::default(), &c, ExactBrt::<_, 128>::new());
    assert!(steps > 100, "{steps}");
    assert_eq!(
        n, 0,
        "double integrator, exact: {n} allocations in {steps} steps"
    );
    let mut c = adaptive(base, BrtBackend::Grid);
    c.zonoreach.brt.precision = f64::PRECISION;
    let (n, steps, _) = run(
        DoubleIntegrator::default(),
        &c,
        grid_brt_in::<_, f64>(81).unwrap(),
    );
    assert!(steps > 100, "{steps}");
    assert_eq!(
        n, 0,
        "double integrator, grid: {n} allocations in {steps} steps"
    );
}

/// `c` on the exact backend with the rollout tube, stretched to 16, following the plan.
fn exact_rollout_plan(mut c: ScenarioConfig) -> ScenarioConfig {
    c.zonoreach.brt.backend = BrtBackend::Exact;
    c.zonoreach.plan.frt_model = zonoreach_core::policy::FrtModel::Rollout;
    c.zonoreach.plan.frt_stretch = 16;
    c.zonoreach.plan.approach = zonoreach_core::policy::Approach::Plan;
    c
}

#[test]
fn a_whole_run_with_the_rollout_tube_allocates_nothing() {
    // The tube linearised along rollouts (four nominals, the warm start among them, at 1, 2,
    // 4, ... periods per step), following the plan, on the pendulum's swing-round start.
    let mut c = exact_rollout_plan(ScenarioConfig::preset(SystemKind::Pendulum));
    c.x0 = vec![-0.35, -0.6];
    let p = zonoreach_core::Pendulum::paper(zonoreach_core::PendulumGravity::CentreOfMass);
    let (n, steps, _) = run(p, &c, ExactBrt::<_, 128>::new());
    assert!(steps > 100, "{steps}");
    assert_eq!(n, 0, "pendulum, rollout: {n} allocations in {steps} steps");
}

#[test]
fn a_whole_run_following_the_plan_into_the_target_allocates_nothing() {
    // `plan.approach = "plan-only"` on the grid backend (whose buffers it never touches): the
    // rollout tube held at its first set within the target, on the swing-round start.
    let mut c = exact_rollout_plan(ScenarioConfig::preset(SystemKind::Pendulum));
    c.zonoreach.plan.approach = zonoreach_core::policy::Approach::PlanOnly;
    c.zonoreach.brt.backend = BrtBackend::Grid;
    c.zonoreach.brt.precision = f64::PRECISION;
    c.x0 = vec![-0.35, -0.6];
    let p = zonoreach_core::Pendulum::paper(zonoreach_core::PendulumGravity::CentreOfMass);
    let (n, steps, _) = run(p, &c, grid_brt_in::<_, f64>(51).unwrap());
    assert!(steps > 100, "{steps}");
    assert_eq!(
        n, 0,
        "pendulum, plan only: {n} allocations in {steps} steps"
    );
}

#[test]
fn a_whole_run_ranked_by_time_to_go_allocates_nothing() {
    // The Dubins car facing away, its rollout states ranked by the closed-form time to go.
    let mut c = exact_rollout_plan(ScenarioConfig::preset(SystemKind::Dubins));
    c.zonoreach.plan.target_metric = zonoreach_core::policy::TargetMetric::TimeToGo;
    c.x0 = vec![3.0, 0.0, 0.0];
    let (n, steps, _) = run(
        zonoreach_core::DubinsCar::default(),
        &c,
        ExactBrt::<_, 128>::new(),
    );
    // The first 300 steps of the turn (30 replans), the car still on its way (8.2 s).
    assert_eq!(steps, 300);
    assert_eq!(n, 0, "Dubins, time to go: {n} allocations in {steps} steps");
}

#[test]
fn a_whole_run_with_the_exact_backend_allocates_nothing() {
    // Every step evaluates V and grad V at the state (GJK per FRS step, depth inside); every
    // replan prepares the exact backend. No grid exists (1 x 1 x 1 nodes).
    let exact = |mut c: ScenarioConfig| {
        c.zonoreach.brt.backend = BrtBackend::Exact;
        c
    };
    let c = exact(ScenarioConfig::preset(SystemKind::DoubleIntegrator));
    let (n, steps, reached) = run(DoubleIntegrator::default(), &c, ExactBrt::<_, 128>::new());
    assert!(reached && steps > 100);
    assert_eq!(n, 0, "double integrator: {n} allocations in {steps} steps");
    for system in [SystemKind::Pendulum, SystemKind::PendulumAsPrinted] {
        let c = exact(ScenarioConfig::preset(system));
        let (n, steps, _) = run(c.pendulum().unwrap(), &c, ExactBrt::<_, 128>::new());
        assert!(steps > 30);
        assert_eq!(n, 0, "{system:?}: {n} allocations in {steps} steps");
    }
    let c = exact(ScenarioConfig::preset(SystemKind::Dubins));
    let (n, steps, reached) = run(DubinsCar::default(), &c, ExactBrt::<_, 128>::new());
    assert!(reached && steps > 100);
    assert_eq!(n, 0, "Dubins: {n} allocations in {steps} steps");
    let c = ScenarioConfig::preset(SystemKind::QuadIntegrator);
    let (n, steps, _) = run(
        ChainOfIntegrators4::default(),
        &c,
        ExactBrt::<_, 128>::new(),
    );
    assert!(steps > 100);
    assert_eq!(n, 0, "quad integrator: {n} allocations in {steps} steps");
}

#[test]
fn a_whole_robust_run_allocates_nothing() {
    // The robust variant against a disturbed, noisy plant: every replan also computes the
    // disturbance tube (with reductions: 24 generators a step kept), the robust intermediate
    // target and the game (grid) or the shrunk input box (exact).
    let robust = |brt: BrtBackend| {
        ScenarioConfig::load(
            "double-integrator",
            None,
            &[
                format!("zonoreach.brt.backend={}", brt.name()),
                "zonoreach.robust.enabled=true".into(),
                "zonoreach.robust.disturbance_lo=[0.0,-0.1]".into(),
                "zonoreach.robust.disturbance_hi=[0.0,0.1]".into(),
                "plant.disturbance.on=state".into(),
                "plant.disturbance.lo=[0.0,-0.1]".into(),
                "plant.disturbance.hi=[0.0,0.1]".into(),
                "plant.noise.kind=uniform".into(),
                "plant.noise.level=[0.001,0.001]".into(),
                "plant.seed=7".into(),
            ],
        )
        .unwrap()
    };
    let c = robust(BrtBackend::Grid);
    let (n, steps, reached) = run(
        DoubleIntegrator::default(),
        &c,
        grid_brt_in::<_, f32>(81).unwrap(),
    );
    assert!(reached && steps > 100, "{steps} steps, reached {reached}");
    assert_eq!(n, 0, "robust, grid: {n} allocations in {steps} steps");
    let c = robust(BrtBackend::Exact);
    let (n, steps, reached) = run(DoubleIntegrator::default(), &c, ExactBrt::<_, 128>::new());
    assert!(reached && steps > 100, "{steps} steps, reached {reached}");
    assert_eq!(n, 0, "robust, exact: {n} allocations in {steps} steps");
    // A disturbance on the position as well (no matched part: the exact backend's Pontryagin
    // difference, the tube's reductions: two generators a step).
    let mut c = robust(BrtBackend::Exact);
    c.zonoreach.robust.disturbance_lo =
        zonoreach_core::policy::Entries::new(&[-0.01, -0.1]).unwrap();
    c.zonoreach.robust.disturbance_hi = zonoreach_core::policy::Entries::new(&[0.01, 0.1]).unwrap();
    let (n, steps, _) = run(DoubleIntegrator::default(), &c, ExactBrt::<_, 128>::new());
    assert!(steps > 50, "{steps} steps");
    assert_eq!(
        n, 0,
        "robust, exact, unmatched: {n} allocations in {steps} steps"
    );
}

#[test]
fn a_whole_identified_run_allocates_nothing() {
    // Identified models, on the model the controller is given (`Unknown`: no f, no
    // Jacobians): every step records a transition, every replan fits the window (Givens, the
    // excitation's pivot), takes the continuous model's logarithm and plans with it; the
    // start-up excitation first. Both backends, three scenarios, the pendulum under sensor
    // noise and mismatch (the fit told the noise: its compensation and noise ridge), and the
    // noisy Dubins car with the output-error refinement.
    let identified = |system: &str, extra: &[&str]| {
        let mut o = vec!["zonoreach.model=identified".to_string()];
        o.extend(extra.iter().map(|s| s.to_string()));
        ScenarioConfig::load(system, None, &o).unwrap()
    };
    for brt in [BrtBackend::Grid, BrtBackend::Exact] {
        let b = format!("zonoreach.brt.backend={}", brt.name());
        // The Dubins car on the model it is given (no f, no Jacobians), on this backend.
        let dubins = |c: &ScenarioConfig| {
            let blind = zonoreach_core::Unknown::like(&DubinsCar::default());
            match brt {
                BrtBackend::Grid => run_on(
                    blind,
                    DubinsCar::default(),
                    c,
                    grid_brt_in::<_, f32>(21).unwrap(),
                ),
                BrtBackend::Exact => {
                    run_on(blind, DubinsCar::default(), c, ExactBrt::<_, 128>::new())
                }
            }
        };
        let c = identified("double-integrator", &[&b]);
        let blind = zonoreach_core::Unknown::like(&DoubleIntegrator::default());
        let (n, steps, reached) = match brt {
            BrtBackend::Grid => run_on(
                blind,
                DoubleIntegrator::default(),
                &c,
                grid_brt_in::<_, f32>(81).unwrap(),
            ),
            BrtBackend::Exact => run_on(
                blind,
                DoubleIntegrator::default(),
                &c,
                ExactBrt::<_, 128>::new(),
            ),
        };
        assert!(
            reached && steps > 100,
            "{brt:?}: {steps} steps, reached {reached}"
        );
        assert_eq!(
            n, 0,
            "identified DI ({brt:?}): {n} allocations in {steps} steps"
        );
        let c = identified(
            "pendulum",
            &[
                &b,
                "plant.noise.kind=gaussian",
                "plant.noise.level=[0.002,0.01]",
                "plant.mismatch.mass=1.1",
                "plant.seed=3",
                "zonoreach.identify.noise=[0.002,0.01]",
            ],
        );
        let pend = c.pendulum().unwrap();
        let blind = zonoreach_core::Unknown::like(&pend);
        let (n, steps, _) = match brt {
            BrtBackend::Grid => run_on(blind, pend, &c, grid_brt_in::<_, f32>(51).unwrap()),
            BrtBackend::Exact => run_on(blind, pend, &c, ExactBrt::<_, 128>::new()),
        };
        assert!(steps > 30, "{steps}");
        assert_eq!(
            n, 0,
            "identified pendulum ({brt:?}): {n} allocations in {steps} steps"
        );
        // The Dubins car under its sensor noise with the output-error refinement (Gauss-Newton
        // on the window's simulated run, its Givens rows) and held state columns at first.
        let c = identified(
            "dubins",
            &[
                &b,
                "plant.noise.kind=uniform",
                "plant.noise.level=[0.01,0.01,0.02]",
                "plant.seed=1",
                "zonoreach.identify.noise=[0.0058,0.0058,0.0115]",
                "zonoreach.identify.output_error=3",
                "zonoreach.identify.state_after=46",
                "zonoreach.identify.startup_steps=8",
            ],
        );
        let (n, steps, _) = dubins(&c);
        assert!(steps > 100, "{steps}");
        assert_eq!(
            n, 0,
            "identified Dubins, output error ({brt:?}): {n} allocations in {steps} steps"
        );
        let (n, steps, reached) = dubins(&identified("dubins", &[&b]));
        assert!(
            reached && steps > 100,
            "{brt:?}: {steps} steps, reached {reached}"
        );
        assert_eq!(
            n, 0,
            "identified Dubins ({brt:?}): {n} allocations in {steps} steps"
        );
    }
}
