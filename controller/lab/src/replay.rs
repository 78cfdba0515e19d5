//! Replaying a recording (`zonoreach run --record`, `plant-sim --record`; [`zonoreach_contract::record`])
//! against this build's controller: the one closed loop ([`control_loop`]) runs the policy
//! against the recorded states, through a [`PlantPort`] that hands it the states the recorded
//! controller answered, in the order it answered them, and compares every command it publishes
//! with the recorded one (sequence number, kind, and `u` by its bits).
//!
//! Which states: the ones the recorded commands answer (`apply` and `finish`, by their `seq`),
//! so a realtime run, where the controller answered the newest state of its queue and some
//! states never reached it, replays exactly as it ran; `hold`s answer refused states, which the
//! policy never saw, and are skipped; a last state with the end flag that nobody answered ends
//! the replay as it ended the run. The policy is built in-process (plans made at their request,
//! as `zonoreach simulate` makes them), so a run with `zonoreach.schedule.replan = "planner"` replays
//! identically as long as no plan of the recorded run was late (a late plan is adopted at a
//! later step, which only the recorded run's wall clock decided).
//!
//! The plant's side of a lockstep recording is replayed too ([`replay_plant`], unless
//! `--controller-only`): the plant library re-simulates the run from x0 under the recorded
//! commands, and every recorded state is compared with the re-simulated one by its bits
//! ("record A == resim(A)"). A realtime recording's plant side is not: which command the plant
//! applied in each period was decided by its clock.

use serde::Serialize;
use zonoreach_contract::handshake::Role;
use zonoreach_contract::ipc::{Command, CommandKind, Mode, PlantState, RunDescription};
use zonoreach_contract::record::Recorded;
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_core::{Dynamics, Vector};
use zonoreach_plant_sim::Plant;
use zonoreach_runtime::closed_loop::{Incoming, PlantPort, RunLog, control_loop};
use zonoreach_runtime::harness::Feedback;

/// A command as the report shows it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CommandView {
    /// The state it answers.
    pub seq: u64,
    /// `apply`, `finish` or `hold`.
    pub kind: &'static str,
    /// The input.
    pub u: f64,
}

impl CommandView {
    fn of(c: &Command) -> Self {
        Self {
            seq: c.header.seq,
            kind: kind_name(c.kind),
            u: c.u,
        }
    }
}

fn kind_name(kind: u32) -> &'static str {
    match kind {
        k if k == CommandKind::Apply as u32 => "apply",
        k if k == CommandKind::Finish as u32 => "finish",
        k if k == CommandKind::Hold as u32 => "hold",
        _ => "unknown",
    }
}

/// The first step where the replayed controller and the recording part.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Divergence {
    /// The step (0 first): the index among the recorded answers.
    pub step: usize,
    /// The state's sequence number.
    pub seq: u64,
    /// The recorded command (`None`: the recording has no more; the replay went on).
    pub recorded: Option<CommandView>,
    /// The replayed controller's command (`None`: it ended the run before the recording did).
    pub replayed: Option<CommandView>,
    /// The state both answered (the first `dim` entries).
    pub x: Vec<f64>,
}

/// The first recorded state that the re-simulated plant does not reproduce.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlantDivergence {
    /// The state's sequence number.
    pub seq: u64,
    /// The recorded state.
    pub recorded: Vec<f64>,
    /// The re-simulated state.
    pub resimulated: Vec<f64>,
}

/// The plant's side of a lockstep recording, re-simulated ([`replay_plant`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlantReplay {
    /// States compared.
    pub steps_compared: usize,
    /// Every recorded state was the re-simulated one, bit for bit.
    pub identical: bool,
    /// The first state that differs.
    pub divergence: Option<PlantDivergence>,
}

/// What a replay found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    /// The recording's pacing.
    pub mode: Mode,
    /// The policy replayed.
    pub policy: String,
    /// Recorded answers (`apply` and `finish`).
    pub recorded_steps: usize,
    /// Steps whose commands were compared.
    pub steps_compared: usize,
    /// `hold`s in the recording (answers to refused states, which the policy never saw).
    pub holds_skipped: usize,
    /// Every compared command was the recorded one, and both ended at the same step (and,
    /// where the plant's side was replayed, every state was the re-simulated one).
    pub identical: bool,
    /// The first step where the controller and the recording part.
    pub divergence: Option<Divergence>,
    /// The plant's side (lockstep recordings, unless `--controller-only`).
    pub plant: Option<PlantReplay>,
    /// The recording ends where the run did: with a `finish`, or a state with the end flag.
    /// False for a run that was interrupted, or a recording cut at a record boundary (which no
    /// single file shows).
    pub recording_complete: bool,
}

impl ReplayReport {
    /// "controller: identical over N steps" or its first divergence, and the plant's line.
    #[must_use]
    pub fn summary(&self) -> String {
        let plant = match &self.plant {
            None if self.mode == Mode::Realtime => {
                "; plant: not re-simulated (realtime: its clock chose the command of each period)"
                    .to_string()
            }
            None => String::new(),
            Some(p) => match &p.divergence {
                None => format!("; plant: identical over {} states", p.steps_compared),
                Some(d) => format!(
                    "; plant: the re-simulated state {} is {:?}, the recorded one {:?}",
                    d.seq, d.resimulated, d.recorded
                ),
            },
        };
        let end = if self.recording_complete {
            ""
        } else {
            "; NOTE: the recording ends before the run did (no finish, no end state): the run \
             was interrupted, or the files were cut at a record boundary"
        };
        format!("controller: {}{plant}{end}", self.controller_summary())
    }

    fn controller_summary(&self) -> String {
        let Some(d) = &self.divergence else {
            return format!(
                "identical over {} steps ({} policy, {} recording)",
                self.steps_compared,
                self.policy,
                self.mode.name()
            );
        };
        let show = |c: &Option<CommandView>, none: &str| match c {
            Some(c) => format!("{} u = {:?}", c.kind, c.u),
            None => none.to_string(),
        };
        format!(
            "first divergence at step {} (state seq {}, x = {:?}): recorded {}, replayed {}",
            d.step,
            d.seq,
            d.x,
            show(&d.recorded, "nothing (the recording ends here)"),
            show(
                &d.replayed,
                "nothing (the replayed controller ended the run)"
            )
        )
    }
}

/// Why a recording could not be replayed ([`check_scenario`], [`replay`], [`replay_plant`]).
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The recording has no controller description: the run never got past its handshake.
    #[error(
        "the recording has no controller description (controller-description.iox2 is empty): \
         the run never got past its handshake"
    )]
    NoControllerDescription,
    /// The scenario's model refuses its parameters; fix the scenario.
    #[error(transparent)]
    Model(#[from] zonoreach_core::ModelError),
    /// The recording is of another run; give the scenario and settings the run had.
    #[error(
        "the recording is of another run: {field}: recorded {recorded}, this replay {replay}; \
         give the scenario and the --set / --config values the run had"
    )]
    OtherRun {
        /// The first field that differs.
        field: zonoreach_contract::handshake::Field,
        /// The recorded value.
        recorded: zonoreach_contract::handshake::Value,
        /// This replay's value.
        replay: zonoreach_contract::handshake::Value,
    },
    /// A recorded answer's state is not in the recording: it is incomplete or out of order.
    #[error(
        "command.iox2 record {record} answers state {seq}, which is not in state.iox2 after the \
         states answered before it: the recording is incomplete or out of order"
    )]
    MissingState {
        /// The record number in command.iox2.
        record: usize,
        /// The state's sequence number.
        seq: u64,
    },
    /// The recording holds no answered state: there is nothing to replay.
    #[error(
        "the recording holds no answered state ({states} states, {commands} commands): the run \
         never got past its handshake, so there is nothing to replay"
    )]
    NothingToReplay {
        /// The recorded states.
        states: usize,
        /// The recorded commands.
        commands: usize,
    },
    /// The scenario's plant cannot be built (its model or x0).
    #[error(transparent)]
    PlantSetup(#[from] zonoreach_plant_sim::PlantSetupError),
    /// The plant refuses a recorded command: the recording is not of this plant.
    #[error("the plant refuses the recorded command {step} ({u}): {source}")]
    PlantRefuses {
        /// The command's index among the answers.
        step: usize,
        /// The command.
        u: f64,
        /// The plant's error.
        #[source]
        source: zonoreach_plant_sim::PlantError,
    },
}

/// Checks that `cfg` (the replay's scenario and settings) describes the recorded run: the
/// controller's recorded description against this configuration's, field by field. Returns the
/// recording's pacing.
///
/// # Errors
/// [`ReplayError::OtherRun`] naming the first field that differs and both values,
/// [`ReplayError::NoControllerDescription`] if the recording has no controller description,
/// [`ReplayError::Model`] if the scenario's model refuses its parameters.
pub fn check_scenario(rec: &Recorded, cfg: &ScenarioConfig) -> Result<Mode, ReplayError> {
    let Some(recorded) = rec.controller_descriptions.first().map(|t| t.msg) else {
        return Err(ReplayError::NoControllerDescription);
    };
    let mode = if recorded.mode == Mode::Realtime.code() {
        Mode::Realtime
    } else {
        Mode::Lockstep
    };
    let mine = RunDescription::of(cfg, mode, Role::Controller)?;
    if let Some((field, r, m)) = zonoreach_contract::handshake::first_difference(&recorded, &mine) {
        return Err(ReplayError::OtherRun {
            field,
            recorded: r,
            replay: m,
        });
    }
    Ok(mode)
}

/// The states the recorded controller answered, in order (and a last unanswered end state),
/// and the recorded answers.
///
/// # Errors
/// [`ReplayError::MissingState`] if a recorded answer's state is not in the recording,
/// [`ReplayError::NothingToReplay`] if the recording holds no answer and no end state (the run
/// never got past its handshake).
fn feed(rec: &Recorded) -> Result<(Vec<PlantState>, Vec<Command>, usize), ReplayError> {
    // The answers with their record numbers in command.iox2 (holds left out).
    let numbered: Vec<(usize, Command)> = rec
        .commands
        .iter()
        .map(|t| t.msg)
        .enumerate()
        .filter(|(_, c)| c.kind != CommandKind::Hold as u32)
        .collect();
    let answers: Vec<Command> = numbered.iter().map(|(_, c)| *c).collect();
    let holds = rec.commands.len() - answers.len();
    let mut states = Vec::with_capacity(answers.len() + 1);
    let mut from = 0;
    for (i, c) in numbered {
        // States are recorded in order: search on from the last one found.
        let seq = c.header.seq;
        let Some(k) = rec.states[from..]
            .iter()
            .position(|s| s.msg.header.seq == seq)
            .map(|k| k + from)
        else {
            return Err(ReplayError::MissingState { record: i, seq });
        };
        states.push(rec.states[k].msg);
        from = k;
    }
    if let Some(last) = rec.states.last()
        && last.msg.flags & PlantState::FLAG_END != 0
        && answers
            .last()
            .is_none_or(|c| c.header.seq < last.msg.header.seq)
    {
        states.push(last.msg);
    }
    if states.is_empty() {
        return Err(ReplayError::NothingToReplay {
            states: rec.states.len(),
            commands: rec.commands.len(),
        });
    }
    Ok((states, answers, holds))
}

/// The port the replay runs the loop against.
struct Replay<'a, V> {
    states: &'a [PlantState],
    answers: &'a [Command],
    next: usize,
    compared: usize,
    divergence: Option<Divergence>,
    _v: core::marker::PhantomData<V>,
}

impl<V: Vector> PlantPort<V> for Replay<'_, V> {
    type Error = core::convert::Infallible;
    /// A recording holds no plant refusals: the plant process reported them itself.
    type Failure = core::convert::Infallible;

    fn receive(&mut self) -> Result<Incoming<V, Self::Failure>, Self::Error> {
        // After a divergence, or past the recording's end, the replay stops.
        if self.divergence.is_some() || self.next >= self.states.len() {
            return Ok(Incoming::Interrupted);
        }
        let s = self.states[self.next];
        self.next += 1;
        let (seq, x) = (s.header.seq, V::from_fn(|i| s.x[i]));
        Ok(if s.flags & PlantState::FLAG_END != 0 {
            Incoming::End { seq, x }
        } else {
            Incoming::State { seq, x }
        })
    }

    fn publish(&mut self, seq: u64, kind: CommandKind, u: f64) -> Result<(), Self::Error> {
        let step = self.next - 1;
        let replayed = CommandView {
            seq,
            kind: kind_name(kind as u32),
            u,
        };
        let recorded = self.answers.get(step);
        let same = recorded.is_some_and(|c| {
            c.header.seq == seq && c.kind == kind as u32 && c.u.to_bits() == u.to_bits()
        });
        if same {
            self.compared += 1;
        } else if self.divergence.is_none() {
            let s = self.states[step];
            self.divergence = Some(Divergence {
                step,
                seq,
                recorded: recorded.map(CommandView::of),
                replayed: Some(replayed),
                x: s.x[..s.dim.min(4) as usize].to_vec(),
            });
        }
        Ok(())
    }
}

/// Replays `rec` against `policy` (built from `cfg`, which [`check_scenario`] has checked).
///
/// # Errors
/// A [`ReplayError`] if the recording is inconsistent (an answer to a state it does not hold).
pub fn replay<V: Vector>(
    policy: &mut dyn Feedback<V>,
    rec: &Recorded,
    cfg: &ScenarioConfig,
    mode: Mode,
) -> Result<ReplayReport, ReplayError> {
    let (states, answers, holds) = feed(rec)?;
    let recording_complete = answers
        .last()
        .is_some_and(|c| c.kind == CommandKind::Finish as u32)
        || states
            .last()
            .is_some_and(|s| s.flags & PlantState::FLAG_END != 0);
    let mut port = Replay::<V> {
        states: &states,
        answers: &answers,
        next: 0,
        compared: 0,
        divergence: None,
        _v: core::marker::PhantomData,
    };
    let mut log = RunLog::for_run(cfg.time_limit, cfg.dt, cfg.zonoreach.n_c);
    let Ok(_) = control_loop(policy, &mut port, cfg.dt, cfg.time_limit, &mut log, &mut ());
    let mut divergence = port.divergence.take();
    if divergence.is_none() && port.compared < answers.len() {
        // The replayed controller ended the run (or stopped answering) before the recording.
        let step = port.compared;
        let s = states[step.min(states.len() - 1)];
        divergence = Some(Divergence {
            step,
            seq: answers[step].header.seq,
            recorded: Some(CommandView::of(&answers[step])),
            replayed: None,
            x: s.x[..s.dim.min(4) as usize].to_vec(),
        });
    }
    Ok(ReplayReport {
        mode,
        policy: policy.name().to_string(),
        recorded_steps: answers.len(),
        steps_compared: port.compared,
        holds_skipped: holds,
        identical: divergence.is_none(),
        divergence,
        plant: None,
        recording_complete,
    })
}

/// Re-simulates the plant's side of a lockstep recording: the plant of `dynamics` from the
/// scenario's x0 (wrapped, as [`check_scenario`] checked against the recording), each recorded
/// `apply` applied in turn, every recorded state compared with the plant's by its bits, until
/// the recorded `finish` (or the first difference).
///
/// # Errors
/// A [`ReplayError`] if the recording is inconsistent, the plant cannot be built
/// ([`ReplayError::PlantSetup`]) or it refuses a recorded command
/// ([`ReplayError::PlantRefuses`]).
pub fn replay_plant<D: Dynamics + zonoreach_contract::scenario::FromModel>(
    _dynamics: D,
    rec: &Recorded,
    cfg: &ScenarioConfig,
) -> Result<PlantReplay, ReplayError> {
    let (states, answers, _) = feed(rec)?;
    // The scenario's plant, with its `[plant]` disturbance, noise and seed: the published states
    // are compared.
    let mut plant = Plant::<D>::for_scenario(cfg)?;
    let n = D::State::DIM;
    let mut compared = 0;
    for (k, s) in states.iter().enumerate() {
        let x = plant.measured();
        if (0..n).any(|i| x[i].to_bits() != s.x[i].to_bits()) || s.header.seq != k as u64 {
            return Ok(PlantReplay {
                steps_compared: compared,
                identical: false,
                divergence: Some(PlantDivergence {
                    seq: s.header.seq,
                    recorded: s.x[..n].to_vec(),
                    resimulated: (0..n).map(|i| x[i]).collect(),
                }),
            });
        }
        compared += 1;
        match answers.get(k) {
            Some(c) if c.kind == CommandKind::Apply as u32 => {
                plant
                    .step(c.u)
                    .map_err(|source| ReplayError::PlantRefuses {
                        step: k,
                        u: c.u,
                        source,
                    })?;
            }
            _ => break,
        }
    }
    Ok(PlantReplay {
        steps_compared: compared,
        identical: true,
        divergence: None,
    })
}
