//! The closed loop, once: [`control_loop`] runs a [`Feedback`] policy against a [`PlantPort`],
//! wherever the plant is. The lab's `InProcess` port steps the plant library in this process
//! (`zonoreach simulate`, the tests); the controller process's port crosses iceoryx2
//! (`crate::node`). So "`simulate` equals `run`" holds by construction: the same loop, the same
//! records, the same hash.
//!
//! The cycle is receive -> act -> publish; logging, timing and FRS snapshots come after the
//! publish, into buffers allocated before the first cycle.

use crate::harness::{Act, Feedback};
use std::time::Instant;
use zonoreach_contract::ipc::CommandKind;
use zonoreach_contract::scenario::MAX_FRT_STEPS;
use zonoreach_core::Vector;
use zonoreach_core::policy::{ControlSource, PolicyError};

/// One logged step: the state at time t, the command applied over [t, t + dt], the intermediate
/// target, V at the state, whether the step replanned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record<V> {
    /// Simulated time (s).
    pub t: f64,
    /// State at t.
    pub x: V,
    /// Command applied from t (0 on the final row, where no command is applied).
    pub u: f64,
    /// Intermediate target in force.
    pub x_int: V,
    /// V at the state (NaN outside the BRT box or on the final row).
    pub value: f64,
    /// Whether the policy replanned at this step.
    pub replan: bool,
    /// Where the command came from.
    pub source: Option<ControlSource>,
}

impl<V> Record<V> {
    /// The final row: the state where the run ended, no command, no value.
    #[must_use]
    pub fn final_row(t: f64, x: V, x_int: V) -> Self {
        Self {
            t,
            x,
            u: 0.0,
            x_int,
            value: f64::NAN,
            replan: false,
            source: None,
        }
    }
}

/// How a run ended (as reports and summaries write it: `reached`, `time_limit`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The state entered the target ball.
    Reached,
    /// Proven out of reach: the policy gave up, and the scenario's minimum time from the state
    /// (a closed form) exceeds the time left.
    Unreachable,
    /// The policy gave up (ZonoReach's progress watch: the tube's closest approach to the target
    /// grew for `unreachable_patience` replans), without a proof that the target is out of reach.
    GaveUp,
    /// The time limit passed first.
    TimeLimit,
    /// The policy or the plant failed.
    Error,
    /// A termination request (SIGINT, SIGTERM) ended the run.
    Interrupted,
}

impl Status {
    /// `reached`, `unreachable`, `gave_up`, `time_limit`, `error` or `interrupted`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Reached => "reached",
            Self::Unreachable => "unreachable",
            Self::GaveUp => "gave_up",
            Self::TimeLimit => "time_limit",
            Self::Error => "error",
            Self::Interrupted => "interrupted",
        }
    }
}

/// The result of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// How it ended.
    pub status: Status,
    /// First time the state was inside the target ball.
    pub time_to_reach: Option<f64>,
    /// Plant steps taken.
    pub steps: u64,
    /// Replans.
    pub replans: usize,
    /// Wall time of each replan step (µs): the policy step that replanned.
    pub replan_us: Vec<f64>,
    /// A human explanation for `unreachable`, `gave_up` and `error`.
    pub message: Option<String>,
}

impl Outcome {
    /// The outcome of a run whose port failed (the plant died, fell silent or refused the run
    /// before state 0), from what `log` holds of it (what [`control_loop`] logged before its
    /// error): status `error` with `message`, the last state answered as the steps (0 before
    /// any), the policy's replans and their times so far.
    #[must_use]
    pub fn failed<V, F>(policy: &F, log: &RunLog<V>, message: Option<String>) -> Self
    where
        V: Vector,
        F: Feedback<V> + ?Sized,
    {
        Self {
            status: Status::Error,
            time_to_reach: None,
            steps: log.seqs.last().copied().unwrap_or(0),
            replans: policy.replans(),
            replan_us: log.replan_us.clone(),
            message,
        }
    }
}

/// The (p50, p99, max) of a sample, nearest-rank; zeros when empty.
#[must_use]
pub fn percentiles(sample: &[f64]) -> (f64, f64, f64) {
    let p = zonoreach_contract::stats::Percentiles::of(&mut sample.to_vec());
    (p.p50, p.p99, p.max)
}

/// What the plant side handed the loop at a receive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Incoming<V, F> {
    /// State `seq` (time seq dt), to answer.
    State {
        /// Sequence number (the plant's step count).
        seq: u64,
        /// The state.
        x: V,
    },
    /// The plant's last state: it ended the run (realtime: its time limit).
    End {
        /// Sequence number.
        seq: u64,
        /// The state.
        x: V,
    },
    /// A termination request (SIGINT, SIGTERM) arrived.
    Interrupted,
    /// The plant refused the last command or its integration blew up (the port's own
    /// failure type, [`PlantPort::Failure`]).
    PlantFailed(F),
}

/// Where the plant is: the loop receives states from it and publishes commands to it.
pub trait PlantPort<V> {
    /// A failure of the port itself (IPC); ends the run with an error.
    type Error;
    /// The plant's own refusal of a command, reported to the loop as [`Incoming::PlantFailed`]
    /// (ends the run with [`Status::Error`]).
    type Failure: core::fmt::Display;
    /// The next state to answer (blocking, within the port's own timeout).
    ///
    /// # Errors
    /// The port's failure.
    fn receive(&mut self) -> Result<Incoming<V, Self::Failure>, Self::Error>;
    /// The answer to state `seq`: apply `u` (`Apply`) or end the run (`Finish`).
    ///
    /// # Errors
    /// The port's failure.
    fn publish(&mut self, seq: u64, kind: CommandKind, u: f64) -> Result<(), Self::Error>;
}

/// Calls at fixed points of the cycle (the controller process counts allocations there).
pub trait CycleHooks {
    /// Before the policy acts on the `cycle`-th state (from 0).
    fn before_act(&mut self, _cycle: u64) {}
    /// After an `Apply` command of `cycle` was published.
    fn after_apply(&mut self, _cycle: u64) {}
}

impl CycleHooks for () {}

/// An FRS at a replan: time, centre and generators on the first two axes, generator count.
pub type FrsRaw = (f64, [f64; 2], [[f64; 2]; MAX_FRT_STEPS], usize);

/// Everything a run logs, in buffers sized before the first cycle.
#[derive(Debug, Clone)]
pub struct RunLog<V> {
    /// One record per received state, and the final row.
    pub records: Vec<Record<V>>,
    /// The sequence number of each record.
    pub seqs: Vec<u64>,
    /// Wall time of each step that replanned (µs).
    pub replan_us: Vec<f64>,
    /// Wall time of each step that did not replan (µs).
    pub step_us: Vec<f64>,
    /// Wall time of each cycle that published `Apply`, from the state's receipt to the
    /// command's publish (µs).
    pub cycle_us: Vec<f64>,
    /// The FRS holding x_int at every replan (policies with a tube).
    pub frs: Vec<FrsRaw>,
}

impl<V> RunLog<V> {
    /// Buffers for a run of `time_limit` at `dt` replanning every `n_c` steps.
    #[must_use]
    pub fn for_run(time_limit: f64, dt: f64, n_c: usize) -> Self {
        let steps = (time_limit / dt).ceil() as usize + 2;
        Self {
            records: Vec::with_capacity(steps),
            seqs: Vec::with_capacity(steps),
            replan_us: Vec::with_capacity(steps),
            step_us: Vec::with_capacity(steps),
            cycle_us: Vec::with_capacity(steps),
            frs: Vec::with_capacity(steps / n_c.max(1) + 2),
        }
    }
}

/// Runs the closed loop until the target is reached, the policy gives up, the plant ends the
/// run or `time_limit` passes; logs every step into `log`. Any [`Feedback`] policy (ZonoReach or
/// a baseline), any [`PlantPort`].
///
/// # Errors
/// The port's failure (the run ends there; `log` holds what happened before, and
/// [`Outcome::failed`] is its outcome).
pub fn control_loop<V, F, P, H>(
    policy: &mut F,
    port: &mut P,
    dt: f64,
    time_limit: f64,
    log: &mut RunLog<V>,
    hooks: &mut H,
) -> Result<Outcome, P::Error>
where
    V: Vector,
    F: Feedback<V> + ?Sized,
    P: PlantPort<V>,
    H: CycleHooks,
{
    let mut out = Outcome {
        status: Status::TimeLimit,
        time_to_reach: None,
        steps: 0,
        replans: 0,
        replan_us: Vec::new(),
        message: None,
    };
    let mut last_x_int: Option<V> = None;
    let mut last_t = 0.0;
    // The time limit in whole periods: the loop ends at the first state past it.
    let last_period = zonoreach_contract::ipc::periods_within(time_limit, dt);
    let mut cycle = 0u64;
    loop {
        let received = port.receive()?;
        let t_cycle = Instant::now();
        let (seq, x, end) = match received {
            Incoming::State { seq, x } => (seq, x, false),
            Incoming::End { seq, x } => (seq, x, true),
            Incoming::Interrupted => {
                out.status = Status::Interrupted;
                break;
            }
            Incoming::PlantFailed(e) => {
                out.status = Status::Error;
                out.message = Some(plant_error_message(&e, last_t));
                break;
            }
        };
        out.steps = seq;
        let t = seq as f64 * dt;
        last_t = t;
        if end || policy.reached(x, t) || seq > last_period {
            let reached = policy.reached(x, t);
            if !end {
                port.publish(seq, CommandKind::Finish, 0.0)?;
            }
            log.seqs.push(seq);
            log.records
                .push(Record::final_row(t, x, last_x_int.unwrap_or(x)));
            if reached {
                out.status = Status::Reached;
                out.time_to_reach = Some(t);
            } else if let Some(e) = policy.take_fault() {
                // A planner fault found after the last publish.
                out.status = Status::Error;
                out.message = Some(e.message(t));
            }
            break;
        }
        hooks.before_act(cycle);
        let t0 = Instant::now();
        let act = match policy.act(x, t) {
            Ok(a) => a,
            Err(e) => {
                port.publish(seq, CommandKind::Finish, 0.0)?;
                out.status = Status::Error;
                out.message = Some(e.message(t));
                break;
            }
        };
        let took = t0.elapsed().as_secs_f64() * 1e6;
        let kind = if act.unreachable {
            CommandKind::Finish
        } else {
            CommandKind::Apply
        };
        port.publish(seq, kind, if act.unreachable { 0.0 } else { act.u })?;
        if kind == CommandKind::Apply {
            log.cycle_us.push(t_cycle.elapsed().as_secs_f64() * 1e6);
            policy.after_publish();
            hooks.after_apply(cycle);
        }
        // After the publish: the log, the timing, the FRS snapshot.
        log_step(policy, log, seq, t, x, &act, took);
        last_x_int = Some(act.x_int);
        cycle += 1;
        if act.unreachable {
            (out.status, out.message) = give_up_outcome(policy, x, t, time_limit);
            break;
        }
    }
    out.replans = policy.replans();
    out.replan_us.clone_from(&log.replan_us);
    Ok(out)
}

/// Logs one answered step after its publish: the timing, the FRS snapshot, the record.
fn log_step<V, F>(policy: &F, log: &mut RunLog<V>, seq: u64, t: f64, x: V, act: &Act<V>, took: f64)
where
    V: Vector,
    F: Feedback<V> + ?Sized,
{
    if act.replanned {
        log.replan_us.push(took);
        let mut g = [[0.0; 2]; MAX_FRT_STEPS];
        if let Some((c, len)) = policy.frs_2d(&mut g) {
            log.frs.push((t, c, g, len));
        }
    } else {
        log.step_us.push(took);
    }
    log.seqs.push(seq);
    log.records.push(Record {
        t,
        x,
        u: act.u,
        x_int: act.x_int,
        value: act.value,
        replan: act.replanned,
        source: Some(act.source),
    });
}

/// The status and message of a run the policy gave up at `x` and time `t`: `unreachable` with
/// the proof if the scenario has one, `gave_up` otherwise.
fn give_up_outcome<V, F>(policy: &F, x: V, t: f64, time_limit: f64) -> (Status, Option<String>)
where
    V: Vector,
    F: Feedback<V> + ?Sized,
{
    let gave_up = policy.unreachable_message(x, t);
    match policy.out_of_reach(x, t, time_limit - t) {
        Some(proof) => (Status::Unreachable, Some(format!("{proof}; {gave_up}"))),
        None => (
            Status::GaveUp,
            Some(format!(
                "{gave_up}; this does not prove the target out of reach \
                 (zonoreach.unreachable_patience sets the count)"
            )),
        ),
    }
}

/// The human explanation of ZonoReach giving up (the progress watch).
#[must_use]
pub fn unreachable_message(
    patience: usize,
    un: &zonoreach_core::policy::Unreachable,
    t: f64,
    why: Option<zonoreach_core::WhyUnreachable>,
) -> String {
    let (what, figure) = if un.by_time_to_go {
        ("the estimated arrival grew", "estimated arrival")
    } else {
        (
            "the forward reachable tube moved away from the target",
            "closest approach",
        )
    };
    format!(
        "gave up: {what} for {patience} consecutive replans ({figure} {:.3} -> {:.3}) after {} \
         replans at t = {t:.2} s{}",
        un.first_distance,
        un.last_distance,
        un.replans,
        why.map(|w| format!("; {w}")).unwrap_or_default()
    )
}

/// The human explanation of a policy failure.
#[must_use]
pub fn policy_error_message(e: &PolicyError, t: f64) -> String {
    format!("controller failed at t = {t:.2} s: {e}")
}

/// The human explanation of a plant failure.
#[must_use]
pub fn plant_error_message(e: &impl core::fmt::Display, t: f64) -> String {
    format!("plant failed at t = {t:.2} s: {e}")
}
