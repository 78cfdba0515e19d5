//! Lines 4-9 of Algorithm 1: a replan's forward tube and its intermediate target, from the
//! model linearised at the state (with the adaptive horizon, `plan.frt_stretch`) or along
//! nominal rollouts (`plan.frt_model = "rollout"`), and the rollout tubes' ranking and warm start.

use super::plan::local_goal;
use super::{Plan, PolicyError, TargetMetric, TargetSet};
use crate::discretize::discretize;
use crate::frt::ForwardTube;
use crate::rollout::{Guide, RolloutError};
use crate::target::TargetPath;
use crate::{Dynamics, Vector};

/// What a nominal tube and its intermediate target are computed from.
pub(super) struct Frt<'a, D: Dynamics> {
    pub(super) dynamics: &'a D,
    pub(super) k: usize,
    pub(super) target_set: TargetSet,
    pub(super) metric: TargetMetric,
    pub(super) x: D::State,
    pub(super) goal: D::State,
    pub(super) goal_radius: f64,
    /// With `plan.approach = "plan-only"`: the first rollout set within this radius of the goal
    /// holds it.
    pub(super) hold: Option<f64>,
    pub(super) path: Option<TargetPath<D::State>>,
    pub(super) t_plan: f64,
}

/// Lines 4-9 of Algorithm 1 for the nominal tube of `model` with steps of `h` seconds: FRS_1..k
/// (eq. 17) and the intermediate target (eq. 19) against the static goal, or against the moving
/// goal's ball at each step's time.
fn nominal_frt<D: Dynamics, const K: usize, B>(
    f: &Frt<'_, D>,
    model: &crate::discretize::DiscreteModel<D::State>,
    h: f64,
    plan: &mut Plan<D::State, K, B>,
) -> Result<(), PolicyError> {
    plan.tube
        .compute(model, f.x, f.dynamics.input_box(), f.k)
        .map_err(PolicyError::Frt)?;
    if let Some(path) = f.path {
        // A moving target: FRS_j (eq. 17) is compared with the ball around the target's centre
        // at the time of step j, t + j h (the per-step eq. 19), each centre's angles taken the
        // short way round from x. (Robust + moving is refused at construction.)
        plan.tube
            .moving_intermediate_target(
                |j| local_goal(f.dynamics, path.center_at(f.t_plan + j as f64 * h), f.x),
                f.goal_radius,
                &mut plan.it,
            )
            .map_err(PolicyError::Frt)
    } else {
        plan.tube
            .intermediate_target(f.goal, &mut plan.it)
            .map_err(PolicyError::Frt)
    }?;
    if f.target_set == TargetSet::Last && plan.it.distance > f.goal_radius {
        let goal = match f.path {
            Some(path) => local_goal(f.dynamics, path.center_at(f.t_plan + f.k as f64 * h), f.x),
            None => f.goal,
        };
        plan.tube
            .set_target(f.k, goal, &mut plan.it)
            .map_err(PolicyError::Frt)?;
    }
    Ok(())
}

/// The largest growth of a stretched tube's generators over its horizon, |g_(k-1)| / |g_0|:
/// e^20, the bound the scenario puts on the paper's tube (k dt times the model's fastest rate).
const MAX_STRETCHED_GROWTH: f64 = 4.85e8;

/// |g_(k-1)| / |g_0| of `tube` (the spread of its last set against its first).
fn tube_growth<V: Vector, const K: usize>(tube: &ForwardTube<V, K>) -> f64 {
    match tube.frs(tube.horizon()) {
        Some(z) if !z.generators.is_empty() => {
            let first = z.generators[0].length();
            let last = z.generators[z.generators.len() - 1].length();
            if first > 0.0 { last / first } else { 1.0 }
        }
        _ => 1.0,
    }
}

/// The adaptive FRT horizon (`plan.frt_stretch`): the nominal tube with steps of s dt for
/// s = 1, 2, 4, ... up to `max_stretch`, stopping at the first s whose tube holds the goal
/// (Algorithm 1, line 5); else the s of least closest approach (the smallest on ties), among
/// the tubes whose generators grow by at most [`MAX_STRETCHED_GROWTH`]. Leaves
/// that tube and its intermediate target in `plan` and returns s. `model` is the tube's model
/// at the plant's period `dt`, `lin` the continuous model it came from.
pub(super) fn stretched_frt<D: Dynamics, const K: usize, B>(
    f: &Frt<'_, D>,
    max_stretch: usize,
    lin: &crate::LinearModel<D::State>,
    (model, dt): (&crate::discretize::DiscreteModel<D::State>, f64),
    plan: &mut Plan<D::State, K, B>,
) -> Result<usize, PolicyError> {
    nominal_frt(f, model, dt, plan)?;
    let (mut best, mut best_distance) = (1, plan.it.distance);
    // The stretch of the tube in `plan` now.
    let mut computed = 1;
    while plan.it.distance > f.goal_radius && 2 * computed <= max_stretch {
        computed *= 2;
        let h = dt * computed as f64;
        let m = discretize(lin, h).map_err(PolicyError::Discretize)?;
        match nominal_frt(f, &m, h, plan) {
            Ok(()) if tube_growth(&plan.tube) <= MAX_STRETCHED_GROWTH => {}
            // A tube that grows too fast or overflows at this stretch (an unstable model over
            // a long horizon): the stretches before it decide.
            Ok(()) | Err(PolicyError::Frt(crate::frt::FrtError::NonFinite { .. })) => break,
            Err(e) => return Err(e),
        }
        if plan.it.distance <= f.goal_radius {
            return Ok(computed);
        }
        if plan.it.distance < best_distance {
            (best, best_distance) = (computed, plan.it.distance);
        }
    }
    if computed != best {
        // The last tube tried is not the one kept: compute that one again.
        let h = dt * best as f64;
        if best == 1 {
            nominal_frt(f, model, h, plan)?;
        } else {
            let m = discretize(lin, h).map_err(PolicyError::Discretize)?;
            nominal_frt(f, &m, h, plan)?;
        }
    }
    Ok(best)
}

/// How much sooner (s) another nominal must be estimated to arrive than the plan carried on
/// to replace it, with the `time-to-go` metric: without it, near-ties of the estimate (where
/// two shortest paths are equally long) switch the plan back and forth at every replan.
pub(super) const COMMIT_MARGIN_S: f64 = 0.05;

/// Which of a replan's rollout tubes is kept: one that holds the goal, at the earliest time
/// (`arrival`, in plant periods), else the closest approach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct RolloutChoice {
    pub(super) stretch: usize,
    pub(super) nominal: usize,
    pub(super) holds: bool,
    pub(super) arrival: usize,
    pub(super) distance: f64,
    /// The estimated arrival time with the `time-to-go` metric (infinite without).
    pub(super) arrival_s: f64,
}

impl RolloutChoice {
    pub(super) fn better_than(&self, other: &Self) -> bool {
        match (self.holds, other.holds) {
            (true, false) => true,
            (false, true) => false,
            // The warm start (nominal 0) holding the goal keeps the plan in force.
            (true, true) => {
                other.nominal != 0 && (self.nominal == 0 || self.arrival < other.arrival)
            }
            // The warm start (the plan carried on) is kept unless another tube is estimated
            // to arrive sooner by more than COMMIT_MARGIN_S.
            (false, false) if self.arrival_s.is_finite() || other.arrival_s.is_finite() => {
                // Also the warm start at a coarser stretch: the plan carried on at its finest
                // step is kept. A warm start replaces a held nominal when sooner at all.
                let margin = if other.nominal == 0 {
                    COMMIT_MARGIN_S
                } else {
                    1e-9
                };
                self.arrival_s < other.arrival_s - margin
            }
            (false, false) => self.distance < other.distance,
        }
    }
}

/// The input past the end of a plan's sequence, if fixed: with the time-to-go metric the middle
/// input (the plan's point is where its segment ends); `None`, the last command held.
pub(super) fn input_after_plan(metric: TargetMetric, input: crate::InputBox) -> Option<f64> {
    (metric == TargetMetric::TimeToGo).then(|| input.center())
}

/// An earlier plan's input sequence, per plant period from the new plan's state: the rollout
/// tube's warm-start nominal (the plan carried on, its last input held past its end). It is
/// the plan the buffer being written held: inline, the plan before; with the planner schedule,
/// the one before that (the spare plan), or none when the new state is past its end.
pub(super) struct Warm<const K: usize> {
    pub(super) inputs: [f64; K],
    pub(super) len: usize,
    /// The input past the plan's end ([`input_after_plan`]; `None`: its last held, as the
    /// policy holds its last command there).
    pub(super) after: Option<f64>,
    pub(super) stretch: usize,
    pub(super) shift: usize,
}

impl<const K: usize> Warm<K> {
    pub(super) fn of<V: Vector, B>(
        plan: &Plan<V, K, B>,
        from_step: u64,
        after: Option<f64>,
    ) -> Option<Self> {
        let len = plan.it.inputs.len();
        let shift = usize::try_from(from_step - plan.from_step).ok()?;
        if len == 0 || plan.local.is_some() || shift >= len * plan.stretch {
            return None;
        }
        let mut inputs = [0.0; K];
        inputs[..len].copy_from_slice(&plan.it.inputs);
        Some(Self {
            inputs,
            len,
            after,
            stretch: plan.stretch,
            shift,
        })
    }

    /// The nominal input of tube step t at `stretch` periods a step.
    pub(super) fn at(&self, t: usize, stretch: usize) -> f64 {
        let i = (self.shift + t * stretch) / self.stretch;
        match self.after {
            Some(u) if i >= self.len => u,
            _ => self.inputs[i.min(self.len - 1)],
        }
    }
}

/// Lines 4-9 of Algorithm 1 with the rollout tube (`plan.frt_model = "rollout"`): for the stretches
/// s = 1, 2, 4, ... up to `max_stretch` (stopping at the first whose tubes hold the goal) and
/// the nominals holding the middle, the lowest and the highest input, the tube of k steps of
/// s dt along the nominal ([`crate::rollout`]), among those whose generators grow by at most
/// [`MAX_STRETCHED_GROWTH`]. Keeps the tube that holds the goal soonest, else the one of least
/// closest approach (the first on ties), its intermediate target in `plan`; returns its s.
pub(super) fn rollout_frt<D: Dynamics, const K: usize, B>(
    f: &Frt<'_, D>,
    max_stretch: usize,
    dt: f64,
    warm: Option<&Warm<K>>,
    plan: &mut Plan<D::State, K, B>,
) -> Result<usize, PolicyError> {
    let input = f.dynamics.input_box();
    // Nominal 0 is the warm start; the others hold one input.
    let held = [input.center(), input.lo(), input.hi()];
    let time_to_go = |p, cutoff| f.dynamics.time_to_go(p, f.goal, f.goal_radius, cutoff);
    let guide = |stretch: usize| {
        (f.metric == TargetMetric::TimeToGo).then_some(Guide {
            radius: f.goal_radius,
            first_ranked: if stretch == 1 { 1 } else { f.k / 2 + 1 },
            sets_hold: stretch == 1,
            time_to_go: &time_to_go,
        })
    };
    let run = |stretch: usize, nominal: usize, plan: &mut Plan<D::State, K, B>| {
        let mut inputs = [0.0; K];
        for (t, u) in inputs[..f.k].iter_mut().enumerate() {
            *u = match (nominal, warm) {
                (0, Some(w)) => w.at(t, stretch),
                _ => held[nominal.saturating_sub(1)],
            };
        }
        plan.rollout
            .target(
                f.dynamics,
                (f.x, dt * stretch as f64),
                &inputs[..f.k],
                f.goal,
                (f.target_set == TargetSet::Last, f.hold, guide(stretch)),
                &mut plan.it,
            )
            .map_err(PolicyError::Rollout)
    };
    let first = if warm.is_some() { 0 } else { 1 };
    let mut best: Option<RolloutChoice> = None;
    let mut last = None;
    let mut stretch = 1;
    while stretch <= max_stretch {
        let mut any = false;
        for nominal in first..=held.len() {
            // What `plan` holds now (a failed tube leaves it part-written).
            last = Some((stretch, nominal));
            let a = match run(stretch, nominal, plan) {
                Ok(a) => a,
                Err(PolicyError::Rollout(RolloutError::NonFinite { .. })) => continue,
                Err(e) => return Err(e),
            };
            if a.growth > MAX_STRETCHED_GROWTH && stretch > 1 {
                continue;
            }
            any = true;
            let c = RolloutChoice {
                stretch,
                nominal,
                holds: a.distance <= f.goal_radius,
                arrival: a.step * stretch,
                distance: a.distance,
                arrival_s: a.arrival_s,
            };
            if best.is_none_or(|b| c.better_than(&b)) {
                best = Some(c);
            }
        }
        if !any || best.is_some_and(|b| b.holds) {
            break;
        }
        stretch *= 2;
    }
    let Some(best) = best else {
        return Err(PolicyError::Rollout(RolloutError::NonFinite {
            what: "every rollout tube",
        }));
    };
    if last != Some((best.stretch, best.nominal)) {
        run(best.stretch, best.nominal, plan)?;
    }
    plan.arrival_s = best.arrival_s;
    Ok(best.stretch)
}
