//! The wire types: the `repr(C)` messages, their header and ids, and the `sim_time_ns`
//! formula.

use iceoryx2::prelude::ZeroCopySend;

/// The iceoryx2 service flavour of both processes: inter-process, shared memory.
pub type Transport = iceoryx2::service::ipc::Service;

/// "ZRCH" little-endian: the first four bytes of every message.
pub const MAGIC: u32 = u32::from_le_bytes(*b"ZRCH");
/// Contract version; bumped on any layout or meaning change. Version 2 added the run
/// description handshake ([`RunDescription`]); the state and command layouts (and their type
/// names, `*.v1`) are those of version 1.
///
/// [`RunDescription`]: super::RunDescription
pub const CONTRACT_VERSION: u16 = 2;
/// Largest state dimension a message carries.
pub const MAX_STATE_DIM: usize = 4;

/// System ids carried in every header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
pub enum SystemId {
    /// Eq. (22).
    DoubleIntegrator = 1,
    /// Eq. (24), gravity at the centre of mass.
    Pendulum = 2,
    /// Eq. (24) as printed.
    PendulumAsPrinted = 3,
    /// Eq. (25).
    Dubins = 4,
    /// A chain of four integrators (n = 4).
    QuadIntegrator = 5,
}

/// The header of every message (24 bytes).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("zonoreach.Header.v1")]
#[repr(C)]
pub struct Header {
    /// [`MAGIC`].
    pub magic: u32,
    /// [`CONTRACT_VERSION`].
    pub version: u16,
    /// A [`SystemId`] value.
    pub system: u16,
    /// Sequence number: the plant's step index k for a state; for a command, the k of the
    /// state it answers.
    pub seq: u64,
    /// Simulated time of state k in nanoseconds: exactly k * round(dt * 1e9) ([`sim_time_ns`]),
    /// on a state and on the command that answers it.
    pub sim_time_ns: u64,
}

/// Plant state k (64 bytes).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("zonoreach.PlantState.v1")]
#[repr(C)]
pub struct PlantState {
    /// Header; `seq` = k.
    pub header: Header,
    /// State dimension n (<= 4); entries of `x` past n are +0.0 (all bits zero, checked).
    pub dim: u32,
    /// Bit flags: [`PlantState::FLAG_SAFE_COMMAND`] when the plant applied its safe command
    /// in the step that led here, [`PlantState::FLAG_END`] on the last state; no other bit.
    pub flags: u32,
    /// The state x_k (SI units of the system: m, rad, m/s, rad/s).
    pub x: [f64; MAX_STATE_DIM],
}

impl PlantState {
    /// The plant applied its safe command in the last step (realtime mode, commands missing).
    pub const FLAG_SAFE_COMMAND: u32 = 1;
    /// The plant stopped (realtime mode: time limit reached or terminated): this is the last
    /// state of the run and needs no answer.
    pub const FLAG_END: u32 = 2;
    /// Every flag this contract defines; a state with another bit set is rejected.
    pub const FLAGS_KNOWN: u32 = Self::FLAG_SAFE_COMMAND | Self::FLAG_END;

    /// Whether `other` has the same bytes (the contract's "exact repeat": floats by their bits,
    /// so -0.0 differs from 0.0 and a NaN equals the same NaN).
    #[must_use]
    pub fn same_bytes(&self, other: &Self) -> bool {
        self.header == other.header
            && self.dim == other.dim
            && self.flags == other.flags
            && self
                .x
                .iter()
                .zip(&other.x)
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }
}

/// round(dt * 1e9): the time step in nanoseconds that every `sim_time_ns` is a multiple of.
#[must_use]
#[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
pub fn dt_ns(dt: f64) -> u64 {
    (dt * 1e9).round() as u64
}

/// The `sim_time_ns` of state `seq`: seq * dt_ns in integers (one formula for every peer, so
/// that both sides compute the same bits; None past u64).
#[must_use]
pub fn sim_time_ns(seq: u64, dt_ns: u64) -> Option<u64> {
    seq.checked_mul(dt_ns)
}

/// What a command asks of the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum CommandKind {
    /// Apply `u` for one step.
    Apply = 0,
    /// The run is over (target reached, the policy gave up, or time limit): stop.
    Finish = 1,
    /// The controller rejected the state whose `seq` this echoes (`u` is 0). Not an answer:
    /// in lockstep the plant keeps waiting for the command that answers k, in realtime it keeps
    /// holding its last command (and falls back to the safe command if that goes on).
    Hold = 2,
}

/// Command answering state k (40 bytes).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("zonoreach.Command.v1")]
#[repr(C)]
pub struct Command {
    /// Header; `seq` echoes the state's k.
    pub header: Header,
    /// A [`CommandKind`] value.
    pub kind: u32,
    /// Reserved, 0.
    pub reserved: u32,
    /// The input u (N m, rad/s or m/s^2), finite, within the input box.
    pub u: f64,
}

const _: () = {
    assert!(core::mem::size_of::<Header>() == 24);
    assert!(core::mem::offset_of!(Header, seq) == 8);
    assert!(core::mem::offset_of!(Header, sim_time_ns) == 16);
    assert!(core::mem::size_of::<PlantState>() == 64);
    assert!(core::mem::offset_of!(PlantState, dim) == 24);
    assert!(core::mem::offset_of!(PlantState, x) == 32);
    assert!(core::mem::size_of::<Command>() == 40);
    assert!(core::mem::offset_of!(Command, kind) == 24);
    assert!(core::mem::offset_of!(Command, u) == 32);
};

impl Header {
    /// A header for `system` with sequence number `seq` at `sim_time_ns`.
    #[must_use]
    pub fn new(system: SystemId, seq: u64, sim_time_ns: u64) -> Self {
        Self {
            magic: MAGIC,
            version: CONTRACT_VERSION,
            system: system as u16,
            seq,
            sim_time_ns,
        }
    }
}

impl SystemId {
    /// The id of a scenario's system.
    #[must_use]
    pub fn of(kind: crate::scenario::SystemKind) -> Self {
        kind.spec().wire
    }
}
