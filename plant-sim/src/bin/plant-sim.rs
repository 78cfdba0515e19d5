//! `plant-sim`: the plant process. Publishes the plant state on `zonoreach/<run-id>/state`,
//! receives commands on `zonoreach/<run-id>/command`, integrates with the same library code as
//! `zonoreach simulate` (RK4 under zero-order hold).
//!
//! ```text
//! plant-sim [OPTIONS] --run-id <ID> <SCENARIO>
//! ```
//!
//! The command line is clap's ([`args::Cli`]): the options it shares with `controller` are
//! `zonoreach_transport::rig_args::RigArgs`; `--report`, `--max-missed` and `--safe-u` are its
//! own. `plant-sim --help` explains each, with examples.
//!
//! First the handshake (contract v2): it waits, bounded by `--startup-timeout-ms`, for the
//! controller's run description on `zonoreach/<run-id>/controller-description`, answers it with
//! its own and compares them; a difference ends the run naming the field and both values. It
//! answers every later description too (a realtime controller started again).
//!
//! - `lockstep`: after publishing state k it waits (bounded by `--timeout-ms`; state 0 by
//!   `--startup-timeout-ms` until the controller is heard from) for the command
//!   that answers k, then steps. Deterministic: bit-identical to `zonoreach simulate`. It ends
//!   when the controller sends `Finish`; it fails if the controller dies or stays silent (the
//!   wait counts only the time this process ran: stopped with the controller, e.g. Ctrl-Z on
//!   the rig, it blames nobody; `zonoreach_transport::awake`).
//! - `realtime`: state k is published at the absolute deadline start + k dt; the plant then
//!   steps with the command that answered k if it arrived before the next deadline, else it
//!   holds the last command (counted as missed; a command answering an older state counts as
//!   late and becomes the held command). After `--max-missed` consecutive periods without any
//!   command it applies `--safe-u` (flagged in the state and counted) until commands return —
//!   a controller started again with the same run id reconnects and the run continues. It ends
//!   on `Finish` or at the scenario's time limit (the last state carries `FLAG_END`). A state
//!   published more than half a period late (this process was stopped or not scheduled)
//!   restarts the schedule from it: the controller gets whole periods again, and the lost time
//!   is counted as the plant's (`schedule_restarts`, `schedule_lost_s`), never as periods the
//!   controller missed.
//!
//! Either way it writes a JSON report (`--report`): what it applied, on-time / late / missed
//! commands, safe-command periods and the round trip from state publish to command receipt.
//! `--record DIR` records every state it publishes, every command it receives and both run
//! descriptions into a new directory, in iceoryx2's record format (`zonoreach replay`).

#[path = "plant-sim/args.rs"]
mod args;

use args::{Args, Cli};
use core::time::Duration;
use iceoryx2::prelude::*;
use std::process::ExitCode;
use std::time::Instant;
use zonoreach_contract::ipc::{
    self, Command, CommandKind, Header, Mode, PlantState, Rejection, SystemId,
};
use zonoreach_contract::report::{
    PlantFigures, PlantReport, PlantRow, PlantStatus, SafeEpisode, rejected_by_reason, write_json,
};
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_contract::stats::Percentiles;
use zonoreach_contract::with_model;
use zonoreach_core::{Dynamics, Vector};
use zonoreach_plant_sim::Plant;
use zonoreach_transport::awake::AwakeDeadline;
use zonoreach_transport::endpoint;
use zonoreach_transport::recorder::{self, Recording};
use zonoreach_transport::rig_args;

/// Which command a period got.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Got {
    /// The one answering this state, before the next deadline.
    OnTime,
    /// Only one answering an older state.
    Late,
    /// None.
    Nothing,
}

/// What the plant did, for the report.
struct Log {
    rows: Vec<PlantRow>,
    rtt_us: Vec<f64>,
    on_time: u64,
    late: u64,
    missed: u64,
    holds: u64,
    safe_steps: u64,
    first_safe_t: Option<f64>,
    safe_episodes: Vec<SafeEpisode>,
    overruns: u64,
    schedule_restarts: u64,
    schedule_lost: Duration,
    rejected: [u64; ipc::REJECTIONS],
}

impl Log {
    fn new(capacity: usize) -> Self {
        Self {
            rows: Vec::with_capacity(capacity),
            rtt_us: Vec::with_capacity(capacity),
            on_time: 0,
            late: 0,
            missed: 0,
            holds: 0,
            safe_steps: 0,
            first_safe_t: None,
            safe_episodes: Vec::new(),
            overruns: 0,
            schedule_restarts: 0,
            schedule_lost: Duration::ZERO,
            rejected: [0; ipc::REJECTIONS],
        }
    }
    fn reject(&mut self, r: Rejection) {
        self.rejected[r.index()] += 1;
    }
    fn rejected_total(&self) -> u64 {
        self.rejected.iter().sum()
    }
    fn rejected_summary(&self) -> String {
        Rejection::ALL
            .iter()
            .filter(|r| self.rejected[r.index()] > 0)
            .map(|r| format!("{} x {}", self.rejected[r.index()], r.name()))
            .collect::<Vec<_>>()
            .join(", ")
    }
    fn row<V: Vector>(&mut self, k: u64, dt: f64, x: V, u: f64, safe: bool, got: Got) {
        let mut xs = [0.0; 4];
        for i in 0..V::DIM {
            xs[i] = x[i];
        }
        self.rows.push(PlantRow {
            seq: k,
            t: k as f64 * dt,
            x: xs,
            u,
            safe,
            answered: got == Got::OnTime,
            late: got == Got::Late,
        });
    }
}

struct Rig<'a> {
    node: &'a Node<ipc::Transport>,
    cfg: &'a Config,
    publisher: endpoint::Publisher<PlantState>,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Transport, Command, ()>,
    /// The handshake's ports: every controller description is answered, also during the run.
    descriptions: endpoint::Descriptions,
    /// `--record`: every message published and received, in iceoryx2's record format.
    recording: core::cell::RefCell<Option<Recording>>,
    system: SystemId,
    /// `ipc::dt_ns` of the run's dt: every `sim_time_ns` is k times it.
    dt_ns: u64,
    controller_name: String,
}

impl Rig<'_> {
    fn publish(&self, msg: PlantState) -> Result<(), String> {
        endpoint::publish(&self.publisher, msg).map_err(|e| e.to_string())?;
        self.record(|r| r.state(&msg)).map_err(|e| e.to_string())
    }
    /// Writes to the recording, if there is one.
    fn record(
        &self,
        f: impl FnOnce(&mut Recording) -> Result<(), recorder::RecordingError>,
    ) -> Result<(), recorder::RecordingError> {
        match self.recording.borrow_mut().as_mut() {
            Some(r) => f(r),
            None => Ok(()),
        }
    }
    /// Answers the controller's descriptions (a realtime controller started again sends a new
    /// one); a mismatch ends the run, after the controller has had the answer.
    fn answer_descriptions(&self) -> Result<usize, String> {
        self.descriptions
            .answer_with(&mut |d| self.record(|r| r.description(d)))
            .map_err(|e| e.to_string())
            .inspect_err(|_| self.linger())
    }

    /// After a failed handshake: keeps the ports (and the answer in them) until the controller
    /// has left, at most 1 s.
    fn linger(&self) {
        let deadline = Instant::now() + Duration::from_secs(1);
        while Instant::now() < deadline
            && endpoint::peer(self.cfg, &self.controller_name) == Ok(endpoint::Peer::Alive)
        {
            if endpoint::wait(self.node, Duration::from_millis(1)).is_err() {
                return;
            }
        }
    }

    fn receive(&self, log: &mut Log) -> Result<Option<Command>, String> {
        self.answer_descriptions()?;
        loop {
            let Some(s) = self
                .subscriber
                .receive()
                .map_err(|e| format!("iceoryx2 could not receive a command: {e:?}"))?
            else {
                return Ok(None);
            };
            let c = *s;
            self.record(|r| r.command(&c)).map_err(|e| e.to_string())?;
            match ipc::check_command(&c, self.system, self.dt_ns) {
                Ok(()) if c.kind == CommandKind::Hold as u32 => log.holds += 1,
                Ok(()) => return Ok(Some(c)),
                Err(r) => log.reject(r),
            }
        }
    }
}

fn run<D: Dynamics + zonoreach_contract::scenario::FromModel>(
    d: D,
    cfg: &ScenarioConfig,
    args: &Args,
    node: &Node<ipc::Transport>,
    icfg: &Config,
) -> Result<PlantReport, String> {
    let system = SystemId::of(cfg.system);
    let mine =
        ipc::RunDescription::of(cfg, args.mode, ipc::Role::Plant).map_err(|e| e.to_string())?;
    let descriptions =
        endpoint::Descriptions::open(node, &args.run_id, mine).map_err(|e| e.to_string())?;
    let (state_svc, command_svc) =
        endpoint::services(node, &args.run_id).map_err(|e| e.to_string())?;
    let recording = match &args.record {
        Some(dir) => Some(
            recorder::services(node, &args.run_id)
                .and_then(|services| Recording::create(dir, services))
                .map_err(|e| e.to_string())?,
        ),
        None => None,
    };
    let rig = Rig {
        node,
        cfg: icfg,
        publisher: state_svc
            .publisher_builder()
            .create()
            .map_err(|e| format!("state publisher: {e:?}"))?,
        subscriber: command_svc
            .subscriber_builder()
            // The plant drains its commands at every wait: a deep queue loses none (and so
            // neither does its recording) when it is descheduled across periods.
            .buffer_size(endpoint::RECORDER_QUEUE)
            .create()
            .map_err(|e| format!("command subscriber: {e:?}"))?,
        descriptions,
        recording: core::cell::RefCell::new(recording),
        system,
        dt_ns: ipc::dt_ns(cfg.dt),
        controller_name: format!("controller-{}", args.run_id),
    };
    let _ = d; // the controller's model; the plant runs its own (`[plant.mismatch]`)
    let mut plant = Plant::<D>::for_scenario(cfg).map_err(|e| e.to_string())?;
    let max_steps = ipc::periods_within(cfg.time_limit, cfg.dt);
    let mut log = Log::new(max_steps as usize + 2);

    handshake(&rig, &command_svc, args)?;
    let status = step_loop(&rig, &mut plant, cfg, args, &mut log, max_steps)?;
    if log.rejected_total() > 0 {
        eprintln!(
            "plant-sim: rejected {} commands ({})",
            log.rejected_total(),
            log.rejected_summary()
        );
    }
    Ok(PlantReport {
        mode: args.mode,
        status,
        steps: plant.steps(),
        dt: cfg.dt,
        ipc: PlantFigures {
            rtt_us: Percentiles::of(&mut log.rtt_us),
            commands_on_time: log.on_time,
            commands_late: log.late,
            periods_missed: log.missed,
            holds_received: log.holds,
            safe_command: args.safe_u,
            max_missed: args.max_missed,
            safe_steps: log.safe_steps,
            first_safe_t: log.first_safe_t,
            safe_episodes: log.safe_episodes,
            deadline_overruns: log.overruns,
            schedule_restarts: log.schedule_restarts,
            schedule_lost_s: log.schedule_lost.as_secs_f64(),
            rejected_commands: log.rejected.iter().sum(),
        },
        rejected_by_reason: rejected_by_reason(&log.rejected),
        rows: log.rows,
        true_final_state: {
            let x = plant.state();
            (0..D::State::DIM).map(|i| x[i]).collect()
        },
    })
}

/// The handshake, bounded by the start-up wait: the controller's description, answered with
/// ours and compared (a controller of contract version 1, or none in time, ends the run).
fn handshake(
    rig: &Rig<'_>,
    command_svc: &endpoint::Service<Command>,
    args: &Args,
) -> Result<(), String> {
    let deadline = Instant::now() + args.startup_timeout;
    let mut v1_since: Option<Instant> = None;
    while rig.answer_descriptions()? == 0 {
        let now = Instant::now();
        // A command publisher without a description publisher (a version-2 controller makes
        // its description publisher first): a controller of contract version 1.
        if command_svc.dynamic_config().number_of_publishers() > 0
            && rig.descriptions.peer_publishers() == 0
        {
            // ... from the controller's node (not, say, `iox2 service replay` onto the run).
            if now.duration_since(*v1_since.get_or_insert(now)) > Duration::from_millis(500)
                && endpoint::peer(rig.cfg, &rig.controller_name) == Ok(endpoint::Peer::Alive)
            {
                return Err(format!(
                    "a controller publishes commands but no run description: it speaks contract \
                     version 1, this plant version {} (IPC-CONTRACT.md, \"Handshake\"); use a \
                     controller of version {}",
                    ipc::CONTRACT_VERSION,
                    ipc::CONTRACT_VERSION
                ));
            }
        } else {
            v1_since = None;
        }
        if now > deadline {
            return Err(format!(
                "no controller sent its run description on zonoreach/{}/controller-description \
                 within {} ms (--startup-timeout-ms); start `controller {} --run-id {}`",
                args.run_id,
                args.startup_timeout.as_millis(),
                args.scenario,
                args.run_id
            ));
        }
        endpoint::wait(rig.node, Duration::from_millis(1))
            .map_err(|_| "terminated while waiting for the controller".to_string())?;
    }
    Ok(())
}

/// The plant's one stepping loop: publish state k, wait for its answer, step. The pacing only
/// changes how long it waits and what a missing answer means:
///
/// - lockstep: the answer to k is awaited (bounded by `--timeout-ms`; state 0's by
///   `--startup-timeout-ms` until the controller is heard from; with liveness checks of the
///   controller's node); a command for another state is rejected;
/// - realtime: the wait ends at the absolute deadline start + (k + 1) dt; then the plant steps
///   with the answer to k, else the newest late command, else holds the last one, and after
///   `--max-missed` silent periods applies `--safe-u`. At the time limit the last state carries
///   `FLAG_END`.
fn step_loop<D: Dynamics>(
    rig: &Rig<'_>,
    plant: &mut Plant<D>,
    cfg: &ScenarioConfig,
    args: &Args,
    log: &mut Log,
    max_steps: u64,
) -> Result<PlantStatus, String> {
    let realtime = args.mode == Mode::Realtime;
    let mut schedule = Schedule::new(Instant::now(), Duration::from_secs_f64(cfg.dt));
    let mut hold = Hold {
        held: args.safe_u,
        silent_periods: 0,
        safe_last: false,
    };
    loop {
        let k = plant.steps();
        // The published state: the true state plus the `[plant.noise]`.
        let x = plant.measured();
        let end = realtime && k >= max_steps;
        let flags = if hold.safe_last {
            PlantState::FLAG_SAFE_COMMAND
        } else {
            0
        } | if end { PlantState::FLAG_END } else { 0 };
        // The schedule's view of the publish: before the recording's write, so a slow disk is
        // not taken for a stop of this process.
        let t_pub = Instant::now();
        rig.publish(state_message(rig, k, x, flags))?;
        if end {
            log.row(k, cfg.dt, x, 0.0, false, Got::Nothing);
            return Ok(PlantStatus::TimeLimit);
        }
        // Lockstep: the first answer may take the controller's start-up (and its first plan),
        // so state 0 waits the start-up wait until the controller is heard from (a hold or a
        // rejected command: it is there), every later state the in-run silence timeout.
        let heard_before = log.holds + log.rejected_total();
        let startup_wait = k == 0;
        let answer_wait = if startup_wait {
            args.startup_timeout
        } else {
            args.timeout
        };
        if realtime && t_pub > schedule.due(k + 1) {
            log.overruns += 1;
        }
        if realtime {
            schedule.restart_if_late(k, t_pub, log);
        }
        let deadline = if realtime {
            schedule.due(k + 1)
        } else {
            t_pub + answer_wait
        };
        let mut wait = Wait {
            k,
            t_pub,
            deadline: AwakeDeadline::new(t_pub, deadline.saturating_duration_since(t_pub)),
            startup_wait,
            answer_wait,
            heard_before,
            next_check: t_pub + Duration::from_millis(50),
            next_resend: t_pub + Duration::from_millis(50),
            answer: None,
            late: None,
        };
        if let Some(status) = await_answer(rig, cfg, args, log, &mut wait, x, &hold)? {
            return Ok(status);
        }
        let t = k as f64 * cfg.dt;
        let (applied, safe) = hold.settle(wait.answer, wait.late, t, args, rig, log);
        let got = match (wait.answer, wait.late) {
            (Some(_), _) => Got::OnTime,
            (None, Some(_)) => Got::Late,
            (None, None) => Got::Nothing,
        };
        log.row(k, cfg.dt, x, applied, safe, got);
        plant.step(applied).map_err(|e| e.to_string())?;
    }
}

/// Realtime: the plant's schedule, state k due at `anchor + (k - anchor_k) period`. A state
/// published more than half a period after it was due (the plant itself was stopped, e.g.
/// SIGSTOP, or descheduled) restarts the schedule from that state: every period then gives
/// the controller its whole length, and the lost time is counted as the plant's
/// (`schedule_restarts`, `schedule_lost_s`), not as periods the controller missed.
struct Schedule {
    anchor: Instant,
    anchor_k: u64,
    period: Duration,
}

impl Schedule {
    fn new(start: Instant, period: Duration) -> Self {
        Self {
            anchor: start,
            anchor_k: 0,
            period,
        }
    }

    /// When state `k` is due (`k` before the anchor: the anchor).
    fn due(&self, k: u64) -> Instant {
        let n = u32::try_from(k.saturating_sub(self.anchor_k)).unwrap_or(u32::MAX);
        self.anchor + self.period.saturating_mul(n)
    }

    /// Restarts the schedule from state `k`, published at `t_pub`, if that was more than half a
    /// period after `k` was due.
    fn restart_if_late(&mut self, k: u64, t_pub: Instant, log: &mut Log) {
        let late = t_pub.saturating_duration_since(self.due(k));
        if late <= self.period / 2 {
            return;
        }
        log.schedule_restarts += 1;
        log.schedule_lost += late;
        eprintln!(
            "plant-sim: state {k} went out {:.1} ms late (this process was stopped or not \
             scheduled); the schedule restarts from it",
            late.as_secs_f64() * 1e3
        );
        self.anchor = t_pub;
        self.anchor_k = k;
    }
}

/// The state message of step `k` publishing `x` with `flags`.
fn state_message<V: Vector>(rig: &Rig<'_>, k: u64, x: V, flags: u32) -> PlantState {
    let n = V::DIM;
    let mut m = PlantState {
        header: Header::new(
            rig.system,
            k,
            ipc::sim_time_ns(k, rig.dt_ns).unwrap_or(u64::MAX),
        ),
        dim: n as u32,
        flags,
        x: [0.0; ipc::MAX_STATE_DIM],
    };
    for i in 0..n {
        m.x[i] = x[i];
    }
    m
}

/// The command the plant falls back on across periods ([`step_loop`]).
struct Hold {
    /// The last command received (at first `--safe-u`).
    held: f64,
    /// Consecutive periods without a command.
    silent_periods: u32,
    /// Whether the last period applied `--safe-u`.
    safe_last: bool,
}

impl Hold {
    /// Ends the period at time `t` that got `answer` (to its state) and `late` (the newest
    /// command answering an older one): counts it, holds the command, and enters or leaves the
    /// safe command after `--max-missed` silent periods. Returns the input to apply and whether
    /// it is the safe one.
    fn settle(
        &mut self,
        answer: Option<f64>,
        late: Option<f64>,
        t: f64,
        args: &Args,
        rig: &Rig<'_>,
        log: &mut Log,
    ) -> (f64, bool) {
        let u = match (answer, late) {
            (Some(u), _) => {
                log.on_time += 1;
                Some(u)
            }
            (None, l) => {
                log.missed += 1;
                l
            }
        };
        if let Some(u) = u {
            self.held = u;
            self.silent_periods = 0;
        } else {
            self.silent_periods = self.silent_periods.saturating_add(1);
        }
        let silent_periods = self.silent_periods;
        let safe = silent_periods >= args.max_missed;
        if safe && !self.safe_last {
            log.first_safe_t.get_or_insert(t);
            log.safe_episodes.push(SafeEpisode {
                from_t: t,
                to_t: None,
            });
            eprintln!(
                "plant-sim: no command for {silent_periods} periods at t = {t:.3} s; applying the \
                 safe command u = {:?}",
                args.safe_u
            );
            // The controller may have died: release its stale resources so a new one can
            // connect cleanly.
            endpoint::cleanup_dead_nodes(rig.cfg);
        }
        if !safe
            && self.safe_last
            && let Some(e) = log.safe_episodes.last_mut()
        {
            e.to_t = Some(t);
        }
        let applied = if safe { args.safe_u } else { self.held };
        if safe {
            log.safe_steps += 1;
        }
        self.safe_last = safe;
        (applied, safe)
    }
}

/// One period's wait for the answer to state `k` ([`step_loop`]).
struct Wait {
    k: u64,
    /// When state k was published.
    t_pub: Instant,
    /// When the wait ends (realtime: the next period; lockstep: the answer's timeout, counting
    /// only the time this process ran: [`AwakeDeadline`]).
    deadline: AwakeDeadline,
    /// Lockstep state 0: the wait is still the start-up wait (the controller not heard from).
    startup_wait: bool,
    /// The wait's bound at the start.
    answer_wait: Duration,
    /// Holds and rejected commands before the wait (more: the controller is there).
    heard_before: u64,
    /// Lockstep: the next liveness check of the controller.
    next_check: Instant,
    /// Lockstep: the next publish again of state 0 until it is answered.
    next_resend: Instant,
    /// The command answering state k.
    answer: Option<f64>,
    /// The newest `Apply` answering an older state.
    late: Option<f64>,
}

/// What a drain of the commands found ([`Wait::drain`]).
enum Drained {
    /// Nothing that ends the wait.
    Empty,
    /// Lockstep: the answer to k.
    Answered,
    /// The controller ended the run.
    Finished,
}

/// Waits for the answer to state `wait.k` (published as `x`), draining the commands as they
/// come, until the answer (lockstep) or the deadline (realtime). `Some` status: the run ended
/// during the wait (finished or interrupted), its last row logged.
fn await_answer<V: Vector>(
    rig: &Rig<'_>,
    cfg: &ScenarioConfig,
    args: &Args,
    log: &mut Log,
    wait: &mut Wait,
    x: V,
    hold: &Hold,
) -> Result<Option<PlantStatus>, String> {
    let realtime = args.mode == Mode::Realtime;
    let k = wait.k;
    loop {
        match wait.drain(rig, realtime, log)? {
            Drained::Finished => {
                log.row(k, cfg.dt, x, 0.0, false, Got::OnTime);
                return Ok(Some(PlantStatus::Finished));
            }
            Drained::Answered => return Ok(None),
            Drained::Empty => {}
        }
        let now = Instant::now();
        if !realtime {
            wait.lockstep_checks(rig, args, log, now, x)?;
        }
        if now >= wait.deadline.at() {
            if realtime {
                return Ok(None);
            }
            return Err(wait.timeout_error(args, log));
        }
        let pause = wait.pause(realtime, now);
        let interrupted = endpoint::wait(rig.node, pause).is_err();
        if !realtime {
            // Lockstep: time this process was stopped does not count against the controller.
            wait.deadline.after_wait(Instant::now(), pause);
        }
        if interrupted {
            let (u, safe) = if realtime {
                (hold.held, hold.safe_last)
            } else {
                (0.0, false)
            };
            log.row(k, cfg.dt, x, u, safe, Got::Nothing);
            return Ok(Some(PlantStatus::Interrupted));
        }
    }
}

impl Wait {
    /// Reads every command waiting: the answer to k (its round trip timed), late answers to
    /// older states, rejections of the rest.
    fn drain(&mut self, rig: &Rig<'_>, realtime: bool, log: &mut Log) -> Result<Drained, String> {
        let k = self.k;
        while let Some(c) = rig.receive(log)? {
            let seq = c.header.seq;
            let finish = c.kind == CommandKind::Finish as u32;
            if !realtime && seq != k {
                log.reject(Rejection::Sequence);
            } else if realtime && finish && seq <= k {
                // The controller ended the run, answering this state or (late) an older
                // one.
                return Ok(Drained::Finished);
            } else if seq == k {
                if self.answer.is_none() {
                    log.rtt_us.push(self.t_pub.elapsed().as_secs_f64() * 1e6);
                }
                if finish {
                    log.on_time += 1;
                    return Ok(Drained::Finished);
                }
                self.answer = Some(c.u);
                if !realtime {
                    return Ok(Drained::Answered);
                }
            } else if seq < k {
                log.late += 1;
                if c.kind == CommandKind::Apply as u32 {
                    self.late = Some(c.u);
                }
            } else {
                log.reject(Rejection::Sequence);
            }
        }
        Ok(Drained::Empty)
    }

    /// Lockstep, between drains: ends state 0's start-up wait once the controller is heard
    /// from, publishes the first state `x` again until it is answered, and checks now and then
    /// that the controller is alive.
    fn lockstep_checks<V: Vector>(
        &mut self,
        rig: &Rig<'_>,
        args: &Args,
        log: &Log,
        now: Instant,
        x: V,
    ) -> Result<(), String> {
        if self.startup_wait && log.holds + log.rejected_total() > self.heard_before {
            self.startup_wait = false;
            self.deadline.shorten_to(now + args.timeout);
        }
        if log.on_time == 0 && now > self.next_resend {
            // Until the first answer, another subscriber (an observer) may have started
            // us before the controller subscribed, and a subscriber sees only what is
            // published after it connects: publish the first state again. The
            // controller ignores an exact repeat of the state it already has.
            self.next_resend = now + Duration::from_millis(50);
            rig.publish(state_message(rig, self.k, x, 0))?;
        }
        if now > self.next_check {
            // Silent for a while: is the controller still there?
            self.next_check = now + Duration::from_millis(50);
            let peer = endpoint::peer(rig.cfg, &rig.controller_name).map_err(|e| {
                format!("cannot list the iceoryx2 nodes to check on the controller: {e:?}")
            })?;
            if peer == endpoint::Peer::Dead {
                endpoint::cleanup_dead_nodes(rig.cfg);
                return Err(format!(
                    "the controller process died (its iceoryx2 node is dead) while state \
                     {} waited for its answer",
                    self.k
                ));
            }
        }
        Ok(())
    }

    /// The error of a lockstep wait that timed out, naming the option that bounds it.
    fn timeout_error(&self, args: &Args, log: &Log) -> String {
        let why = if log.rejected_total() > 0 {
            format!("; its commands were rejected: {}", log.rejected_summary())
        } else {
            String::new()
        };
        format!(
            "controller did not answer state {} within {} ms ({}){why}",
            self.k,
            if self.startup_wait {
                self.answer_wait.as_millis()
            } else {
                args.timeout.as_millis()
            },
            if self.startup_wait {
                "--startup-timeout-ms"
            } else {
                "--timeout-ms"
            }
        )
    }

    /// How long to sleep before the next drain.
    fn pause(&self, realtime: bool, now: Instant) -> Duration {
        if realtime && self.answer.is_some() {
            // Answered on time: nothing more is due before the deadline (a repeat of the
            // answer is read at the next drain), so sleep through to it instead of polling.
            self.deadline.at().saturating_duration_since(now)
        } else if realtime {
            self.deadline
                .at()
                .saturating_duration_since(now)
                .min(Duration::from_micros(50))
        } else {
            Duration::from_micros(10)
        }
    }
}

fn main() -> ExitCode {
    // iceoryx2 warns when no config file exists; the defaults are what we want.
    set_log_level(LogLevel::Error);
    // Dies with the launcher (its SIGTERM ends the run; see `start` for the report).
    let parent = zonoreach_transport::rt::die_with_parent();
    // `--help` and `-h` exit 0 here, a usage error exits 2 naming the option.
    let args = Args::from(rig_args::parse::<Cli>());
    match start(&args, parent) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("plant-sim: error: {e}");
            ExitCode::from(2)
        }
    }
}

/// The scenario of the run, and every check that can be made before anything starts.
fn load(args: &Args) -> Result<ScenarioConfig, String> {
    let cfg = ScenarioConfig::load_from(&args.scenario, args.config.as_deref(), &args.set)
        .map_err(|e| e.to_string())?;
    let (in_box_lo, in_box_hi) = (-cfg.model.u_max, cfg.model.u_max);
    if !(in_box_lo..=in_box_hi).contains(&args.safe_u) {
        return Err(format!(
            "--safe-u {:?} is outside the input box [{in_box_lo:?}, {in_box_hi:?}]",
            args.safe_u
        ));
    }
    if let Some(path) = &args.report {
        zonoreach_contract::report::check_writable(path).map_err(|e| e.to_string())?;
    }
    if let Some(dir) = &args.record {
        zonoreach_transport::recorder::check_new_dir(dir).map_err(|e| e.to_string())?;
    }
    if args.mode == Mode::Realtime {
        cfg.check_realtime_timeout(args.timeout.as_millis() as u64)
            .map_err(|e| e.to_string())?;
    }
    args.rt.check().map_err(|e| e.to_string())?;
    Ok(cfg)
}

/// The run: the checks, the node, the stepping loop, the report. `parent` is the launcher's
/// pid ([`zonoreach_transport::rt::die_with_parent`]).
fn start(args: &Args, parent: i32) -> Result<(), String> {
    let cfg = load(args)?;
    let (icfg, node) = endpoint::open("plant", &args.run_id).map_err(|e| e.to_string())?;
    // Pinning, SCHED_FIFO, mlockall: warnings, not errors, where the system refuses.
    args.rt.apply().map_err(|e| e.to_string())?;
    if !args.quiet {
        eprintln!(
            "plant-sim: run {id} ({scenario}, {mode}): waiting for the controller, e.g. \
             `controller {scenario} --run-id {id} --mode {mode} --report FILE`",
            id = args.run_id,
            scenario = args.scenario,
            mode = args.mode.name(),
        );
    }
    let report = cfg
        .model()
        .map_err(|e| e.to_string())
        .and_then(|model| with_model!(model, d => run(d, &cfg, args, &node, &icfg)));
    // Drop the node and its ports before the report, then leave nothing of the run behind
    // if this was its last process.
    drop(node);
    endpoint::release_domain(&icfg);
    let report = report?;
    if report.status == PlantStatus::Interrupted && zonoreach_transport::rt::parent_gone(parent) {
        // The launcher died: nobody will read the report, which would be left behind.
        return Err("the parent process (the launcher) died; the run ended, no report".into());
    }
    if let Some(path) = &args.report {
        write_json(path, &report).map_err(|e| e.to_string())?;
    }
    if !args.quiet {
        let status = match report.status {
            PlantStatus::Finished => "finished (the controller ended the run)",
            PlantStatus::TimeLimit => "time limit",
            PlantStatus::Interrupted => "interrupted",
        };
        eprintln!(
            "plant-sim: {status} after {} steps of {:?} s{}",
            report.steps,
            report.dt,
            args.report
                .as_ref()
                .map_or_else(String::new, |p| format!("; report in {p}"))
        );
    }
    if report.status == PlantStatus::Interrupted {
        return Err("terminated by a signal; report written".into());
    }
    Ok(())
}
