//! The IPC contract between the plant process and the controller process (iceoryx2
//! publish-subscribe, zero-copy). Layout, units and meaning: `shared/IPC-CONTRACT.md`; the
//! byte offsets are asserted at compile time (`ipc/wire.rs`).
//!
//! Four services per run, named from the run id so two rigs on one host never collide:
//! `zonoreach/<run-id>/state` (plant -> controller, [`PlantState`]),
//! `zonoreach/<run-id>/command` (controller -> plant, [`Command`]), and the handshake's
//! `zonoreach/<run-id>/plant-description` and `zonoreach/<run-id>/controller-description`
//! ([`RunDescription`], each side's view of the run, compared by both before state 0).

// The parts: the wire types and the `sim_time_ns` formula (`wire.rs`), the checks of received
// messages (`check.rs`), the pacing and the timeouts (`pacing.rs`), and the service names and
// the iceoryx2 file prefix (`names.rs`). The iceoryx2 endpoint is the transport crate's
// (`zonoreach_transport::endpoint`).

mod check;
mod names;
mod pacing;
mod wire;

pub use check::{REJECTIONS, Rejection, StateRules, check_command, check_header, check_state};
pub use names::{InvalidRunId, description_service_names, prefix, service_names};
pub use pacing::{
    MAX_TIMEOUT_MS, Mode, STARTUP_TIMEOUT_MS, TimeoutError, Timeouts, UnknownMode, parse_timeout_ms,
};
pub use wire::{
    CONTRACT_VERSION, Command, CommandKind, Header, MAGIC, MAX_STATE_DIM, PlantState, SystemId,
    Transport, dt_ns, sim_time_ns,
};

pub use crate::handshake::{HandshakeError, Role, RunDescription};

#[cfg(test)]
mod tests;
