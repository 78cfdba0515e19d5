//! The planner schedule of ZonoReach (`schedule.replan = "planner"`): where its plans are made
//! ([`PlanningMode`]) and the control side's state of it.

use super::feedback::ActError;
use crate::planner::{BoxedPlan, Made, PlanSource, PlannerStats};
use zonoreach_contract::scenario::MAX_FRT_STEPS;
use zonoreach_core::Dynamics;
use zonoreach_core::brt::Brt;
use zonoreach_core::policy::{PlanFrom, ZonoReach};

/// Where the plans of `schedule.replan = "planner"` are made.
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
        rt: zonoreach_transport::rt::RtOptions,
    },
}

/// The planner schedule of a [`ZonoReachFeedback`](super::ZonoReachFeedback).
pub(super) struct Planning<D: Dynamics, B> {
    pub(super) source: Box<dyn PlanSource<D, B>>,
    pub(super) spare: Option<BoxedPlan<D, B>>,
    /// The adoption step of the plan in flight.
    pub(super) pending: Option<u64>,
    /// The request due after this step's publish.
    pub(super) request: Option<RequestAt<D::State>>,
    /// A planner fault found after a publish, returned by the next step.
    pub(super) fault: Option<ActError>,
    pub(super) wait: bool,
    pub(super) plan_from: PlanFrom,
    /// The state the first plan was made from at start-up.
    pub(super) primed: D::State,
    /// A plan later than this many steps (the FRT horizon) means a stuck planner.
    pub(super) stuck_after: u64,
    /// Replan times of the plans made (µs), room for the whole run allocated at start-up.
    pub(super) replan_us: Vec<f64>,
    /// Plan ages at the control steps: a histogram (the last bin holds every older age).
    pub(super) ages: [u64; 64],
    pub(super) n_c: u64,
    pub(super) stats: PlannerStats,
}

impl<D: Dynamics, B: Brt<D::State>> Planning<D, B> {
    /// Puts the plan in flight in force before step `step` if it is ready (waits for it if
    /// `wait`); counts it late if `step` is past its adoption step. Whether it was ready.
    pub(super) fn collect(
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
pub(super) struct RequestAt<V> {
    pub(super) x: V,
    pub(super) u_prev: f64,
    pub(super) age: usize,
    pub(super) step: u64,
}
