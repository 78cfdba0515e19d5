//! What the controller does with each state it receives, and the commands it publishes: the
//! decision of the live controller (`zonoreach_runtime::node`) and of the replay of a recording
//! against this build's controller (`zonoreach_lab::replay`), so that both decide the same.
//!
//! For every received state, in order ([`StateGate::judge`]): an exact repeat of the last
//! accepted state (the same bytes: the lockstep plant publishes state 0 again until it is
//! answered) is ignored; any other state is checked ([`check_state`], after the last accepted
//! one) and either accepted, or rejected and answered with the `hold` of [`hold_for`]. The
//! command answering an accepted state is [`command_for`]'s. A rejection's reason comes with the
//! field and its value ([`StateFault`]), for messages.
//!
//! ```
//! use zonoreach_contract::ipc::{
//!     CommandKind, Header, Mode, PlantState, Rejection, StateGate, StateRules, SystemId,
//!     Verdict, command_for, hold_for,
//! };
//!
//! let system = SystemId::DoubleIntegrator;
//! let rules = StateRules { system, dim: 2, dt_ns: 10_000_000, mode: Mode::Lockstep };
//! let mut gate = StateGate::new(rules);
//! let x = [0.5, 0.25, 0.0, 0.0];
//! let s0 = PlantState { header: Header::new(system, 0, 0), dim: 2, flags: 0, x };
//! assert_eq!(gate.judge(&s0), Verdict::Accepted { lost: 0 });
//! // The plant publishes state 0 again until it is answered: not a fault, not answered again.
//! assert_eq!(gate.judge(&s0), Verdict::Repeat);
//! // State 1 with x[3] (past dim) not +0.0: rejected, answered with a hold echoing it.
//! let mut s1 = PlantState { header: Header::new(system, 1, 10_000_000), ..s0 };
//! s1.x[3] = 1.0;
//! let Verdict::Rejected(fault) = gate.judge(&s1) else { panic!() };
//! assert_eq!(fault.rejection(), Rejection::Reserved);
//! let words = "x[3] = 1.0 (bits 0x3ff0000000000000) past dim 2: the contract's is +0.0";
//! assert_eq!(fault.to_string(), words);
//! let hold = hold_for(&s1, system);
//! assert_eq!((hold.header.seq, hold.kind, hold.u), (1, CommandKind::Hold as u32, 0.0));
//! // The answer to an accepted state carries its seq and seq * dt_ns.
//! let c = command_for(system, 10_000_000, 1, CommandKind::Apply, -1.0);
//! assert_eq!((c.header.sim_time_ns, c.reserved), (10_000_000, 0));
//! assert_eq!(gate.last_seq(), Some(0));
//! ```

use super::{
    CONTRACT_VERSION, Command, CommandKind, Header, MAGIC, MAX_STATE_DIM, Mode, PlantState,
    Rejection, StateRules, SystemId, check_state, sim_time_ns,
};

/// What the controller does with a received state ([`StateGate::judge`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// An exact repeat of the last accepted state: ignored (no answer, no count).
    Repeat,
    /// Accepted: the policy answers it.
    Accepted {
        /// States between the last accepted one and this one that never arrived (realtime
        /// accepts a gap; lockstep does not).
        lost: u64,
    },
    /// Rejected: counted by its reason and answered with [`hold_for`].
    Rejected(StateFault),
}

/// Why a state was rejected: the first rule it breaks, in [`check_state`]'s order, with the
/// field's value (and what the rule wants).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StateFault {
    /// `header.magic` is not [`MAGIC`] ([`Rejection::Magic`]).
    Magic {
        /// The state's.
        found: u32,
    },
    /// `header.version` is not [`CONTRACT_VERSION`] ([`Rejection::Version`]).
    Version {
        /// The state's.
        found: u16,
    },
    /// `header.system` is not the run's ([`Rejection::System`]).
    System {
        /// The state's.
        found: u16,
        /// The run's.
        expected: SystemId,
    },
    /// `header.seq` is out of order ([`Rejection::Sequence`]).
    Sequence {
        /// The state's.
        found: u64,
        /// The last accepted state's.
        last: Option<u64>,
        /// The pacing (lockstep: exactly one after `last`, 0 first; realtime: after it).
        mode: Mode,
    },
    /// `header.sim_time_ns` is not `seq * dt_ns` ([`Rejection::Time`]).
    Time {
        /// The state's.
        found: u64,
        /// seq * dt_ns (`None`: past u64).
        expected: Option<u64>,
    },
    /// `dim` is not the run's ([`Rejection::Value`]).
    Dim {
        /// The state's.
        found: u32,
        /// The run's.
        expected: usize,
    },
    /// An entry of `x` within `dim` is NaN or infinite ([`Rejection::Value`]).
    NonFinite {
        /// Its index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// An entry of `x` past `dim` is not +0.0 (all bits zero) ([`Rejection::Reserved`]).
    Padding {
        /// Its index.
        index: usize,
        /// Its value.
        value: f64,
        /// The run's dimension.
        dim: usize,
    },
    /// `flags` has a bit the contract does not define ([`Rejection::Reserved`]).
    Flags {
        /// The state's flags.
        flags: u32,
    },
    /// [`check_state`] rejected the state for `0` and no field above explains it (a bug: the
    /// two disagree).
    Other(Rejection),
}

impl StateFault {
    /// The reason it is counted under.
    #[must_use]
    pub fn rejection(&self) -> Rejection {
        match *self {
            Self::Magic { .. } => Rejection::Magic,
            Self::Version { .. } => Rejection::Version,
            Self::System { .. } => Rejection::System,
            Self::Sequence { .. } => Rejection::Sequence,
            Self::Time { .. } => Rejection::Time,
            Self::Dim { .. } | Self::NonFinite { .. } => Rejection::Value,
            Self::Padding { .. } | Self::Flags { .. } => Rejection::Reserved,
            Self::Other(r) => r,
        }
    }
}

impl core::fmt::Display for StateFault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        use crate::handshake::Value;
        match *self {
            Self::Magic { found } => write!(
                f,
                "magic {found:#010x}, not the contract's {MAGIC:#010x} (\"ZRCH\")"
            ),
            Self::Version { found } => {
                write!(f, "contract version {found}, not {CONTRACT_VERSION}")
            }
            Self::System { found, expected } => write!(
                f,
                "system {} (id {found}), not this run's {} (id {})",
                Value::System(found),
                Value::System(expected as u16),
                expected as u16
            ),
            Self::Sequence { found, last, mode } => match (mode, last) {
                (Mode::Lockstep, None) => {
                    write!(f, "seq {found} first: lockstep starts with state 0")
                }
                (Mode::Lockstep, Some(l)) => write!(
                    f,
                    "seq {found} after the accepted state {l}: lockstep takes state {} next",
                    l.saturating_add(1)
                ),
                (Mode::Realtime, l) => write!(
                    f,
                    "seq {found}, not after the accepted state {}",
                    l.map_or_else(|| "(none)".to_string(), |l| l.to_string())
                ),
            },
            Self::Time { found, expected } => match expected {
                Some(e) => write!(f, "sim_time_ns {found}, not seq * dt_ns = {e}"),
                None => write!(f, "sim_time_ns {found}, and seq * dt_ns is past u64"),
            },
            Self::Dim { found, expected } => write!(f, "dim {found}, not this run's {expected}"),
            Self::NonFinite { index, value } => write!(f, "x[{index}] = {value:?}, not finite"),
            Self::Padding { index, value, dim } => write!(
                f,
                "x[{index}] = {value:?} (bits {:#018x}) past dim {dim}: the contract's is +0.0",
                value.to_bits()
            ),
            Self::Flags { flags } => write!(
                f,
                "flags {flags:#x}: bit(s) {:#x} unknown (the contract defines bits 0 and 1)",
                flags & !PlantState::FLAGS_KNOWN
            ),
            Self::Other(r) => write!(f, "{}", r.name()),
        }
    }
}

/// The first rule of [`check_state`] that `s` breaks (checked after the state `last_seq`), with
/// the field's value; `None` if it breaks none. Its [`StateFault::rejection`] is
/// [`check_state`]'s error, rule for rule (tested).
#[must_use]
pub fn state_fault(
    s: &PlantState,
    rules: &StateRules,
    last_seq: Option<u64>,
) -> Option<StateFault> {
    let h = &s.header;
    if h.magic != MAGIC {
        return Some(StateFault::Magic { found: h.magic });
    }
    if h.version != CONTRACT_VERSION {
        return Some(StateFault::Version { found: h.version });
    }
    if h.system != rules.system as u16 {
        return Some(StateFault::System {
            found: h.system,
            expected: rules.system,
        });
    }
    if check_state(s, rules, last_seq) == Err(Rejection::Sequence) {
        return Some(StateFault::Sequence {
            found: h.seq,
            last: last_seq,
            mode: rules.mode,
        });
    }
    let expected = sim_time_ns(h.seq, rules.dt_ns);
    if expected != Some(h.sim_time_ns) {
        return Some(StateFault::Time {
            found: h.sim_time_ns,
            expected,
        });
    }
    let dim = rules.dim;
    if s.dim as usize != dim || dim > MAX_STATE_DIM {
        return Some(StateFault::Dim {
            found: s.dim,
            expected: dim,
        });
    }
    if let Some(index) = (0..dim).find(|&i| !s.x[i].is_finite()) {
        return Some(StateFault::NonFinite {
            index,
            value: s.x[index],
        });
    }
    if let Some(index) = (dim..MAX_STATE_DIM).find(|&i| s.x[i].to_bits() != 0) {
        return Some(StateFault::Padding {
            index,
            value: s.x[index],
            dim,
        });
    }
    if s.flags & !PlantState::FLAGS_KNOWN != 0 {
        return Some(StateFault::Flags { flags: s.flags });
    }
    None
}

/// The controller's decision on each state it receives, in order: the last accepted state and
/// the rules of the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateGate {
    rules: StateRules,
    last: Option<PlantState>,
}

impl StateGate {
    /// A gate for a run of `rules`, no state accepted yet.
    #[must_use]
    pub const fn new(rules: StateRules) -> Self {
        Self { rules, last: None }
    }

    /// The run's rules.
    #[must_use]
    pub fn rules(&self) -> &StateRules {
        &self.rules
    }

    /// The last accepted state.
    #[must_use]
    pub fn last(&self) -> Option<&PlantState> {
        self.last.as_ref()
    }

    /// The last accepted state's sequence number.
    #[must_use]
    pub fn last_seq(&self) -> Option<u64> {
        self.last.map(|l| l.header.seq)
    }

    /// What the controller does with the received state `s`: ignores an exact repeat of the
    /// last accepted state, else checks it ([`check_state`] after the last accepted one) and
    /// accepts it (it becomes the last accepted state) or rejects it, naming the field
    /// ([`state_fault`]).
    pub fn judge(&mut self, s: &PlantState) -> Verdict {
        if self.last.is_some_and(|l| l.same_bytes(s)) {
            return Verdict::Repeat;
        }
        let last = self.last_seq();
        match check_state(s, &self.rules, last) {
            Ok(()) => {
                let lost = last.map_or(0, |l| s.header.seq.saturating_sub(l).saturating_sub(1));
                self.last = Some(*s);
                Verdict::Accepted { lost }
            }
            Err(r) => Verdict::Rejected(
                state_fault(s, &self.rules, last)
                    .filter(|f| f.rejection() == r)
                    .unwrap_or(StateFault::Other(r)),
            ),
        }
    }
}

/// The `hold` the controller publishes for a rejected state `s`: its `seq` and `sim_time_ns`
/// echoed, the run's `system`, `u` 0.
#[must_use]
pub fn hold_for(s: &PlantState, system: SystemId) -> Command {
    Command {
        header: Header::new(system, s.header.seq, s.header.sim_time_ns),
        kind: CommandKind::Hold as u32,
        reserved: 0,
        u: 0.0,
    }
}

/// The command the controller publishes in answer to state `seq` of a run of `system` at
/// `dt_ns`: `kind` and `u`, at `seq * dt_ns` (0 if that is past u64, which no accepted state
/// is).
#[must_use]
pub fn command_for(system: SystemId, dt_ns: u64, seq: u64, kind: CommandKind, u: f64) -> Command {
    Command {
        header: Header::new(system, seq, sim_time_ns(seq, dt_ns).unwrap_or(0)),
        kind: kind as u32,
        reserved: 0,
        u,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{parse_state, state_bytes};

    const RULES: StateRules = StateRules {
        system: SystemId::DoubleIntegrator,
        dim: 2,
        dt_ns: 10_000_000,
        mode: Mode::Lockstep,
    };

    fn state(seq: u64) -> PlantState {
        PlantState {
            header: Header::new(SystemId::DoubleIntegrator, seq, seq * 10_000_000),
            dim: 2,
            flags: 0,
            x: [0.5, -0.25, 0.0, 0.0],
        }
    }

    #[test]
    fn every_single_bit_flip_of_a_state_is_explained_as_check_state_rejects_it() {
        for mode in [Mode::Lockstep, Mode::Realtime] {
            let rules = StateRules { mode, ..RULES };
            let good = state_bytes(&state(5));
            for byte in 0..good.len() {
                for bit in 0..8 {
                    let mut b = good.clone();
                    b[byte] ^= 1 << bit;
                    let s = parse_state(&b).unwrap();
                    let checked = check_state(&s, &rules, Some(4));
                    let fault = state_fault(&s, &rules, Some(4));
                    assert_eq!(fault.map(|f| f.rejection()), checked.err(), "{byte}.{bit}");
                    assert!(!matches!(fault, Some(StateFault::Other(_))));
                    let mut gate = StateGate::new(rules);
                    gate.last = Some(state(4));
                    match (gate.judge(&s), fault) {
                        // x within dim (finite), the flags' known bits, realtime's later seq.
                        (Verdict::Accepted { .. }, None) => {}
                        (Verdict::Rejected(f), Some(g)) => assert_eq!(f, g),
                        (v, f) => panic!("{byte}.{bit}: {v:?} but {f:?}"),
                    }
                }
            }
        }
    }

    #[test]
    fn faults_name_the_field_and_its_value() {
        type Spoil = fn(&mut PlantState);
        let cases: [(Spoil, &str); 9] = [
            (
                |s| s.header.magic ^= 1,
                "magic 0x4843525b, not the contract's 0x4843525a (\"ZRCH\")",
            ),
            (|s| s.header.version = 3, "contract version 3, not 2"),
            (
                |s| s.header.system = 4,
                "system dubins (id 4), not this run's double-integrator (id 1)",
            ),
            (
                |s| s.header.seq = 7,
                "seq 7 after the accepted state 4: lockstep takes state 5 next",
            ),
            (
                |s| s.header.sim_time_ns += 1,
                "sim_time_ns 50000001, not seq * dt_ns = 50000000",
            ),
            (|s| s.dim = 3, "dim 3, not this run's 2"),
            (|s| s.x[1] = f64::NAN, "x[1] = NaN, not finite"),
            (
                |s| s.x[2] = -0.0,
                "x[2] = -0.0 (bits 0x8000000000000000) past dim 2: the contract's is +0.0",
            ),
            (
                |s| s.flags = 4,
                "flags 0x4: bit(s) 0x4 unknown (the contract defines bits 0 and 1)",
            ),
        ];
        for (spoil, want) in cases {
            let mut s = state(5);
            spoil(&mut s);
            let f = state_fault(&s, &RULES, Some(4)).unwrap();
            assert_eq!(f.to_string(), want);
            assert_eq!(Err(f.rejection()), check_state(&s, &RULES, Some(4)));
        }
        assert_eq!(state_fault(&state(5), &RULES, Some(4)), None);
    }

    #[test]
    fn the_gate_ignores_repeats_counts_gaps_and_keeps_the_last_accepted_state() {
        let mut gate = StateGate::new(StateRules {
            mode: Mode::Realtime,
            ..RULES
        });
        assert_eq!(gate.judge(&state(0)), Verdict::Accepted { lost: 0 });
        assert_eq!(gate.judge(&state(0)), Verdict::Repeat);
        assert_eq!(gate.judge(&state(4)), Verdict::Accepted { lost: 3 });
        assert!(matches!(
            gate.judge(&state(3)),
            Verdict::Rejected(StateFault::Sequence {
                found: 3,
                last: Some(4),
                ..
            })
        ));
        assert_eq!(gate.last_seq(), Some(4));
        let h = hold_for(&state(3), SystemId::DoubleIntegrator);
        assert_eq!(h.header, state(3).header);
        let c = command_for(SystemId::Dubins, 7, 3, CommandKind::Finish, 0.5);
        assert_eq!(c.header, Header::new(SystemId::Dubins, 3, 21));
        assert_eq!((c.kind, c.reserved, c.u), (1, 0, 0.5));
    }
}
