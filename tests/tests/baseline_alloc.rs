//! Heap allocations of the baselines' `step` after construction, measured with the counting
//! global allocator: the time-optimal law allocates nothing; the linear MPC and the NMPC allocate
//! nothing on the steps that follow their plan, and the solver crates (Clarabel, PANOC) allocate
//! a bounded number of times inside each re-solve (counted and reported here).

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use glam::{DVec2, DVec3};
use zonoreach_baselines::{
    Baseline, LinearMpc, MpcSettings, Nmpc, NmpcSettings, TimeOptimal, TimeOptimalAim,
};
use zonoreach_contract::scenario::{ScenarioConfig, SystemKind};
use zonoreach_core::{DoubleIntegrator, DubinsCar, Dynamics};
use zonoreach_plant_sim::Plant;
use zonoreach_tests::{CountingAlloc, count_allocations};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

/// Runs `steps` closed-loop steps; returns (max allocations of a plan-following step, max and
/// total allocations of a re-solve step, re-solves).
fn measure<D: Dynamics, B: Baseline<State = D::State>>(
    plant: &mut Plant<D>,
    baseline: &mut B,
    steps: usize,
) -> (u64, u64, u64, u64) {
    let (mut follow_max, mut solve_max, mut solve_total, mut solves) = (0, 0, 0, 0);
    for _ in 0..steps {
        let x = plant.state();
        let (s, n) = count_allocations(|| baseline.step(x));
        let s = s.unwrap();
        if s.resolved {
            solves += 1;
            solve_max = solve_max.max(n);
            solve_total += n;
        } else {
            follow_max = follow_max.max(n);
        }
        plant.step(s.u).unwrap();
    }
    (follow_max, solve_max, solve_total, solves)
}

#[test]
fn time_optimal_step_allocates_nothing() {
    let c = ScenarioConfig::preset(SystemKind::DoubleIntegrator);
    for aim in [TimeOptimalAim::TargetBall, TimeOptimalAim::Centre] {
        let mut p = TimeOptimal::new(&c, aim).unwrap();
        let mut plant =
            Plant::new(DoubleIntegrator::default(), DVec2::new(0.5, 0.25), c.dt).unwrap();
        let (_, solve_max, _, solves) = measure(&mut plant, &mut p, 150);
        assert_eq!(solves, 150, "a feedback law: every step evaluates it");
        assert_eq!(solve_max, 0, "{aim:?}");
    }
}

#[test]
fn mpc_and_nmpc_allocate_only_inside_the_solver() {
    let c = ScenarioConfig::preset(SystemKind::DoubleIntegrator);
    let mut mpc = LinearMpc::new(&c, MpcSettings::paper()).unwrap();
    let mut plant = Plant::new(DoubleIntegrator::default(), DVec2::new(0.5, 0.25), c.dt).unwrap();
    let (follow, solve_max, total, solves) = measure(&mut plant, &mut mpc, 100);
    eprintln!(
        "linear MPC: re-solve allocations max {solve_max}, mean {}",
        total / solves
    );
    assert_eq!(follow, 0, "plan-following steps allocate nothing");
    assert!(
        solve_max <= 2,
        "Clarabel's solve: at most 2 allocations, got {solve_max}"
    );

    let c = ScenarioConfig::preset(SystemKind::Pendulum);
    let mut nmpc = Nmpc::pendulum(&c, NmpcSettings::pendulum(15)).unwrap();
    let mut plant = Plant::new(c.pendulum().unwrap(), DVec2::new(c.x0[0], c.x0[1]), c.dt).unwrap();
    let (follow, solve_max, total, solves) = measure(&mut plant, &mut nmpc, 100);
    eprintln!(
        "pendulum NMPC(15): re-solve allocations max {solve_max}, mean {}",
        total / solves
    );
    assert_eq!(follow, 0, "plan-following steps allocate nothing");
    assert!(
        solve_max <= 1,
        "PANOC's solve: one work vector, got {solve_max}"
    );

    let c = ScenarioConfig::preset(SystemKind::Dubins);
    let mut nmpc = Nmpc::dubins(&c, NmpcSettings::dubins()).unwrap();
    let x0 = DVec3::new(c.x0[0], c.x0[1], c.x0[2]);
    let mut plant = Plant::new(DubinsCar::default(), x0, c.dt).unwrap();
    let (follow, solve_max, total, solves) = measure(&mut plant, &mut nmpc, 100);
    eprintln!(
        "dubins NMPC(40): re-solve allocations max {solve_max}, mean {}",
        total / solves
    );
    assert_eq!(follow, 0, "plan-following steps allocate nothing");
    assert!(
        solve_max <= 1,
        "PANOC's solve: one work vector, got {solve_max}"
    );
}
