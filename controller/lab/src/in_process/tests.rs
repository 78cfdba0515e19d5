//! The baselines in the one closed loop against the plant library: the paper's figures of
//! linear MPC, NMPC and the time-optimal law, run through [`run_to_target`].

use super::*;
use glam::{DVec2, DVec3};
use zonoreach_baselines::linear_mpc::{LinearMpc, MpcSettings, TerminalCost};
use zonoreach_baselines::nmpc::{Nmpc, NmpcSettings, NmpcWeights};
use zonoreach_baselines::time_optimal::{TimeOptimal, TimeOptimalAim};
use zonoreach_baselines::{BaselineStep, SolveStatus};
use zonoreach_contract::scenario::{ScenarioConfig, SystemKind};
use zonoreach_core::{DoubleIntegrator, DubinsCar};

/// (median, max) of the iteration counts of the steps that solved.
fn iteration_summary(log: &[BaselineStep]) -> (u32, u32) {
    let mut it: Vec<u32> = log
        .iter()
        .filter(|s| s.resolved)
        .map(|s| s.iterations)
        .collect();
    if it.is_empty() {
        return (0, 0);
    }
    it.sort_unstable();
    (it[it.len() / 2], it[it.len() - 1])
}

fn scenario() -> ScenarioConfig {
    ScenarioConfig::preset(SystemKind::DoubleIntegrator)
}

// Linear MPC (double integrator).

fn closed_loop(settings: MpcSettings) -> (f64, BaselineRun) {
    let c = scenario();
    let x0 = DVec2::new(c.x0[0], c.x0[1]);
    let mut mpc = LinearMpc::new(&c, settings).unwrap();
    let plant = Plant::new(DoubleIntegrator::default(), x0, c.dt).unwrap();
    let (run, _) =
        run_to_target(plant, &mut mpc, DVec2::ZERO, c.target_radius, c.time_limit).unwrap();
    let (med, max) = iteration_summary(&run.log);
    eprintln!(
        "linear MPC q = {:?}, terminal {:?}: reached {:?} s, solves {}, fallbacks {}, \
         iterations median {med} max {max}",
        settings.q, settings.terminal, run.time_to_reach, run.stats.solves, run.stats.fallbacks
    );
    assert_eq!(run.stats.fallbacks, 0);
    assert!(run.log.iter().all(|s| s.u.is_finite() && s.u.abs() <= 1.0));
    (run.time_to_reach.unwrap_or(f64::INFINITY), run)
}

/// Q = I with the LQR terminal cost within 0.1 s of the paper's 2.51 s.
#[test]
fn lqr_terminal_reproduces_the_paper() {
    let (t, run) = closed_loop(MpcSettings::paper());
    assert!((t - 2.51).abs() <= 0.1, "time to reach {t}");
    assert!(run.log.iter().all(|s| s.status != SolveStatus::Failed));
}

/// The independent implementation's 4.3 s without a terminal cost; tolerance 0.1 s.
#[test]
fn no_terminal_cost_is_slower() {
    let (t, _) = closed_loop(MpcSettings {
        terminal: TerminalCost::None,
        ..MpcSettings::paper()
    });
    assert!((t - 4.3).abs() <= 0.1, "time to reach {t}");
}

/// Q = diag(1, 0.1): reported (no paper figure); both terminal costs reach the target.
#[test]
fn q_diag_is_reported() {
    let (t1, _) = closed_loop(MpcSettings::paper_q_diag());
    let (t2, _) = closed_loop(MpcSettings {
        terminal: TerminalCost::None,
        ..MpcSettings::paper_q_diag()
    });
    assert!(t1.is_finite() && t2.is_finite(), "{t1} {t2}");
}

// NMPC (pendulum, Dubins car).

fn run_pendulum(system: SystemKind, horizon: usize) -> BaselineRun {
    let name = format!("{} NMPC({horizon})", system.name());
    run_pendulum_with(system, NmpcSettings::pendulum(horizon), &name).0
}

/// A closed-loop run of NMPC with `settings`, reported under `name`; the run and the final
/// state.
fn run_pendulum_with(
    system: SystemKind,
    settings: NmpcSettings<DVec2>,
    name: &str,
) -> (BaselineRun, DVec2) {
    let c = ScenarioConfig::preset(system);
    let mut nmpc = Nmpc::pendulum(&c, settings).unwrap();
    let x0 = DVec2::new(c.x0[0], c.x0[1]);
    let plant = Plant::new(c.pendulum().unwrap(), x0, c.dt).unwrap();
    let (run, last) =
        run_to_target(plant, &mut nmpc, DVec2::ZERO, c.target_radius, c.time_limit).unwrap();
    report(name, &run);
    (run, last)
}

fn report(name: &str, run: &BaselineRun) {
    let (med, max) = iteration_summary(&run.log);
    let not_conv = run
        .log
        .iter()
        .filter(|s| s.status == SolveStatus::NotConverged)
        .count();
    eprintln!(
        "{name}: reached {:?} s after {} steps, solves {}, fallbacks {} (not converged {not_conv}), \
         PANOC iterations median {med} max {max}",
        run.time_to_reach, run.steps, run.stats.solves, run.stats.fallbacks
    );
    assert!(
        run.log.iter().all(|s| s.u.is_finite()),
        "no NaN reaches the plant"
    );
}

#[test]
fn pendulum_nmpc_15_reaches_the_target() {
    let run = run_pendulum(SystemKind::Pendulum, 15);
    let t = run.time_to_reach.expect("reaches within the time limit");
    assert!(t < 10.0, "{t}");
    assert!(run.log.iter().all(|s| s.u.abs() <= 2.0));
}

/// MATLAB's default weights alone (no terminal weight): reported, not required to reach.
#[test]
fn pendulum_without_terminal_weight_is_reported() {
    for h in [15, 100] {
        let s = NmpcSettings {
            weights: NmpcWeights::matlab_defaults(),
            ..NmpcSettings::pendulum(h)
        };
        let name = format!("pendulum NMPC({h}) without terminal weight");
        let (_, last) = run_pendulum_with(SystemKind::Pendulum, s, &name);
        eprintln!("  final state {last:?}");
    }
}

#[test]
fn pendulum_nmpc_100_reaches_the_target() {
    let run = run_pendulum(SystemKind::Pendulum, 100);
    assert!(run.time_to_reach.is_some());
}

#[test]
fn pendulum_as_printed_is_reported() {
    for h in [15, 100] {
        let run = run_pendulum(SystemKind::PendulumAsPrinted, h);
        assert!(run.log.iter().all(|s| s.u.abs() <= 2.0));
    }
}

#[test]
fn dubins_nmpc_reaches_the_target() {
    let c = ScenarioConfig::preset(SystemKind::Dubins);
    let mut nmpc = Nmpc::dubins(&c, NmpcSettings::dubins()).unwrap();
    let x0 = DVec3::new(c.x0[0], c.x0[1], c.x0[2]);
    let plant = Plant::new(DubinsCar::default(), x0, c.dt).unwrap();
    let (run, _) =
        run_to_target(plant, &mut nmpc, DVec3::ZERO, c.target_radius, c.time_limit).unwrap();
    report("dubins NMPC(40)", &run);
    assert!(run.time_to_reach.is_some());
    assert!(run.log.iter().all(|s| s.u.abs() <= 1.0));
}

// The time-optimal law (double integrator).

/// Tolerance of the closed-loop time: the sampled loop checks the ball at multiples of dt
/// and holds u over each step, so the entry comes up to 2 dt after the continuous optimum.
const CLOSED_LOOP_TOL_STEPS: f64 = 2.0;

#[test]
fn closed_loop_reaches_the_ball_in_the_minimum_time() {
    let c = scenario();
    let x0 = DVec2::new(c.x0[0], c.x0[1]);
    let mut policy = TimeOptimal::new(&c, TimeOptimalAim::TargetBall).unwrap();
    let t_min = policy.min_time_from(x0);
    let plant = Plant::new(DoubleIntegrator::default(), x0, c.dt).unwrap();
    let (run, _) = run_to_target(plant, &mut policy, DVec2::ZERO, 0.1, c.time_limit).unwrap();
    let t = run.time_to_reach.unwrap();
    eprintln!("time-optimal (ball): reached at {t:.2} s, minimum {t_min:.4} s");
    assert!(t >= t_min - 1e-9, "faster than the minimum time: {t}");
    assert!(t <= t_min + CLOSED_LOOP_TOL_STEPS * c.dt, "{t} vs {t_min}");
    assert!(t <= 1.55 + 1e-9, "at most 1.55 s, got {t}");
    assert!(run.log.iter().all(|s| s.u.abs() == 1.0));
    // Eq. (23) to the origin enters the ball later (about 1.61 s: it aims at the centre).
    let mut policy = TimeOptimal::new(&c, TimeOptimalAim::Centre).unwrap();
    let plant = Plant::new(DoubleIntegrator::default(), x0, c.dt).unwrap();
    let (run, _) = run_to_target(plant, &mut policy, DVec2::ZERO, 0.1, c.time_limit).unwrap();
    let t = run.time_to_reach.unwrap();
    eprintln!("time-optimal (eq. 23 to the origin): reached the ball at {t:.2} s");
    assert!((t - 1.608).abs() <= CLOSED_LOOP_TOL_STEPS * c.dt, "{t}");
}

#[test]
fn the_time_limit_counts_whole_periods_even_for_a_tiny_dt() {
    // dt = 1e-12 s: an absolute tolerance of 1e-9 s in the end test ran 1,101 periods for a
    // limit of 100. Now as any time-limited run: states 0..=100 answered, the run ends at 101.
    let c = ScenarioConfig::load(
        "double-integrator",
        None,
        &["dt=1e-12".into(), "time_limit=1e-10".into()],
    )
    .unwrap();
    let e = crate::experiment::simulate_policy(
        &c,
        zonoreach_runtime::harness::PolicyChoice::TimeOptimal,
    )
    .unwrap();
    assert_eq!(e.outcome.steps, 101);
    assert_eq!(
        e.outcome.status,
        zonoreach_runtime::closed_loop::Status::TimeLimit
    );
    // And at the paper's dt the count is as before: 0.3 s of 0.01 s.
    let c = ScenarioConfig::load("double-integrator", None, &["time_limit=0.3".into()]).unwrap();
    let e = crate::experiment::simulate_policy(
        &c,
        zonoreach_runtime::harness::PolicyChoice::TimeOptimal,
    )
    .unwrap();
    assert_eq!(e.outcome.steps, 31);
}
