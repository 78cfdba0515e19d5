//! The forward tube along a nominal rollout: eq. (17) with the model linearised anew at every
//! step of a nominal trajectory instead of once at the current state (the
//! `plan.frt_model = "rollout"` setting; controller/core/DERIVATIONS.md, section 7).
//!
//! With a nominal input sequence ū_0..ū_(k-1) and x̄_0 = x0, step t linearises the plant at
//! (x̄_t, ū_t) (eq. 13), discretises it exactly with step h (eq. 18) into (A_t, B_t, E_t), and
//!
//! ```text
//! x̄_(t+1) = A_t x̄_t + B_t ū_t + E_t,
//! c_(t+1) = A_t c_t + B_t u_c + E_t,                   c_0 = x0,
//! G_(t+1) = [A_t G_t, B_t u_r],                        G_0 = [],
//! FRS_(t+1) = { c_(t+1) + G_(t+1) alpha : |alpha|_inf <= 1 }.
//! ```
//!
//! This is the reachable set of the linear time-varying model along the rollout (the first-order
//! model of the plant around it) with every input in U = [u_c - u_r, u_c + u_r]; the nominal
//! inputs only choose where the plant is linearised. Generator t of FRS_j multiplies input t, so
//! a point with coefficients alpha is reached by u_t = u_c + u_r alpha_t. A time-invariant model
//! gives the tube of [`crate::frt::ForwardTube`] whatever the nominal.
//!
//! The generators of FRS_j change with j (every earlier one is multiplied by A_j), so the tube is
//! not stored: [`RolloutTube::target`] sweeps j = 1..k once with one set's k generators, keeps
//! the closest point's input sequence, and stores each set's interval hull for the BRT's box.
//! Cost O(k^2 n^2) per tube against the time-invariant tube's O(k n^2).
//!
//! With a [`Guide`] (`plan.target_metric = "time-to-go"`) the intermediate target is chosen among
//! the nominal's own states by estimated arrival time instead of among the sets' points by distance
//! (DERIVATIONS.md, section 7, "Ranking by time to go").

use crate::discretize::{DiscretizeError, discretize};
use crate::frt::IntermediateTarget;
use crate::model::{Dynamics, ModelError};
use crate::zonotope::{ZonoRef, ZonotopeError};
use crate::{InputBox, Vector};
use core::fmt;

/// Why a rollout tube could not be computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RolloutError {
    /// The horizon is 0 or above the compiled capacity `K`, or the nominal sequence is shorter
    /// than the horizon.
    Horizon {
        /// The horizon asked for.
        k: usize,
        /// The compiled capacity.
        capacity: usize,
        /// The nominal inputs given.
        nominal: usize,
    },
    /// The start, the goal, or a propagated set is NaN or infinite.
    NonFinite {
        /// Which value.
        what: &'static str,
    },
    /// A linearisation along the rollout failed.
    Model(ModelError),
    /// A discretisation along the rollout failed.
    Discretize(DiscretizeError),
    /// A zonotope operation failed (cannot happen with the tube's own buffers).
    Zonotope(ZonotopeError),
}

impl fmt::Display for RolloutError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Horizon {
                k,
                capacity,
                nominal,
            } => write!(
                f,
                "rollout tube horizon k = {k} with {nominal} nominal inputs: k must be in \
                 1..={capacity} (the compiled capacity) with at least k nominal inputs"
            ),
            Self::NonFinite { what } => write!(f, "{what} is not finite (NaN or infinite)"),
            Self::Model(e) => write!(f, "linearisation along the rollout failed: {e}"),
            Self::Discretize(e) => write!(f, "discretisation along the rollout failed: {e}"),
            Self::Zonotope(e) => write!(f, "zonotope operation failed: {e}"),
        }
    }
}

impl core::error::Error for RolloutError {}

/// The closest approach of a rollout tube to a goal, in the terms the policy compares tubes by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Approach {
    /// The least distance from the goal over FRS_1..k (0 when a set holds it).
    pub distance: f64,
    /// The first set at that distance (1..=k).
    pub step: usize,
    /// |g_0| / |g_(k-1)| of the last set: the oldest input's generator against the newest's
    /// (the tube's growth over its horizon, as the time-invariant tube's |A^(k-1) B| / |B|).
    pub growth: f64,
    /// With a [`Guide`]: the estimated arrival time (s) of the chosen point, its step's time
    /// plus its time to go (the step's time alone when a set holds the goal); else infinite.
    pub arrival_s: f64,
}

/// Estimates of arrival within this many seconds of the least are ties (the later state wins).
const TIE_S: f64 = 2e-3;

/// Ranks a rollout tube's points by estimated arrival time instead of distance (the
/// `time-to-go` target metric).
#[derive(Clone, Copy)]
pub struct Guide<'a, V> {
    /// The goal ball's radius: the first set that comes within it of the goal holds the goal.
    pub radius: f64,
    /// The first step whose state is ranked (the steps before are only checked for the goal:
    /// a tube of twice the step repeats the one before's first half).
    pub first_ranked: usize,
    /// Whether a set within the radius of the goal holds it too (not only a nominal state):
    /// for short tubes, whose first-order sets are accurate.
    pub sets_hold: bool,
    /// The time to go (s) from a point to the goal, or any value >= the second argument where
    /// it is at least that; `None` where it is not known.
    pub time_to_go: &'a dyn Fn(V, f64) -> Option<f64>,
}

/// A candidate intermediate target of step j: its point, its distance from the goal, and where
/// its input sequence comes from.
#[derive(Clone, Copy)]
enum Candidate<V> {
    /// The point of FRS_j with the coefficients in the tube's `alpha` buffer.
    Coefficients(V, f64),
    /// The nominal rollout's state after j steps (its inputs the nominal's).
    Nominal(V, f64),
}

/// Working buffers for one rollout tube: one set's generators, every set's interval hull.
#[derive(Debug, Clone)]
pub struct RolloutTube<V: Vector, const K: usize> {
    k: usize,
    generators: [V; K],
    alpha: [f64; K],
    lo: [V; K],
    hi: [V; K],
}

impl<V: Vector, const K: usize> Default for RolloutTube<V, K> {
    fn default() -> Self {
        Self::new()
    }
}

impl<V: Vector, const K: usize> RolloutTube<V, K> {
    /// Empty buffers for horizons up to `K`.
    #[must_use]
    pub fn new() -> Self {
        Self {
            k: 0,
            generators: [V::ZERO; K],
            alpha: [0.0; K],
            lo: [V::ZERO; K],
            hi: [V::ZERO; K],
        }
    }

    /// The horizon of the last tube (0 before the first).
    #[must_use]
    pub fn horizon(&self) -> usize {
        self.k
    }

    /// The interval hull of FRS_`j` of the last tube, 1 <= j <= k.
    #[must_use]
    pub fn hull(&self, j: usize) -> Option<(V, V)> {
        (1..=self.k)
            .contains(&j)
            .then(|| (self.lo[j - 1], self.hi[j - 1]))
    }

    /// The tube of `dynamics` from `x0` along `nominal` (k = `nominal.len()` inputs, steps of
    /// `h` s), and its intermediate target against `goal` (eq. 19): the closest point of the
    /// tube, the first set that holds the goal if one does (with `hold`, the first set within
    /// that radius of the goal: its point closest to the goal), or (`last_only`) the closest
    /// point of FRS_k. Writes the point, distance, step and input sequence into `out`. With a
    /// `guide` (`hold` is then unused) the candidates are the nominal's own states: the first
    /// in the ball holds the goal (or, with `sets_hold`, the first set within the ball's radius
    /// of it); before one does, the kept state is the latest whose estimated arrival time (step
    /// time plus time to go) is within `TIE_S` (2 ms) of the least.
    ///
    /// # Errors
    /// [`RolloutError`] for a bad horizon, a non-finite start, goal or set, or a failed
    /// linearisation.
    pub fn target<D: Dynamics<State = V>>(
        &mut self,
        dynamics: &D,
        (x0, h): (V, f64),
        nominal: &[f64],
        goal: V,
        (last_only, hold, guide): (bool, Option<f64>, Option<Guide<'_, V>>),
        out: &mut IntermediateTarget<V, K>,
    ) -> Result<Approach, RolloutError> {
        let k = nominal.len();
        if k == 0 || k > K {
            return Err(RolloutError::Horizon {
                k,
                capacity: K,
                nominal: nominal.len(),
            });
        }
        if !(x0.is_finite() && goal.is_finite()) {
            return Err(RolloutError::NonFinite {
                what: "rollout start or goal",
            });
        }
        let input: InputBox = dynamics.input_box();
        self.k = 0;
        out.distance = f64::INFINITY;
        out.robust_distance = f64::INFINITY;
        out.target_in_frt = false;
        out.step = 0;
        out.inputs.clear();
        out.projections = 0;
        out.goal = goal;
        let (mut xn, mut c) = (x0, x0);
        let mut warm = None;
        let mut arrival_s = f64::INFINITY;
        for (t, &un) in nominal.iter().enumerate() {
            let lin = dynamics.linearize(xn, un).map_err(RolloutError::Model)?;
            let m = discretize(&lin, h).map_err(RolloutError::Discretize)?;
            for g in &mut self.generators[..t] {
                *g = m.ad * *g;
            }
            self.generators[t] = m.bd * input.radius();
            xn = m.step(xn, un);
            c = m.step(c, input.center());
            let j = t + 1;
            let z = ZonoRef::new(c, &self.generators[..j]);
            // The hull is finite exactly when the centre and every generator are.
            let (lo, hi) = z.interval_hull();
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(RolloutError::NonFinite {
                    what: "propagated rollout set",
                });
            }
            (self.lo[t], self.hi[t]) = (lo, hi);
            self.k = j;
            if last_only && j < k {
                continue;
            }
            if let Some(g) = guide {
                let state = (dynamics.wrap_state(xn - goal).length(), xn);
                let tube = (nominal, input);
                if self.guided_step(&g, (j, c, goal), state, tube, &mut warm, out)? {
                    arrival_s = j as f64 * h;
                    break;
                }
                // The latest state within TIE_S of the least estimate: along a shortest path's
                // first segment the estimate is flat, and its end is where the plan turns.
                let t = j as f64 * h;
                if j >= g.first_ranked
                    && let Some(ttg) =
                        (g.time_to_go)(xn, arrival_s + TIE_S - t).filter(|v| v.is_finite())
                    && t + ttg < arrival_s + TIE_S
                {
                    arrival_s = arrival_s.min(t + ttg);
                    self.keep(out, Candidate::Nominal(xn, state.0), j, nominal, input);
                }
                continue;
            }
            let (point, d, q) = self.project(c, j, goal, &mut warm, out)?;
            // Compared by the projection's distance, kept with the point's.
            let dq = if q.inside { 0.0 } else { q.distance };
            let held = hold.is_some_and(|r| d <= r);
            if dq < out.distance || held {
                self.keep(out, Candidate::Coefficients(point, d), j, nominal, input);
                out.target_in_frt = q.inside;
            }
            if q.inside || held {
                break;
            }
        }
        let first = self.generators[0].length();
        let last = self.generators[self.k - 1].length();
        Ok(Approach {
            distance: out.distance,
            step: out.step,
            growth: if last > 0.0 { first / last } else { 1.0 },
            arrival_s,
        })
    }

    /// With a guide, whether step `j` holds the goal: the nominal's state (its distance from
    /// the goal and the state) in the ball, or (with `sets_hold`) FRS_j, centre `c`, within
    /// the ball's radius of `goal`; writes the holding point into `out`.
    fn guided_step(
        &mut self,
        g: &Guide<'_, V>,
        (j, c, goal): (usize, V, V),
        (d, xn): (f64, V),
        (nominal, input): (&[f64], InputBox),
        warm: &mut Option<V>,
        out: &mut IntermediateTarget<V, K>,
    ) -> Result<bool, RolloutError> {
        if d <= g.radius {
            self.keep(out, Candidate::Nominal(xn, d), j, nominal, input);
            return Ok(true);
        }
        if g.sets_hold {
            let (point, pd, q) = self.project(c, j, goal, warm, out)?;
            if pd <= g.radius {
                self.keep(out, Candidate::Coefficients(point, pd), j, nominal, input);
                out.target_in_frt = q.inside;
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// The point of FRS_j (centre `c`, the first j generators) closest to `goal` (the goal
    /// itself inside), its distance, and the projection; its coefficients in `alpha`.
    fn project(
        &mut self,
        c: V,
        j: usize,
        goal: V,
        warm: &mut Option<V>,
        out: &mut IntermediateTarget<V, K>,
    ) -> Result<(V, f64, crate::zonotope::DistanceQuery<V>), RolloutError> {
        let z = ZonoRef::new(c, &self.generators[..j]);
        let scale = (c - goal).length()
            + self.generators[..j]
                .iter()
                .map(|g| g.norm_l1())
                .sum::<f64>();
        let q = z
            .distance_query(goal, *warm, Some(scale))
            .map_err(RolloutError::Zonotope)?;
        out.projections += 1;
        *warm = if q.inside { None } else { Some(-q.direction) };
        let point = z.coefficients(&q, &mut self.alpha[..j]);
        Ok(if q.inside {
            (goal, 0.0, q)
        } else {
            (point, (point - goal).length(), q)
        })
    }

    /// Writes candidate `c` of step `j` into `out`: point, distance, step and inputs.
    fn keep(
        &self,
        out: &mut IntermediateTarget<V, K>,
        c: Candidate<V>,
        j: usize,
        nominal: &[f64],
        input: InputBox,
    ) {
        let (point, distance) = match c {
            Candidate::Coefficients(p, d) | Candidate::Nominal(p, d) => (p, d),
        };
        out.point = point;
        out.distance = distance;
        out.robust_distance = distance;
        out.step = j;
        out.target_in_frt = false;
        out.inputs.clear();
        // Cannot fail: j <= K.
        match c {
            Candidate::Coefficients(..) => {
                for &a in &self.alpha[..j] {
                    let _ = out.inputs.push(input.from_coefficient(a));
                }
            }
            Candidate::Nominal(..) => {
                let _ = out.inputs.extend_from_slice(&nominal[..j]);
            }
        }
    }
}

#[cfg(test)]
mod tests;
