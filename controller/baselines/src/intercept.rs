//! Minimum intercept times of a moving target: the references a moving-target run's
//! time to reach is measured against. Independent of the controller's FRT code.
//!
//! # The double integrator: support functions, continuous time
//! With |u| <= u_max the set R_T the double integrator (eq. 22) reaches at exactly time T from
//! x0 is convex, with the support function
//!
//! ```text
//! h_T(l) = l . e^{AT} x0 + u_max \int_0^T |l^T e^{A(T-s)} B| ds
//!        = l1 (p0 + v0 T) + l2 v0 + u_max \int_0^T |l1 tau + l2| d tau,
//! ```
//!
//! the last integral in closed form (split at the root of l1 tau + l2). The distance from the
//! target's centre c(T) to R_T is max(0, max over unit l of l . c(T) - h_T(l)); it is evaluated on
//! [`DIRECTIONS`] directions evenly spaced in angle, which can only under-estimate it (so the
//! reference can only come early). The minimum intercept time is the least T with
//! dist(c(T), R_T) <= r: a scan in steps of [`SCAN_STEP`] s, then bisection to 1e-9 s. A sampled
//! closed loop (zero-order hold, the ball tested at the sampling instants) cannot be earlier.
//!
//! # The Dubins car: direct search at dt
//! [`min_time::min_time_to`] with the target's centre at N dt: the smallest N after which some
//! admissible input sequence (found by PANOC from several starts) puts the state in the ball at
//! c(N dt), the scan starting at a proven lower bound (the car's position moves at most V per
//! second). A found N is certified by a rollout; a missed one could be a local minimum, so this
//! is an upper bound on the discrete minimum.

use super::min_time;
use crate::ReferenceError;
use glam::{DVec2, DVec3};
use zonoreach_contract::scenario::{ScenarioConfig, SystemKind};
use zonoreach_core::DubinsCar;
use zonoreach_core::Dynamics;

/// Unit directions the double integrator's distance is maximised over.
pub const DIRECTIONS: usize = 7200;

/// The scan step of the double integrator's intercept time (s).
pub const SCAN_STEP: f64 = 1e-3;

/// \int_0^T |a tau + b| d tau.
fn abs_linear_integral(a: f64, b: f64, t: f64) -> f64 {
    let f = |tau: f64| 0.5 * a * tau * tau + b * tau;
    if a == 0.0 {
        return b.abs() * t;
    }
    let root = -b / a;
    if root > 0.0 && root < t {
        (f(root) - f(0.0)).abs() + (f(t) - f(root)).abs()
    } else {
        (f(t) - f(0.0)).abs()
    }
}

/// The [`DIRECTIONS`] unit directions, evenly spaced in angle.
fn directions() -> Vec<DVec2> {
    (0..DIRECTIONS)
        .map(|i| {
            let th = core::f64::consts::TAU * i as f64 / DIRECTIONS as f64;
            DVec2::new(th.cos(), th.sin())
        })
        .collect()
}

/// dist(c, R_T) for the double integrator from `x0` with |u| <= `u_max` (sampled directions).
#[must_use]
pub fn double_integrator_distance(x0: DVec2, u_max: f64, t: f64, c: DVec2) -> f64 {
    distance_over(&directions(), x0, u_max, t, c)
}

fn distance_over(dirs: &[DVec2], x0: DVec2, u_max: f64, t: f64, c: DVec2) -> f64 {
    let free = DVec2::new(x0.x + x0.y * t, x0.y);
    let mut worst: f64 = 0.0;
    for &l in dirs {
        let h = l.dot(free) + u_max * abs_linear_integral(l.x, l.y, t);
        worst = worst.max(l.dot(c) - h);
    }
    worst
}

/// The double integrator's minimum intercept time of the ball of `radius` around `center(T)`,
/// searched up to `t_max` (s); `None` if it is not reached by then.
#[must_use]
pub fn double_integrator_intercept(
    x0: DVec2,
    u_max: f64,
    radius: f64,
    center: impl Fn(f64) -> DVec2,
    t_max: f64,
) -> Option<f64> {
    let dirs = directions();
    let inside = |t: f64| distance_over(&dirs, x0, u_max, t, center(t)) <= radius;
    if inside(0.0) {
        return Some(0.0);
    }
    let mut lo = 0.0;
    let mut k = 1u64;
    loop {
        let t = k as f64 * SCAN_STEP;
        if t > t_max {
            return None;
        }
        if inside(t) {
            let mut hi = t;
            while hi - lo > 1e-9 {
                let mid = 0.5 * (lo + hi);
                if inside(mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Some(hi);
        }
        lo = t;
        k += 1;
    }
}

/// A proven lower bound on the Dubins car's intercept time (s), at whole periods: the first
/// N dt at which the position could be within r of the centre's, having moved at most V N dt.
///
/// # Errors
/// [`ReferenceError::TargetPath`] for a path that does not validate.
pub fn dubins_lower_bound(cfg: &ScenarioConfig) -> Result<f64, ReferenceError> {
    let max_steps = (cfg.time_limit / cfg.dt).ceil() as usize;
    let mut n = 0;
    while n < max_steps {
        let c = cfg
            .target_at(n as f64 * cfg.dt)
            .ok_or(ReferenceError::TargetPath)?;
        let gap = (cfg.x0[0] - c[0]).hypot(cfg.x0[1] - c[1]) - cfg.target_radius;
        if gap <= cfg.model.speed * n as f64 * cfg.dt {
            break;
        }
        n += 1;
    }
    Ok(n as f64 * cfg.dt)
}

/// The intercept reference of a moving-target scenario: (time (s), how it was found); `None`
/// for a static target or a system without one (the pendulums, the chain of integrators).
///
/// # Errors
/// [`ReferenceError::TargetPath`] for a path that does not validate, [`ReferenceError::Model`]
/// for a model that does not, [`ReferenceError::Search`] for the search's error.
pub fn reference(cfg: &ScenarioConfig) -> Result<Option<(f64, String)>, ReferenceError> {
    if cfg.target_path.is_none() {
        return Ok(None);
    }
    let at = |t: f64| cfg.target_at(t).ok_or(ReferenceError::TargetPath);
    match cfg.system {
        SystemKind::DoubleIntegrator => {
            let x0 = DVec2::new(cfg.x0[0], cfg.x0[1]);
            at(0.0)?;
            let center = |t: f64| {
                let c = cfg.target_at(t).unwrap_or_default();
                DVec2::new(c[0], c[1])
            };
            Ok(double_integrator_intercept(
                x0,
                cfg.model.u_max,
                cfg.target_radius,
                center,
                cfg.time_limit,
            )
            .map(|t| {
                (
                    t,
                    format!(
                        "minimum intercept time, continuous: the least T with dist(c(T), R_T) <= \
                         r, R_T by its support function on {DIRECTIONS} directions"
                    ),
                )
            }))
        }
        SystemKind::Dubins => {
            let d = DubinsCar::new(cfg.model.speed, cfg.model.u_max)?;
            let max_steps = ((cfg.time_limit / cfg.dt).ceil() as usize).min(800);
            // A proven lower bound: the position must be within r of c(N dt) after moving at
            // most V N dt.
            let from = ((dubins_lower_bound(cfg)? / cfg.dt).round() as usize).max(1);
            let center = |n: usize| {
                let c = cfg.target_at(n as f64 * cfg.dt).unwrap_or_default();
                DVec3::new(c[0], c[1], c[2])
            };
            let b = d.input_box();
            let m = min_time::min_time_to(
                &d,
                DVec3::new(cfg.x0[0], cfg.x0[1], cfg.x0[2]),
                center,
                cfg.target_radius,
                b.lo(),
                b.hi(),
                cfg.dt,
                from,
                max_steps,
            )?;
            Ok(Some((
                m.time_s,
                format!(
                    "direct search at dt: the smallest number of periods ({}) after which some \
                     admissible input sequence puts the state in the ball around c(N dt)",
                    m.steps
                ),
            )))
        }
        _ => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_static_target_gives_the_closed_form_minimum_time() {
        // From rest at 1 to the origin's ball: with a point target (r -> 0) the time is 2 s;
        // the support-function reference with a small ball is just under it.
        let t = double_integrator_intercept(DVec2::new(1.0, 0.0), 1.0, 1e-3, |_| DVec2::ZERO, 5.0)
            .unwrap();
        assert!((t - 2.0).abs() < 5e-3, "{t}");
        let closed =
            crate::time_optimal::min_time_to_ball(DVec2::new(0.5, 0.25), DVec2::ZERO, 0.1, 1.0)
                .time;
        let ours =
            double_integrator_intercept(DVec2::new(0.5, 0.25), 1.0, 0.1, |_| DVec2::ZERO, 5.0)
                .unwrap();
        assert!((ours - closed).abs() < 2e-3, "{ours} vs {closed}");
    }

    #[test]
    fn a_target_at_constant_velocity_is_the_relative_problem() {
        // Chasing (0.5 + 0.2 t, 0.2) from rest is reaching the origin from (-0.5, -0.2) in
        // relative coordinates (the relative motion is a double integrator too).
        let ours = double_integrator_intercept(
            DVec2::ZERO,
            1.0,
            0.1,
            |t| DVec2::new(0.5 + 0.2 * t, 0.2),
            5.0,
        )
        .unwrap();
        let rel =
            crate::time_optimal::min_time_to_ball(DVec2::new(-0.5, -0.2), DVec2::ZERO, 0.1, 1.0)
                .time;
        assert!((ours - rel).abs() < 2e-3, "{ours} vs {rel}");
    }
}
