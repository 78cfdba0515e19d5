//! Lines 2-10 of Algorithm 1: a replan into a [`Plan`] (the local model, the forward tube and
//! its intermediate target, the BRT's box and the BRT), and the [`Planner`] that makes plans
//! off the control path.

#[cfg(doc)]
use super::ZonoReach;
use super::tube::{Frt, Warm, input_after_plan, rollout_frt, stretched_frt};
use super::{Approach, FrtModel, LocalModel, PolicyError, ZonoReachSettings};
use crate::brt::{Brt, BrtRequest};
use crate::discretize::{DiscreteModel, discretize};
use crate::disturbance::{DISTURBANCE_GENERATORS, DisturbanceTube};
use crate::frt::{ForwardTube, IntermediateTarget};
#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;
use crate::rollout::RolloutTube;
use crate::target::TargetPath;
use crate::{Dynamics, InputBox, LinearModel, Vector};
use core::f64::consts::TAU;

/// What a replan (lines 2-10 of Algorithm 1) produces: the FRT, the intermediate target, the
/// BRT around it and its box, with the step of the state it was made from. The policy controls
/// from one plan while another may be made (by a [`Planner`], on another thread) into a second
/// `Plan` allocated at start-up; [`ZonoReach::adopt`] swaps them.
#[derive(Debug)]
pub struct Plan<V: Vector, const K: usize, B> {
    pub(super) tube: ForwardTube<V, K>,
    /// The rollout tube's buffers (`plan.frt_model = "rollout"`; unused otherwise).
    pub(super) rollout: RolloutTube<V, K>,
    /// The robust variant's disturbance tube (unused otherwise).
    pub(super) disturbance: DisturbanceTube<V, K, DISTURBANCE_GENERATORS>,
    pub(super) it: IntermediateTarget<V, K>,
    pub(super) brt: B,
    pub(super) x_int: V,
    pub(super) box_lo: V,
    pub(super) box_hi: V,
    pub(super) from_step: u64,
    pub(super) id: u64,
    pub(super) valid: bool,
    /// The identified model the plan was made with (`None`: the Jacobian model).
    pub(super) local: Option<LocalModel<V>>,
    /// The stretch of the tube's step (plant periods per FRT step; `plan.frt_stretch`).
    pub(super) stretch: usize,
    /// Whether the goal was in the FRT (Algorithm 1, line 5).
    pub(super) goal_in_frt: bool,
    /// The intermediate target's estimated arrival time (s) with the `time-to-go` metric;
    /// infinite without it.
    pub(super) arrival_s: f64,
}

impl<V: Vector, const K: usize, B> Plan<V, K, B> {
    /// An empty plan over the BRT backend `brt` (made, with its buffers, by the caller).
    pub fn new(brt: B) -> Self {
        Self {
            tube: ForwardTube::new(),
            rollout: RolloutTube::new(),
            disturbance: DisturbanceTube::new(),
            it: IntermediateTarget::new(),
            brt,
            x_int: V::ZERO,
            box_lo: V::ZERO,
            box_hi: V::ZERO,
            from_step: 0,
            id: 0,
            valid: false,
            local: None,
            stretch: 1,
            goal_in_frt: false,
            arrival_s: f64::INFINITY,
        }
    }

    /// Plant periods per step of the plan's tube and BRT (1 but with `plan.frt_stretch`).
    #[must_use]
    pub fn stretch(&self) -> usize {
        self.stretch
    }

    /// The identified model the plan was made with (`None` with the Jacobian model).
    #[must_use]
    pub fn local_model(&self) -> Option<&LocalModel<V>> {
        self.local.as_ref()
    }

    /// The forward tube (empty with `plan.frt_model = "rollout"`, whose sets are not stored).
    #[must_use]
    pub fn tube(&self) -> &ForwardTube<V, K> {
        &self.tube
    }

    /// The robust variant's disturbance tube D_1..D_k (empty when not robust): the robust FRT
    /// is FRS_j (+) D_j.
    #[must_use]
    pub fn disturbance(&self) -> &DisturbanceTube<V, K, DISTURBANCE_GENERATORS> {
        &self.disturbance
    }

    /// The BRT backend (its last solve).
    #[must_use]
    pub fn brt(&self) -> &B {
        &self.brt
    }

    /// The intermediate target x_int.
    #[must_use]
    pub fn x_int(&self) -> V {
        self.x_int
    }

    /// The BRT box.
    #[must_use]
    pub fn brt_box(&self) -> (V, V) {
        (self.box_lo, self.box_hi)
    }

    /// The step of the state the plan was made from.
    #[must_use]
    pub fn from_step(&self) -> u64 {
        self.from_step
    }

    /// The plan's id (given by whoever made it).
    #[must_use]
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Whether the plan was made completely (a failed replan leaves it invalid).
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.valid
    }
}

/// Makes plans (lines 2-10 of Algorithm 1) for a policy, without its control state: what a
/// planning thread owns. Its settings, model and goal are the policy's
/// ([`ZonoReach::planner`]).
#[derive(Debug, Clone)]
pub struct Planner<D: Dynamics, const K: usize> {
    pub(super) dynamics: D,
    pub(super) settings: ZonoReachSettings,
    pub(super) dt: f64,
    pub(super) goal_center: D::State,
    pub(super) goal_radius: f64,
    pub(super) path: Option<TargetPath<D::State>>,
}

impl<D: Dynamics, const K: usize> Planner<D, K> {
    /// Lines 2-10 from state `x` (step `from_step`) and the last command `u_prev`, into `plan`
    /// (which gets `id`). Never allocates.
    ///
    /// # Errors
    /// The replan's failure; `plan` is then invalid.
    pub fn plan<B: Brt<D::State>>(
        &self,
        plan: &mut Plan<D::State, K, B>,
        x: D::State,
        u_prev: f64,
        from_step: u64,
        id: u64,
    ) -> Result<(), PolicyError> {
        if !x.is_finite() {
            return Err(PolicyError::NonFiniteState);
        }
        replan(
            &self.dynamics,
            &self.settings,
            self.dt,
            Goal {
                center: self.goal_center,
                radius: self.goal_radius,
                path: self.path,
                t: from_step as f64 * self.dt,
            },
            plan,
            (x, u_prev, from_step),
            None,
        )?;
        plan.from_step = from_step;
        plan.id = id;
        Ok(())
    }
}

/// The goal's centre with its angle components moved by whole turns next to `x`, so that
/// distances are measured the short way round.
pub(super) fn local_goal<D: Dynamics>(
    dynamics: &D,
    goal_center: D::State,
    x: D::State,
) -> D::State {
    let mut c = goal_center;
    for &i in dynamics.angle_axes() {
        c[i] += TAU * ((x[i] - c[i]) / TAU).round();
    }
    c
}

/// The robust variant's disturbance against the input: on the one state component the input
/// drives (B = b e_i), the box's half-width in input units must be below the input box's, or
/// the disturbance can cancel any command.
fn check_disturbance<V: Vector>(
    lin: &crate::LinearModel<V>,
    input: crate::InputBox,
    lo: V,
    hi: V,
) -> Result<(), PolicyError> {
    // An identified B is never exactly sparse (its first fits are off by up to a percent):
    // entries below 1 % of its largest count as 0 (a Jacobian B's zeros are exact, so its
    // check is unchanged).
    let largest = (0..V::DIM).fold(0.0_f64, |m, i| m.max(lin.b[i].abs()));
    let driven: heapless::Vec<usize, 4> = (0..V::DIM)
        .filter(|&i| lin.b[i].abs() > 1e-2 * largest)
        .collect();
    if let &[i] = driven.as_slice() {
        let w = 0.5 * (hi[i] - lo[i]) / lin.b[i].abs();
        if w >= input.radius() {
            return Err(PolicyError::DisturbanceExceedsInput {
                axis: i,
                disturbance: w,
                input: input.radius(),
            });
        }
    }
    Ok(())
}

/// The goal of a replan: the static ball (`center`, `radius`), or the moving ball of `path`
/// seen from time `t` (s), the time of the state the plan is made from.
#[derive(Debug, Clone, Copy)]
pub(super) struct Goal<V> {
    pub(super) center: V,
    pub(super) radius: f64,
    pub(super) path: Option<TargetPath<V>>,
    pub(super) t: f64,
}

/// Lines 2–10 of Algorithm 1 into `plan`.
pub(super) fn replan<D: Dynamics, const K: usize, B: Brt<D::State>>(
    dynamics: &D,
    s: &ZonoReachSettings,
    dt: f64,
    Goal {
        center: goal_center,
        radius: goal_radius,
        path,
        t: t_plan,
    }: Goal<D::State>,
    plan: &mut Plan<D::State, K, B>,
    (x, u_prev, from_step): (D::State, f64, u64),
    local: Option<&LocalModel<D::State>>,
) -> Result<(), PolicyError> {
    // The plan this buffer held: the rollout tube's warm start.
    let warm = (plan.valid && plan.from_step <= from_step)
        .then(|| {
            let after = input_after_plan(s.plan.target_metric, dynamics.input_box());
            Warm::of(plan, from_step, after)
        })
        .flatten();
    plan.valid = false;
    plan.local = local.copied();
    plan.arrival_s = f64::INFINITY;
    let input = dynamics.input_box();
    // Lines 2-3: local model at the current state and input, exact ZOH; or the identified
    // model, discrete as identified and its continuous counterpart.
    let (lin, model) = match local {
        Some(l) => (l.continuous, l.discrete),
        None => {
            let lin = dynamics.linearize(x, u_prev).map_err(PolicyError::Model)?;
            (lin, discretize(&lin, dt).map_err(PolicyError::Discretize)?)
        }
    };
    // Lines 4-9: FRT and the intermediate target.
    let goal = local_goal(dynamics, goal_center, x);
    let disturbance = s.disturbance::<D::State>();
    plan.stretch = 1;
    if let Some((w_lo, w_hi)) = disturbance {
        robust_frt(
            plan,
            s.k,
            (&lin, &model, dt),
            (x, input),
            (goal, goal_radius),
            (w_lo, w_hi),
        )?;
    } else {
        let frt = Frt {
            dynamics,
            k: s.k,
            target_set: s.plan.target_set,
            metric: s.plan.target_metric,
            x,
            goal,
            goal_radius,
            hold: (s.plan.approach == Approach::PlanOnly).then_some(goal_radius),
            path,
            t_plan,
        };
        plan.stretch = match s.plan.frt_model {
            FrtModel::Local => stretched_frt(&frt, s.plan.frt_stretch, &lin, (&model, dt), plan)?,
            FrtModel::Rollout => rollout_frt(&frt, s.plan.frt_stretch, dt, warm.as_ref(), plan)?,
        };
    }
    // The plan's step: the plant's period, stretched with `plan.frt_stretch` (the BRT is solved at
    // the tube's step).
    let dt = dt * plan.stretch as f64;
    let (x_int, radius) = brt_target(
        plan,
        s,
        (goal, goal_radius),
        path.is_some(),
        disturbance.is_some(),
    );
    plan.x_int = x_int;
    // Line 10: BRT around x_int with the model linearised at x_int, on a box holding the
    // whole FRT, the current state and the intermediate target ball, plus a margin.
    let (lo, hi) = brt_box(plan, s, x, (x_int, radius), disturbance.is_some());
    plan.box_lo = lo;
    plan.box_hi = hi;
    if s.plan.approach == Approach::PlanOnly {
        // The plan steers all the way: no BRT.
        plan.valid = true;
        return Ok(());
    }
    // An identified model is local to the data around x: it is the BRT's model too (there is
    // no model at x_int to linearise).
    let brt_model = match local {
        Some(l) => l.continuous,
        None => dynamics
            .linearize(x_int, u_prev)
            .map_err(PolicyError::Model)?,
    };
    plan.brt.prepare(&BrtRequest {
        settings: s,
        dt,
        model: brt_model,
        discrete: local.map(|l| l.discrete),
        input,
        center: x_int,
        radius,
        lo,
        hi,
        state: x,
        disturbance,
    })?;
    plan.valid = true;
    Ok(())
}

/// Lines 4-9 of [`replan`] for the robust variant: the tube of `model` (the discretisation of
/// `lin` with period `dt`) from `x` over `k` steps, the disturbance box (`w_lo`, `w_hi`)'s
/// reachable set along it, and the robust intermediate target towards `goal`.
fn robust_frt<V: Vector, const K: usize, B>(
    plan: &mut Plan<V, K, B>,
    k: usize,
    (lin, model, dt): (&LinearModel<V>, &DiscreteModel<V>, f64),
    (x, input): (V, InputBox),
    (goal, goal_radius): (V, f64),
    (w_lo, w_hi): (V, V),
) -> Result<(), PolicyError> {
    // The robust variant: the disturbance's reachable set along the tube (the robust FRT
    // is FRS_j (+) D_j), and the robust intermediate target. Checked at every replan, as
    // the model is linearised anew (on the pendulum a run can stop mid-way).
    plan.tube
        .compute(model, x, input, k)
        .map_err(PolicyError::Frt)?;
    check_disturbance(lin, input, w_lo, w_hi)?;
    plan.disturbance
        .compute(lin, dt, w_lo, w_hi, k)
        .map_err(PolicyError::Frt)?;
    let spread = plan.disturbance.min_radius();
    if spread >= goal_radius {
        return Err(PolicyError::RobustGoalEmpty {
            goal_radius,
            disturbance_radius: spread,
        });
    }
    plan.tube
        .robust_intermediate_target(goal, &plan.disturbance, &mut plan.it)
        .map_err(PolicyError::Frt)?;
    Ok(())
}

/// Lines 5-8 of [`replan`], once the tube and its intermediate target are in `plan`: whether
/// the goal (`goal`, `goal_radius`) is in the FRT (kept in `plan`), and the BRT's target ball
/// (x_int, radius). `moving`: the goal has a path; `robust`: the robust variant.
fn brt_target<V: Vector, const K: usize, B: Brt<V>>(
    plan: &mut Plan<V, K, B>,
    s: &ZonoReachSettings,
    (goal, goal_radius): (V, f64),
    moving: bool,
    robust: bool,
) -> (V, f64) {
    // Line 5: the target (a ball) is in the FRT when the FRT comes within its radius; then
    // line 6 sets x_int to the target and the BRT's target is the goal ball itself, so the
    // control is time-optimal to the goal set rather than to its centre. Otherwise x_int is
    // the closest point (line 8) with a ball of `brt.intermediate_radius` around it (grid
    // backend) or of `brt.exact_intermediate_radius` (exact backend).
    // The robust variant: the goal is in the FRT when the worst case lands in it.
    let goal_in_frt = if robust {
        plan.it.robust_distance <= goal_radius
    } else {
        plan.it.distance <= goal_radius
    };
    plan.goal_in_frt = goal_in_frt;
    // A moving target met by FRS_j*: the BRT's target is the ball at the intercept point,
    // the target's centre at t + j* dt.
    if goal_in_frt && moving {
        (plan.it.goal, goal_radius)
    } else if goal_in_frt {
        (goal, goal_radius)
    } else {
        (plan.it.point, plan.brt.intermediate_radius(s))
    }
}

/// Line 10's box in [`replan`]: the interval hull of the plan's whole FRT (with `robust`, of
/// FRS_j (+) D_j), the current state `x` and the BRT's target ball (`x_int`, `radius`), grown
/// to `brt.min_box_extent` and by `brt.box_margin` on every side: (lo, hi).
fn brt_box<V: Vector, const K: usize, B>(
    plan: &Plan<V, K, B>,
    s: &ZonoReachSettings,
    x: V,
    (x_int, radius): (V, f64),
    robust: bool,
) -> (V, V) {
    let mut lo = x;
    let mut hi = x;
    let rollout = s.plan.frt_model == FrtModel::Rollout;
    let horizon = if rollout {
        plan.rollout.horizon()
    } else {
        plan.tube.horizon()
    };
    for j in 1..=horizon {
        let hull = if rollout {
            plan.rollout.hull(j)
        } else {
            plan.tube.frs(j).map(|z| z.interval_hull())
        };
        if let Some((mut a, mut b)) = hull {
            if robust {
                // The robust FRT: FRS_j (+) D_j.
                let (da, db) = plan.disturbance.hull(j);
                a += da;
                b += db;
            }
            for i in 0..V::DIM {
                lo[i] = lo[i].min(a[i]);
                hi[i] = hi[i].max(b[i]);
            }
        }
    }
    for i in 0..V::DIM {
        lo[i] = lo[i].min(x_int[i] - radius);
        hi[i] = hi[i].max(x_int[i] + radius);
        let extent = (hi[i] - lo[i]).max(s.brt.min_box_extent);
        let mid = 0.5 * (lo[i] + hi[i]);
        let half = 0.5 * extent * (1.0 + 2.0 * s.brt.box_margin);
        lo[i] = mid - half;
        hi[i] = mid + half;
    }
    (lo, hi)
}
