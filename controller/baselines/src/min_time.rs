//! The minimum time to the target set under the true model, at the plant's sampling period:
//! the reference every closed-loop time to reach is measured against (`reference_min_time_s`).
//!
//! # The problem
//! The closed loop applies one input per sampling period (zero-order hold) and the plant steps
//! with one classic RK4 step of the true f per period ([`zonoreach_core::rk4_step`]), so
//! the fastest any policy can be is the smallest N such that some admissible sequence
//! u_0..u_{N-1} in [u_lo, u_hi] brings x_N into the target ball:
//!
//! ```text
//! N* = min { N : min_{u in U^N} |e(x_N(u))| <= r },   e = x - c with angles wrapped,
//! ```
//!
//! reported as N* dt. For each N the inner problem, min |e(x_N)|^2 over the box, is solved by
//! PANOC (optimization_engine; box constraints by projection) with the exact gradient (a forward
//! rollout and the adjoint through the RK4 steps' Jacobians, as the NMPC baseline's), from
//! several starts: the previous N's solution with its last input repeated, and the three
//! constant inputs u_lo, 0 and u_hi; the best one decides. N runs up from 1.
//!
//! # What it guarantees
//! A feasible N is certified: the inputs found bring x_N into the ball (checked by a plain
//! rollout). An N declared infeasible could be a local minimum the starts missed, so N* dt is an
//! upper bound of the true discrete minimum; on the double integrator it is checked against the
//! closed form (eq. 23: the discrete N* dt is the continuous minimum time rounded up to a whole
//! period, or one period more).

use super::nmpc::rk4_jacobians;
use super::state_error;
use optimization_engine::constraints::Rectangle;
use optimization_engine::core::panoc::{PANOCCache, PANOCOptimizer};
use optimization_engine::{Problem, SolverError};
use zonoreach_core::{Dynamics, Matrix, Vector};

/// The minimum time found.
#[derive(Debug, Clone, PartialEq)]
pub struct MinTime {
    /// N*: periods to the target set.
    pub steps: usize,
    /// N* dt (s).
    pub time_s: f64,
    /// |e(x_N*)| of the inputs found (<= the radius).
    pub distance: f64,
    /// The inputs found, u_0..u_{N*-1}.
    pub inputs: Vec<f64>,
}

/// Why no minimum time was found.
#[derive(Debug, Clone, PartialEq)]
pub enum MinTimeError {
    /// No N up to the limit reaches the set (from any start).
    NotWithin {
        /// The limit (periods).
        max_steps: usize,
        /// The smallest distance found at the limit.
        distance: f64,
    },
    /// Bad input.
    Invalid(&'static str),
}

impl core::fmt::Display for MinTimeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NotWithin {
                max_steps,
                distance,
            } => write!(
                f,
                "no input sequence of up to {max_steps} periods reaches the target set (closest \
                 {distance:.4} at the limit)"
            ),
            Self::Invalid(what) => write!(f, "minimum time: {what}"),
        }
    }
}

impl core::error::Error for MinTimeError {}

/// x_N from `x0` under `u` (the plant's steps).
fn rollout<D: Dynamics>(d: &D, x0: D::State, u: &[f64], dt: f64) -> D::State {
    u.iter().fold(x0, |x, &ui| {
        d.wrap_state(zonoreach_core::rk4_step(d, x, ui, dt))
    })
}

/// |e(x_N)|^2 and its gradient (the adjoint through the RK4 steps).
fn distance_gradient<D: Dynamics>(
    d: &D,
    x0: D::State,
    target: D::State,
    u: &[f64],
    dt: f64,
    xs: &mut Vec<D::State>,
    grad: &mut [f64],
) -> f64 {
    xs.clear();
    xs.push(x0);
    for (i, &ui) in u.iter().enumerate() {
        let x = zonoreach_core::rk4_step(d, xs[i], ui, dt);
        xs.push(x);
    }
    let e = state_error(d, xs[u.len()], target);
    let mut lambda = e * 2.0;
    for i in (0..u.len()).rev() {
        let (jx, ju) = rk4_jacobians(d, xs[i], u[i], dt);
        grad[i] = ju.dot(lambda);
        lambda = jx.transpose() * lambda;
    }
    e.dot(e)
}

/// The minimum time from `x0` into the ball of `radius` around `target` with inputs in
/// [`lo`, `hi`], at sampling period `dt`, trying N = `from`, `from` + 1, ... up to `max_steps`
/// (module docs). `from` must be a proven lower bound (1 if none is known; [`lower_bound`]).
///
/// # Errors
/// [`MinTimeError::NotWithin`] if no N up to `max_steps` reaches; [`MinTimeError::Invalid`] for
/// a non-finite or non-positive dt or radius, or an empty box.
#[allow(clippy::too_many_arguments)]
pub fn min_time<D: Dynamics>(
    d: &D,
    x0: D::State,
    target: D::State,
    radius: f64,
    lo: f64,
    hi: f64,
    dt: f64,
    from: usize,
    max_steps: usize,
) -> Result<MinTime, MinTimeError> {
    min_time_to(d, x0, |_| target, radius, lo, hi, dt, from, max_steps)
}

/// [`min_time`] to a moving ball: after N periods the state must be in the ball of `radius`
/// around `target(N)` (a moving target's centre at N dt). `from` must be a proven
/// lower bound.
///
/// # Errors
/// As [`min_time`].
#[allow(clippy::too_many_arguments)]
pub fn min_time_to<D: Dynamics>(
    d: &D,
    x0: D::State,
    target_at: impl Fn(usize) -> D::State,
    radius: f64,
    lo: f64,
    hi: f64,
    dt: f64,
    from: usize,
    max_steps: usize,
) -> Result<MinTime, MinTimeError> {
    let target = target_at(0);
    if !(dt.is_finite() && dt > 0.0) {
        return Err(MinTimeError::Invalid("dt must be finite and > 0"));
    }
    if !(radius.is_finite() && radius > 0.0) {
        return Err(MinTimeError::Invalid("the radius must be finite and > 0"));
    }
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return Err(MinTimeError::Invalid(
            "the input box must be finite and not empty",
        ));
    }
    let x0 = d.wrap_state(x0);
    if state_error(d, x0, target).length() <= radius {
        return Ok(MinTime {
            steps: 0,
            time_s: 0.0,
            distance: state_error(d, x0, target).length(),
            inputs: Vec::new(),
        });
    }
    let mut best_prev: Vec<f64> = Vec::new();
    let mut last_distance = f64::INFINITY;
    let mut xs = Vec::with_capacity(max_steps + 1);
    for n in from.max(1)..=max_steps {
        let target = target_at(n);
        let lower = vec![lo; n];
        let upper = vec![hi; n];
        let bounds = Rectangle::new(Some(&lower), Some(&upper));
        let mut cache = PANOCCache::new(n, 1e-8, 10);
        let mut starts: Vec<Vec<f64>> = Vec::with_capacity(4);
        if !best_prev.is_empty() {
            let mut s = best_prev.clone();
            s.push(*best_prev.last().unwrap_or(&0.0));
            starts.push(s);
        }
        for c in [lo, 0.0_f64.clamp(lo, hi), hi] {
            starts.push(vec![c; n]);
        }
        let mut best: Option<(f64, Vec<f64>)> = None;
        for mut u in starts {
            {
                let xs_cell = core::cell::RefCell::new(&mut xs);
                let df = |u: &[f64], g: &mut [f64]| -> Result<(), SolverError> {
                    distance_gradient(d, x0, target, u, dt, &mut xs_cell.borrow_mut(), g);
                    Ok(())
                };
                let f = |u: &[f64], c: &mut f64| -> Result<(), SolverError> {
                    let e = state_error(d, rollout(d, x0, u, dt), target);
                    *c = e.dot(e);
                    Ok(())
                };
                let problem = Problem::new(&bounds, df, f);
                let mut opt = PANOCOptimizer::new(problem, &mut cache).with_max_iter(300);
                // A failed or unconverged solve still leaves admissible inputs in `u`: judged
                // below by a plain rollout, like any other.
                let _ = opt.solve(&mut u);
            }
            for v in &mut u {
                *v = v.clamp(lo, hi);
            }
            let dist = state_error(d, rollout(d, x0, &u, dt), target).length();
            if dist.is_finite() && best.as_ref().is_none_or(|(b, _)| dist < *b) {
                best = Some((dist, u));
            }
        }
        let Some((dist, u)) = best else {
            continue;
        };
        if dist <= radius {
            return Ok(MinTime {
                steps: n,
                time_s: n as f64 * dt,
                distance: dist,
                inputs: u,
            });
        }
        last_distance = dist;
        best_prev = u;
    }
    Err(MinTimeError::NotWithin {
        max_steps,
        distance: last_distance,
    })
}

/// A proven lower bound on N* for a system whose position (the first two state components)
/// moves at most `speed` (m/s): the Dubins car (its forward speed) needs at least
/// (|p0 - pc| - r) / (speed dt) periods to bring its position within r of the target's.
#[must_use]
pub fn lower_bound(p0: [f64; 2], pc: [f64; 2], radius: f64, speed: f64, dt: f64) -> usize {
    let d = (p0[0] - pc[0]).hypot(p0[1] - pc[1]) - radius;
    if d <= 0.0 || speed.is_nan() || speed <= 0.0 {
        return 1;
    }
    // One period less than the bound: rounding must never make it wrong.
    ((d / (speed * dt)).floor() as usize).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time_optimal::min_time_to_ball;
    use glam::{DVec2, DVec3};
    use zonoreach_core::{DoubleIntegrator, DubinsCar};

    #[test]
    fn the_double_integrator_matches_the_closed_form_within_a_period() {
        // Eq. (23): the continuous minimum time into the ball. With one input per period the
        // discrete minimum is at least the continuous one and at most about a period more.
        let d = DoubleIntegrator::new(1.0).unwrap();
        for (x0, r) in [
            (DVec2::new(0.5, 0.25), 0.1),
            (DVec2::new(-0.8, 0.3), 0.05),
            (DVec2::new(0.2, -0.6), 0.1),
        ] {
            let exact = min_time_to_ball(x0, DVec2::ZERO, r, 1.0).time;
            let m = min_time(&d, x0, DVec2::ZERO, r, -1.0, 1.0, 0.01, 1, 400).unwrap();
            assert!(
                m.time_s >= exact - 1e-9 && m.time_s <= exact + 0.02 + 1e-9,
                "{x0}: discrete {} s, closed form {exact} s",
                m.time_s
            );
            // Certified: the inputs found reach, and are admissible.
            let x = rollout(&d, x0, &m.inputs, 0.01);
            assert!(x.length() <= r && m.inputs.iter().all(|u| u.abs() <= 1.0));
        }
    }

    #[test]
    fn a_target_the_limit_cannot_reach_is_an_error_and_bad_input_is_typed() {
        let d = DubinsCar::new(1.0, 1.0).unwrap();
        let far = DVec3::new(50.0, 0.0, 0.0);
        assert!(matches!(
            min_time(&d, DVec3::ZERO, far, 0.5, -1.0, 1.0, 0.05, 1, 20),
            Err(MinTimeError::NotWithin { max_steps: 20, .. })
        ));
        assert!(matches!(
            min_time(&d, DVec3::ZERO, far, 0.0, -1.0, 1.0, 0.05, 1, 20),
            Err(MinTimeError::Invalid(_))
        ));
        // Already inside: zero.
        let m = min_time(
            &d,
            DVec3::ZERO,
            DVec3::new(0.1, 0.0, 0.0),
            0.5,
            -1.0,
            1.0,
            0.05,
            1,
            20,
        );
        assert_eq!(m.unwrap().steps, 0);
    }
}

#[cfg(test)]
mod presets {
    use super::*;
    use crate::reference_min_time;
    use zonoreach_contract::scenario::ScenarioConfig;

    #[test]
    fn the_paper_scenarios_have_their_minimum_times_and_the_dubins_bound_holds() {
        // The continuous minima quoted for the paper's scenarios are 0.481 s (pendulum) and
        // 1.684 s (Dubins car); at one input per 10 ms period the discrete minima are those
        // rounded up to the period, and no policy can beat them.
        let get = |name: &str| {
            let cfg = ScenarioConfig::load(name, None, &[]).unwrap();
            reference_min_time(&cfg).unwrap().unwrap()
        };
        let p = get("pendulum");
        let d = get("dubins");
        // The chain of four integrators (dt = 40 ms): below ZonoReach's 4.52 s (exact backend).
        let q = get("quad-integrator");
        println!(
            "pendulum {} s, dubins {} s, quad-integrator {} s",
            p.time_s, d.time_s, q.time_s
        );
        assert!(q.time_s > 1.0 && q.time_s < 4.52, "quad {}", q.time_s);
        assert!((0.48..=0.50).contains(&p.time_s), "pendulum {}", p.time_s);
        assert!((1.68..=1.70).contains(&d.time_s), "dubins {}", d.time_s);
        // The bound that starts the Dubins scan is below the minimum found, and from 1 the scan
        // finds the same N.
        let cfg = ScenarioConfig::load("dubins", None, &[]).unwrap();
        let lb = lower_bound([cfg.x0[0], cfg.x0[1]], [0.0, 0.0], 0.5, 1.0, 0.01);
        assert!(lb < d.steps, "{lb} >= {}", d.steps);
    }
}
