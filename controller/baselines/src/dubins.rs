//! The minimum time of the Dubins car (eq. 25) into its target ball, in closed form: the
//! reference every Dubins closed-loop time is measured against.
//!
//! # Shortest paths to a pose
//! The shortest path between two poses is one of the six Dubins words, in closed form in
//! [`zonoreach_core::dubins_path`] (re-exported here); its time is its length over V.
//!
//! # Minimum time to the ball
//! The target is the ball of radius r around c in the full state (x, y, theta), theta's
//! difference wrapped to (-pi, pi]. A path into the ball crosses its boundary first, so the
//! minimum time to the ball is the minimum, over poses g on the boundary sphere
//! g = c + r (cos phi cos psi, cos phi sin psi, sin phi), of the shortest path's time to g, and
//! by Dubins' theorem that is the exact continuous-time minimum. [`min_time_to_ball`] finds it on
//! a grid of [`SPHERE_GRID`] x 2 [`SPHERE_GRID`] poses over (phi, psi), then refines the best
//! [`REFINE_SEEDS`] nodes by a compass search (halving steps to 1e-10 rad). Its accuracy is
//! checked against a grid four times finer in each angle, and against the direct search of
//! [`super::min_time`] at the plant's period where that search finds one (module tests).
//!
//! # Continuous time and the sampled plant
//! The closed loop holds each command over a period dt and the plant steps RK4. The continuous
//! minimum is the reference, as the closed form is for the double integrator: a sampled input
//! can follow a bang-bang path up to its switching instants (a period that holds a switch takes
//! the average command, which turns the heading exactly as the path does), so the discrete
//! minimum is within a few periods above it; [`sampled_inputs`] is that input
//! sequence, and the tests roll it out through the plant's steps into the ball.

use core::f64::consts::{PI, TAU};
use glam::DVec3;
pub use zonoreach_core::dubins_path::{DubinsPath, Word, advance, shortest_path, word_path};

/// Nodes in phi (latitude) of the grid over the ball's boundary in [`min_time_to_ball`]; psi
/// (longitude) has twice as many.
pub const SPHERE_GRID: usize = 48;

/// How many of the grid's best nodes the compass search refines.
pub const REFINE_SEEDS: usize = 6;

/// The path's input u(t) (rad/s) held over each period of `dt` as the period's average
/// (so that the heading turns exactly as on the path), for `periods` periods; after the
/// path's end, 0. `u_max` is the turn-rate bound and `speed` the forward speed.
#[must_use]
pub fn sampled_inputs(
    path: &DubinsPath,
    speed: f64,
    u_max: f64,
    dt: f64,
    periods: usize,
) -> Vec<f64> {
    // Segment boundaries in time.
    let mut ends = [0.0; 3];
    let mut t = 0.0;
    for (i, len) in path.segments.iter().enumerate() {
        t += len * path.radius / speed;
        ends[i] = t;
    }
    let turns = path.word.turns();
    let input_between = |a: f64, b: f64| -> f64 {
        // The integral of u over [a, b].
        let mut start = 0.0;
        let mut total = 0.0;
        for i in 0..3 {
            let (lo, hi) = (a.max(start), b.min(ends[i]));
            if hi > lo {
                total += turns[i] * u_max * (hi - lo);
            }
            start = ends[i];
        }
        total
    };
    (0..periods)
        .map(|n| {
            let a = n as f64 * dt;
            (input_between(a, a + dt) / dt).clamp(-u_max, u_max)
        })
        .collect()
}

/// The minimum time into the target ball, and how.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallTime {
    /// The minimum time (s); 0 when the start is in the ball.
    pub time_s: f64,
    /// The pose on the ball's boundary where the path enters (the start itself when inside).
    pub entry: DVec3,
    /// The shortest path to `entry`.
    pub path: DubinsPath,
}

/// Why a minimum time could not be computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DubinsError {
    /// The speed, turn rate or radius is not finite and positive, or a pose is not finite.
    Invalid(&'static str),
}

impl core::fmt::Display for DubinsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Invalid(what) => write!(f, "Dubins minimum time: {what}"),
        }
    }
}

impl core::error::Error for DubinsError {}

/// The boundary pose at (phi, psi).
fn sphere_pose(c: DVec3, r: f64, phi: f64, psi: f64) -> DVec3 {
    c + r * DVec3::new(phi.cos() * psi.cos(), phi.cos() * psi.sin(), phi.sin())
}

/// The exact continuous-time minimum time from `x0` into the ball of radius `r` around `c` for
/// the Dubins car with forward `speed` and turn-rate bound `u_max` (module docs).
///
/// # Errors
/// [`DubinsError::Invalid`] for a non-finite or non-positive speed, turn rate or radius, or a
/// non-finite pose.
pub fn min_time_to_ball(
    x0: DVec3,
    c: DVec3,
    r: f64,
    speed: f64,
    u_max: f64,
) -> Result<BallTime, DubinsError> {
    let positive = |v: f64| v.is_finite() && v > 0.0;
    if !(positive(speed) && positive(u_max) && positive(r)) {
        return Err(DubinsError::Invalid(
            "speed, turn rate and radius must be finite and > 0",
        ));
    }
    if !(x0.is_finite() && c.is_finite()) {
        return Err(DubinsError::Invalid("the poses must be finite"));
    }
    let rho = speed / u_max;
    let mut e = x0 - c;
    e.z = (e.z + PI).rem_euclid(TAU) - PI;
    if e.length() <= r {
        let path = shortest_path(x0, x0, rho);
        return Ok(BallTime {
            time_s: 0.0,
            entry: x0,
            path,
        });
    }
    let cost = |phi: f64, psi: f64| shortest_path(x0, sphere_pose(c, r, phi, psi), rho).length();
    let (n_phi, n_psi) = (SPHERE_GRID, 2 * SPHERE_GRID);
    let h_phi = PI / (n_phi - 1) as f64;
    let h_psi = TAU / n_psi as f64;
    let mut nodes: Vec<(f64, f64, f64)> = Vec::with_capacity(n_phi * n_psi);
    for i in 0..n_phi {
        let phi = -0.5 * PI + i as f64 * h_phi;
        for j in 0..n_psi {
            let psi = j as f64 * h_psi;
            nodes.push((cost(phi, psi), phi, psi));
        }
    }
    nodes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best = nodes[0];
    for &(l0, phi0, psi0) in nodes.iter().take(REFINE_SEEDS) {
        let refined = compass(cost, (l0, phi0, psi0), h_phi, h_psi);
        if refined.0 < best.0 {
            best = refined;
        }
    }
    let entry = sphere_pose(c, r, best.1, best.2);
    let path = shortest_path(x0, entry, rho);
    Ok(BallTime {
        time_s: path.length() / speed,
        entry,
        path,
    })
}

/// Compass search of `f(phi, psi)` from `start` (value, phi, psi) with initial steps `h_phi`,
/// `h_psi`, halving them to 1e-10 rad; phi stays in [-pi/2, pi/2]. A move must gain more
/// than rounding (1e-14 relative: near the poles psi moves the pose by less than that), and
/// the search stops after 4096 evaluations.
fn compass(
    f: impl Fn(f64, f64) -> f64,
    start: (f64, f64, f64),
    h_phi: f64,
    h_psi: f64,
) -> (f64, f64, f64) {
    let (mut best, mut phi, mut psi) = start;
    let (mut a, mut b) = (h_phi, h_psi);
    let mut evaluations = 0;
    while (a > 1e-10 || b > 1e-10) && evaluations < 4096 {
        let mut moved = false;
        for (dp, ds) in [(a, 0.0), (-a, 0.0), (0.0, b), (0.0, -b)] {
            let p = (phi + dp).clamp(-0.5 * PI, 0.5 * PI);
            let v = f(p, psi + ds);
            evaluations += 1;
            if v < best - 1e-14 * best.abs() {
                (best, phi, psi) = (v, p, psi + ds);
                moved = true;
            }
        }
        if !moved {
            a *= 0.5;
            b *= 0.5;
        }
    }
    (best, phi, psi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use zonoreach_core::{DubinsCar, Dynamics};

    fn wrap(a: f64) -> f64 {
        (a + PI).rem_euclid(TAU) - PI
    }

    fn pose_error(a: DVec3, b: DVec3) -> f64 {
        (a.x - b.x)
            .abs()
            .max((a.y - b.y).abs())
            .max(wrap(a.z - b.z).abs())
    }

    #[test]
    fn every_word_ends_at_the_goal_pose() {
        // The closed forms are checked by driving each path's arcs and lines.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut found = [0usize; 6];
        for _ in 0..4000 {
            let from = DVec3::new(
                rng.random_range(-4.0..4.0),
                rng.random_range(-4.0..4.0),
                rng.random_range(-PI..PI),
            );
            let to = DVec3::new(
                rng.random_range(-4.0..4.0),
                rng.random_range(-4.0..4.0),
                rng.random_range(-PI..PI),
            );
            let rho = rng.random_range(0.3..2.0);
            for (k, w) in Word::ALL.into_iter().enumerate() {
                if let Some(p) = word_path(w, from, to, rho) {
                    found[k] += 1;
                    assert!(p.segments.iter().all(|s| *s >= 0.0));
                    let err = pose_error(p.end_pose(from), to);
                    assert!(err < 1e-9, "{w:?} {from} -> {to}, rho {rho}: off by {err}");
                }
            }
        }
        // Every word occurs (the CCC words only for close poses).
        assert!(found.iter().all(|&n| n > 20), "{found:?}");
    }

    #[test]
    fn the_shortest_path_is_no_longer_than_sampled_bang_bang_paths() {
        // An independent check of optimality: no three-segment bang-bang path with switching
        // times on a grid, driven from the start, ends nearer the goal pose with a shorter length.
        // Brute force: for goals made by driving random three-segment paths, the shortest path is
        // no longer than the path that made them.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let turns = [-1.0, 0.0, 1.0];
        for _ in 0..3000 {
            let from = DVec3::new(0.3, -0.2, rng.random_range(-PI..PI));
            let mut to = from;
            let mut len = 0.0;
            for _ in 0..3 {
                let l = rng.random_range(0.0..3.0);
                to = advance(to, turns[rng.random_range(0..3)], l, 1.0);
                len += l;
            }
            let best = shortest_path(from, to, 1.0);
            assert!(
                best.length() <= len + 1e-9,
                "{from} -> {to}: {} > a path of {len}",
                best.length()
            );
            assert!(pose_error(best.end_pose(from), to) < 1e-9);
        }
    }

    #[test]
    fn straight_ahead_and_a_quarter_turn_have_their_closed_lengths() {
        let p = shortest_path(DVec3::ZERO, DVec3::new(3.0, 0.0, 0.0), 1.0);
        assert!((p.length() - 3.0).abs() < 1e-12);
        let q = shortest_path(DVec3::ZERO, DVec3::new(1.0, 1.0, 0.5 * PI), 1.0);
        assert!((q.length() - 0.5 * PI).abs() < 1e-12, "{q:?}");
    }

    #[test]
    fn the_ball_minimum_agrees_with_a_finer_grid() {
        // The grid plus compass search against a grid four times finer in each angle, without
        // refinement: the refined minimum is never above the finer grid's (beyond 1e-9), and no
        // more than the finer grid's cell can account for below it.
        let c = DVec3::ZERO;
        for x0 in [
            DVec3::new(-2.0, 0.5, PI / 6.0),
            DVec3::new(3.0, 3.0, -PI),
            DVec3::new(1.5, -3.0, 1.5),
            DVec3::new(0.0, 1.5, 0.0),
            DVec3::new(3.0, 0.0, 0.0),
        ] {
            let m = min_time_to_ball(x0, c, 0.5, 1.0, 1.0).unwrap();
            let n = 4 * SPHERE_GRID;
            let mut fine = f64::INFINITY;
            for i in 0..n {
                let phi = -0.5 * PI + i as f64 * PI / (n - 1) as f64;
                for j in 0..2 * n {
                    let psi = j as f64 * PI / n as f64;
                    let l = shortest_path(x0, sphere_pose(c, 0.5, phi, psi), 1.0).length();
                    fine = fine.min(l);
                }
            }
            assert!(
                m.time_s <= fine + 1e-9,
                "{x0}: {} > fine grid {fine}",
                m.time_s
            );
            assert!(
                m.time_s >= fine - 2e-3,
                "{x0}: {} << fine grid {fine}",
                m.time_s
            );
            let mut e = m.entry - c;
            e.z = wrap(e.z);
            assert!((e.length() - 0.5).abs() < 1e-12);
        }
    }

    #[test]
    fn the_sampled_path_drives_the_plant_to_the_ball() {
        // The sampled path through the plant's steps (RK4 per period) for ceil(T / dt) + 2
        // periods comes within r + 2e-3 of the centre: the path enters the ball at T, often
        // tangentially, and the samples at whole periods can miss the touch by a little.
        let car = DubinsCar::default();
        let dt = 0.01;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..40 {
            let x0 = DVec3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-PI..PI),
            );
            let m = min_time_to_ball(x0, DVec3::ZERO, 0.5, 1.0, 1.0).unwrap();
            let n = (m.time_s / dt).ceil() as usize + 2;
            let u = sampled_inputs(&m.path, 1.0, 1.0, dt, n);
            let mut x = x0;
            let mut closest = f64::INFINITY;
            for &ui in &u {
                x = car.wrap_state(zonoreach_core::rk4_step(&car, x, ui, dt));
                closest = closest.min(DVec3::new(x.x, x.y, wrap(x.z)).length());
            }
            assert!(closest <= 0.5 + 2e-3, "{x0}: closest {closest}");
        }
    }

    #[test]
    fn the_direct_search_at_dt_lands_within_three_periods_above() {
        // The direct search of `min_time` at the plant's period (an upper bound of the discrete
        // minimum) from one period under the continuous minimum: it finds no N below the
        // continuous minimum (the closed form is a lower bound) and one at most three periods
        // above it.
        let car = DubinsCar::default();
        let dt = 0.01;
        for x0 in [
            DVec3::new(-2.0, 0.5, PI / 6.0),
            DVec3::new(-1.0, -1.0, 0.0),
            DVec3::new(0.0, 1.2, -1.0),
        ] {
            let c = min_time_to_ball(x0, DVec3::ZERO, 0.5, 1.0, 1.0)
                .unwrap()
                .time_s;
            let from = (c / dt).floor() as usize - 1;
            let m = crate::min_time::min_time(
                &car,
                x0,
                DVec3::ZERO,
                0.5,
                -1.0,
                1.0,
                dt,
                from,
                from + 10,
            )
            .unwrap();
            assert!(m.steps > from, "{x0}: found at the lower bound {from}");
            assert!(m.time_s >= c - 1e-9, "{x0}: {} s below {c} s", m.time_s);
            assert!(
                m.time_s <= c + 3.0 * dt + 1e-9,
                "{x0}: {} s, closed form {c} s",
                m.time_s
            );
        }
    }

    #[test]
    fn the_cars_time_to_go_bounds_the_ball_minimum_from_above() {
        // The estimate the `time-to-go` target metric ranks by: never below the exact minimum
        // into the ball (its paths end in the ball), at most 0.7 s above it (0.67 s over these
        // poses, where the best entry lies between the fixed poses), 0 inside; a cutoff below the estimate gives a value >= the cutoff, one
        // above it the estimate itself.
        let car = DubinsCar::default();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut worst = 0.0_f64;
        for _ in 0..300 {
            let x0 = DVec3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-PI..PI),
            );
            let exact = min_time_to_ball(x0, DVec3::ZERO, 0.5, 1.0, 1.0)
                .unwrap()
                .time_s;
            let est = car.time_to_go(x0, DVec3::ZERO, 0.5, f64::INFINITY).unwrap();
            assert!(est >= exact - 1e-9, "{x0}: {est} < {exact}");
            worst = worst.max(est - exact);
            let cut = car.time_to_go(x0, DVec3::ZERO, 0.5, 0.5 * est).unwrap();
            assert!(cut >= 0.5 * est - 1e-12, "{x0}: {cut} under the cutoff");
            let above = car.time_to_go(x0, DVec3::ZERO, 0.5, est + 1.0).unwrap();
            assert_eq!(above.to_bits(), est.to_bits(), "{x0}");
        }
        assert!(worst <= 0.7, "worst {worst} s above the minimum");
        let inside = car.time_to_go(DVec3::new(0.1, 0.2, 6.2), DVec3::ZERO, 0.5, 1.0);
        assert_eq!(inside, Some(0.0));
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let x = DVec3::new(1.0, 1.0, 0.0);
        assert!(min_time_to_ball(x, DVec3::ZERO, 0.0, 1.0, 1.0).is_err());
        assert!(min_time_to_ball(x, DVec3::ZERO, 0.5, f64::NAN, 1.0).is_err());
        assert!(min_time_to_ball(DVec3::NAN, DVec3::ZERO, 0.5, 1.0, 1.0).is_err());
        let inside = min_time_to_ball(DVec3::new(0.1, 0.0, 0.0), DVec3::ZERO, 0.5, 1.0, 1.0);
        assert_eq!(inside.unwrap().time_s, 0.0);
    }
}
