//! The plant's side of a replay: every recorded state is, in every byte, the message the plant
//! library publishes (lockstep: re-simulated under the recorded commands; realtime: the step
//! from the state before under a command the plant could have applied).

use super::compare::state_difference;
use super::{PlantDivergence, PlantReplay, ReplayError};
use zonoreach_contract::ipc::{
    self, Command, CommandKind, Header, MAX_STATE_DIM, Mode, PlantState, SystemId,
};
use zonoreach_contract::record::Recorded;
use zonoreach_contract::scenario::{FromModel, ScenarioConfig};
use zonoreach_core::{Dynamics, Vector};
use zonoreach_plant_sim::Plant;

/// What the plant of a run publishes: its system, dt and, in realtime, its time limit.
#[derive(Debug, Clone, Copy)]
struct Wire {
    system: SystemId,
    dt_ns: u64,
    /// Realtime: the state at the time limit, which carries the end flag
    /// (`ceil(time_limit / dt)`, as plant-sim counts it).
    end_seq: Option<u64>,
}

impl Wire {
    /// The state message of step `k` with `x` and `flags`, as plant-sim publishes it.
    fn message<V: Vector>(&self, k: u64, x: V, flags: u32) -> PlantState {
        let mut m = PlantState {
            header: Header::new(
                self.system,
                k,
                ipc::sim_time_ns(k, self.dt_ns).unwrap_or(u64::MAX),
            ),
            dim: V::DIM as u32,
            flags,
            x: [0.0; MAX_STATE_DIM],
        };
        for i in 0..V::DIM {
            m.x[i] = x[i];
        }
        m
    }

    /// Whether the plant takes command `c` (its checks; a hold is not an answer).
    fn accepts(&self, c: &Command) -> bool {
        c.kind != CommandKind::Hold as u32 && ipc::check_command(c, self.system, self.dt_ns).is_ok()
    }

    /// The flags the plant puts on state `k`: the end flag at the time limit (realtime), and
    /// the safe flag as `recorded` says (which command led there is the plant's clock's).
    fn flags(&self, k: u64, recorded: &PlantState) -> u32 {
        let end = if self.end_seq == Some(k) {
            PlantState::FLAG_END
        } else {
            0
        };
        end | (recorded.flags & PlantState::FLAG_SAFE_COMMAND)
    }
}

/// A recorded state `got` (record `record`, after `compared` equal ones) that is not the
/// plant's message `want`: the first field that differs, both values, and `why` after an entry
/// of x (what the plant was stepped under).
fn divergence(
    (record, compared): (usize, usize),
    got: &PlantState,
    want: &PlantState,
    why: &str,
) -> PlantReplay {
    let d = state_difference(got, want);
    let (field, reason) = match &d {
        Some(d) => {
            let why = if d.field.starts_with("x[") { why } else { "" };
            (
                d.field.clone(),
                format!("{}: recorded {}, the plant's {}{why}", d.field, d.a, d.b),
            )
        }
        None => (String::new(), String::new()),
    };
    stopped(
        (record, compared),
        got,
        want.header.seq,
        field,
        reason,
        want,
    )
}

/// A recorded state `got` (record `record`, after `compared` equal ones) that the plant, at its
/// state `seq` (`plant` its message there), cannot have published: `reason`.
fn stopped(
    (record, compared): (usize, usize),
    got: &PlantState,
    seq: u64,
    field: String,
    reason: String,
    plant: &PlantState,
) -> PlantReplay {
    let x = |s: &PlantState| s.x[..(s.dim as usize).clamp(1, MAX_STATE_DIM)].to_vec();
    PlantReplay {
        steps_compared: compared,
        identical: false,
        divergence: Some(PlantDivergence {
            seq,
            record,
            field,
            recorded: x(got),
            resimulated: x(plant),
            reason,
        }),
    }
}

/// The plant's side of `rec`, a recording at `mode` of the run of `cfg` with the plant of
/// `dynamics`' system (`safe_u`: the plant's safe command, `plant-sim --safe-u`): every
/// recorded state compared, in every byte, with the message the plant library publishes.
/// Lockstep: the plant from the scenario's x0 (wrapped, as [`check_scenario`] checked against
/// the recording) steps under each recorded command it accepts (`apply` for the state it
/// published), until the recorded `finish`. Realtime: each state must be the plant's step from
/// the state before under the input of an `apply` it had received (for that state or an
/// earlier one), the command it held (at first `safe_u`), or `safe_u` where the state carries
/// the safe flag; the end flag only at the time limit.
///
/// # Errors
/// [`ReplayError::PlantSetup`] if the scenario's plant cannot be built.
///
/// [`check_scenario`]: super::check_scenario
pub fn replay_plant<D: Dynamics + FromModel + Clone>(
    _dynamics: D,
    rec: &Recorded,
    cfg: &ScenarioConfig,
    mode: Mode,
    safe_u: f64,
) -> Result<PlantReplay, ReplayError> {
    // The scenario's plant, with its `[plant]` disturbance, noise and seed: the published states
    // are compared.
    let plant = Plant::<D>::for_scenario(cfg)?;
    let wire = Wire {
        system: SystemId::of(cfg.system),
        dt_ns: ipc::dt_ns(cfg.dt),
        end_seq: (mode == Mode::Realtime).then(|| ipc::periods_within(cfg.time_limit, cfg.dt)),
    };
    Ok(match mode {
        Mode::Lockstep => lockstep(plant, rec, wire),
        Mode::Realtime => realtime(plant, rec, wire, safe_u),
    })
}

/// Lockstep: the plant re-simulated under the recorded commands it accepts.
fn lockstep<D: Dynamics>(mut plant: Plant<D>, rec: &Recorded, wire: Wire) -> PlantReplay {
    let commands: Vec<Command> = rec.commands.iter().map(|t| t.msg).collect();
    let mut next_command = 0;
    let mut last: Option<PlantState> = None;
    let mut compared = 0;
    for (i, t) in rec.states.iter().enumerate() {
        let s = t.msg;
        if let Some(l) = last {
            // Until state 0 is answered the plant publishes it again (the same bytes).
            if l.header.seq == 0 && plant.steps() == 0 && s.same_bytes(&l) {
                continue;
            }
            // The next state: the plant steps under the answer to the last one.
            let k = plant.steps();
            let answer = commands[next_command..]
                .iter()
                .position(|c| c.header.seq == k && wire.accepts(c))
                .map(|j| j + next_command);
            let why = match answer.map(|j| (j, commands[j])) {
                Some((j, c)) if c.kind == CommandKind::Apply as u32 => {
                    next_command = j + 1;
                    match plant.step(c.u) {
                        Ok(_) => None,
                        Err(e) => Some(format!(
                            "the plant's step under command.iox2 record {j} (u = {:?}) fails: \
                             {e}",
                            c.u
                        )),
                    }
                }
                Some((j, _)) => Some(format!(
                    "the plant stopped at the finish for state {k} (command.iox2 record {j}), \
                     and the recording has another state"
                )),
                None => Some(format!(
                    "no recorded command the plant accepts answers state {k}: it cannot have \
                     published another"
                )),
            };
            if let Some(why) = why {
                let here = wire.message(k, plant.measured(), 0);
                return stopped((i, compared), &s, k + 1, String::new(), why, &here);
            }
        }
        let want = wire.message(plant.steps(), plant.measured(), 0);
        if state_difference(&s, &want).is_some() {
            return divergence((i, compared), &s, &want, "");
        }
        last = Some(s);
        compared += 1;
    }
    PlantReplay {
        steps_compared: compared,
        identical: true,
        divergence: None,
    }
}

/// No input the realtime plant could have applied leads to the recorded state: how many were
/// tried, and the first with the plant's message under it.
struct NoStep {
    tried: usize,
    first: Option<(f64, PlantState)>,
}

/// Realtime: the step after state `k` of `plant` under the first input in `inputs` (each tried
/// once; with whether it is a received command's) whose message is `recorded`: the plant after
/// it and whether the input was a command's, or the number of inputs tried and the message
/// under the first of them (`None`: none could be stepped).
fn step_to<D: Dynamics + Clone>(
    plant: &Plant<D>,
    inputs: impl Iterator<Item = (f64, bool)>,
    wire: Wire,
    recorded: &PlantState,
) -> Result<(Plant<D>, bool), NoStep> {
    let k = plant.steps();
    let mut tried: std::collections::HashSet<u64> = std::collections::HashSet::new();
    let mut first = None;
    for (u, command) in inputs {
        if !tried.insert(u.to_bits()) {
            continue;
        }
        let mut p = plant.clone();
        if p.step(u).is_err() {
            continue;
        }
        let want = wire.message(k + 1, p.measured(), wire.flags(k + 1, recorded));
        if state_difference(recorded, &want).is_none() {
            return Ok((p, command));
        }
        first.get_or_insert((u, want));
    }
    Err(NoStep {
        tried: tried.len(),
        first,
    })
}

/// Realtime: each state the plant's step from the one before under an input it could have
/// applied: the `apply`s it accepts for states up to the one before, most recent first, then,
/// until it has applied one, its held command before any arrived (`safe_u`); only `safe_u`
/// where the state carries the safe flag.
fn realtime<D: Dynamics + Clone>(
    mut plant: Plant<D>,
    rec: &Recorded,
    wire: Wire,
    safe_u: f64,
) -> PlantReplay {
    let commands: Vec<Command> = rec.commands.iter().map(|t| t.msg).collect();
    let mut compared = 0;
    // The commands received before the plant could step past state k: those for states up to
    // k (in the order received, which is the order of the states they answer).
    let mut received = 0;
    // Whether the plant has applied a received command (then it never holds `safe_u` again,
    // but under the safe flag).
    let mut commanded = false;
    for (i, t) in rec.states.iter().enumerate() {
        let s = t.msg;
        let fail = |want: &PlantState, why: &str| divergence((i, compared), &s, want, why);
        if i == 0 {
            let end = if wire.end_seq == Some(0) {
                PlantState::FLAG_END
            } else {
                0
            };
            let want = wire.message(0, plant.measured(), end);
            if state_difference(&s, &want).is_some() {
                return fail(&want, "");
            }
            compared += 1;
            continue;
        }
        let k = plant.steps();
        if wire.end_seq == Some(k) {
            let here = wire.message(k, plant.measured(), PlantState::FLAG_END);
            let why = format!(
                "the plant stopped at its time limit (state {k}, with the end flag), and the \
                 recording has another state"
            );
            return stopped((i, compared), &s, k + 1, String::new(), why, &here);
        }
        while received < commands.len() && commands[received].header.seq <= k {
            received += 1;
        }
        let stepped = if s.flags & PlantState::FLAG_SAFE_COMMAND != 0 {
            step_to(&plant, core::iter::once((safe_u, false)), wire, &s)
        } else {
            let applies = commands[..received]
                .iter()
                .rev()
                .filter(|c| c.kind == CommandKind::Apply as u32 && wire.accepts(c))
                .map(|c| (c.u, true));
            // The plant holds `safe_u` until its first command arrives (when, its clock decided),
            // and a received command's input from then on.
            let held0 = (!commanded).then_some((safe_u, false));
            step_to(&plant, applies.chain(held0), wire, &s)
        };
        match stepped {
            Ok((p, command)) => {
                plant = p;
                commanded |= command;
            }
            Err(NoStep { tried, first }) => {
                let (u, want) = first.unwrap_or((safe_u, wire.message(k + 1, plant.measured(), 0)));
                return fail(
                    &want,
                    &format!(
                        " (under u = {u:?}); it is the plant's step from state {k} under none of \
                         the {tried} inputs it could have applied"
                    ),
                );
            }
        }
        compared += 1;
    }
    PlantReplay {
        steps_compared: compared,
        identical: true,
        divergence: None,
    }
}
