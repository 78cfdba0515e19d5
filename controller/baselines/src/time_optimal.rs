//! The analytic time-optimal control of the double integrator (eq. 22), the paper's reference \[27\].
//!
//! Two laws:
//! - [`switching_curve_law`]: eq. (23), the bang-bang feedback to the origin,
//!   u = -u_max sign(x1 + x2 |x2| / (2 u_max)), with the ties resolved on the switching curve
//!   (there u = -u_max sign(x2), which slides along the curve into the origin; u = 0 at the
//!   origin itself).
//! - [`min_time_to_ball`]: the minimum time to *enter the target ball* and the first arc of the
//!   bang-bang input that achieves it. The paper's "time-optimal 1.54 s" is this time
//!   (1.5354 s from Table 1's x0; eq. 23 itself reaches the ball only at about 1.61 s, on its
//!   way to the origin at 1.708 s; controller/core/DERIVATIONS.md, section 5).
//!
//! # Minimum time to a ball, exactly
//! Every trajectory that enters the ball crosses its boundary first, so the minimum time to the
//! ball is the minimum over boundary points y of T(x, y), the minimum time from x to the *point*
//! y (with any terminal velocity the point prescribes). T(x, y) has a closed form
//! ([`min_time_to_point`]): one switch, u = s u_max then -s u_max, with the switching velocity
//! v_s solving v_s^2 = s u_max (p_f - p_0) + (v_0^2 + v_f^2) / 2. The boundary is a circle
//! y(phi) = c + r (cos phi, sin phi); the minimum over phi is found on a dense grid
//! ([`BALL_GRID`] points) and refined by golden-section search on the grid cell on either side of
//! the best node, to 1e-12 rad. This is exact up to the (unlikely) event of two local minima
//! within one grid cell; the tests cross-check it against an independent brute-force search over
//! switching times.

use super::{
    Baseline, BaselineError, BaselineStep, ScenarioConfig, SolveStats, SolveStatus, state_from,
};
use glam::DVec2;
use zonoreach_contract::scenario::SystemKind;
use zonoreach_core::{DoubleIntegrator, Dynamics};

/// Points of the dense grid over the ball's boundary in [`min_time_to_ball`].
pub const BALL_GRID: usize = 720;

/// The switching function of eq. (23): sigma(x) = x1 + x2 |x2| / (2 u_max). The switching curve
/// is sigma = 0.
#[inline]
#[must_use]
pub fn switching_function(x: DVec2, u_max: f64) -> f64 {
    x.x + x.y * x.y.abs() / (2.0 * u_max)
}

/// Eq. (23): the time-optimal feedback to the origin, u = -u_max sign(sigma(x)). On the switching
/// curve (sigma = 0, the tie) the law is u = -u_max sign(x2), which keeps the state on the curve
/// until the origin; at the origin u = 0.
#[inline]
#[must_use]
pub fn switching_curve_law(x: DVec2, u_max: f64) -> f64 {
    let s = switching_function(x, u_max);
    if s > 0.0 {
        -u_max
    } else if s < 0.0 {
        u_max
    } else if x.y > 0.0 {
        -u_max
    } else if x.y < 0.0 {
        u_max
    } else {
        0.0
    }
}

/// A bang-bang plan with at most one switch: `first_sign * u_max` for `switch_time`, then
/// `-first_sign * u_max` until `time`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BangBang {
    /// The total time (s).
    pub time: f64,
    /// The sign of the first arc (+1.0 or -1.0; 0.0 for the empty plan).
    pub first_sign: f64,
    /// The duration of the first arc (s), in [0, time].
    pub switch_time: f64,
}

/// The minimum time from `x` = (p0, v0) to the point `y` = (pf, vf) with |u| <= u_max, as a
/// [`BangBang`] plan (one switch at most): u = s u_max until the switching velocity v_s, then
/// -s u_max, with v_s^2 = s u_max (pf - p0) + (v0^2 + vf^2) / 2 and s v_s >= s max/min(v0, vf).
/// A single arc is a plan whose first arc has zero length (then `first_sign` is the sign of the
/// arc that is flown).
#[must_use]
pub fn min_time_to_point(x: DVec2, y: DVec2, u_max: f64) -> BangBang {
    let mut best = BangBang {
        time: 0.0,
        first_sign: 0.0,
        switch_time: 0.0,
    };
    if x == y {
        return best;
    }
    best.time = f64::INFINITY;
    let (p0, v0, pf, vf) = (x.x, x.y, y.x, y.y);
    let energy = 0.5 * (v0 * v0 + vf * vf);
    for s in [1.0, -1.0] {
        let sq = s * u_max * (pf - p0) + energy;
        if sq < 0.0 {
            continue;
        }
        let vs = s * sq.sqrt();
        // A tolerance of a few ulps: on a single arc v_s equals v0 or vf up to rounding.
        let tol = 1e-12 * (1.0 + vs.abs());
        if s * vs + tol < (s * v0).max(s * vf) {
            continue;
        }
        let t1 = (s * (vs - v0)).max(0.0) / u_max;
        let t2 = (s * (vs - vf)).max(0.0) / u_max;
        if t1 + t2 < best.time {
            // A first arc of zero length: the plan is the single arc of the other sign.
            let (first_sign, switch_time) = if t1 <= tol / u_max {
                (-s, 0.0)
            } else {
                (s, t1)
            };
            best = BangBang {
                time: t1 + t2,
                first_sign,
                switch_time: if first_sign == s {
                    switch_time
                } else {
                    t1 + t2
                },
            };
        }
    }
    best
}

/// The minimum time to enter a ball and how to start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinTimeToBall {
    /// The minimum time (s); 0 inside the ball.
    pub time: f64,
    /// The optimal plan (its `time` equals [`MinTimeToBall::time`]).
    pub plan: BangBang,
    /// The point of the boundary where the optimal trajectory enters.
    pub entry: DVec2,
}

/// The minimum time from `x` to enter the ball of `radius` around `center` (module docs).
#[must_use]
pub fn min_time_to_ball(x: DVec2, center: DVec2, radius: f64, u_max: f64) -> MinTimeToBall {
    if (x - center).length() <= radius {
        return MinTimeToBall {
            time: 0.0,
            plan: min_time_to_point(x, x, u_max),
            entry: x,
        };
    }
    let point = |phi: f64| center + DVec2::new(phi.cos(), phi.sin()) * radius;
    let time = |phi: f64| min_time_to_point(x, point(phi), u_max).time;
    let h = core::f64::consts::TAU / BALL_GRID as f64;
    let mut best_i = 0;
    let mut best_t = f64::INFINITY;
    for i in 0..BALL_GRID {
        let t = time(i as f64 * h);
        if t < best_t {
            best_t = t;
            best_i = i;
        }
    }
    // Golden-section search on [phi_i - h, phi_i + h].
    let inv_phi = 0.5 * (5.0_f64.sqrt() - 1.0);
    let (mut a, mut b) = ((best_i as f64 - 1.0) * h, (best_i as f64 + 1.0) * h);
    let mut c = b - inv_phi * (b - a);
    let mut d = a + inv_phi * (b - a);
    let (mut fc, mut fd) = (time(c), time(d));
    while b - a > 1e-12 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - inv_phi * (b - a);
            fc = time(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + inv_phi * (b - a);
            fd = time(d);
        }
    }
    let phi = if fc < fd { c } else { d };
    let mut phi_best = phi;
    let mut t_best = time(phi);
    if best_t < t_best {
        phi_best = best_i as f64 * h;
        t_best = best_t;
    }
    let entry = point(phi_best);
    MinTimeToBall {
        time: t_best,
        plan: min_time_to_point(x, entry, u_max),
        entry,
    }
}

/// Where the time-optimal baseline steers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TimeOptimalAim {
    /// Minimum time into the target ball ([`min_time_to_ball`] from the current state at every
    /// step, first arc applied). The default: it is the paper's "time-optimal" reference.
    TargetBall,
    /// Eq. (23) as printed: minimum time to the target centre (which must be at rest), relative
    /// coordinates x - c.
    Centre,
}

/// The time-optimal double-integrator baseline: a state feedback evaluated at every step.
///
/// `step` allocates nothing: [`min_time_to_ball`] is [`BALL_GRID`] closed-form evaluations plus
/// about 60 golden-section steps (a few microseconds), all on the stack.
#[derive(Debug, Clone)]
pub struct TimeOptimal {
    u_max: f64,
    dt: f64,
    center: DVec2,
    radius: f64,
    aim: TimeOptimalAim,
    stats: SolveStats,
}

impl TimeOptimal {
    /// From a double-integrator scenario (its u_max, target and radius).
    ///
    /// # Errors
    /// [`BaselineError::WrongSystem`] for another system, [`BaselineError::WrongDimension`],
    /// [`BaselineError::Model`] for a bad u_max, [`BaselineError::InvalidSetting`] for a bad
    /// radius, [`BaselineError::TargetNotAtRest`] for [`TimeOptimalAim::Centre`] with a moving
    /// target.
    pub fn new(config: &ScenarioConfig, aim: TimeOptimalAim) -> Result<Self, BaselineError> {
        if config.system != SystemKind::DoubleIntegrator {
            return Err(BaselineError::WrongSystem {
                baseline: "time-optimal",
                system: config.system,
            });
        }
        let u_max = DoubleIntegrator::new(config.model.u_max)?.input_box().hi();
        let center: DVec2 = state_from("target", &config.target)?;
        let radius = super::check_positive("target_radius", config.target_radius)?;
        if aim == TimeOptimalAim::Centre && center.y != 0.0 {
            return Err(BaselineError::TargetNotAtRest { velocity: center.y });
        }
        let dt = super::check_positive("dt", config.dt)?;
        Ok(Self {
            u_max,
            dt,
            center,
            radius,
            aim,
            stats: SolveStats::default(),
        })
    }

    /// The minimum time from `x` into this scenario's target ball (s): the reference time of a
    /// double-integrator run.
    #[must_use]
    pub fn min_time_from(&self, x: DVec2) -> f64 {
        min_time_to_ball(x, self.center, self.radius, self.u_max).time
    }

    /// The aim.
    #[must_use]
    pub fn aim(&self) -> TimeOptimalAim {
        self.aim
    }
}

impl Baseline for TimeOptimal {
    type State = DVec2;

    fn name(&self) -> &'static str {
        match self.aim {
            TimeOptimalAim::TargetBall => "time-optimal",
            TimeOptimalAim::Centre => "time-optimal-centre",
        }
    }

    fn step(&mut self, x: DVec2) -> Result<BaselineStep, BaselineError> {
        if !x.is_finite() {
            return Err(BaselineError::NonFiniteState);
        }
        let u = match self.aim {
            TimeOptimalAim::TargetBall => {
                let plan = min_time_to_ball(x, self.center, self.radius, self.u_max).plan;
                // The switch rounded to the nearest sampling instant (zero-order hold).
                let sign = if plan.switch_time >= 0.5 * self.dt {
                    plan.first_sign
                } else {
                    -plan.first_sign
                };
                sign * self.u_max
            }
            TimeOptimalAim::Centre => switching_curve_law(x - self.center, self.u_max),
        };
        let s = BaselineStep {
            u,
            resolved: true,
            iterations: 0,
            status: SolveStatus::Analytic,
            fallback: false,
        };
        self.stats.record(&s);
        Ok(s)
    }

    fn stats(&self) -> SolveStats {
        self.stats
    }

    fn reset(&mut self) {
        self.stats = SolveStats::default();
    }
}

#[cfg(test)]
mod tests;
