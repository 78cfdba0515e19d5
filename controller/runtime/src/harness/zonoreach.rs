//! ZonoReach (Algorithm 1) as a [`Feedback`]: [`ZonoReachFeedback`], with the inline schedule
//! or the planner schedule.

use super::error::BuildError;
use super::feedback::{Act, ActError, Feedback, FitRow, Telemetry};
use super::planning::{Planning, PlanningMode, RequestAt};
use crate::closed_loop;
use crate::planner::{Deferred, PlanSource, PlannerStartError, PlannerStats, Threaded};
use zonoreach_contract::scenario::{MAX_FRT_STEPS, ScenarioConfig};
use zonoreach_core::brt::Brt;
use zonoreach_core::policy::{IdentifyStats, ModelSource, Plan, PlanFrom, ZonoReach};
use zonoreach_core::{Dynamics, Vector};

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
    /// [`BuildError::Policy`], the policy's construction error; [`BuildError::TargetPath`] for a
    /// target path that does not validate.
    pub fn new(dynamics: D, config: &ScenarioConfig, brt: B) -> Result<Self, BuildError> {
        let goal = D::State::from_fn(|i| config.target[i]);
        let policy = ZonoReach::new(
            dynamics.clone(),
            config.zonoreach,
            config.dt,
            goal,
            config.target_radius,
            brt,
        )?;
        // A moving target: the path the FRT, the BRT target and `reached` follow.
        let policy = match config.target_path::<D::State>()? {
            None => policy,
            Some(path) => policy.with_target_path(path)?,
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
            reference: (config.system.spec().closed_form_min_time
                && config.target_path.is_none()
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
    /// `spare` (a second backend, allocated now), adopted `schedule.plan_delay` steps after each
    /// request.
    ///
    /// # Errors
    /// As [`Self::new`], [`BuildError::FirstPlan`] for the first plan's failure,
    /// [`BuildError::Planner`] if the planning thread does not start.
    pub fn with_planner(
        dynamics: D,
        config: &ScenarioConfig,
        brt: B,
        spare: B,
        mode: PlanningMode,
    ) -> Result<Self, BuildError>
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
    /// As [`Self::new`], [`BuildError::FirstPlan`] for the first plan's failure,
    /// [`BuildError::Planner`] for `source`'s.
    pub fn with_source(
        dynamics: D,
        config: &ScenarioConfig,
        brt: B,
        spare: B,
        source: impl FnOnce(
            zonoreach_core::policy::Planner<D, MAX_FRT_STEPS>,
        ) -> Result<(Box<dyn PlanSource<D, B>>, bool), PlannerStartError>,
    ) -> Result<Self, BuildError> {
        let mut f = Self::new(dynamics, config, brt)?;
        // The first plan, from the scenario's initial state as the plant has it (angles
        // wrapped), at start-up: the first control step then waits for nothing. Without it
        // there is no valid plan, and the run does not start.
        let primed = f.dynamics.wrap_state(D::State::from_fn(|i| config.x0[i]));
        f.policy.plan_now(primed).map_err(BuildError::FirstPlan)?;
        let (source, wait) = source(f.policy.planner())?;
        f.planning = Some(Planning {
            source,
            spare: Some(Box::new(Plan::new(spare))),
            pending: None,
            request: None,
            fault: None,
            wait,
            plan_from: config.zonoreach.schedule.plan_from,
            primed,
            stuck_after: config.zonoreach.k as u64,
            replan_us: Vec::with_capacity(
                (config.time_limit / config.dt).ceil() as usize / config.zonoreach.n_c + 2,
            ),
            ages: [0; 64],
            n_c: config.zonoreach.n_c as u64,
            stats: PlannerStats {
                plan_delay: config.zonoreach.schedule.plan_delay,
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
        // late plan), so that step is controlled by it; with schedule.plan_delay = 1 that is the
        // plan just requested. Lockstep waits for it here.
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
        let (t_min, method) = zonoreach_baselines::closed_form_reference(&c)?;
        // The margin covers the Dubins minimum's search over the ball's boundary (within 2e-3 s
        // of a grid four times finer; the double integrator's is exact).
        (t_min > time_left + PROOF_MARGIN_S).then(|| {
            format!(
                "target unreachable within the time limit: the minimum time from the state at \
                 t = {t:.2} s is {t_min:.3} s, more than the {time_left:.3} s left ({method})"
            )
        })
    }
}

impl<D: Dynamics + Clone, B: Brt<D::State>> Telemetry<D::State> for ZonoReachFeedback<D, B> {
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
    fn step_allocates(&self) -> bool {
        false
    }
    fn identification(&self) -> Option<(IdentifyStats, &[FitRow<D::State>])> {
        (self.policy.settings().model == ModelSource::Identified)
            .then(|| (self.policy.identify_stats(), self.fits.as_slice()))
    }
    fn planner_stats(&self) -> Option<PlannerStats> {
        let p = self.planning.as_ref()?;
        let times = zonoreach_contract::stats::Percentiles::of(&mut p.replan_us.clone());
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
