//! The controller's side of a replay: the policy through a port that does with each recorded
//! state what the live controller's port does, and compares every command it would publish
//! with the recorded one.

use super::compare::command_difference;
use super::{CommandView, Divergence, ReplayError, ReplayReport};
use zonoreach_contract::ipc::{
    self, Command, CommandKind, Mode, PlantState, StateFault, StateGate, StateRules, SystemId,
    Verdict,
};
use zonoreach_contract::record::Recorded;
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_core::Vector;
use zonoreach_runtime::closed_loop::{Incoming, PlantPort, RunLog, control_loop};
use zonoreach_runtime::harness::Feedback;

/// The port the replay runs the loop against.
struct Port<'a, V> {
    states: Vec<PlantState>,
    commands: Vec<Command>,
    mode: Mode,
    system: SystemId,
    dt_ns: u64,
    gate: StateGate,
    /// The next state record to look at (realtime: every one before it is taken or checked).
    next_state: usize,
    /// The next recorded command to compare.
    next_command: usize,
    /// The state the policy is answering: its record number and message.
    answering: Option<(usize, PlantState)>,
    /// The state with the end flag that ended the replayed run, if one did.
    ended_at: Option<(usize, PlantState)>,
    answers: usize,
    holds: usize,
    states_checked: usize,
    divergence: Option<Divergence>,
    _v: core::marker::PhantomData<&'a V>,
}

/// The first `dim` entries of a state's x (at most 4).
fn shown_x(s: &PlantState) -> Vec<f64> {
    s.x[..(s.dim as usize).min(ipc::MAX_STATE_DIM)].to_vec()
}

impl<V: Vector> Port<'_, V> {
    fn new(rec: &Recorded, cfg: &ScenarioConfig, mode: Mode) -> Self {
        let system = SystemId::of(cfg.system);
        let dt_ns = ipc::dt_ns(cfg.dt);
        Self {
            states: rec.states.iter().map(|t| t.msg).collect(),
            commands: rec.commands.iter().map(|t| t.msg).collect(),
            mode,
            system,
            dt_ns,
            gate: StateGate::new(StateRules {
                system,
                dim: V::DIM,
                dt_ns,
                mode,
            }),
            next_state: 0,
            next_command: 0,
            answering: None,
            ended_at: None,
            answers: 0,
            holds: 0,
            states_checked: 0,
            divergence: None,
            _v: core::marker::PhantomData,
        }
    }

    /// The recorded command at `next_command`, with its record number.
    fn recorded(&self) -> (Option<usize>, Option<CommandView>) {
        let c = self.commands.get(self.next_command);
        (c.map(|_| self.next_command), c.map(CommandView::of))
    }

    /// Records the first divergence (later ones are not looked for).
    fn diverge(
        &mut self,
        seq: u64,
        replayed: Option<&Command>,
        state: Option<(usize, &PlantState)>,
        reason: String,
    ) {
        if self.divergence.is_some() {
            return;
        }
        let (command_record, recorded) = self.recorded();
        self.divergence = Some(Divergence {
            step: self.answers,
            seq,
            recorded,
            replayed: replayed.map(CommandView::of),
            x: state.map(|(_, s)| shown_x(s)).unwrap_or_default(),
            reason,
            command_record,
            state_record: state.map(|(i, _)| i),
        });
    }

    /// The next state the live controller would have received, with its record number: in
    /// lockstep the next recorded one; in realtime the one the next recorded command answers or
    /// holds (the states skipped on the way checked, [`Port::check_unseen`]), or after the last
    /// command the state with the end flag. `None` at the end of the recording (or a
    /// divergence).
    fn next(&mut self) -> Result<Option<(usize, PlantState)>, ReplayError> {
        if self.mode == Mode::Lockstep {
            let i = self.next_state;
            self.next_state += 1;
            return Ok(self.states.get(i).map(|s| (i, *s)));
        }
        let Some(c) = self.commands.get(self.next_command).copied() else {
            let last = self.states.len().checked_sub(1);
            let end = last.filter(|&l| {
                l >= self.next_state && self.states[l].flags & PlantState::FLAG_END != 0
            });
            self.check_unseen(end.unwrap_or(self.states.len()));
            self.next_state = end.map_or(self.states.len(), |l| l + 1);
            return Ok(end
                .filter(|_| self.divergence.is_none())
                .map(|l| (l, self.states[l])));
        };
        let seq = c.header.seq;
        let found = self.states[self.next_state..]
            .iter()
            .position(|s| s.header.seq == seq)
            .map(|k| k + self.next_state);
        let Some(k) = found else {
            if let Some(i) = self.states[..self.next_state]
                .iter()
                .rposition(|s| s.header.seq == seq)
            {
                let s = self.states[i];
                self.diverge(
                    seq,
                    None,
                    Some((i, &s)),
                    format!(
                        "command.iox2 record {} is for state {seq} again, or out of order: this \
                         build's controller takes a realtime state only after the last one it \
                         accepted, and answers it once",
                        self.next_command
                    ),
                );
                return Ok(None);
            }
            // A state the controller would have rejected on the way is the first divergence
            // (a changed seq is one); else the recording lacks the state.
            self.check_unseen(self.states.len());
            if self.divergence.is_some() {
                return Ok(None);
            }
            return Err(ReplayError::MissingState {
                record: self.next_command,
                seq,
            });
        };
        self.check_unseen(k);
        self.next_state = k + 1;
        Ok(self.divergence.is_none().then(|| (k, self.states[k])))
    }

    /// Realtime: the recorded states from `next_state` up to `to` that no recorded command
    /// answers or holds (states the controller skipped for a newer one, or never received):
    /// checked as the controller would check them. One it would reject is a divergence: the
    /// live controller answers it with a `hold`, which the recording does not have.
    fn check_unseen(&mut self, to: usize) {
        for i in self.next_state..to {
            let s = self.states[i];
            self.states_checked += 1;
            if let Some(fault) = ipc::state_fault(&s, self.gate.rules(), self.gate.last_seq()) {
                let hold = ipc::hold_for(&s, self.system);
                self.diverge(
                    s.header.seq,
                    Some(&hold),
                    Some((i, &s)),
                    format!(
                        "state.iox2 record {i} (seq {}) is one this build's controller rejects: \
                         {fault} [{}]; the live controller answers it with hold, and the \
                         recording has no hold for it (realtime: unless it never reached the \
                         controller, whose queue of 2 drops the oldest state)",
                        s.header.seq,
                        fault.rejection().key()
                    ),
                );
                return;
            }
        }
    }

    /// A state the gate rejected (record `i`): the live controller publishes a hold for it;
    /// the recorded command must be that hold.
    fn expect_hold(&mut self, i: usize, s: &PlantState, fault: StateFault) {
        let hold = ipc::hold_for(s, self.system);
        let recorded = self.commands.get(self.next_command).copied();
        let difference = recorded.and_then(|r| command_difference(&r, &hold));
        if recorded.is_some() && difference.is_none() {
            self.holds += 1;
            self.next_command += 1;
            return;
        }
        let then = match (recorded, &difference) {
            (None, _) => "the recording has no command for it".to_string(),
            (Some(r), Some(d)) if r.kind == CommandKind::Hold as u32 => {
                format!("the recorded hold differs: {d}")
            }
            (Some(r), _) => format!(
                "the recording has {} u = {:?}",
                super::kind_name(r.kind),
                r.u
            ),
        };
        let reason = format!(
            "state.iox2 record {i} (seq {}) is one this build's controller rejects: {fault} [{}]; \
             the live controller answers it with hold; {then}",
            s.header.seq,
            fault.rejection().key()
        );
        self.diverge(s.header.seq, Some(&hold), Some((i, s)), reason);
    }
}

impl<V: Vector> PlantPort<V> for Port<'_, V> {
    type Error = ReplayError;
    /// A recording holds no plant refusals: the plant process reported them itself.
    type Failure = core::convert::Infallible;

    fn receive(&mut self) -> Result<Incoming<V, Self::Failure>, Self::Error> {
        loop {
            // After a divergence, or past the recording's end, the replay stops.
            if self.divergence.is_some() {
                return Ok(Incoming::Interrupted);
            }
            let Some((i, s)) = self.next()? else {
                return Ok(Incoming::Interrupted);
            };
            self.states_checked += 1;
            match self.gate.judge(&s) {
                Verdict::Repeat => {}
                Verdict::Rejected(fault) => self.expect_hold(i, &s, fault),
                Verdict::Accepted { .. } => {
                    let (seq, x) = (s.header.seq, V::from_fn(|k| s.x[k]));
                    if s.flags & PlantState::FLAG_END != 0 {
                        self.ended_at = Some((i, s));
                        return Ok(Incoming::End { seq, x });
                    }
                    self.answering = Some((i, s));
                    return Ok(Incoming::State { seq, x });
                }
            }
        }
    }

    fn publish(&mut self, seq: u64, kind: CommandKind, u: f64) -> Result<(), Self::Error> {
        let state = self.answering.take();
        let state = state.as_ref().map(|(i, s)| (*i, s));
        let mine = ipc::command_for(self.system, self.dt_ns, seq, kind, u);
        if !u.is_finite() {
            self.diverge(
                seq,
                Some(&mine),
                state,
                format!(
                    "this build's controller computes a non-finite input ({u:?}) for state \
                     {seq}: the live controller refuses to publish it and fails the run"
                ),
            );
            return Ok(());
        }
        let recorded = self.commands.get(self.next_command).copied();
        let reason = match recorded.map(|r| (r, command_difference(&r, &mine))) {
            Some((_, None)) => {
                self.answers += 1;
                self.next_command += 1;
                return Ok(());
            }
            None => format!(
                "the recording has no more commands; this build's controller answers state {seq}"
            ),
            Some((r, _)) if r.kind == CommandKind::Hold as u32 && r.header.seq == seq => format!(
                "command.iox2 record {}: the recorded controller rejected state {seq} (hold); \
                 this build's controller accepts it",
                self.next_command
            ),
            Some((_, Some(d))) => format!(
                "command.iox2 record {}: {}: recorded {}, this build's controller {}",
                self.next_command, d.field, d.a, d.b
            ),
        };
        self.diverge(seq, Some(&mine), state, reason);
        Ok(())
    }
}

/// Replays `rec` against `policy` (built from `cfg`, which [`check_scenario`] has checked)
/// at the recording's pacing `mode`.
///
/// # Errors
/// [`ReplayError::NothingToReplay`] for a recording without states,
/// [`ReplayError::MissingState`] for a realtime command answering a state the recording does
/// not hold.
///
/// [`check_scenario`]: super::check_scenario
pub fn replay<V: Vector>(
    policy: &mut dyn Feedback<V>,
    rec: &Recorded,
    cfg: &ScenarioConfig,
    mode: Mode,
) -> Result<ReplayReport, ReplayError> {
    if rec.states.is_empty() {
        return Err(ReplayError::NothingToReplay {
            commands: rec.commands.len(),
        });
    }
    let mut port = Port::<V>::new(rec, cfg, mode);
    let mut log = RunLog::for_run(cfg.time_limit, cfg.dt, cfg.zonoreach.n_c);
    control_loop(policy, &mut port, cfg.dt, cfg.time_limit, &mut log, &mut ())?;
    if port.divergence.is_none() && port.next_command < port.commands.len() {
        // The replayed controller ended the run (or stopped answering) before the recording.
        let r = port.commands[port.next_command];
        let why = match port.ended_at {
            Some((i, s)) => format!(
                "state.iox2 record {i} (seq {}) carries the end flag: the live controller ends \
                 the run there without answering",
                s.header.seq
            ),
            None => "this build's controller ended the run".to_string(),
        };
        let at = port.ended_at.or_else(|| {
            let i = port
                .states
                .iter()
                .rposition(|s| s.header.seq == r.header.seq)?;
            Some((i, port.states[i]))
        });
        let reason = format!(
            "{why}; the recording goes on with command.iox2 record {}",
            port.next_command
        );
        port.diverge(
            r.header.seq,
            None,
            at.as_ref().map(|(i, s)| (*i, s)),
            reason,
        );
    }
    let answers = rec
        .commands
        .iter()
        .filter(|c| c.msg.kind != CommandKind::Hold as u32)
        .count();
    let recording_complete = rec
        .commands
        .last()
        .is_some_and(|c| c.msg.kind == CommandKind::Finish as u32)
        || rec
            .states
            .last()
            .is_some_and(|s| s.msg.flags & PlantState::FLAG_END != 0);
    Ok(ReplayReport {
        mode,
        policy: policy.name().to_string(),
        recorded_steps: answers,
        steps_compared: port.answers,
        holds_compared: port.holds,
        states_checked: port.states_checked,
        identical: port.divergence.is_none(),
        divergence: port.divergence,
        plant: None,
        recording_complete,
    })
}
