//! Replaying a recording (`zonoreach run --record`, `plant-sim --record`; [`zonoreach_contract::record`])
//! against this build's controller, comparing every byte the live controller would have seen and
//! every byte it would have published.
//!
//! **The run descriptions** ([`check_scenario`]): every recorded controller description must be
//! the one this replay's controller publishes (the rules of the contract, then every field, by
//! bits), and every recorded plant description must pass the live controller's judgement
//! (`handshake::judge`: the rules, then every field against this replay's description). A
//! difference is a refusal ([`ReplayError`]) naming the file, the record, the field and both
//! values: the live controller of this scenario would have ended the run at the handshake,
//! before state 0, so there is nothing to compare.
//!
//! **The controller's side** ([`replay`]): the one closed loop
//! ([`control_loop`](zonoreach_runtime::closed_loop::control_loop)) runs the policy through a
//! [`PlantPort`](zonoreach_runtime::closed_loop::PlantPort) that does with each recorded state
//! what the live controller's port does ([`zonoreach_contract::ipc::StateGate`], the same
//! decision): an exact repeat of the last accepted state is ignored, any other state is checked
//! (magic, version, system, seq, `sim_time_ns`, dim, finite values, the entries of x past dim
//! +0.0, no unknown flag) and either handed to the policy or rejected, which the live
//! controller answers with a `hold`. Every command this build's controller would publish, the
//! holds included, is compared with the recorded one in every field (magic, version, system,
//! seq, `sim_time_ns`, kind, reserved, `u` by its bits); the first difference is the
//! divergence, with the reason named. Which states: lockstep, every recorded state in order
//! (the controller sees them all); realtime, the ones the recorded commands answer or hold, in
//! their order (the controller answered the newest state of its queue, and some never reached
//! it), and every other recorded state is checked too: one the controller would reject, with no
//! hold for it, is a divergence. A last state with the end flag that nobody answered ends the
//! replay as it ended the run. The policy is built in-process (plans made at their request, as
//! `zonoreach simulate` makes them), so a run with `zonoreach.schedule.replan = "planner"`
//! replays identically as long as no plan of the recorded run was late (a late plan is adopted
//! at a later step, which only the recorded run's wall clock decided).
//!
//! **The plant's side** ([`replay_plant`], unless `--controller-only`): every recorded state
//! must be, in every byte, the message the plant library publishes. Lockstep: re-simulated from
//! x0 under the recorded commands the plant accepts ("record A == resim(A)"). Realtime: which
//! command the plant applied in each period was its clock's choice, so each state must be the
//! plant's step from the one before under a command it had received (an `apply` for that or
//! an earlier state), its held command, or its safe command where the state carries the safe
//! flag; the end flag only on the state at the time limit.

mod compare;
mod controller;
mod plant;
#[cfg(test)]
mod tests;

pub use controller::replay;
pub use plant::replay_plant;

use serde::Serialize;
use zonoreach_contract::handshake::{self, Field, HandshakeError, Role, Value};
use zonoreach_contract::ipc::{Command, CommandKind, Mode, RunDescription};
use zonoreach_contract::record::{Recorded, Stream};
use zonoreach_contract::scenario::ScenarioConfig;

/// A command as the report shows it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CommandView {
    /// The state it answers.
    pub seq: u64,
    /// `apply`, `finish` or `hold` (`unknown` for another kind).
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
    /// The step (0 first): the answers compared before it.
    pub step: usize,
    /// The state's sequence number.
    pub seq: u64,
    /// The recorded command (`None`: the recording has no command there).
    pub recorded: Option<CommandView>,
    /// This build's controller's command (`None`: it publishes none there: it ended the run).
    pub replayed: Option<CommandView>,
    /// The state (its first `dim` entries, at most 4).
    pub x: Vec<f64>,
    /// Why, in words: the first field in which the commands differ, or the field of the state
    /// this build's controller rejects, with the values.
    pub reason: String,
    /// The recorded command's record number in command.iox2 (`None`: there is none).
    pub command_record: Option<usize>,
    /// The state's record number in state.iox2 (`None`: none is involved).
    pub state_record: Option<usize>,
}

/// The first recorded state that the plant does not reproduce.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlantDivergence {
    /// The sequence number the plant's state there has.
    pub seq: u64,
    /// The record number in state.iox2.
    pub record: usize,
    /// The first field that differs (`x[0]`, `flags`, `sim_time_ns`, ...).
    pub field: String,
    /// The recorded state (the first `dim` entries).
    pub recorded: Vec<f64>,
    /// The plant's state (lockstep: re-simulated; realtime: under the command it held).
    pub resimulated: Vec<f64>,
    /// Why, in words, with the field's values.
    pub reason: String,
}

/// The plant's side of a recording ([`replay_plant`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlantReplay {
    /// Distinct states compared (lockstep's repeats of state 0 not counted).
    pub steps_compared: usize,
    /// Every recorded state was the plant's message, bit for bit.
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
    /// Answers compared, equal in every field.
    pub steps_compared: usize,
    /// Recorded `hold`s (the recorded controller's answers to states it rejected) compared,
    /// equal in every field: this build's controller rejects the same states.
    pub holds_compared: usize,
    /// Recorded states run through the controller's checks (a lockstep repeat of state 0
    /// included).
    pub states_checked: usize,
    /// Every compared command was the recorded one, both ended at the same step, no recorded
    /// state is one the controller would have rejected unanswered (and, where the plant's side
    /// was replayed, every state was the plant's).
    pub identical: bool,
    /// The first step where the controller and the recording part.
    pub divergence: Option<Divergence>,
    /// The plant's side (unless `--controller-only`).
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
            None => String::new(),
            Some(p) => match (&p.divergence, self.mode) {
                (None, Mode::Lockstep) => {
                    format!("; plant: identical over {} states", p.steps_compared)
                }
                (None, Mode::Realtime) => format!(
                    "; plant: consistent over {} states (each the plant's step under a command it \
                     had received, or its safe command: its clock chose which)",
                    p.steps_compared
                ),
                (Some(d), _) => format!(
                    "; plant: state.iox2 record {} (seq {}) is not the plant's: {}",
                    d.record, d.seq, d.reason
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
            let holds = match self.holds_compared {
                0 => String::new(),
                n => format!(" and {n} holds"),
            };
            return format!(
                "identical over {} steps{holds} ({} policy, {} recording, {} states checked)",
                self.steps_compared,
                self.policy,
                self.mode.name(),
                self.states_checked
            );
        };
        let show = |c: &Option<CommandView>, none: &str| match c {
            Some(c) => format!("{} u = {:?}", c.kind, c.u),
            None => none.to_string(),
        };
        format!(
            "first divergence at step {} (state seq {}, x = {:?}): recorded {}, replayed {}: {}",
            d.step,
            d.seq,
            d.x,
            show(&d.recorded, "nothing"),
            show(&d.replayed, "nothing"),
            d.reason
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
    /// The recording has no plant description: the live controller would have waited for one
    /// and never started.
    #[error(
        "the recording has no plant description (plant-description.iox2 is empty): the live \
         controller waits for it before state 0, so the run never started"
    )]
    NoPlantDescription,
    /// The scenario's model refuses its parameters; fix the scenario.
    #[error(transparent)]
    Model(#[from] zonoreach_core::ModelError),
    /// The recorded controller's description is not this replay's: the recording is of another
    /// run; give the scenario and settings the run had.
    #[error(
        "the recording is of another run: {field}: recorded {recorded}, this replay {replay} \
         ({file} record {record}); give the scenario and the --set / --config values the run had"
    )]
    OtherRun {
        /// The first field that differs.
        field: Field,
        /// The recorded value.
        recorded: Value,
        /// This replay's value.
        replay: Value,
        /// The file (`controller-description.iox2`).
        file: String,
        /// The record number in it.
        record: usize,
    },
    /// A recorded plant description is not this replay's: the live controller of this scenario
    /// would have ended the run at the handshake.
    #[error(
        "the recording's plant described another run: {field}: recorded {recorded}, this replay \
         {replay} ({file} record {record}); the live controller of this scenario ends such a run \
         at the handshake (\"run description mismatch: {field}: plant {recorded}, controller \
         {replay}\")"
    )]
    PlantDescribesOtherRun {
        /// The first field that differs.
        field: Field,
        /// The recorded value.
        recorded: Value,
        /// This replay's value.
        replay: Value,
        /// The file (`plant-description.iox2`).
        file: String,
        /// The record number in it.
        record: usize,
    },
    /// A recorded description breaks a rule of the contract: the live peer would have refused
    /// it at the handshake.
    #[error("{file} record {record}: {error}; the live {judge} refuses it at the handshake")]
    Malformed {
        /// The file.
        file: String,
        /// The record number in it.
        record: usize,
        /// The rule broken: the field and its value.
        error: HandshakeError,
        /// Who judges such a description (`controller` for the plant's, `plant` for the
        /// controller's).
        judge: &'static str,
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
    /// The recording holds no state: there is nothing to replay.
    #[error(
        "the recording holds no state ({commands} commands): the run never got past its \
         handshake, so there is nothing to replay"
    )]
    NothingToReplay {
        /// The recorded commands.
        commands: usize,
    },
    /// The scenario's plant cannot be built (its model or x0).
    #[error(transparent)]
    PlantSetup(#[from] zonoreach_plant_sim::PlantSetupError),
}

/// The name of `stream`'s file in a recording (`state.iox2`, ...).
fn file_name(stream: Stream) -> String {
    format!("{}.iox2", stream.service())
}

/// Checks that `cfg` (the replay's scenario and settings) describes the recorded run, as the
/// live handshake would: every recorded controller description is the one this configuration's
/// controller publishes (the contract's rules, then every field by bits), and every recorded
/// plant description passes the live controller's judgement against it. Returns the
/// recording's pacing (the first controller description's).
///
/// # Errors
/// [`ReplayError::OtherRun`] (a controller description) or
/// [`ReplayError::PlantDescribesOtherRun`] (a plant description) naming the file, the record,
/// the first field that differs and both values; [`ReplayError::Malformed`] for a description
/// that breaks a rule; [`ReplayError::NoControllerDescription`] or
/// [`ReplayError::NoPlantDescription`] for none; [`ReplayError::Model`] if the scenario's model
/// refuses its parameters.
pub fn check_scenario(rec: &Recorded, cfg: &ScenarioConfig) -> Result<Mode, ReplayError> {
    let Some(first) = rec.controller_descriptions.first().map(|t| t.msg) else {
        return Err(ReplayError::NoControllerDescription);
    };
    let mode = if first.mode == Mode::Realtime.code() {
        Mode::Realtime
    } else {
        Mode::Lockstep
    };
    let mine = RunDescription::of(cfg, mode, Role::Controller)?;
    let malformed = |stream, record, error, judge| ReplayError::Malformed {
        file: file_name(stream),
        record,
        error,
        judge,
    };
    for (record, d) in rec.controller_descriptions.iter().enumerate() {
        let stream = Stream::ControllerDescription;
        handshake::check_description(&d.msg, Role::Controller)
            .map_err(|e| malformed(stream, record, e, "plant"))?;
        if let Some((field, recorded, replay)) = handshake::first_difference(&d.msg, &mine) {
            return Err(ReplayError::OtherRun {
                field,
                recorded,
                replay,
                file: file_name(stream),
                record,
            });
        }
    }
    if rec.plant_descriptions.is_empty() {
        return Err(ReplayError::NoPlantDescription);
    }
    for (record, d) in rec.plant_descriptions.iter().enumerate() {
        let stream = Stream::PlantDescription;
        match handshake::judge(&mine, &d.msg) {
            Ok(()) => {}
            Err(HandshakeError::Mismatch {
                field,
                plant,
                controller,
            }) => {
                return Err(ReplayError::PlantDescribesOtherRun {
                    field,
                    recorded: plant,
                    replay: controller,
                    file: file_name(stream),
                    record,
                });
            }
            Err(e) => return Err(malformed(stream, record, e, "controller")),
        }
    }
    Ok(mode)
}
