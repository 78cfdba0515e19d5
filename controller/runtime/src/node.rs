//! The controller process: [`IpcPlant`], the [`PlantPort`] onto a plant across iceoryx2, and
//! [`run`], which runs the one closed loop ([`control_loop`]) over it and returns the typed
//! [`ControllerReport`] (a failed run's too, with its cause: [`Failed`]). The binary
//! (`bin/controller.rs`) parses arguments, builds the policy and opens the node; everything else
//! is here.
//!
//! The port's first receive does the handshake (contract v2, [`IpcPlant`]'s `handshake`): this
//! side's run description published every 50 ms until the plant's arrives, then judged. The
//! port's receive is where waiting happens: timed polls of `node.wait(10 µs)` between
//! receives (a termination request ends the wait), a liveness check of the plant's node after
//! 50 ms of silence and every 50 ms after, and the run's timeout. Rejected states are counted and
//! answered with `Hold`. Its errors are small `Copy` values ([`PortError`]), formatted once, at
//! the end ([`PortError::message`]).

use crate::alloc::AllocCounts;
use crate::closed_loop::{CycleHooks, Incoming, Outcome, PlantPort, RunLog, Status, control_loop};
use crate::harness::Feedback;
use crate::report::{
    AllocFigures, ControllerReport, ControllerRow, IdentifyFigures, SolverSummary,
};
use crate::trajectory::{frs_snapshots, rows_of, sha256_hex, trajectory_bytes};
use core::cell::Cell;
use core::time::Duration;
use iceoryx2::node::NodeListFailure;
use iceoryx2::port::ReceiveError;
use iceoryx2::prelude::*;
use std::time::Instant;
use zonoreach_contract::ipc::{self, Command, CommandKind, Mode, PlantState, Rejection, SystemId};
use zonoreach_contract::report::rejected_by_reason;
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_core::Vector;
use zonoreach_transport::awake::AwakeDeadline;
use zonoreach_transport::endpoint;

/// Why the controller's port onto the plant failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PortError {
    /// iceoryx2 could not receive from the state service.
    Receive(ReceiveError),
    /// iceoryx2 could not publish a command.
    Publish(endpoint::PublishError),
    /// The policy produced a NaN or infinite command (never published).
    NonFiniteCommand {
        /// The state it answered.
        seq: u64,
    },
    /// The plant's node is dead: its process was killed.
    PlantDied {
        /// The last state received.
        after: Option<u64>,
    },
    /// The plant's node is gone without ending the run.
    PlantLeft {
        /// The last state received.
        after: Option<u64>,
    },
    /// The run's node list could not be read (this says nothing about the plant).
    NodeList(NodeListFailure),
    /// The handshake failed: the plant describes another run, or its description breaks the
    /// contract.
    Handshake(ipc::HandshakeError),
    /// A state of another contract version arrived before the handshake (a version-1 plant
    /// sends no description and starts with state 0).
    PeerVersion {
        /// The version in its header.
        version: u16,
    },
    /// No run description from the plant within the start-up wait.
    NoDescription {
        /// The wait (ms).
        ms: u64,
    },
    /// No valid state within the timeout.
    Timeout {
        /// The timeout (ms).
        ms: u64,
        /// Whether no state had been accepted yet (the start-up wait).
        startup: bool,
        /// The last state received.
        last: Option<u64>,
        /// States rejected so far, per [`Rejection::index`].
        rejected: [u64; ipc::REJECTIONS],
    },
}

/// "after state 49", or "before any state".
fn after_state(last: Option<u64>) -> String {
    last.map_or_else(
        || "before any state".to_string(),
        |s| format!("after state {s}"),
    )
}

impl PortError {
    /// What happened and what to do, for a run of `scenario` with run id `run_id`.
    #[must_use]
    pub fn message(&self, scenario: &str, run_id: &str) -> String {
        match *self {
            Self::Receive(e) => format!("iceoryx2 could not receive a state: {e:?}"),
            Self::Publish(e) => format!("cannot publish the command: {e}"),
            Self::NonFiniteCommand { seq } => {
                format!("refusing to publish a non-finite command for state {seq}")
            }
            Self::PlantDied { after } => format!(
                "the plant process died (its iceoryx2 node is dead; killed?) {}",
                after_state(after)
            ),
            Self::PlantLeft { after } => {
                format!(
                    "the plant left the run without ending it ({})",
                    after_state(after)
                )
            }
            Self::NodeList(e) => format!(
                "cannot list the iceoryx2 nodes of run {run_id} to check on the plant: {e:?}"
            ),
            Self::Handshake(e) => e.to_string(),
            Self::PeerVersion { version } => format!(
                "the plant speaks contract version {version}: its first state came without a run \
                 description; this controller speaks version {}, which begins with the \
                 run-description handshake (shared/IPC-CONTRACT.md, \"Handshake\"): update the plant",
                ipc::CONTRACT_VERSION
            ),
            Self::NoDescription { ms } => format!(
                "no run description from the plant on zonoreach/{run_id}/plant-description within \
                 {ms} ms (--startup-timeout-ms); is plant-sim {scenario} running with run id \
                 {run_id}, contract version {}?",
                ipc::CONTRACT_VERSION
            ),
            Self::Timeout {
                ms,
                startup,
                last,
                rejected,
            } => {
                let total: u64 = rejected.iter().sum();
                let why = if total > 0 {
                    let parts: Vec<String> = Rejection::ALL
                        .iter()
                        .filter(|r| rejected[r.index()] > 0)
                        .map(|r| format!("{} x {}", rejected[r.index()], r.name()))
                        .collect();
                    format!(
                        "; {total} states were rejected ({}): is the plant running scenario \
                         {scenario}, with the same dt, and contract v{}?",
                        parts.join(", "),
                        ipc::CONTRACT_VERSION
                    )
                } else {
                    String::new()
                };
                let which = if startup {
                    "--startup-timeout-ms"
                } else {
                    "--timeout-ms"
                };
                format!(
                    "no valid state from the plant for {ms} ms ({which}; {}); is the plant \
                     (plant-sim) running with run id {run_id}?{why}",
                    after_state(last)
                )
            }
        }
    }
}

/// Liveness checks (node listings) and the allocations they made: (checks, heap, pool).
#[derive(Debug, Default)]
pub struct Liveness {
    checks: Cell<u64>,
    heap: Cell<u64>,
    pool: Cell<u64>,
}

impl Liveness {
    fn snapshot(&self) -> (u64, u64, u64) {
        (self.checks.get(), self.heap.get(), self.pool.get())
    }
}

/// Realtime: how long before a state is due on the plant's schedule the port stops sleeping
/// and starts polling (it covers the sleep's wake-up latency).
pub const SCHEDULE_GUARD: Duration = Duration::from_micros(500);

/// The plant across iceoryx2 (the run's state and command services).
pub struct IpcPlant<'a, V> {
    node: &'a Node<ipc::Transport>,
    icfg: &'a Config,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Transport, PlantState, ()>,
    publisher: endpoint::Publisher<Command>,
    descriptions: endpoint::Descriptions,
    /// Whether the handshake is done (it runs in the first receive).
    shaken: bool,
    /// The newest version-2 state that arrived during the handshake: the plant publishes state
    /// 0 right after its answer, so it may come in the same poll (the first receive takes it).
    pending: Option<PlantState>,
    system: SystemId,
    mode: Mode,
    timeouts: ipc::Timeouts,
    plant_name: String,
    /// The decision on each received state: the one the replay of a recording makes too.
    gate: ipc::StateGate,
    rejected: [u64; ipc::REJECTIONS],
    states_lost: u64,
    /// Whether any state (valid or not) has arrived: the start-up wait ends then.
    heard: bool,
    liveness: &'a Liveness,
    counts: fn() -> AllocCounts,
    period: Duration,
    schedule_start: Option<Instant>,
    /// Realtime: a receipt that put the schedule's start more than half a period later than
    /// `schedule_start` (the plant restarts its schedule after it was itself stopped); a
    /// second one in a row moves the schedule.
    later_start: Option<Instant>,
    /// Realtime: receives in a row whose state was already waiting when the sleep before it
    /// ended.
    late_wakes: u32,
    _state: core::marker::PhantomData<V>,
}

/// Why [`IpcPlant::open`] could not open the controller's side of the run.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The scenario's model refuses its parameters (the run description needs it); fix the
    /// scenario.
    #[error(transparent)]
    Model(#[from] zonoreach_core::ModelError),
    /// A service or the run-description ports could not be opened; the message says what to do.
    #[error(transparent)]
    Endpoint(#[from] endpoint::EndpointError),
    /// iceoryx2 could not create the state subscriber.
    #[error("cannot create the state subscriber: {0:?}")]
    StateSubscriber(#[source] iceoryx2::port::subscriber::SubscriberCreateError),
    /// iceoryx2 could not create the command publisher.
    #[error("cannot create the command publisher: {0:?}")]
    CommandPublisher(#[source] iceoryx2::port::publisher::PublisherCreateError),
}

impl<'a, V: Vector> IpcPlant<'a, V> {
    /// The port of run `run_id` on `node` (the services opened, a subscriber and a publisher
    /// made). `counts` reads the process's allocation counters (for the liveness checks' own
    /// allocations, reported apart from the cycle's).
    ///
    /// # Errors
    /// An [`OpenError`] naming the service or port that could not be made.
    #[allow(clippy::too_many_arguments)]
    pub fn open(
        node: &'a Node<ipc::Transport>,
        icfg: &'a Config,
        run_id: &str,
        cfg: &ScenarioConfig,
        mode: Mode,
        timeouts: ipc::Timeouts,
        liveness: &'a Liveness,
        counts: fn() -> AllocCounts,
    ) -> Result<Self, OpenError> {
        // The handshake's ports first: a plant that sees a command publisher without them
        // takes this for a version-1 controller.
        let mine = ipc::RunDescription::of(cfg, mode, ipc::Role::Controller)?;
        let descriptions = endpoint::Descriptions::open(node, run_id, mine)?;
        let (state_svc, command_svc) = endpoint::services(node, run_id)?;
        let subscriber = state_svc
            .subscriber_builder()
            .buffer_size(endpoint::PEER_QUEUE)
            .create()
            .map_err(OpenError::StateSubscriber)?;
        let publisher = command_svc
            .publisher_builder()
            .create()
            .map_err(OpenError::CommandPublisher)?;
        Ok(Self {
            node,
            icfg,
            subscriber,
            publisher,
            descriptions,
            shaken: false,
            pending: None,
            system: SystemId::of(cfg.system),
            mode,
            timeouts,
            plant_name: format!("plant-{run_id}"),
            gate: ipc::StateGate::new(ipc::StateRules {
                system: SystemId::of(cfg.system),
                dim: V::DIM,
                dt_ns: ipc::dt_ns(cfg.dt),
                mode,
            }),
            rejected: [0; ipc::REJECTIONS],
            states_lost: 0,
            heard: false,
            liveness,
            counts,
            // A period Duration cannot hold (validation keeps dt sane) only turns the sleep off.
            period: Duration::try_from_secs_f64(cfg.dt).unwrap_or(Duration::ZERO),
            schedule_start: None,
            later_start: None,
            late_wakes: 0,
            _state: core::marker::PhantomData,
        })
    }

    /// States rejected so far, per [`Rejection::index`].
    #[must_use]
    pub fn rejected(&self) -> [u64; ipc::REJECTIONS] {
        self.rejected
    }

    /// Realtime: states never received so far (gaps in the accepted sequence numbers).
    #[must_use]
    pub fn states_lost(&self) -> u64 {
        self.states_lost
    }

    /// What the report takes of the port.
    fn figures(&self) -> PortFigures {
        PortFigures {
            mode: self.mode,
            rejected: self.rejected,
            states_lost: self.states_lost,
        }
    }

    /// Publishes `msg` (never a non-finite one).
    fn publish_command(&mut self, msg: Command) -> Result<(), PortError> {
        // Never publish a non-finite command (the policy's output is finite by construction;
        // this is the last line of defence).
        if !msg.u.is_finite() {
            return Err(PortError::NonFiniteCommand {
                seq: msg.header.seq,
            });
        }
        endpoint::publish(&self.publisher, msg).map_err(PortError::Publish)
    }

    /// The last accepted state's sequence number.
    fn last_seq(&self) -> Option<u64> {
        self.gate.last_seq()
    }

    /// Realtime: records the receipt of state `seq` for the plant's schedule (only receipts
    /// caught by polling, within one poll interval of the state's arrival). The plant
    /// publishes state k at start + k dt (absolute deadlines), so `receipt - k dt` is the
    /// schedule's start plus this state's delay (IPC and the poll interval): never earlier
    /// than the start, and the smallest value seen is the best estimate, later than the start
    /// by the smallest delay (tens of µs, well inside [`SCHEDULE_GUARD`]).
    ///
    /// A plant that was itself stopped restarts its schedule from the state it publishes on
    /// waking (plant-sim, "Realtime"): two receipts in a row that put the start more than half
    /// a period later, and agree to within [`SCHEDULE_GUARD`], move the estimate there (one
    /// alone, or two that disagree, are this process's own delays). A state already waiting
    /// when the sleep before it ends, three receives in a row, means the estimate is late: it
    /// is dropped and learnt again ([`IpcPlant::receive`]).
    fn observe_schedule(&mut self, seq: u64) {
        if self.mode != Mode::Realtime {
            return;
        }
        let now = Instant::now();
        let Some(start) = self.since_start(seq).and_then(|d| now.checked_sub(d)) else {
            return;
        };
        match self.schedule_start {
            Some(s) if start > s + self.period / 2 => {
                // A restart gives the same start in both receipts (to within µs); two delays of
                // this process do not agree to within the guard.
                let agree = self.later_start.take().filter(|p| {
                    p.max(&start).saturating_duration_since(*p.min(&start)) <= SCHEDULE_GUARD
                });
                match agree {
                    Some(p) => self.schedule_start = Some(p.min(start)),
                    None => self.later_start = Some(start),
                }
            }
            Some(s) => {
                self.later_start = None;
                if start < s {
                    self.schedule_start = Some(start);
                }
            }
            None => self.schedule_start = Some(start),
        }
    }

    /// `seq` periods, if a `Duration` holds it.
    fn since_start(&self, seq: u64) -> Option<Duration> {
        Duration::try_from_secs_f64(self.period.as_secs_f64() * seq as f64).ok()
    }

    /// Realtime: when to start polling for the state after the last one received (a guard of
    /// [`SCHEDULE_GUARD`], at most a quarter period, before it is due); `None` before the
    /// first state, in lockstep (where the next state follows the command at once) and where
    /// the arithmetic would overflow (absurd periods or sequence numbers: then it polls).
    fn next_due(&self) -> Option<Instant> {
        let (start, last) = (self.schedule_start?, self.last_seq()?);
        if self.period.is_zero() {
            return None;
        }
        let guard = SCHEDULE_GUARD.min(self.period / 4);
        start
            .checked_add(self.since_start(last.checked_add(1)?)?)?
            .checked_sub(guard)
    }

    /// After the run's last command: waits (polling every millisecond, at most the port's silence
    /// timeout and at most 1 s: a plant that stays, e.g. a test's publisher, is not waited
    /// for) until the plant's node is gone, or a termination request comes.
    fn wait_for_plant_to_leave(&self) {
        let deadline = Instant::now() + self.timeouts.silence.min(Duration::from_secs(1));
        while Instant::now() < deadline
            && endpoint::peer(self.icfg, &self.plant_name) == Ok(endpoint::Peer::Alive)
        {
            if endpoint::wait(self.node, Duration::from_millis(1)).is_err() {
                return;
            }
        }
    }

    /// The handshake (shared/IPC-CONTRACT.md, "Handshake"), within the start-up wait: publishes
    /// this side's description at once and every 50 ms until the plant's arrives, then judges
    /// it. A state that arrives meanwhile is not answered yet: a version-1 plant's (its first
    /// state comes without a description) ends the run by name; the newest version-2 one is
    /// kept for the first receive (state 0 right after the plant's answer, or in realtime the
    /// newest state of a run under way that this controller joins). Returns false on a
    /// termination request.
    fn handshake(&mut self) -> Result<bool, PortError> {
        let start = Instant::now();
        let deadline = start + self.timeouts.startup;
        let mut next_send = start;
        let mut next_check = start + Duration::from_millis(50);
        loop {
            let now = Instant::now();
            if now >= next_send {
                self.descriptions.publish().map_err(PortError::Publish)?;
                next_send = now + Duration::from_millis(50);
            }
            if let Some(theirs) = self.descriptions.receive().map_err(PortError::Receive)? {
                zonoreach_contract::handshake::judge(self.descriptions.mine(), &theirs)
                    .map_err(PortError::Handshake)?;
                self.shaken = true;
                self.heard = true;
                return Ok(true);
            }
            while let Some(s) = self.subscriber.receive().map_err(PortError::Receive)? {
                if s.header.magic == ipc::MAGIC && s.header.version != ipc::CONTRACT_VERSION {
                    return Err(PortError::PeerVersion {
                        version: s.header.version,
                    });
                }
                // Kept, not answered yet: in realtime the first receive answers the newest
                // state anyway; in lockstep this is state 0, published right after the
                // plant's answer.
                self.pending = Some(*s);
            }
            if now > next_check {
                next_check = now + Duration::from_millis(50);
                self.check_plant()?;
            }
            if now > deadline {
                return Err(PortError::NoDescription {
                    ms: self.timeouts.startup.as_millis() as u64,
                });
            }
            if endpoint::wait(self.node, Duration::from_micros(100)).is_err() {
                return Ok(false);
            }
        }
    }

    /// Lists the run's nodes: is the plant still there?
    fn check_plant(&self) -> Result<(), PortError> {
        let before = (self.counts)();
        let peer = endpoint::peer(self.icfg, &self.plant_name);
        let after = (self.counts)();
        let l = self.liveness;
        l.checks.set(l.checks.get() + 1);
        l.heap.set(l.heap.get() + after.heap - before.heap);
        l.pool.set(l.pool.get() + after.pool - before.pool);
        match peer.map_err(PortError::NodeList)? {
            endpoint::Peer::Dead => {
                endpoint::cleanup_dead_nodes(self.icfg);
                Err(PortError::PlantDied {
                    after: self.last_seq(),
                })
            }
            endpoint::Peer::Absent if self.last_seq().is_some() => Err(PortError::PlantLeft {
                after: self.last_seq(),
            }),
            _ => Ok(()),
        }
    }
}

impl<V: Vector> PlantPort<V> for IpcPlant<'_, V> {
    type Error = PortError;
    /// A plant process reports its refusals in its own report, not on the wire.
    type Failure = core::convert::Infallible;

    fn receive(&mut self) -> Result<Incoming<V, Self::Failure>, PortError> {
        if !self.shaken && !self.handshake()? {
            return Ok(Incoming::Interrupted);
        }
        let t_wait = Instant::now();
        // The start-up wait until the plant is heard from (any state, valid or not), then the
        // silence timeout.
        let startup = !self.heard;
        let limit = if startup {
            self.timeouts.startup
        } else {
            self.timeouts.silence
        };
        // The timeout counts only time this process ran ([`AwakeDeadline`]): stopped with the
        // plant (Ctrl-Z on the rig) it blames nobody for the time lost.
        let mut deadline = AwakeDeadline::new(t_wait, limit);
        let mut next_check = t_wait + Duration::from_millis(50);
        // Whether this receive slept through to the schedule's guard before the first drain.
        let mut slept = false;
        if let Some(due) = self.next_due() {
            // Realtime: the next state is not due before `due` on the plant's schedule; sleep
            // through to a guard before it instead of polling (a poller on a 2-core machine
            // takes the planning thread's core and gets preempted in its own cycle).
            // At most 50 ms, the liveness checks' cadence.
            let early = due
                .saturating_duration_since(t_wait)
                .min(Duration::from_millis(50));
            if !early.is_zero() && endpoint::wait(self.node, early).is_err() {
                return Ok(Incoming::Interrupted);
            }
            deadline.after_wait(Instant::now(), early);
            slept = !early.is_zero();
        }
        // Whether a drain of the queue has come up empty in this receive: a state found after
        // that arrived within one poll interval (its receipt times the plant's schedule), one
        // found at once may have waited for any time (it does not).
        let mut polled_empty = false;
        loop {
            // The next valid state (realtime: the newest one); a state kept from the handshake
            // first.
            let mut newest = None;
            loop {
                let st = match self.pending.take() {
                    Some(p) => p,
                    None => match self.subscriber.receive().map_err(PortError::Receive)? {
                        Some(s) => *s,
                        None => break,
                    },
                };
                self.heard = true;
                // The gate of `zonoreach_contract::ipc::gate`, which replay runs too: an exact
                // repeat of the state already answered (the lockstep plant's retransmission of
                // state 0, shared/IPC-CONTRACT.md) is ignored; a state that breaks a rule is
                // counted and answered with a `hold` echoing its seq and sim_time_ns (u = 0 is
                // not applied).
                match self.gate.judge(&st) {
                    ipc::Verdict::Repeat => {}
                    ipc::Verdict::Accepted { lost } => {
                        if polled_empty {
                            self.late_wakes = 0;
                            self.observe_schedule(st.header.seq);
                        } else if slept {
                            // Already there when the sleep ended: this process woke late, or
                            // the schedule's estimate is (the plant restarted its schedule).
                            // Three in a row: learn the schedule again.
                            self.late_wakes += 1;
                            if self.late_wakes >= 3 {
                                self.late_wakes = 0;
                                self.schedule_start = None;
                                self.later_start = None;
                            }
                        }
                        // Realtime accepts a gap (lockstep refuses one): the states between
                        // were never received.
                        self.states_lost += lost;
                        newest = Some(st);
                        if self.mode == Mode::Lockstep {
                            break;
                        }
                    }
                    ipc::Verdict::Rejected(fault) => {
                        self.rejected[fault.rejection().index()] += 1;
                        self.publish_command(ipc::hold_for(&st, self.system))?;
                    }
                }
            }
            if let Some(st) = newest {
                let seq = st.header.seq;
                let x = V::from_fn(|i| st.x[i]);
                return Ok(if st.flags & PlantState::FLAG_END != 0 {
                    Incoming::End { seq, x }
                } else {
                    Incoming::State { seq, x }
                });
            }
            polled_empty = true;
            let now = Instant::now();
            if now > next_check {
                // The node list allocates; it runs only while the plant is silent, so its
                // allocations are counted apart from the steady-state cycle's.
                next_check = now + Duration::from_millis(50);
                self.check_plant()?;
            }
            if deadline.passed(now) {
                return Err(PortError::Timeout {
                    ms: limit.as_millis() as u64,
                    startup,
                    last: self.last_seq(),
                    rejected: self.rejected,
                });
            }
            if endpoint::wait(self.node, Duration::from_micros(10)).is_err() {
                return Ok(Incoming::Interrupted);
            }
            deadline.after_wait(Instant::now(), Duration::from_micros(10));
        }
    }

    fn publish(&mut self, seq: u64, kind: CommandKind, u: f64) -> Result<(), PortError> {
        let dt_ns = self.gate.rules().dt_ns;
        self.publish_command(ipc::command_for(self.system, dt_ns, seq, kind, u))
    }
}

/// The process's allocator, as the cycle hooks see it.
#[derive(Debug, Clone, Copy)]
pub struct Allocator {
    /// Reads the counters.
    pub counts: fn() -> AllocCounts,
    /// Switches small requests to the fixed pool (the steady state begins).
    pub activate: fn(),
    /// Pool blocks.
    pub capacity: usize,
    /// Reads the calling thread's own (heap, pool) counters.
    pub thread_counts: fn() -> (u64, u64),
}

/// Allocation counting over the steady state: from the second cycle (the first one warms up
/// iceoryx2's lazily made buffers) to the last cycle that published an `Apply`.
struct Counting<'a> {
    alloc: Allocator,
    liveness: &'a Liveness,
    at_init: AllocCounts,
    at_last_apply: AllocCounts,
    thread_at_init: (u64, u64),
    thread_at_last_apply: (u64, u64),
    liveness_at_init: (u64, u64, u64),
    liveness_at_last_apply: (u64, u64, u64),
    steady_cycles: u64,
}

impl CycleHooks for Counting<'_> {
    fn before_act(&mut self, cycle: u64) {
        if cycle == 1 {
            (self.alloc.activate)();
            self.at_init = (self.alloc.counts)();
            self.at_last_apply = self.at_init;
            self.thread_at_init = (self.alloc.thread_counts)();
            self.thread_at_last_apply = self.thread_at_init;
            self.liveness_at_init = self.liveness.snapshot();
            self.liveness_at_last_apply = self.liveness_at_init;
        }
    }
    fn after_apply(&mut self, cycle: u64) {
        if cycle >= 1 {
            self.at_last_apply = (self.alloc.counts)();
            self.thread_at_last_apply = (self.alloc.thread_counts)();
            self.liveness_at_last_apply = self.liveness.snapshot();
            self.steady_cycles = cycle;
        }
    }
}

impl<'a> Counting<'a> {
    /// Counting from now (nothing counted until the second cycle).
    fn new(alloc: Allocator, liveness: &'a Liveness) -> Self {
        let start = (alloc.counts)();
        let thread = (alloc.thread_counts)();
        Self {
            alloc,
            liveness,
            at_init: start,
            at_last_apply: start,
            thread_at_init: thread,
            thread_at_last_apply: thread,
            liveness_at_init: (0, 0, 0),
            liveness_at_last_apply: (0, 0, 0),
            steady_cycles: 0,
        }
    }

    fn figures(&self) -> AllocFigures {
        let now = self.at_last_apply;
        let (c0, h0, p0) = self.liveness_at_init;
        let (c1, h1, p1) = self.liveness_at_last_apply;
        AllocFigures {
            allocations_after_init: now.heap - self.at_init.heap - (h1 - h0),
            pool_allocations_after_init: now.pool - self.at_init.pool - (p1 - p0),
            liveness_checks_after_init: c1 - c0,
            liveness_check_allocations: (h1 - h0) + (p1 - p0),
            pool_fallbacks_after_init: now.pool_fallbacks - self.at_init.pool_fallbacks,
            // The liveness checks run on the control thread too.
            control_thread_allocations_after_init: (self.thread_at_last_apply.0
                - self.thread_at_init.0)
                .saturating_sub(h1 - h0),
            pool_high_water: now.pool_high_water,
            pool_capacity: self.alloc.capacity,
            cycles_after_init: self.steady_cycles,
        }
    }
}

/// A run that failed (IPC, a dead or silent plant, a refusal before state 0): why, and the
/// report of what happened until then.
#[derive(Debug)]
pub struct Failed {
    /// Why.
    pub error: PortError,
    /// Status `error`, the rows, steps, replans, timings and allocation figures up to the
    /// failure; its `message` is `None` until [`Failed::worded`] sets it.
    pub report: ControllerReport,
}

impl Failed {
    /// The failure's message ([`PortError::message`]) and the report with it as its message.
    #[must_use]
    pub fn worded(self, scenario: &str, run_id: &str) -> (String, ControllerReport) {
        let message = self.error.message(scenario, run_id);
        let mut report = self.report;
        report.message = Some(message.clone());
        (message, report)
    }
}

/// Runs the controller of `cfg` with `policy` against the plant behind `port` until the run
/// ends; the report of what happened.
///
/// # Errors
/// The port's failure (IPC, a dead or silent plant, a refusal before state 0), with the
/// report of the run until then ([`Failed`]).
pub fn run<V: Vector>(
    policy: &mut dyn Feedback<V>,
    port: &mut IpcPlant<'_, V>,
    cfg: &ScenarioConfig,
    alloc: Allocator,
) -> Result<ControllerReport, Box<Failed>> {
    let mut log = RunLog::for_run(cfg.time_limit, cfg.dt, cfg.zonoreach.n_c);
    let mut hooks = Counting::new(alloc, port.liveness);
    let outcome = match control_loop(policy, port, cfg.dt, cfg.time_limit, &mut log, &mut hooks) {
        Ok(o) => o,
        Err(error) => {
            // After the loop: what it logged is the failed run's report.
            let outcome = Outcome::failed(&*policy, &log, None);
            let (figures, counted) = (port.figures(), hooks.figures());
            let report = report(policy, figures, &log, outcome, counted, cfg.dt);
            return Err(Box::new(Failed { error, report }));
        }
    };
    if outcome.status != Status::Interrupted {
        // The run ended with a `Finish` (or the plant's `End`): keep the ports until the plant
        // has read it and left. A sample lives in its publisher's shared memory, so a
        // controller that exits at once (a failure at the first state) could take its last
        // command with it before the plant read it.
        port.wait_for_plant_to_leave();
    }
    let (figures, counted) = (port.figures(), hooks.figures());
    Ok(report(policy, figures, &log, outcome, counted, cfg.dt))
}

/// The report of a run that failed before its port onto the plant was open
/// ([`IpcPlant::open`]'s error, e.g. services made by a peer of another contract version):
/// status `error` with `message`, nothing received, nothing answered.
#[must_use]
pub fn report_before_port<V: Vector>(
    policy: &dyn Feedback<V>,
    cfg: &ScenarioConfig,
    mode: Mode,
    alloc: Allocator,
    message: String,
) -> ControllerReport {
    let log = RunLog::for_run(0.0, cfg.dt, 1);
    let liveness = Liveness::default();
    let figures = PortFigures {
        mode,
        rejected: [0; ipc::REJECTIONS],
        states_lost: 0,
    };
    let outcome = Outcome::failed(policy, &log, Some(message));
    let alloc = Counting::new(alloc, &liveness).figures();
    report(policy, figures, &log, outcome, alloc, cfg.dt)
}

/// What a report takes of the port onto the plant.
#[derive(Debug, Clone, Copy)]
struct PortFigures {
    mode: Mode,
    rejected: [u64; ipc::REJECTIONS],
    states_lost: u64,
}

fn report<V: Vector>(
    policy: &dyn Feedback<V>,
    port: PortFigures,
    log: &RunLog<V>,
    outcome: Outcome,
    alloc: AllocFigures,
    dt: f64,
) -> ControllerReport {
    let rows = rows_of(&log.records);
    let rejected = port.rejected;
    ControllerReport {
        mode: port.mode,
        status: outcome.status,
        message: outcome.message,
        time_to_reach_s: outcome.time_to_reach,
        steps: outcome.steps,
        replans: outcome.replans,
        policy: policy.name().to_string(),
        step_allocates: policy.step_allocates(),
        solver: SolverSummary::of(policy.solver_stats(), policy.solves()),
        planner: policy.planner_stats(),
        identify: policy
            .identification()
            .map(|(stats, fits)| IdentifyFigures::of(stats, fits, dt, None)),
        replan_us: log.replan_us.clone(),
        step_us: log.step_us.clone(),
        cycle_us: log.cycle_us.clone(),
        trajectory_sha256: sha256_hex(&trajectory_bytes(&rows, V::DIM)),
        alloc,
        rejected_messages: rejected.iter().sum(),
        rejected_by_reason: rejected_by_reason(&rejected),
        states_lost: port.states_lost,
        rows: log
            .seqs
            .iter()
            .zip(&rows)
            .map(|(seq, r)| ControllerRow::new(*seq, r))
            .collect(),
        frs: frs_snapshots(&log.frs),
    }
}

/// Whether the run ended on a termination request.
#[must_use]
pub fn interrupted(report: &ControllerReport) -> bool {
    report.status == Status::Interrupted
}
