//! The ZonoReach policy: Algorithm 1 of the paper, one control step at a time.
//!
//! ```text
//! Algorithm 1                                   here
//!  1 while not in the target set                the caller's loop (it checks the target ball)
//!  2   local (A, B, E) at the current state     Dynamics::linearize(x, u_prev)      [replan]
//!  3   discretise                               discretize (eq. 18, exact ZOH)
//!  4   FRT over k steps                         ForwardTube::compute (eq. 17)
//!  5-9 x_int = target if in FRT, else closest   ForwardTube::intermediate_target (eq. 19)
//! 10   BRT around x_int, model at x_int         HjSolver::solve (eqs. 7, 8, 20)
//!                                               or ExactBrt::prepare (grid-free backend)
//! 11   for i = 1..n_c                           `since_replan` counts the n_c steps
//! 12     grad V at the current state            HjSolver::query or ExactBrt::query
//! 13     u* by eq. (21)                         bang_bang, then the chattering filter
//! 14     apply u*, update the state             the caller applies the returned command
//! ```
//!
//! Everything the paper leaves open is a field of [`ZonoReachSettings`] (see its docs for the
//! defaults and why). [`ZonoReach::step`] allocates nothing.
//!
//! # Moving targets
//! With a [`TargetPath`] ([`ZonoReach::with_target_path`]) lines 5-9 compare FRS_j
//! (eq. 17) with the ball around the centre at t + j dt
//! ([`ForwardTube::moving_intermediate_target`], eq. 19 per step); at the first step j* that
//! meets it, line 10's BRT aims at the ball at the intercept point c(t + j* dt); line 1's test
//! is [`ZonoReach::reached_at`], the ball at the state's time. Without one, the arithmetic is
//! the static target's, unchanged.
//!
//! # BRT backends
//! [`BrtBackend::Grid`] is the paper's: the HJ grid solver on a box around x_int (n <= 3).
//! [`BrtBackend::Exact`] solves nothing on a grid: at each step it evaluates V and
//! grad V at the current state only, from the zonotopes of the same linear model (linearised at
//! x_int, discretised with dt, the same target ball, or `brt.exact_intermediate_radius` around an
//! intermediate x_int), as the exact reach
//! value V(x) = min_j dist(x_int, FRS_j(x)) - r of the discretised model ([`crate::exact`]);
//! the `brt.early_stop` setting picks [`crate::exact::HorizonRule::FirstReach`] (the horizon
//! truncated at the first step that reaches, as the grid's early stop) and the horizon is
//! round(`brt.horizon_factor` k) steps. The command is eq. (21) with the same B as the grid's.

mod error;
mod identified;
mod limits;
mod options;
mod plan;
mod sections;
mod settings;
mod tube;
mod validate;

pub use error::PolicyError;
pub use identified::{IdentifyStats, LocalModel};
pub use limits::{
    Limit, MAX_BOX_MARGIN, MAX_BRT_HORIZON_FACTOR, MAX_FRT_STRETCH, MAX_LENGTH, MIN_CFL, Section,
    Setting,
};
pub use options::{
    Approach, BrtBackend, Chattering, ChatteringMode, FrtModel, IdentifyPrior, ModelSource,
    PlanFrom, ReplanSchedule, TargetMetric, TargetSet,
};
pub use plan::{Plan, Planner};
pub use sections::{
    BrtSettings, ChatteringSettings, IdentifySettings, PlanSettings, RobustSettings,
    ScheduleSettings,
};
pub use settings::{DEFAULT_PATIENCE, Entries, ZonoReachSettings};

use crate::brt::Brt;
use crate::discretize::discretize;
use crate::frt::ForwardTube;
use crate::hj::{TubeMembership, bang_bang};
use crate::identify::TransitionWindow;
use crate::target::TargetPath;
use crate::{Dynamics, Vector};
use identified::Identification;
use plan::{Goal, local_goal, replan};
use tube::input_after_plan;
#[cfg(test)]
use tube::{COMMIT_MARGIN_S, RolloutChoice, Warm};

/// How the command of a step was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlSource {
    /// Eq. (21) at a state inside the BRT.
    BrtInTube,
    /// Eq. (21) at a state in the box but outside the tube (V > 0): still the greedy descent.
    BrtNotInTube,
    /// The state left the BRT box: the FRT's admissible input sequence towards x_int
    /// (open loop), or the last command once that sequence is used up.
    FrtPlan,
    /// A baseline's command (time-optimal law, MPC, NMPC; `crate::harness`).
    Baseline,
    /// The identified model's start-up excitation: no model yet (`identify.startup_steps`).
    Excitation,
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo<V> {
    /// The command to apply.
    pub u: f64,
    /// Whether this step replanned (lines 2–10).
    pub replanned: bool,
    /// The current intermediate target.
    pub x_int: V,
    /// V at the current state (NaN when the state is outside the box).
    pub value: f64,
    /// B^T grad V at the current state (NaN outside the box).
    pub switching: f64,
    /// Where the command came from.
    pub source: ControlSource,
    /// The FRS (1..=k) of the last replan that holds x_int.
    pub frs_step: usize,
    /// The FRT's closest approach to the target at the last replan (0 if inside).
    pub frt_distance: f64,
    /// Set when the policy gives up (the progress watch: the FRT moved away for
    /// `unreachable_patience` replans in a row), with the figures that explain it. Not a proof
    /// that the target is out of reach.
    pub unreachable: Option<Unreachable>,
}

/// The progress watch's verdict: the policy gives up (the FRT's closest approach grew for
/// `unreachable_patience` replans in a row). It proves nothing about the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unreachable {
    /// Replans done.
    pub replans: usize,
    /// The FRT's closest approach to the target when the growth started (with the
    /// `time-to-go` metric, the estimated arrival time in s).
    pub first_distance: f64,
    /// Its closest approach now (or the estimated arrival time).
    pub last_distance: f64,
    /// Whether the two figures are estimated arrival times (`plan.target_metric = "time-to-go"`).
    pub by_time_to_go: bool,
}

/// The ZonoReach controller for plant `D`, with FRT capacity `K` steps and the BRT backend `B`
/// ([`crate::hj::HjSolver`], the paper's grid, or [`crate::exact::ExactBrt`]). Create once with
/// [`ZonoReach::new`]; [`ZonoReach::step`] never allocates.
#[derive(Debug)]
pub struct ZonoReach<D: Dynamics, const K: usize, B> {
    dynamics: D,
    settings: ZonoReachSettings,
    /// The sampling period (s).
    dt: f64,
    chattering: Chattering,
    goal_center: D::State,
    goal_radius: f64,
    /// The moving target's path; `None`: the static ball around `goal_center`.
    path: Option<TargetPath<D::State>>,
    /// The plan in force (lines 2-10 of the last replan or the last adopted plan).
    plan: Plan<D::State, K, B>,
    /// Steps since the state the plan in force was made from (inline: modulo n_c).
    since_replan: usize,
    /// Whether a plan was adopted since the last control step.
    adopted: bool,
    steps: u64,
    last_u: f64,
    /// Whether `last_u` is a planned command (eq. 21), which the hysteresis filter may hold;
    /// false before the first control step and after a start-up excitation step.
    last_u_planned: bool,
    replans: usize,
    growth: usize,
    growth_start: f64,
    last_distance: f64,
    /// The identified model's data and state (unused with the Jacobian model).
    identify: Identification<D::State>,
}

impl<D: Dynamics, const K: usize, B: Brt<D::State>> ZonoReach<D, K, B> {
    /// A policy driving `dynamics` to the ball (`goal_center`, `goal_radius`) with the BRT
    /// backend `brt` (made, with its buffers, by the caller).
    ///
    /// # Errors
    /// [`PolicyError::InvalidSetting`] naming the first bad setting (including a `brt.backend`
    /// setting that is not the backend given).
    pub fn new(
        dynamics: D,
        settings: ZonoReachSettings,
        dt: f64,
        goal_center: D::State,
        goal_radius: f64,
        brt: B,
    ) -> Result<Self, PolicyError> {
        let s = &settings;
        let bad = |name, allowed| Err(PolicyError::InvalidSetting { name, allowed });
        if !(dt.is_finite() && dt > 0.0) {
            return bad("dt", "a finite time step > 0");
        }
        s.validate(K, D::State::DIM)?;
        if s.brt.backend != B::BACKEND {
            return bad("brt.backend", "the backend the policy is built with");
        }
        brt.check(s)?;
        if !goal_center.is_finite() {
            return bad("target", "a finite state");
        }
        if !(goal_radius.is_finite() && goal_radius > 0.0) {
            return bad("target_radius", "a finite radius > 0");
        }
        if s.plan.target_metric == TargetMetric::TimeToGo
            && dynamics
                .time_to_go(goal_center, goal_center, goal_radius, f64::INFINITY)
                .is_none()
        {
            return bad(
                "plan.target_metric",
                "\"distance\" for this system (it has no closed-form time to go; the Dubins car \
                 has)",
            );
        }
        Ok(Self {
            dynamics,
            chattering: settings.chattering_filter(),
            settings,
            dt,
            goal_center,
            goal_radius,
            path: None,
            plan: Plan::new(brt),
            since_replan: 0,
            adopted: false,
            steps: 0,
            last_u: 0.0,
            last_u_planned: false,
            replans: 0,
            growth: 0,
            growth_start: f64::INFINITY,
            last_distance: f64::INFINITY,
            identify: Identification {
                observed: TransitionWindow::new(),
                last_x: None,
                fit: None,
                stats: IdentifyStats::default(),
            },
        })
    }

    /// The BRT backend (its last solve, for plots and dumps).
    #[must_use]
    pub fn brt(&self) -> &B {
        &self.plan.brt
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &ZonoReachSettings {
        &self.settings
    }

    /// The forward tube of the last replan (for plots; empty with `plan.frt_model = "rollout"`,
    /// whose sets are not stored).
    #[must_use]
    pub fn tube(&self) -> &ForwardTube<D::State, K> {
        &self.plan.tube
    }

    /// The BRT box of the last replan.
    #[must_use]
    pub fn brt_box(&self) -> (D::State, D::State) {
        self.plan.brt_box()
    }

    /// The plan in force.
    #[must_use]
    pub fn plan(&self) -> &Plan<D::State, K, B> {
        &self.plan
    }

    /// A planner with this policy's model, settings and goal (for a planning thread).
    #[must_use]
    pub fn planner(&self) -> Planner<D, K>
    where
        D: Clone,
    {
        Planner {
            dynamics: self.dynamics.clone(),
            settings: self.settings,
            dt: self.dt,
            goal_center: self.goal_center,
            goal_radius: self.goal_radius,
            path: self.path,
        }
    }

    /// Control steps taken.
    #[must_use]
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The last command (the linearisation input of the next plan).
    #[must_use]
    pub fn last_command(&self) -> f64 {
        self.last_u
    }

    /// Makes the first plan now, from `x` (e.g. the known initial state, at start-up, so the
    /// first control step need not wait for a replan); the next [`ZonoReach::control`] reports
    /// `replanned`. Only before the first control step.
    ///
    /// # Errors
    /// [`PolicyError::NonFiniteState`], [`PolicyError::AlreadyStarted`] after the first step,
    /// or the replan's failure.
    pub fn plan_now(&mut self, x: D::State) -> Result<(), PolicyError> {
        if !x.is_finite() {
            return Err(PolicyError::NonFiniteState);
        }
        if self.steps > 0 {
            return Err(PolicyError::AlreadyStarted);
        }
        if self.settings.model == ModelSource::Identified {
            return Err(PolicyError::InvalidSetting {
                name: "model",
                allowed: "\"jacobian\" for a plan before the first step: an identified model \
                          needs observed transitions",
            });
        }
        self.replan(x, None)?;
        self.adopted = true;
        self.since_replan = 0;
        Ok(())
    }

    /// Puts `plan` in force (swapping: `plan` gets the one it replaces, to be reused) and counts
    /// it as a replan; the next [`ZonoReach::control`] reports `replanned`. The FRT fallback's
    /// input sequence is indexed from the plan's own step.
    pub fn adopt(&mut self, plan: &mut Plan<D::State, K, B>) {
        core::mem::swap(&mut self.plan, plan);
        self.since_replan =
            usize::try_from(self.steps.saturating_sub(self.plan.from_step)).unwrap_or(usize::MAX);
        self.adopted = true;
        self.after_replan();
    }

    /// Whether `x` lies in the goal ball (angles measured the short way round); a moving ball
    /// at the time of the next control step, `steps() * dt` ([`ZonoReach::reached_at`]).
    #[must_use]
    pub fn reached(&self, x: D::State) -> bool {
        self.reached_at(x, self.steps as f64 * self.dt)
    }

    /// Whether `x` lies in the goal ball at time `t` (s): the static ball, or the moving ball
    /// around the path's centre at `t`.
    #[must_use]
    pub fn reached_at(&self, x: D::State, t: f64) -> bool {
        let c = self.goal_center_at(t);
        (x - local_goal(&self.dynamics, c, x)).length() <= self.goal_radius
    }

    /// The target's centre at time `t` (s): the static centre, or the path's.
    #[must_use]
    pub fn goal_center_at(&self, t: f64) -> D::State {
        match &self.path {
            None => self.goal_center,
            Some(p) => p.center_at(t),
        }
    }

    /// Makes the target move on `path` before the first plan: the FRT compares FRS_j
    /// with the ball at `path.center_at(t + j dt)`, the BRT aims at the intercept point, and
    /// [`ZonoReach::reached_at`] tests the ball at the given time. The static centre given to
    /// [`ZonoReach::new`] is then unused.
    ///
    /// # Errors
    /// [`PolicyError::InvalidSetting`] for the robust variant (its intermediate target takes a
    /// static goal), or after the first plan ([`PolicyError::AlreadyStarted`]).
    pub fn with_target_path(mut self, path: TargetPath<D::State>) -> Result<Self, PolicyError> {
        if self.settings.robust.enabled {
            return Err(PolicyError::InvalidSetting {
                name: "robust.enabled",
                allowed: "false with a moving target (target_path): the robust intermediate \
                          target takes a static goal",
            });
        }
        if self.settings.plan.frt_model == FrtModel::Rollout {
            return Err(PolicyError::InvalidSetting {
                name: "plan.frt_model",
                allowed: "\"local\" with a moving target (target_path): the rollout tube \
                          takes a static goal",
            });
        }
        if self.replans > 0 || self.steps > 0 {
            return Err(PolicyError::AlreadyStarted);
        }
        self.path = Some(path);
        Ok(self)
    }

    /// The moving target's path, if any.
    #[must_use]
    pub fn target_path(&self) -> Option<&TargetPath<D::State>> {
        self.path.as_ref()
    }

    /// Replans done so far.
    #[must_use]
    pub fn replans(&self) -> usize {
        self.replans
    }

    /// Lines 2–10 of Algorithm 1 into the plan in force, with the identified model `local`
    /// (`None`: the dynamics' own linearisation).
    fn replan(
        &mut self,
        x: D::State,
        local: Option<&LocalModel<D::State>>,
    ) -> Result<(), PolicyError> {
        replan(
            &self.dynamics,
            &self.settings,
            self.dt,
            Goal {
                center: self.goal_center,
                radius: self.goal_radius,
                path: self.path,
                t: self.steps as f64 * self.dt,
            },
            &mut self.plan,
            (x, self.last_u, self.steps),
            local,
        )?;
        self.plan.from_step = self.steps;
        self.plan.id = self.replans as u64 + 1;
        self.after_replan();
        Ok(())
    }

    /// Bookkeeping after a replan: the count and the progress watch.
    fn after_replan(&mut self) {
        self.replans += 1;
        // Progress watch: the FRT's closest approach to the target, or with the `time-to-go`
        // metric the intermediate target's estimated arrival time.
        let d = if self.plan.arrival_s.is_finite() {
            self.plan.arrival_s
        } else {
            self.plan.it.distance
        };
        if d > self.last_distance + 1e-12 {
            if self.growth == 0 {
                self.growth_start = self.last_distance;
            }
            self.growth += 1;
        } else {
            self.growth = 0;
        }
        self.last_distance = d;
    }

    /// Eq. (21) at `x` from the plan in force, `age` steps after the plan's state, with `u_prev`
    /// the last command: (raw command, V, B^T grad V, source).
    fn raw_command(
        &self,
        x: D::State,
        age: usize,
        u_prev: f64,
    ) -> Result<(f64, f64, f64, ControlSource), PolicyError> {
        let input = self.dynamics.input_box();
        let planned = |u_prev| {
            // The plan's inputs are per tube step, `stretch` periods each.
            self.plan
                .it
                .inputs
                .get(age / self.plan.stretch)
                .copied()
                .unwrap_or_else(|| {
                    input_after_plan(self.settings.plan.target_metric, input).unwrap_or(u_prev)
                })
        };
        let plan_steers = match self.settings.plan.approach {
            Approach::Brt => false,
            Approach::Plan => !self.plan.goal_in_frt,
            Approach::PlanOnly => true,
        };
        if plan_steers {
            return Ok((planned(u_prev), f64::NAN, f64::NAN, ControlSource::FrtPlan));
        }
        Ok(match self.plan.brt.query(x)? {
            // Following the plan, the BRT takes over where it holds the state (V <= 0).
            Some(q)
                if self.settings.plan.approach == Approach::Plan
                    && self.settings.plan.frt_model == FrtModel::Rollout
                    && q.membership == TubeMembership::NotInTube =>
            {
                (planned(u_prev), f64::NAN, f64::NAN, ControlSource::FrtPlan)
            }
            Some(q) => {
                let b = match &self.plan.local {
                    Some(l) => l.continuous.b,
                    None => self.dynamics.jacobians(x, u_prev).1,
                };
                let source = match q.membership {
                    TubeMembership::InTube => ControlSource::BrtInTube,
                    TubeMembership::NotInTube => ControlSource::BrtNotInTube,
                };
                // Eq. (21) with B at the current state (the paper's B^T grad V).
                (bang_bang(b, q.grad, input), q.value, b.dot(q.grad), source)
            }
            None => (planned(u_prev), f64::NAN, f64::NAN, ControlSource::FrtPlan),
        })
    }

    /// Steps since the state of the plan in force (the index of the FRT plan's input the next
    /// [`ZonoReach::control`] falls back on); with [`ZonoReach::last_command`], what
    /// [`ZonoReach::predict`] starts from.
    #[must_use]
    pub fn since_replan(&self) -> usize {
        self.since_replan
    }

    /// The state `steps` steps after `x` as the policy expects it: eq. (16) of the model
    /// linearised at `x` (exact ZOH), driven by the commands the plan in force gives along the
    /// way (eq. 21, no chattering filter); and the last of those commands. `u_prev` and `age`
    /// are [`ZonoReach::last_command`] and [`ZonoReach::since_replan`] as they were before the
    /// control step at `x` (so the prediction can run after that step, off the control path).
    /// What the planner schedule plans from, so that a plan adopted `steps` later starts where
    /// the state is.
    ///
    /// # Errors
    /// [`PolicyError`] from the linearisation, the discretisation or a query.
    pub fn predict(
        &self,
        x: D::State,
        u_prev: f64,
        age: usize,
        steps: usize,
    ) -> Result<(D::State, f64), PolicyError> {
        if !x.is_finite() {
            return Err(PolicyError::NonFiniteState);
        }
        let model = match &self.plan.local {
            Some(l) => l
                .fit
                .recentred(x, self.dynamics.angle_axes())
                .discrete(self.dt),
            None => {
                let lin = self
                    .dynamics
                    .linearize(x, u_prev)
                    .map_err(PolicyError::Model)?;
                discretize(&lin, self.dt).map_err(PolicyError::Discretize)?
            }
        };
        let (mut xp, mut u) = (x, u_prev);
        for i in 0..steps {
            u = self.raw_command(xp, age + i, u)?.0;
            xp = self.dynamics.wrap_state(model.step(xp, u));
        }
        if !xp.is_finite() {
            return Err(PolicyError::NonFiniteState);
        }
        Ok((xp, u))
    }

    /// One control step at state `x`: replans every n_c steps (the first call replans), then
    /// the command of eq. (21) from the BRT's gradient at `x` (Algorithm 1 as written: the
    /// `inline` replan schedule).
    ///
    /// # Errors
    /// [`PolicyError`] if the state is not finite or a replan fails.
    pub fn step(&mut self, x: D::State) -> Result<StepInfo<D::State>, PolicyError> {
        if !x.is_finite() {
            return Err(PolicyError::NonFiniteState);
        }
        if self.settings.model == ModelSource::Identified {
            return self.step_identified(x);
        }
        if self.since_replan == 0 {
            self.replan(x, None)?;
            self.adopted = true;
        }
        let info = self.control(x)?;
        self.since_replan %= self.settings.n_c;
        Ok(info)
    }

    /// Lines 12-13 only: the command of eq. (21) at `x` from the plan in force, without any
    /// replan (a plan comes from [`ZonoReach::adopt`]). `replanned` is set on the first step
    /// after a plan was put in force.
    ///
    /// # Errors
    /// [`PolicyError::NonFiniteState`], [`PolicyError::NoPlan`] before the first plan, or the
    /// backend's query failure.
    pub fn control(&mut self, x: D::State) -> Result<StepInfo<D::State>, PolicyError> {
        if !x.is_finite() {
            return Err(PolicyError::NonFiniteState);
        }
        if !self.plan.valid {
            return Err(PolicyError::NoPlan);
        }
        let replanned = core::mem::take(&mut self.adopted);
        let (raw, value, switching, source) =
            self.raw_command(x, self.since_replan, self.last_u)?;
        let plan = &self.plan;
        let u = match self.chattering {
            Chattering::Off => raw,
            Chattering::LowPass { alpha } => self.last_u + alpha * (raw - self.last_u),
            Chattering::Hysteresis { band } => {
                // Only a planned command is held: the start-up excitation's last symbol is
                // not a decision (it would steer whichever way the sequence ended).
                if self.last_u_planned && switching.is_finite() && switching.abs() < band {
                    self.last_u
                } else {
                    raw
                }
            }
        };
        self.last_u = u;
        self.last_u_planned = true;
        self.steps += 1;
        self.since_replan = self.since_replan.saturating_add(1);
        let unreachable =
            (self.growth >= self.settings.unreachable_patience).then_some(Unreachable {
                replans: self.replans,
                first_distance: self.growth_start,
                last_distance: self.last_distance,
                by_time_to_go: self.settings.plan.target_metric == TargetMetric::TimeToGo,
            });
        Ok(StepInfo {
            u,
            replanned,
            x_int: plan.x_int,
            value,
            switching,
            source,
            frs_step: plan.it.step,
            frt_distance: plan.it.distance,
            unreachable,
        })
    }
}

#[cfg(test)]
mod tests;
