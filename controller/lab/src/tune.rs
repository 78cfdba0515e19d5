//! The weight sweep behind the tuned baselines (`mpc-tuned`, `nmpc-tuned`; `zonoreach tune`):
//! every combination of a small grid of weights, each run in the closed loop from the
//! scenario's x0, ranked by time to reach. A baseline with the paper's or MATLAB's default
//! weights can be far from what the method can do; a comparison that leaves the better weights
//! out overstates the method it is compared with.
//!
//! Grids (the diagonal of Q over the state, the input weight r, the input-rate weight r_rate
//! (NMPC), and the terminal cost):
//! - double integrator, linear MPC (k = 50, n_c = 5): Q in {I, diag(1, 0.1), diag(1, 0),
//!   diag(10, 1), diag(0, 1)}, r in {0, 0.01, 0.1}, terminal in {LQR, none};
//! - pendulum, NMPC (N = 15, n_c = 5): Q in {I, diag(1, 0.1), diag(1, 0), diag(10, 1),
//!   diag(0, 1)}, r in {0, 0.01}, r_rate in {0, 0.1}, terminal in {LQR, none};
//! - Dubins car, NMPC (N = 40, n_c = 10): Q in {I, diag(1, 1, 0), diag(1, 1, 0.1),
//!   diag(10, 10, 1)}, r in {0, 0.01}, r_rate in {0, 0.1}, terminal in {none, 10 Q}.

use crate::in_process::run_to_target;
use glam::{DVec2, DVec3};
use serde::Serialize;
use zonoreach_baselines::Baseline;
use zonoreach_baselines::linear_mpc::{LinearMpc, TerminalCost};
use zonoreach_baselines::nmpc::{Nmpc, TerminalWeight};
use zonoreach_baselines::tuned::{dubins_settings, mpc_settings, pendulum_settings};
use zonoreach_contract::scenario::{ScenarioConfig, SystemKind};
use zonoreach_core::Dynamics;
use zonoreach_plant_sim::Plant;

/// Why the weight sweep could not run ([`sweep`]).
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// The scenario's model refuses its parameters; fix the scenario's model.
    #[error(transparent)]
    Model(#[from] zonoreach_core::ModelError),
    /// The plant refuses the scenario's period; fix the scenario's `dt`.
    #[error(transparent)]
    Plant(#[from] zonoreach_plant_sim::PlantError),
    /// The system has no baseline whose weights could be tuned; choose another scenario.
    #[error("the chain of four integrators has no baseline to tune")]
    NoBaseline,
}

/// One combination and its closed-loop result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuneRow {
    /// `mpc` or `nmpc`.
    pub baseline: &'static str,
    /// The prediction horizon (steps).
    pub horizon: usize,
    /// The diagonal of Q.
    pub q: Vec<f64>,
    /// The input weight r.
    pub r: f64,
    /// The input-rate weight (NMPC).
    pub r_rate: Option<f64>,
    /// `lqr`, `none` or `10 Q`.
    pub terminal: &'static str,
    /// `reached`, `time_limit` or the error.
    pub status: String,
    /// The time to reach (s).
    pub time_to_reach_s: Option<f64>,
}

const PLANE_Q: [[f64; 2]; 5] = [[1.0, 1.0], [1.0, 0.1], [1.0, 0.0], [10.0, 1.0], [0.0, 1.0]];
const CAR_Q: [[f64; 3]; 4] = [
    [1.0, 1.0, 1.0],
    [1.0, 1.0, 0.0],
    [1.0, 1.0, 0.1],
    [10.0, 10.0, 1.0],
];

fn outcome<E: core::fmt::Display>(
    r: Result<(crate::in_process::BaselineRun, impl Sized), E>,
) -> (String, Option<f64>) {
    match r {
        Ok((run, _)) => (
            if run.time_to_reach.is_some() {
                "reached".into()
            } else {
                "time_limit".into()
            },
            run.time_to_reach,
        ),
        Err(e) => (format!("error: {e}"), None),
    }
}

/// Runs the sweep of `cfg`'s system (module docs); rows in the grid's order.
///
/// # Errors
/// [`TuneError::Model`] or [`TuneError::Plant`] if the scenario's model or plant cannot be
/// built, [`TuneError::NoBaseline`] if the system has no baseline to tune.
pub fn sweep(cfg: &ScenarioConfig) -> Result<Vec<TuneRow>, TuneError> {
    let mut rows = Vec::new();
    match cfg.system {
        SystemKind::DoubleIntegrator => {
            sweep_double_integrator(cfg, &mut rows)?;
        }
        SystemKind::Pendulum | SystemKind::PendulumAsPrinted => {
            sweep_pendulum(cfg, &mut rows)?;
        }
        SystemKind::Dubins => {
            sweep_dubins(cfg, &mut rows)?;
        }
        SystemKind::QuadIntegrator => {
            return Err(TuneError::NoBaseline);
        }
    }
    Ok(rows)
}

/// The start and the target centre of a system in the plane.
fn plane_ends(cfg: &ScenarioConfig) -> (DVec2, DVec2) {
    (
        DVec2::new(cfg.x0[0], cfg.x0[1]),
        DVec2::new(cfg.target[0], cfg.target[1]),
    )
}

/// One trial: the baseline `made` (or the error that refused its settings) run on the plant of
/// `d` from `x0` to the ball around `target`: (status, time to reach).
fn trial<D, B, E>(
    cfg: &ScenarioConfig,
    d: D,
    x0: D::State,
    target: D::State,
    made: Result<B, E>,
) -> Result<(String, Option<f64>), TuneError>
where
    D: Dynamics + Clone,
    B: Baseline<State = D::State>,
    E: core::fmt::Display,
{
    Ok(match made {
        Ok(mut b) => {
            let plant = Plant::new(d, x0, cfg.dt)?;
            outcome(run_to_target(
                plant,
                &mut b,
                target,
                cfg.target_radius,
                cfg.time_limit,
            ))
        }
        Err(e) => (format!("error: {e}"), None),
    })
}

/// The double integrator's linear MPC over the grid of Q, r and terminal cost.
fn sweep_double_integrator(cfg: &ScenarioConfig, rows: &mut Vec<TuneRow>) -> Result<(), TuneError> {
    let d = zonoreach_core::DoubleIntegrator::new(cfg.model.u_max)?;
    let (x0, target) = plane_ends(cfg);
    for q in PLANE_Q {
        for r in [0.0, 0.01, 0.1] {
            for (terminal, tname) in [(TerminalCost::Lqr, "lqr"), (TerminalCost::None, "none")] {
                let s = mpc_settings(q, r, terminal);
                let (status, t) = trial(cfg, d, x0, target, LinearMpc::new(cfg, s))?;
                rows.push(TuneRow {
                    baseline: "mpc",
                    horizon: s.horizon,
                    q: q.to_vec(),
                    r,
                    r_rate: None,
                    terminal: tname,
                    status,
                    time_to_reach_s: t,
                });
            }
        }
    }
    Ok(())
}

/// The pendulum's NMPC over the grid of Q, r, r_rate and terminal weight.
fn sweep_pendulum(cfg: &ScenarioConfig, rows: &mut Vec<TuneRow>) -> Result<(), TuneError> {
    let d = cfg.pendulum()?;
    let (x0, target) = plane_ends(cfg);
    for q in PLANE_Q {
        for r in [0.0, 0.01] {
            for r_rate in [0.0, 0.1] {
                for (terminal, tname) in
                    [(TerminalWeight::Lqr, "lqr"), (TerminalWeight::None, "none")]
                {
                    let s = pendulum_settings(q, r, r_rate, terminal);
                    let (status, t) = trial(cfg, d, x0, target, Nmpc::pendulum(cfg, s))?;
                    rows.push(TuneRow {
                        baseline: "nmpc",
                        horizon: s.horizon,
                        q: q.to_vec(),
                        r,
                        r_rate: Some(r_rate),
                        terminal: tname,
                        status,
                        time_to_reach_s: t,
                    });
                }
            }
        }
    }
    Ok(())
}

/// The Dubins car's NMPC over the grid of Q, r, r_rate and terminal weight.
fn sweep_dubins(cfg: &ScenarioConfig, rows: &mut Vec<TuneRow>) -> Result<(), TuneError> {
    let d = zonoreach_core::DubinsCar::new(cfg.model.speed, cfg.model.u_max)?;
    let x0 = DVec3::new(cfg.x0[0], cfg.x0[1], cfg.x0[2]);
    let target = DVec3::new(cfg.target[0], cfg.target[1], cfg.target[2]);
    for q in CAR_Q {
        for r in [0.0, 0.01] {
            for r_rate in [0.0, 0.1] {
                let tenfold = DVec3::from_array(q) * 10.0;
                for (terminal, tname) in [
                    (TerminalWeight::None, "none"),
                    (TerminalWeight::Diagonal(tenfold), "10 Q"),
                ] {
                    let s = dubins_settings(q, r, r_rate, terminal);
                    let (status, t) = trial(cfg, d, x0, target, Nmpc::dubins(cfg, s))?;
                    rows.push(TuneRow {
                        baseline: "nmpc",
                        horizon: s.horizon,
                        q: q.to_vec(),
                        r,
                        r_rate: Some(r_rate),
                        terminal: tname,
                        status,
                        time_to_reach_s: t,
                    });
                }
            }
        }
    }
    Ok(())
}

/// The row that reaches first (the earliest in the grid's order on a tie).
#[must_use]
pub fn best(rows: &[TuneRow]) -> Option<&TuneRow> {
    rows.iter()
        .filter(|r| r.time_to_reach_s.is_some())
        .min_by(|a, b| {
            a.time_to_reach_s
                .partial_cmp(&b.time_to_reach_s)
                .unwrap_or(core::cmp::Ordering::Equal)
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use zonoreach_baselines::tuned::{tuned_dubins, tuned_mpc, tuned_pendulum};

    fn best_of(name: &str) -> TuneRow {
        let cfg = ScenarioConfig::load(name, None, &[]).unwrap();
        let rows = sweep(&cfg).unwrap();
        assert!(rows.len() >= 24, "{name}: {} rows", rows.len());
        best(&rows).unwrap().clone()
    }

    #[test]
    fn the_tuned_weights_are_the_sweeps_best_on_the_presets() {
        let b = best_of("double-integrator");
        let m = tuned_mpc();
        assert_eq!(
            (b.q.as_slice(), b.r, b.terminal),
            (&m.q.to_array()[..], m.control_weight, "lqr")
        );
        let b = best_of("pendulum");
        let p = tuned_pendulum();
        assert_eq!(b.q, p.weights.q.to_array().to_vec());
        assert_eq!(
            (b.r, b.r_rate, b.terminal),
            (p.weights.r, Some(p.weights.r_rate), "lqr")
        );
        let b = best_of("dubins");
        let d = tuned_dubins();
        assert_eq!(b.q, d.weights.q.to_array().to_vec());
        assert_eq!(
            (b.r, b.r_rate, b.terminal),
            (d.weights.r, Some(d.weights.r_rate), "none")
        );
        println!("best: {b:?}");
    }
}
