//! The IPC contract between the plant process and the controller process (iceoryx2
//! publish-subscribe, zero-copy). Layout, units and meaning: `shared/IPC-CONTRACT.md`; the
//! byte offsets are asserted at compile time (`ipc/wire.rs`).
//!
//! Four services per run, named from the run id so two rigs on one host never collide:
//! `zonoreach/<run-id>/state` (plant -> controller, [`PlantState`]),
//! `zonoreach/<run-id>/command` (controller -> plant, [`Command`]), and the handshake's
//! `zonoreach/<run-id>/plant-description` and `zonoreach/<run-id>/controller-description`
//! ([`RunDescription`], each side's view of the run, compared by both before state 0).
//!
//! # Checking messages
//! Every received message is checked before it is used ([`check_state`], [`check_command`]);
//! a rejection names its reason:
//!
//! ```
//! use zonoreach_contract::ipc::{
//!     Command, CommandKind, Header, Mode, PlantState, Rejection, StateRules, SystemId,
//!     check_command, check_state, dt_ns, sim_time_ns,
//! };
//!
//! let (system, dt_ns) = (SystemId::DoubleIntegrator, dt_ns(0.01));
//! assert_eq!(dt_ns, 10_000_000);
//! let rules = StateRules { system, dim: 2, dt_ns, mode: Mode::Lockstep };
//! // State 3 at t = 3 dt, after state 2.
//! let t3 = sim_time_ns(3, dt_ns).unwrap();
//! let mut s = PlantState {
//!     header: Header::new(system, 3, t3),
//!     dim: 2,
//!     flags: 0,
//!     x: [0.5, 0.25, 0.0, 0.0],
//! };
//! assert_eq!(check_state(&s, &rules, Some(2)), Ok(()));
//! // In lockstep a state must be exactly one after the last accepted one.
//! assert_eq!(check_state(&s, &rules, Some(1)), Err(Rejection::Sequence));
//! s.x[0] = f64::NAN;
//! assert_eq!(check_state(&s, &rules, Some(2)), Err(Rejection::Value));
//! // The command answering it echoes its seq and sim_time_ns.
//! let mut c = Command {
//!     header: Header::new(system, 3, t3),
//!     kind: CommandKind::Apply as u32,
//!     reserved: 0,
//!     u: -1.0,
//! };
//! assert_eq!(check_command(&c, system, dt_ns), Ok(()));
//! assert_eq!(check_command(&c, SystemId::Dubins, dt_ns), Err(Rejection::System));
//! c.header.sim_time_ns += 1;
//! assert_eq!(check_command(&c, system, dt_ns), Err(Rejection::Time));
//! ```

// The parts: the wire types and the `sim_time_ns` formula (`wire.rs`), the checks of received
// messages (`check.rs`), the pacing and the timeouts (`pacing.rs`), and the service names and
// the iceoryx2 file prefix (`names.rs`). The iceoryx2 endpoint is the transport crate's
// (`zonoreach_transport::endpoint`).

mod check;
mod gate;
mod names;
mod pacing;
mod wire;

pub use check::{REJECTIONS, Rejection, StateRules, check_command, check_header, check_state};
pub use gate::{StateFault, StateGate, Verdict, command_for, hold_for, state_fault};
pub use names::{InvalidRunId, description_service_names, prefix, service_names};
pub use pacing::{
    MAX_TIMEOUT_MS, Mode, STARTUP_TIMEOUT_MS, TimeoutError, Timeouts, UnknownMode,
    parse_timeout_ms, periods_within,
};
pub use wire::{
    CONTRACT_VERSION, Command, CommandKind, Header, MAGIC, MAX_STATE_DIM, PlantState, SystemId,
    Transport, dt_ns, sim_time_ns,
};

pub use crate::handshake::{HandshakeError, Role, RunDescription};

#[cfg(test)]
mod tests;
