//! One interface for every policy the harnesses run (`zonoreach simulate`, the controller
//! process of `zonoreach run`, `zonoreach compare`): ZonoReach and the baselines.
//!
//! [`Feedback`] is what a closed loop needs from a policy: is the state in the target, and what
//! to do at this state. [`ZonoReachFeedback`] wraps the ZonoReach policy without changing a bit
//! of what it does; [`BaselineFeedback`] wraps any [`Baseline`]. [`PolicyChoice`] is the
//! `--policy` setting and [`build`] / [`build_with`] make the boxed policy of a scenario from its
//! model (`ScenarioConfig::model`). With the exact BRT backend (`zonoreach.brt = "exact"`) ZonoReach is built without
//! a grid ([`ExactBrt`] as its backend, no grid workspace).

use crate::baseline::{
    Baseline, BaselineError, LinearMpc, MpcSettings, Nmpc, NmpcSettings, SolveStats, SolveStatus,
    TerminalCost, TimeOptimal, TimeOptimalAim,
};
use crate::closed_loop;
use crate::planner::{BoxedPlan, Deferred, Made, PlanSource, PlannerStats, Threaded};
use zonoreach_core::brt::Brt;
use zonoreach_core::exact::ExactBrt;
use zonoreach_core::hj::{HjSolver, Precision, Real};
use zonoreach_core::policy::{
    BrtBackend, ControlSource, IdentifyPrior, IdentifyStats, ModelSource, Plan, PlanFrom,
    PolicyError, ReplanSchedule, ZonoReach,
};
use zonoreach_core::{
    ChainOfIntegrators4, DoubleIntegrator, DubinsCar, Dynamics, Pendulum, Unknown, Vector,
};
use zonoreach_shared::scenario::{MAX_FRT_STEPS, ScenarioConfig, SystemKind};

/// What a policy decided at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Act<V> {
    /// The command for the next period.
    pub u: f64,
    /// The intermediate target in force (the target itself for the baselines).
    pub x_int: V,
    /// V at the state (NaN where the policy has no value function).
    pub value: f64,
    /// Whether the policy replanned (ZonoReach) or re-solved (baselines) at this step.
    pub replanned: bool,
    /// How the command came about.
    pub source: ControlSource,
    /// The run must end after this step's row is logged (the policy gives up).
    pub unreachable: bool,
}

/// Why a policy could not act at a state: small and `Copy`, formatted once, at the end of the
/// run ([`ActError::message`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActError {
    /// ZonoReach failed (linearisation, discretisation, FRT, BRT).
    Policy(PolicyError),
    /// A baseline refused the state.
    Baseline {
        /// The `--policy` name.
        name: &'static str,
        /// Its error.
        error: BaselineError,
    },
    /// A baseline produced a NaN or infinite command.
    NonFiniteCommand {
        /// The `--policy` name.
        name: &'static str,
    },
    /// The planning thread stopped (it panicked): no plan will come.
    PlannerStopped,
    /// A plan is later than the FRT horizon (realtime), or lockstep waited for it longer than
    /// its source's bound (`planner::MAX_WAIT`): the planning thread is stuck.
    PlannerStuck {
        /// Steps late (realtime).
        late_steps: u64,
        /// How long lockstep waited (ms); `None` in realtime.
        waited_ms: Option<u64>,
    },
}

impl ActError {
    /// The run's `error` message for a failure at time `t` (s).
    #[must_use]
    pub fn message(&self, t: f64) -> String {
        match self {
            Self::Policy(e) => closed_loop::policy_error_message(e, t),
            Self::Baseline { name, error } => format!("{name} at t = {t:.2} s: {error}"),
            Self::NonFiniteCommand { name } => {
                format!("{name} produced a non-finite command at t = {t:.2} s")
            }
            Self::PlannerStopped => format!(
                "the planning thread stopped before t = {t:.2} s (it panicked); no plan can \
                 come, the run ends"
            ),
            Self::PlannerStuck {
                waited_ms: None,
                late_steps,
            } => format!(
                "the planning thread is stuck: its plan is {late_steps} steps late at t = \
                 {t:.2} s, later than the FRT horizon (zonoreach.k); the run ends"
            ),
            Self::PlannerStuck {
                waited_ms: Some(waited_ms),
                ..
            } => format!(
                "the planning thread is stuck: lockstep waited {waited_ms} ms for the plan due \
                 at t = {t:.2} s; the run ends"
            ),
        }
    }
}

/// A policy the closed loop can run.
pub trait Feedback<V: Vector> {
    /// The `--policy` name.
    fn name(&self) -> &'static str;
    /// Whether `x` is inside the target ball at time `t` (s) (the loop ends there; a moving
    /// target's ball is where its path is at `t`).
    fn reached(&self, x: V, t: f64) -> bool;
    /// The decision at state `x` and time `t` (s).
    ///
    /// # Errors
    /// An [`ActError`]: the run ends with status `error`.
    fn act(&mut self, x: V, t: f64) -> Result<Act<V>, ActError>;
    /// Why the policy gave up, after [`Act::unreachable`] (allocates; end of run only).
    fn unreachable_message(&self, x: V, t: f64) -> String;
    /// After [`Act::unreachable`] at `x` and time `t`: a proof that the target is out of reach
    /// within the `time_left` seconds, if the scenario has one (allocates; end of run only).
    fn out_of_reach(&self, _x: V, _t: f64, _time_left: f64) -> Option<String> {
        None
    }
    /// Replans (ZonoReach) or re-solves (baselines) so far.
    fn replans(&self) -> usize;
    /// The FRS of the last replan on axes 0 and 1: writes the generators into `gens` and
    /// returns (centre, number of generators); `None` for policies without a tube.
    fn frs_2d(&self, gens: &mut [[f64; 2]]) -> Option<([f64; 2], usize)>;
    /// The solver counters (baselines), for the summary.
    fn solver_stats(&self) -> Option<SolveStats>;
    /// Whether the step may allocate (measured; see the README).
    fn step_allocates(&self) -> bool;
    /// Work for after the command was published, before the next state: off the control
    /// path (ZonoReach's planner schedule adopts and requests plans here). A failure is
    /// returned by the next [`Feedback::act`], or by [`Feedback::take_fault`] if the run ends
    /// first.
    fn after_publish(&mut self) {}
    /// A failure found by [`Feedback::after_publish`] that no act returned yet (the run ended
    /// first: the loop reports it unless the target was reached).
    fn take_fault(&mut self) -> Option<ActError> {
        None
    }
    /// Every re-solve of a baseline: (t, solver status, iterations); empty for ZonoReach.
    fn solves(&self) -> &[(f64, SolveStatus, u32)] {
        &[]
    }
    /// The planner schedule's figures (`replan = "planner"`); `None` otherwise.
    fn planner_stats(&self) -> Option<PlannerStats> {
        None
    }
    /// The identified model's counts and every replan's fit (`zonoreach.model =
    /// "identified"`); `None` otherwise.
    fn identification(&self) -> Option<(IdentifyStats, &[FitRow<V>])> {
        None
    }
}

/// One replan's identified model, as the run logs it (the accuracy figures compare it with the
/// model's Jacobian discretisation at the same state and input, where the model is known).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitRow<V: Vector> {
    /// The replan's state (the fit's centre).
    pub x: V,
    /// The command before the replan (the Jacobian model's linearisation input).
    pub u_prev: f64,
    /// The identified A_d.
    pub ad: V::Matrix,
    /// The identified B_d.
    pub bd: V,
    /// The fit's excitation.
    pub excitation: f64,
    /// Whether it was the replan's own fit (false: the previous one kept).
    pub trusted: bool,
}

/// Where the plans of `replan = "planner"` are made.
#[derive(Debug, Clone, Copy)]
pub enum PlanningMode {
    /// In the calling thread, at the request (simulate, tests): deterministic.
    InProcess,
    /// On a planning thread; `wait`: the adoption step waits for its plan (lockstep).
    Thread {
        /// Wait at the adoption step (lockstep) or adopt when ready (realtime).
        wait: bool,
        /// Reads the calling thread's allocation counters (the controller process's counting
        /// allocator: [`crate::alloc::thread_counts`]); `None` where nothing counts.
        thread_counts: Option<fn() -> (u64, u64)>,
        /// Pinning and priority of the planning thread (`--planner-cpu`,
        /// `--planner-rt-priority`).
        rt: zonoreach_shared::rt::RtOptions,
    },
}

/// The planner schedule of a [`ZonoReachFeedback`].
struct Planning<D: Dynamics, B> {
    source: Box<dyn PlanSource<D, B>>,
    spare: Option<BoxedPlan<D, B>>,
    /// The adoption step of the plan in flight.
    pending: Option<u64>,
    /// The request due after this step's publish.
    request: Option<RequestAt<D::State>>,
    /// A planner fault found after a publish, returned by the next step.
    fault: Option<ActError>,
    wait: bool,
    plan_from: PlanFrom,
    /// The state the first plan was made from at start-up.
    primed: D::State,
    /// A plan later than this many steps (the FRT horizon) means a stuck planner.
    stuck_after: u64,
    /// Replan times of the plans made (µs), room for the whole run allocated at start-up.
    replan_us: Vec<f64>,
    /// Plan ages at the control steps: a histogram (the last bin holds every older age).
    ages: [u64; 64],
    n_c: u64,
    stats: PlannerStats,
}

impl<D: Dynamics, B: Brt<D::State>> Planning<D, B> {
    /// Puts the plan in flight in force before step `step` if it is ready (waits for it if
    /// `wait`); counts it late if `step` is past its adoption step. Whether it was ready.
    fn collect(
        &mut self,
        policy: &mut ZonoReach<D, MAX_FRT_STEPS, B>,
        step: u64,
        wait: bool,
    ) -> bool {
        let Some(at) = self.pending else {
            return false;
        };
        let Some(Made {
            mut plan,
            result,
            us,
            thread_allocations,
        }) = self.source.poll(wait)
        else {
            return false;
        };
        self.pending = None;
        if self.replan_us.len() < self.replan_us.capacity() {
            self.replan_us.push(us);
        }
        if thread_allocations.is_some() {
            self.stats.planner_thread_allocations = thread_allocations;
        }
        if step > at {
            self.stats.plans_late += 1;
            self.stats.late_steps_max = self.stats.late_steps_max.max(step - at);
        }
        match result {
            Ok(()) => {
                policy.adopt(&mut plan);
                self.stats.plans_adopted += 1;
            }
            Err(e) => {
                // The previous plan stays in force.
                self.stats.plans_failed += 1;
                self.stats.failed_by_reason.count(&e);
            }
        }
        self.spare = Some(plan);
        true
    }
}

/// What a plan request starts from: the state of the step it was noted at and the policy's
/// state before that step's control (see [`ZonoReach::predict`]).
#[derive(Debug, Clone, Copy)]
struct RequestAt<V> {
    x: V,
    u_prev: f64,
    age: usize,
    step: u64,
}

/// The grid backend with its arrays on the heap (allocated once, at construction), in the real
/// type `T` (f64 by default, or f32).
pub type GridBrt<V, T = f64> = HjSolver<V, Box<[T]>, T>;

/// The f64 grid backend for `nodes` per axis on every axis of `V`.
///
/// # Errors
/// [`PolicyError::GridDimension`] for a state of more than 3 dimensions, or the grid's shape
/// error ([`PolicyError::Brt`]).
pub fn grid_brt<V: Vector>(nodes: usize) -> Result<GridBrt<V>, PolicyError> {
    grid_brt_in::<V, f64>(nodes)
}

/// [`grid_brt`] in the real type `T`.
///
/// # Errors
/// As [`grid_brt`].
pub fn grid_brt_in<V: Vector, T: Real>(nodes: usize) -> Result<GridBrt<V, T>, PolicyError> {
    if V::DIM > 3 {
        return Err(PolicyError::GridDimension { dim: V::DIM });
    }
    let shape = [nodes, nodes, if V::DIM == 3 { nodes } else { 1 }];
    HjSolver::with_buffers(shape, |len| vec![T::ZERO; len].into_boxed_slice())
        .map_err(PolicyError::Brt)
}

/// How far the closed-form minimum time must exceed the time left for a proof of `unreachable`.
const PROOF_MARGIN_S: f64 = 0.01;

/// ZonoReach (Algorithm 1) as a [`Feedback`], with the BRT backend `B`: the inline schedule, or
/// the planner schedule (`crate::planner`).
pub struct ZonoReachFeedback<D: Dynamics, B> {
    policy: ZonoReach<D, MAX_FRT_STEPS, B>,
    dynamics: D,
    last_frs_step: usize,
    last_unreachable: Option<zonoreach_core::policy::Unreachable>,
    planning: Option<Planning<D, B>>,
    /// Every replan's identified model (capacity for the run's replans, reserved at start-up;
    /// empty with the Jacobian model).
    fits: Vec<FitRow<D::State>>,
    /// The last state's time and the period (the identified model skips a gap).
    last_t: Option<f64>,
    dt: f64,
    /// The scenario, where it has a closed-form minimum time ([`out_of_reach`]'s proof).
    ///
    /// [`out_of_reach`]: Feedback::out_of_reach
    reference: Option<Box<ScenarioConfig>>,
}

impl<D: Dynamics + Clone, B: Brt<D::State>> ZonoReachFeedback<D, B> {
    /// The policy of `config` for `dynamics` with the backend `brt`.
    ///
    /// # Errors
    /// The policy's construction error, as text.
    pub fn new(dynamics: D, config: &ScenarioConfig, brt: B) -> Result<Self, String> {
        let goal = D::State::from_fn(|i| config.target[i]);
        let policy = ZonoReach::new(
            dynamics.clone(),
            config.zonoreach,
            config.dt,
            goal,
            config.target_radius,
            brt,
        )
        .map_err(|e| e.to_string())?;
        // A moving target (issue 19): the path the FRT, the BRT target and `reached` follow.
        let policy = match config
            .target_path::<D::State>()
            .map_err(|e| e.to_string())?
        {
            None => policy,
            Some(path) => policy.with_target_path(path).map_err(|e| e.to_string())?,
        };
        let identified = config.zonoreach.model == ModelSource::Identified;
        Ok(Self {
            policy,
            dynamics,
            last_frs_step: 0,
            last_unreachable: None,
            planning: None,
            last_t: None,
            dt: config.dt,
            // A proof needs the closed form (double integrator, Dubins car) of the plant as
            // modelled: a static target and a nominal plant (no disturbance, noise or mismatch).
            reference: (matches!(
                config.system,
                SystemKind::DoubleIntegrator | SystemKind::Dubins
            ) && config.target_path.is_none()
                && config.plant.is_nominal())
            .then(|| Box::new(config.clone())),
            fits: Vec::with_capacity(if identified {
                (config.time_limit / config.dt).ceil() as usize / config.zonoreach.n_c + 2
            } else {
                0
            }),
        })
    }

    /// The policy with the planner schedule: plans are made by `mode` into a second plan over
    /// `spare` (a second backend, allocated now), adopted `plan_delay` steps after each request.
    ///
    /// # Errors
    /// The policy's construction error or the planning thread's start, as text.
    pub fn with_planner(
        dynamics: D,
        config: &ScenarioConfig,
        brt: B,
        spare: B,
        mode: PlanningMode,
    ) -> Result<Self, String>
    where
        D: Send + 'static,
        D::State: Send,
        B: Send + 'static,
    {
        Self::with_source(dynamics, config, brt, spare, |planner| match mode {
            PlanningMode::InProcess => Ok((Box::new(Deferred::new(planner)), true)),
            PlanningMode::Thread {
                wait,
                thread_counts,
                rt,
            } => {
                let setup = move || {
                    // Checked before start-up; a refusal by the system is a warning.
                    if let Err(e) = rt.apply_to_thread() {
                        eprintln!("controller: planning thread: {e}");
                    }
                };
                Ok((
                    Box::new(Threaded::start(planner, setup, thread_counts)?),
                    wait,
                ))
            }
        })
    }

    /// The planner schedule over any [`PlanSource`]: `source` gets the policy's planner and
    /// returns the source and whether the control side waits for each plan at its adoption
    /// step (the tests use sources that stall or fail).
    ///
    /// # Errors
    /// The policy's construction error, the first plan's failure or `source`'s, as text.
    pub fn with_source(
        dynamics: D,
        config: &ScenarioConfig,
        brt: B,
        spare: B,
        source: impl FnOnce(
            zonoreach_core::policy::Planner<D, MAX_FRT_STEPS>,
        ) -> Result<(Box<dyn PlanSource<D, B>>, bool), String>,
    ) -> Result<Self, String> {
        let mut f = Self::new(dynamics, config, brt)?;
        // The first plan, from the scenario's initial state as the plant has it (angles
        // wrapped), at start-up: the first control step then waits for nothing. Without it
        // there is no valid plan, and the run does not start.
        let primed = f.dynamics.wrap_state(D::State::from_fn(|i| config.x0[i]));
        f.policy
            .plan_now(primed)
            .map_err(|e| format!("the first plan (from x0, at start-up) failed: {e}"))?;
        let (source, wait) = source(f.policy.planner())?;
        f.planning = Some(Planning {
            source,
            spare: Some(Box::new(Plan::new(spare))),
            pending: None,
            request: None,
            fault: None,
            wait,
            plan_from: config.zonoreach.plan_from,
            primed,
            stuck_after: config.zonoreach.k as u64,
            replan_us: Vec::with_capacity(
                (config.time_limit / config.dt).ceil() as usize / config.zonoreach.n_c + 2,
            ),
            ages: [0; 64],
            n_c: config.zonoreach.n_c as u64,
            stats: PlannerStats {
                plan_delay: config.zonoreach.plan_delay,
                ..PlannerStats::default()
            },
        });
        Ok(f)
    }
}

impl<D: Dynamics + Clone, B: Brt<D::State>> Feedback<D::State> for ZonoReachFeedback<D, B> {
    fn name(&self) -> &'static str {
        "zonoreach"
    }
    fn reached(&self, x: D::State, t: f64) -> bool {
        self.policy.reached_at(x, t)
    }
    fn act(&mut self, x: D::State, t: f64) -> Result<Act<D::State>, ActError> {
        let k = self.policy.steps();
        let u_prev = self.policy.last_command();
        // A state after a gap (realtime: states lost) is not one period from the last one:
        // the identified model must not take the pair as a transition.
        if self
            .last_t
            .is_some_and(|last| (t - last - self.dt).abs() > 0.5 * self.dt)
        {
            self.policy.forget_transition();
        }
        self.last_t = Some(t);
        let info = match &mut self.planning {
            // The first plan, and the inline schedule: Algorithm 1 as written.
            None => self.policy.step(x),
            Some(p) => {
                // A fault of the planner found after the last publish ends the run here, with
                // the safe command.
                if let Some(e) = p.fault.take() {
                    return Err(e);
                }
                if k == 0 && x != p.primed {
                    // The plant did not start at the scenario's x0: the first plan, again, from
                    // the state it did start at (before the first control step).
                    self.policy.plan_now(x).map_err(ActError::Policy)?;
                }
                // Plans are adopted and requested after the publish (`after_publish`). A plan
                // that was not ready there (realtime) may have come since: a poll that never
                // waits, so the plan's whole delay is its time to be made.
                if p.pending.is_some_and(|at| at <= k) {
                    p.collect(&mut self.policy, k, false);
                }
                // The note of what the request at this step starts from (the policy's state
                // before this control step).
                if p.pending.is_none() && k % p.n_c == 0 && p.spare.is_some() {
                    p.request = Some(RequestAt {
                        x,
                        u_prev: self.policy.last_command(),
                        age: self.policy.since_replan(),
                        step: k,
                    });
                }
                let age = k.saturating_sub(self.policy.plan().from_step());
                p.ages[(age as usize).min(p.ages.len() - 1)] += 1;
                self.policy.control(x)
            }
        }
        .map_err(ActError::Policy)?;
        if info.replanned {
            self.last_frs_step = info.frs_step;
            if let Some(l) = self.policy.plan().local_model()
                && self.fits.len() < self.fits.capacity()
            {
                self.fits.push(FitRow {
                    x: l.fit.x_ref,
                    u_prev,
                    ad: l.discrete.ad,
                    bd: l.discrete.bd,
                    excitation: l.fit.excitation,
                    trusted: l.trusted,
                });
            }
        }
        self.last_unreachable = info.unreachable;
        Ok(Act {
            u: info.u,
            x_int: info.x_int,
            value: info.value,
            replanned: info.replanned,
            source: info.source,
            unreachable: info.unreachable.is_some(),
        })
    }
    fn take_fault(&mut self) -> Option<ActError> {
        self.planning.as_mut().and_then(|p| p.fault.take())
    }
    fn after_publish(&mut self) {
        let next = self.policy.steps();
        let Some(p) = &mut self.planning else {
            return;
        };
        // The request noted at the step just published: from the state predicted for its
        // adoption step (or that step's state), made into the spare plan.
        if let Some(r) = p.request.take()
            && let Some(plan) = p.spare.take()
        {
            let delay = p.stats.plan_delay;
            let from = match p.plan_from {
                PlanFrom::Newest => Ok((r.x, r.u_prev, r.step)),
                PlanFrom::Predicted => self
                    .policy
                    .predict(r.x, r.u_prev, r.age, delay)
                    .map(|(xp, up)| (xp, up, r.step + delay as u64)),
            };
            match from {
                Ok((from, u_prev, from_step)) => {
                    p.stats.plans_requested += 1;
                    let id = p.stats.plans_requested + 1;
                    p.source.request(plan, from, u_prev, from_step, id);
                    p.pending = Some(r.step + delay as u64);
                }
                Err(e) => {
                    p.spare = Some(plan);
                    p.fault = Some(ActError::Policy(e));
                }
            }
        }
        // Then adopt the plan in flight if the step about to come is its step (or later: a
        // late plan), so that step is controlled by it; with plan_delay = 1 that is the plan
        // just requested. Lockstep waits for it here.
        if let Some(at) = p.pending
            && next >= at
            && !p.collect(&mut self.policy, next, p.wait)
        {
            if p.source.failed() {
                p.fault = Some(ActError::PlannerStopped);
            } else if p.wait || next - at > p.stuck_after {
                // Lockstep's bounded wait ran out, or the plan is later than the FRT horizon:
                // the planner is stuck.
                p.fault = Some(ActError::PlannerStuck {
                    late_steps: next - at,
                    waited_ms: p.wait.then(|| p.source.max_wait().as_millis() as u64),
                });
            }
        }
    }
    fn unreachable_message(&self, x: D::State, t: f64) -> String {
        match &self.last_unreachable {
            Some(un) => closed_loop::unreachable_message(
                self.policy.settings().unreachable_patience,
                un,
                t,
                self.dynamics.why_unreachable(x),
            ),
            None => format!("gave up at t = {t:.2} s"),
        }
    }
    fn out_of_reach(&self, x: D::State, t: f64, time_left: f64) -> Option<String> {
        // The scenario's minimum time from x, in closed form (no time limit on it).
        let mut c = ScenarioConfig::clone(self.reference.as_deref()?);
        c.x0 = (0..D::State::DIM).map(|i| x[i]).collect();
        c.time_limit = f64::INFINITY;
        let (t_min, method) = crate::baseline::closed_form_reference(&c)?;
        // The margin covers the Dubins minimum's search over the ball's boundary (within 2e-3 s
        // of a grid four times finer; the double integrator's is exact).
        (t_min > time_left + PROOF_MARGIN_S).then(|| {
            format!(
                "target unreachable within the time limit: the minimum time from the state at \
                 t = {t:.2} s is {t_min:.3} s, more than the {time_left:.3} s left ({method})"
            )
        })
    }
    fn replans(&self) -> usize {
        self.policy.replans()
    }
    fn frs_2d(&self, gens: &mut [[f64; 2]]) -> Option<([f64; 2], usize)> {
        let z = self.policy.tube().frs(self.last_frs_step)?;
        let mut len = 0;
        for (slot, g) in gens.iter_mut().zip(z.generators) {
            *slot = [g[0], g[1]];
            len += 1;
        }
        Some(([z.center[0], z.center[1]], len))
    }
    fn solver_stats(&self) -> Option<SolveStats> {
        None
    }
    fn step_allocates(&self) -> bool {
        false
    }
    fn identification(&self) -> Option<(IdentifyStats, &[FitRow<D::State>])> {
        (self.policy.settings().model == ModelSource::Identified)
            .then(|| (self.policy.identify_stats(), self.fits.as_slice()))
    }
    fn planner_stats(&self) -> Option<PlannerStats> {
        let p = self.planning.as_ref()?;
        let times = zonoreach_shared::stats::Percentiles::of(&mut p.replan_us.clone());
        let total: u64 = p.ages.iter().sum();
        let mut seen = 0;
        let mut age_p50 = 0;
        for (age, n) in p.ages.iter().enumerate() {
            seen += n;
            if 2 * seen >= total {
                age_p50 = age as u64;
                break;
            }
        }
        let age_max = p.ages.iter().rposition(|&n| n > 0).unwrap_or(0) as u64;
        // A plan still overdue when the run ended was late too.
        let mut stats = p.stats;
        if let Some(at) = p.pending
            && self.policy.steps() > at
        {
            stats.plans_late += 1;
            stats.late_steps_max = stats.late_steps_max.max(self.policy.steps() - at);
        }
        Some(PlannerStats {
            replan_us_p50: times.p50,
            replan_us_p99: times.p99,
            replan_us_max: times.max,
            plan_age_p50: age_p50,
            plan_age_max: age_max,
            ..stats
        })
    }
}

/// A [`Baseline`] as a [`Feedback`]: the target ball of the scenario decides the end.
pub struct BaselineFeedback<D: Dynamics, B> {
    baseline: B,
    dynamics: D,
    target: D::State,
    radius: f64,
    name: &'static str,
    allocates: bool,
    /// Solver status and iterations of every re-solve: (t, status, iterations).
    solves: Vec<(f64, SolveStatus, u32)>,
}

impl<D: Dynamics, B: Baseline<State = D::State>> BaselineFeedback<D, B> {
    /// Wraps `baseline` for the scenario `config` (target and radius), under the `--policy`
    /// name `name`; `allocates` says whether its step allocates (measured).
    #[must_use]
    pub fn new(
        baseline: B,
        dynamics: D,
        config: &ScenarioConfig,
        name: &'static str,
        allocates: bool,
    ) -> Self {
        let capacity = (config.time_limit / config.dt).ceil() as usize + 2;
        Self {
            baseline,
            dynamics,
            target: D::State::from_fn(|i| config.target[i]),
            radius: config.target_radius,
            name,
            allocates,
            solves: Vec::with_capacity(capacity),
        }
    }
}

impl<D: Dynamics, B: Baseline<State = D::State>> Feedback<D::State> for BaselineFeedback<D, B> {
    fn name(&self) -> &'static str {
        self.name
    }
    fn reached(&self, x: D::State, _t: f64) -> bool {
        // A static target: the baselines refuse a moving one (`build_with`).
        let mut e = x - self.target;
        for &i in self.dynamics.angle_axes() {
            e[i] = zonoreach_core::wrap_angle(e[i]);
        }
        e.length() <= self.radius
    }
    fn act(&mut self, x: D::State, t: f64) -> Result<Act<D::State>, ActError> {
        let s = self.baseline.step(x).map_err(|error| ActError::Baseline {
            name: self.name,
            error,
        })?;
        if !s.u.is_finite() {
            return Err(ActError::NonFiniteCommand { name: self.name });
        }
        if s.resolved && self.solves.len() < self.solves.capacity() {
            self.solves.push((t, s.status, s.iterations));
        }
        Ok(Act {
            u: s.u,
            x_int: self.target,
            value: f64::NAN,
            replanned: s.resolved,
            source: ControlSource::Baseline,
            unreachable: false,
        })
    }
    fn unreachable_message(&self, _x: D::State, t: f64) -> String {
        format!("{} gave up at t = {t:.2} s", self.name)
    }
    fn replans(&self) -> usize {
        self.baseline.stats().solves as usize
    }
    fn frs_2d(&self, _gens: &mut [[f64; 2]]) -> Option<([f64; 2], usize)> {
        None
    }
    fn solver_stats(&self) -> Option<SolveStats> {
        Some(self.baseline.stats())
    }
    fn step_allocates(&self) -> bool {
        self.allocates
    }
    fn solves(&self) -> &[(f64, SolveStatus, u32)] {
        &self.solves
    }
}

/// The `--policy` setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyChoice {
    /// ZonoReach (Algorithm 1), every scenario. The default.
    ZonoReach,
    /// The minimum-time bang-bang law into the target ball (eq. 23, [27]); double integrator.
    TimeOptimal,
    /// Linear MPC, the paper's setup: k = 50, n_c = 5, Q = I, no control penalty, LQR terminal
    /// cost (reproduces the paper's 2.51 s); double integrator.
    Mpc,
    /// Linear MPC with Q = diag(1, 0.1), LQR terminal cost; double integrator.
    MpcQDiag,
    /// Linear MPC, Q = I, no terminal cost; double integrator.
    MpcNoTerminal,
    /// NMPC with the true model: pendulum horizon 15, Dubins horizon 40 / control horizon 10.
    Nmpc,
    /// NMPC with horizon 100; pendulum.
    Nmpc100,
    /// Linear MPC with the weight sweep's best weights (`zonoreach tune`); double integrator.
    MpcTuned,
    /// NMPC with the weight sweep's best weights (`zonoreach tune`); pendulum and Dubins car.
    NmpcTuned,
}

impl PolicyChoice {
    /// Every choice, in the order `compare` lists them.
    pub const ALL: [Self; 9] = [
        Self::ZonoReach,
        Self::TimeOptimal,
        Self::Mpc,
        Self::MpcQDiag,
        Self::MpcNoTerminal,
        Self::MpcTuned,
        Self::Nmpc,
        Self::Nmpc100,
        Self::NmpcTuned,
    ];

    /// The `--policy` name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::ZonoReach => "zonoreach",
            Self::TimeOptimal => "time-optimal",
            Self::Mpc => "mpc",
            Self::MpcQDiag => "mpc-q-diag",
            Self::MpcNoTerminal => "mpc-no-terminal",
            Self::Nmpc => "nmpc",
            Self::Nmpc100 => "nmpc-100",
            Self::MpcTuned => "mpc-tuned",
            Self::NmpcTuned => "nmpc-tuned",
        }
    }

    /// From a `--policy` name.
    ///
    /// # Errors
    /// A message listing the names.
    pub fn parse(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown policy '{s}'; choose one of {}",
                    Self::ALL.map(Self::name).join(", ")
                )
            })
    }

    /// Whether the policy exists for `system`.
    #[must_use]
    pub fn available(self, system: SystemKind) -> bool {
        match self {
            Self::ZonoReach => true,
            Self::TimeOptimal
            | Self::Mpc
            | Self::MpcQDiag
            | Self::MpcNoTerminal
            | Self::MpcTuned => system == SystemKind::DoubleIntegrator,
            Self::Nmpc | Self::NmpcTuned => matches!(
                system,
                SystemKind::Pendulum | SystemKind::PendulumAsPrinted | SystemKind::Dubins
            ),
            Self::Nmpc100 => matches!(system, SystemKind::Pendulum | SystemKind::PendulumAsPrinted),
        }
    }

    /// The policies of `system`, in order.
    #[must_use]
    pub fn for_system(system: SystemKind) -> Vec<Self> {
        Self::ALL
            .into_iter()
            .filter(|c| c.available(system))
            .collect()
    }

    /// Checks that the policy exists for the scenario.
    ///
    /// # Errors
    /// A message naming the policies that do.
    pub fn check(self, system: SystemKind) -> Result<(), String> {
        if self.available(system) {
            return Ok(());
        }
        Err(format!(
            "policy '{}' is not defined for {}; choose one of {}",
            self.name(),
            system.name(),
            Self::for_system(system)
                .iter()
                .map(|c| c.name())
                .collect::<Vec<_>>()
                .join(", ")
        ))
    }
}

/// A boxed policy for the states of `D`.
pub type BoxedFeedback<D> = Box<dyn Feedback<<D as Dynamics>::State>>;

/// ZonoReach for `dynamics` with the system's grid, or without a grid when the scenario asks for
/// the exact backend.
fn zonoreach<D>(
    dynamics: D,
    config: &ScenarioConfig,
    mode: PlanningMode,
) -> Result<BoxedFeedback<D>, String>
where
    D: Dynamics + Clone + Send + 'static,
    D::State: Send,
{
    if config.zonoreach.model == ModelSource::Identified
        && config.zonoreach.identify_prior == IdentifyPrior::None
    {
        // Identified models with no prior (issue 19): the policy is given only what
        // `Unknown::like` keeps (name, input box, angle components); calling the model's f
        // or Jacobians would panic. Boxed as a feedback on the same state type.
        return zonoreach_inner(Unknown::like(&dynamics), config, mode);
    }
    zonoreach_inner(dynamics, config, mode)
}

/// [`zonoreach`] for the policy's model `dynamics` (the scenario's, or [`Unknown`]).
fn zonoreach_inner<D>(
    dynamics: D,
    config: &ScenarioConfig,
    mode: PlanningMode,
) -> Result<BoxedFeedback<D>, String>
where
    D: Dynamics + Clone + Send + 'static,
    D::State: Send,
{
    fn with<D, B>(
        dynamics: D,
        config: &ScenarioConfig,
        mut make: impl FnMut() -> Result<B, String>,
        mode: PlanningMode,
    ) -> Result<BoxedFeedback<D>, String>
    where
        D: Dynamics + Clone + Send + 'static,
        D::State: Send,
        B: Brt<D::State> + Send + 'static,
    {
        Ok(match config.zonoreach.replan {
            ReplanSchedule::Inline => Box::new(ZonoReachFeedback::new(dynamics, config, make()?)?),
            ReplanSchedule::Planner => Box::new(ZonoReachFeedback::with_planner(
                dynamics,
                config,
                make()?,
                make()?,
                mode,
            )?),
        })
    }
    let nodes = config.system.grid_nodes();
    match (config.zonoreach.brt, config.zonoreach.precision) {
        (BrtBackend::Grid, Precision::F64) => with(
            dynamics,
            config,
            || grid_brt_in::<D::State, f64>(nodes).map_err(|e| e.to_string()),
            mode,
        ),
        (BrtBackend::Grid, Precision::F32) => with(
            dynamics,
            config,
            || grid_brt_in::<D::State, f32>(nodes).map_err(|e| e.to_string()),
            mode,
        ),
        (BrtBackend::Exact, _) => with(
            dynamics,
            config,
            || Ok(ExactBrt::<D::State, MAX_FRT_STEPS>::new()),
            mode,
        ),
    }
}

/// The baselines a system has (its model type decides which exist).
pub trait Baselines: Dynamics + Clone + Send + 'static
where
    Self::State: Send,
{
    /// The baseline `choice` for the scenario `config` (`choice` is not ZonoReach and is
    /// available for the system).
    ///
    /// # Errors
    /// The baseline's construction error, as text.
    fn baseline(
        self,
        config: &ScenarioConfig,
        choice: PolicyChoice,
    ) -> Result<BoxedFeedback<Self>, String>;
}

fn boxed<D: Dynamics + 'static, B: Baseline<State = D::State> + 'static>(
    b: B,
    d: D,
    config: &ScenarioConfig,
    choice: PolicyChoice,
    allocates: bool,
) -> BoxedFeedback<D> {
    Box::new(BaselineFeedback::new(
        b,
        d,
        config,
        choice.name(),
        allocates,
    ))
}

impl Baselines for DoubleIntegrator {
    fn baseline(
        self,
        config: &ScenarioConfig,
        choice: PolicyChoice,
    ) -> Result<BoxedFeedback<Self>, String> {
        let settings = match choice {
            PolicyChoice::TimeOptimal => {
                let b = TimeOptimal::new(config, TimeOptimalAim::TargetBall)
                    .map_err(|e| e.to_string())?;
                return Ok(boxed(b, self, config, choice, false));
            }
            PolicyChoice::MpcQDiag => MpcSettings::paper_q_diag(),
            PolicyChoice::MpcTuned => crate::baseline::tune::tuned_mpc(),
            PolicyChoice::MpcNoTerminal => MpcSettings {
                terminal: TerminalCost::None,
                ..MpcSettings::paper()
            },
            _ => MpcSettings::paper(),
        };
        let b = LinearMpc::new(config, settings).map_err(|e| e.to_string())?;
        Ok(boxed(b, self, config, choice, true))
    }
}

impl Baselines for Pendulum {
    fn baseline(
        self,
        config: &ScenarioConfig,
        choice: PolicyChoice,
    ) -> Result<BoxedFeedback<Self>, String> {
        let settings = match choice {
            PolicyChoice::Nmpc100 => NmpcSettings::pendulum(100),
            PolicyChoice::NmpcTuned => crate::baseline::tune::tuned_pendulum(),
            _ => NmpcSettings::pendulum(15),
        };
        let b = Nmpc::pendulum(config, settings).map_err(|e| e.to_string())?;
        Ok(boxed(b, self, config, choice, true))
    }
}

impl Baselines for DubinsCar {
    fn baseline(
        self,
        config: &ScenarioConfig,
        choice: PolicyChoice,
    ) -> Result<BoxedFeedback<Self>, String> {
        let settings = if choice == PolicyChoice::NmpcTuned {
            crate::baseline::tune::tuned_dubins()
        } else {
            NmpcSettings::dubins()
        };
        let b = Nmpc::dubins(config, settings).map_err(|e| e.to_string())?;
        Ok(boxed(b, self, config, choice, true))
    }
}

impl Baselines for ChainOfIntegrators4 {
    fn baseline(
        self,
        _config: &ScenarioConfig,
        choice: PolicyChoice,
    ) -> Result<BoxedFeedback<Self>, String> {
        Err(format!(
            "policy '{}' has no baseline for the chain of four integrators; this is a bug in \
             the caller",
            choice.name()
        ))
    }
}

/// The policy `choice` for the scenario `config` with its model `dynamics` (from
/// [`ScenarioConfig::model`]); with the `with_model!` macro this is the one way any harness
/// builds a policy.
///
/// # Errors
/// The policy does not exist for the scenario, or its construction failed (bad settings).
pub fn build<D: Baselines>(
    dynamics: D,
    config: &ScenarioConfig,
    choice: PolicyChoice,
) -> Result<BoxedFeedback<D>, String>
where
    D::State: Send,
{
    build_with(dynamics, config, choice, PlanningMode::InProcess)
}

/// [`build`], with the plans of `replan = "planner"` made by `mode`.
///
/// # Errors
/// As [`build`].
pub fn build_with<D: Baselines>(
    dynamics: D,
    config: &ScenarioConfig,
    choice: PolicyChoice,
    mode: PlanningMode,
) -> Result<BoxedFeedback<D>, String>
where
    D::State: Send,
{
    choice.check(config.system)?;
    if config.target_path.is_some() && choice != PolicyChoice::ZonoReach {
        return Err(format!(
            "--policy {}: the baselines aim at a static target; this scenario's target moves \
             ([target_path]), which only ZonoReach follows (use --policy zonoreach, or remove \
             [target_path])",
            choice.name()
        ));
    }
    match choice {
        PolicyChoice::ZonoReach => zonoreach(dynamics, config, mode),
        c => dynamics.baseline(config, c),
    }
}
