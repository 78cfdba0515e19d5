//! Plans off the control path (`zonoreach.schedule.replan = "planner"`): a plan (lines 2-10 of
//! Algorithm 1) is requested at step 0 and every n_c steps after, from the state predicted for
//! its adoption step (or the newest state, `schedule.plan_from`), and adopted
//! `schedule.plan_delay` steps later;
//! the control steps in between query the plan in force. The first plan is made at start-up.
//!
//! Where the plan is made is a [`PlanSource`]: [`Deferred`] makes it at once in the calling
//! thread and hands it over at the adoption step (`zonoreach simulate`, the tests), [`Threaded`]
//! makes it on a planning thread started with the policy (the controller process). Both get the
//! same inputs (state, last command, step), run the same code and the control side adopts at
//! the same step, so with waiting at the adoption step (lockstep) the two give the same
//! trajectory bit for bit. Plans travel as boxes between two slots allocated at start-up (the
//! one in force inside the policy, the spare here): adopting swaps their contents, so nothing
//! is allocated after start-up and no half-written plan is ever visible (the planning thread
//! owns the spare until it sends it back).

use core::fmt;
use serde::{Deserialize, Serialize};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TryRecvError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use zonoreach_contract::scenario::MAX_FRT_STEPS;
use zonoreach_core::Dynamics;
use zonoreach_core::brt::Brt;
use zonoreach_core::policy::{Plan, Planner, PolicyError};

/// A plan of the process's FRT capacity, boxed (it moves between threads as a pointer).
pub type BoxedPlan<D, B> = Box<Plan<<D as Dynamics>::State, MAX_FRT_STEPS, B>>;

/// A finished plan.
pub struct Made<D: Dynamics, B> {
    /// The plan (adopted if `result` is `Ok`, else returned to the spare slot).
    pub plan: BoxedPlan<D, B>,
    /// Whether making it succeeded.
    pub result: Result<(), PolicyError>,
    /// How long making it took (µs, wall time on the thread that made it).
    pub us: f64,
    /// Heap allocations on the planning thread since it started, when counted (the process's
    /// global allocator is a counting one).
    pub thread_allocations: Option<u64>,
}

/// Where plans are made.
pub trait PlanSource<D: Dynamics, B> {
    /// Starts making a plan from state `x` (step `step`, last command `u_prev`) into `plan`.
    fn request(&mut self, plan: BoxedPlan<D, B>, x: D::State, u_prev: f64, step: u64, id: u64);
    /// The finished plan: waits for it if `wait` (at most [`MAX_WAIT`]), else `None` while it is
    /// not ready. `None` after a wait means the planner is gone ([`PlanSource::failed`]) or stuck.
    fn poll(&mut self, wait: bool) -> Option<Made<D, B>>;
    /// Whether the planner stopped (its thread ended): no plan will come.
    fn failed(&self) -> bool {
        false
    }
    /// The longest [`PlanSource::poll`] waits.
    fn max_wait(&self) -> Duration {
        MAX_WAIT
    }
}

/// Makes the plan at the request, in the calling thread; hands it over at the adoption step.
pub struct Deferred<D: Dynamics, B> {
    planner: Planner<D, MAX_FRT_STEPS>,
    ready: Option<Made<D, B>>,
}

impl<D: Dynamics, B> Deferred<D, B> {
    /// A source over `planner`.
    #[must_use]
    pub fn new(planner: Planner<D, MAX_FRT_STEPS>) -> Self {
        Self {
            planner,
            ready: None,
        }
    }
}

impl<D: Dynamics, B: Brt<D::State>> PlanSource<D, B> for Deferred<D, B> {
    fn request(&mut self, mut plan: BoxedPlan<D, B>, x: D::State, u_prev: f64, step: u64, id: u64) {
        let t0 = Instant::now();
        let result = self.planner.plan(&mut plan, x, u_prev, step, id);
        self.ready = Some(Made {
            plan,
            result,
            us: t0.elapsed().as_secs_f64() * 1e6,
            thread_allocations: None,
        });
    }
    fn poll(&mut self, _wait: bool) -> Option<Made<D, B>> {
        self.ready.take()
    }
}

/// A request to the planning thread.
struct Request<D: Dynamics, B> {
    plan: BoxedPlan<D, B>,
    x: D::State,
    u_prev: f64,
    step: u64,
    id: u64,
}

/// The control side's poll interval while it waits for a plan (lockstep only).
const POLL: Duration = Duration::from_micros(20);

/// The longest the control side waits for a plan (lockstep) before it calls the planner stuck.
pub const MAX_WAIT: Duration = Duration::from_secs(10);

/// Makes plans on a thread of its own, started here (at start-up) and stopped on drop. The
/// hand-off is two bounded channels of capacity 1 (`std::sync::mpsc::sync_channel`, whose
/// slots are allocated when the channel is made): the control side only ever `try_send`s and
/// `try_recv`s (lock-free, never blocking); in [`PlanSource::poll`] with `wait` (lockstep, where
/// the adoption step waits by design) it polls every 20 µs.
pub struct Threaded<D: Dynamics, B> {
    requests: Option<SyncSender<Request<D, B>>>,
    replies: Receiver<Made<D, B>>,
    thread: Option<JoinHandle<()>>,
    gone: bool,
    max_wait: Duration,
}

/// Why the planning thread could not be started ([`Threaded::start`]).
#[derive(Debug, thiserror::Error)]
pub enum PlannerStartError {
    /// The system refused a new thread (resources, limits); free some, or use the inline
    /// schedule.
    #[error("cannot start the planning thread: {0}")]
    Spawn(#[source] std::io::Error),
    /// The thread ended before it said it was ready (its setup panicked).
    #[error("the planning thread ended at start-up")]
    EndedAtStartUp,
}

impl<D, B> Threaded<D, B>
where
    D: Dynamics + Send + 'static,
    D::State: Send,
    B: Brt<D::State> + Send + 'static,
{
    /// Starts the planning thread over `planner`; `setup` runs on it first (pinning, priority);
    /// `thread_counts` reads the thread's own allocation counters ([`crate::alloc::thread_counts`]
    /// in a process with the counting allocator), or `None`.
    ///
    /// # Errors
    /// [`PlannerStartError`]: the thread could not be started.
    pub fn start(
        planner: Planner<D, MAX_FRT_STEPS>,
        setup: impl FnOnce() + Send + 'static,
        thread_counts: Option<fn() -> (u64, u64)>,
    ) -> Result<Self, PlannerStartError> {
        Self::start_with(
            move |plan, x, u_prev, step, id| planner.plan(plan, x, u_prev, step, id),
            setup,
            thread_counts,
        )
    }

    /// [`Threaded::start`] with any way of making a plan (`make(plan, x, u_prev, step, id)`;
    /// the tests use a planner that stalls or panics).
    ///
    /// # Errors
    /// [`PlannerStartError`]: the thread could not be started.
    pub fn start_with<F>(
        mut make: F,
        setup: impl FnOnce() + Send + 'static,
        thread_counts: Option<fn() -> (u64, u64)>,
    ) -> Result<Self, PlannerStartError>
    where
        F: FnMut(
                &mut Plan<D::State, MAX_FRT_STEPS, B>,
                D::State,
                f64,
                u64,
                u64,
            ) -> Result<(), PolicyError>
            + Send
            + 'static,
    {
        let (requests, inbox) = sync_channel::<Request<D, B>>(1);
        let (outbox, replies) = sync_channel::<Made<D, B>>(1);
        // A thread's first blocking operation on a channel makes the thread's waiting context,
        // and the first wait on a channel grows that channel's list of waiters: one allocation
        // each, kept for the life of the thread and of the channel (measured: without this
        // warm-up the planning thread allocates once, at its first request). So the planning
        // thread waits once here, at start-up, on its request channel, which stays empty until
        // it says it is ready; the control side never blocks on a channel (it polls), so
        // neither thread allocates in the steady state.
        let (ready_tx, ready_rx) = sync_channel::<()>(1);
        let thread = std::thread::Builder::new()
            .name("zonoreach-planner".into())
            .spawn(move || {
                setup();
                if let Err(RecvTimeoutError::Disconnected) =
                    inbox.recv_timeout(Duration::from_millis(1))
                {
                    return;
                }
                let heap = || thread_counts.map(|c| c().0);
                let at_start = heap();
                if ready_tx.try_send(()).is_err() {
                    return;
                }
                while let Ok(mut r) = inbox.recv() {
                    let t0 = Instant::now();
                    let result = make(&mut r.plan, r.x, r.u_prev, r.step, r.id);
                    let us = t0.elapsed().as_secs_f64() * 1e6;
                    let made = Made {
                        plan: r.plan,
                        result,
                        us,
                        thread_allocations: heap().zip(at_start).map(|(a, b)| a - b),
                    };
                    if outbox.send(made).is_err() {
                        break;
                    }
                }
            })
            .map_err(PlannerStartError::Spawn)?;
        loop {
            match ready_rx.try_recv() {
                Ok(()) => break,
                Err(TryRecvError::Empty) => std::thread::sleep(POLL),
                Err(TryRecvError::Disconnected) => {
                    return Err(PlannerStartError::EndedAtStartUp);
                }
            }
        }
        Ok(Self {
            requests: Some(requests),
            replies,
            thread: Some(thread),
            gone: false,
            max_wait: MAX_WAIT,
        })
    }
}

impl<D: Dynamics, B> Threaded<D, B> {
    /// The source with another bound on a lockstep wait than [`MAX_WAIT`].
    #[must_use]
    pub fn with_max_wait(mut self, max_wait: Duration) -> Self {
        self.max_wait = max_wait;
        self
    }
}

impl<D: Dynamics, B> PlanSource<D, B> for Threaded<D, B> {
    fn request(&mut self, plan: BoxedPlan<D, B>, x: D::State, u_prev: f64, step: u64, id: u64) {
        let sent = self.requests.as_ref().is_some_and(|tx| {
            tx.try_send(Request {
                plan,
                x,
                u_prev,
                step,
                id,
            })
            .is_ok()
        });
        if !sent {
            self.gone = true;
        }
    }
    fn poll(&mut self, wait: bool) -> Option<Made<D, B>> {
        let deadline = wait.then(|| Instant::now() + self.max_wait);
        loop {
            match self.replies.try_recv() {
                Ok(m) => return Some(m),
                Err(TryRecvError::Empty) if deadline.is_some_and(|d| Instant::now() < d) => {
                    std::thread::sleep(POLL);
                }
                Err(TryRecvError::Empty) => return None,
                Err(TryRecvError::Disconnected) => {
                    self.gone = true;
                    return None;
                }
            }
        }
    }
    fn failed(&self) -> bool {
        self.gone
    }
    fn max_wait(&self) -> Duration {
        self.max_wait
    }
}

/// How long dropping a [`Threaded`] waits for its thread to finish the plan it is making.
pub const JOIN_WAIT: Duration = Duration::from_secs(1);

impl<D: Dynamics, B> Drop for Threaded<D, B> {
    fn drop(&mut self) {
        // Closing the request channel ends the thread's loop after the plan in progress. A
        // stuck thread is not waited for past JOIN_WAIT: it is detached (the process's exit
        // ends it), so a stuck planner cannot keep the controller from writing its report.
        drop(self.requests.take());
        if let Some(t) = self.thread.take() {
            let deadline = Instant::now() + JOIN_WAIT;
            while !t.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(1));
            }
            if t.is_finished() {
                let _ = t.join();
            }
        }
    }
}

/// What the planner schedule did, for the summary.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PlannerStats {
    /// The steps from a request to its adoption (`zonoreach.schedule.plan_delay`).
    pub plan_delay: usize,
    /// Plans requested.
    pub plans_requested: u64,
    /// Plans put in force.
    pub plans_adopted: u64,
    /// Plans that were not ready at their adoption step (realtime; adopted when ready).
    pub plans_late: u64,
    /// The most steps a plan was late.
    pub late_steps_max: u64,
    /// Plans that failed (the previous plan stayed in force).
    pub plans_failed: u64,
    /// Those failures by reason.
    pub failed_by_reason: PlanFailures,
    /// Heap allocations on the planning thread after its start-up (null: not counted, e.g.
    /// plans made in the calling thread by `simulate`).
    pub planner_thread_allocations: Option<u64>,
    /// Time to make a plan on the planning thread (µs): median.
    pub replan_us_p50: f64,
    /// Time to make a plan (µs): 99th percentile.
    pub replan_us_p99: f64,
    /// Time to make a plan (µs): maximum.
    pub replan_us_max: f64,
    /// The age of the plan in force at each control step (steps since its state): median.
    pub plan_age_p50: u64,
    /// The age of the plan in force (steps): maximum.
    pub plan_age_max: u64,
}

/// Failed plans by reason (counted without allocating, on the control thread).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PlanFailures {
    /// The state planned from was not finite.
    pub non_finite_state: u64,
    /// Linearisation failed.
    pub linearisation: u64,
    /// Discretisation failed.
    pub discretisation: u64,
    /// The forward tube failed (e.g. a non-finite matrix, or over its capacity).
    pub frt: u64,
    /// The BRT failed (the grid's solve, e.g. a non-finite value, or the exact backend).
    pub brt: u64,
    /// Anything else.
    pub other: u64,
}

impl PlanFailures {
    /// Counts one failure with error `e`.
    pub fn count(&mut self, e: &PolicyError) {
        let slot = match e {
            PolicyError::NonFiniteState => &mut self.non_finite_state,
            PolicyError::Model(_) => &mut self.linearisation,
            PolicyError::Discretize(_) => &mut self.discretisation,
            PolicyError::Frt(_) => &mut self.frt,
            PolicyError::Brt(_) | PolicyError::Exact(_) => &mut self.brt,
            _ => &mut self.other,
        };
        *slot += 1;
    }
}

impl fmt::Display for PlannerStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "plan delay {} steps: {} plans requested, {} adopted, {} late (at most {} steps), {} \
             failed",
            self.plan_delay,
            self.plans_requested,
            self.plans_adopted,
            self.plans_late,
            self.late_steps_max,
            self.plans_failed
        )
    }
}
