//! The checks a receiver makes of every message, and why a message was rejected.

use super::{
    CONTRACT_VERSION, Command, CommandKind, Header, MAGIC, MAX_STATE_DIM, Mode, PlantState,
    SystemId, sim_time_ns,
};

/// Why a received message was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Rejection {
    /// Wrong magic.
    Magic,
    /// Another contract version.
    Version,
    /// Another system.
    System,
    /// A sequence number not after the last accepted one (out of order or repeated), or in
    /// lockstep not exactly one after it (state 0 first).
    Sequence,
    /// A NaN or infinite value, or a bad dimension or kind.
    Value,
    /// A `sim_time_ns` other than seq * round(dt * 1e9).
    Time,
    /// Nonzero padding (state entries past `dim`, the command's `reserved`) or an unknown flag.
    Reserved,
}

/// The number of [`Rejection`] reasons (the length of per-reason counters).
pub const REJECTIONS: usize = Rejection::ALL.len();

impl Rejection {
    /// Every rejection, in the order of [`Rejection::index`].
    pub const ALL: [Self; 7] = [
        Self::Magic,
        Self::Version,
        Self::System,
        Self::Sequence,
        Self::Value,
        Self::Time,
        Self::Reserved,
    ];

    /// Position in [`Rejection::ALL`] (for per-reason counters).
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }

    /// A snake_case key for reports.
    #[must_use]
    pub fn key(self) -> &'static str {
        match self {
            Self::Magic => "magic",
            Self::Version => "version",
            Self::System => "system",
            Self::Sequence => "sequence",
            Self::Value => "value",
            Self::Time => "time",
            Self::Reserved => "reserved",
        }
    }

    /// A short name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Magic => "wrong magic",
            Self::Version => "wrong contract version",
            Self::System => "wrong system id",
            Self::Sequence => "out-of-order, repeated or (lockstep) skipped sequence number",
            Self::Value => "non-finite or malformed value",
            Self::Time => "sim_time_ns not seq * round(dt * 1e9)",
            Self::Reserved => "nonzero padding or reserved field, or an unknown flag",
        }
    }
}

/// Checks a header against the expected system.
///
/// # Errors
/// The first [`Rejection`] that applies.
pub fn check_header(h: &Header, system: SystemId) -> Result<(), Rejection> {
    if h.magic != MAGIC {
        return Err(Rejection::Magic);
    }
    if h.version != CONTRACT_VERSION {
        return Err(Rejection::Version);
    }
    if h.system != system as u16 {
        return Err(Rejection::System);
    }
    Ok(())
}

/// What a receiver expects of the states it checks ([`check_state`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateRules {
    /// The run's system.
    pub system: SystemId,
    /// The state dimension.
    pub dim: usize,
    /// [`dt_ns`](super::dt_ns) of the run's dt.
    pub dt_ns: u64,
    /// The pacing: in lockstep every state is exactly one after the last accepted one (state 0
    /// first), so a lost state cannot pass unnoticed.
    pub mode: Mode,
}

/// Checks a state message: header, sequence (strictly after `last_seq`; in lockstep exactly
/// one after it, 0 first), `sim_time_ns`, dimension, finiteness, zero padding and known flags.
///
/// # Errors
/// The first [`Rejection`] that applies.
pub fn check_state(
    s: &PlantState,
    rules: &StateRules,
    last_seq: Option<u64>,
) -> Result<(), Rejection> {
    check_header(&s.header, rules.system)?;
    let seq = s.header.seq;
    let in_order = match (rules.mode, last_seq) {
        (Mode::Lockstep, None) => seq == 0,
        (Mode::Lockstep, Some(l)) => l.checked_add(1) == Some(seq),
        (Mode::Realtime, l) => l.is_none_or(|l| seq > l),
    };
    if !in_order {
        return Err(Rejection::Sequence);
    }
    if sim_time_ns(seq, rules.dt_ns) != Some(s.header.sim_time_ns) {
        return Err(Rejection::Time);
    }
    let dim = rules.dim;
    if s.dim as usize != dim || dim > MAX_STATE_DIM || s.x[..dim].iter().any(|v| !v.is_finite()) {
        return Err(Rejection::Value);
    }
    if s.x[dim..].iter().any(|v| v.to_bits() != 0) || s.flags & !PlantState::FLAGS_KNOWN != 0 {
        return Err(Rejection::Reserved);
    }
    Ok(())
}

/// Checks a command: header, `sim_time_ns` (that of the state it answers; a `hold` echoes the
/// refused state's, whatever it was), finite input, known kind, zero `reserved`.
///
/// # Errors
/// The first [`Rejection`] that applies.
pub fn check_command(c: &Command, system: SystemId, dt_ns: u64) -> Result<(), Rejection> {
    check_header(&c.header, system)?;
    let hold = c.kind == CommandKind::Hold as u32;
    if !hold && sim_time_ns(c.header.seq, dt_ns) != Some(c.header.sim_time_ns) {
        return Err(Rejection::Time);
    }
    if !c.u.is_finite() || c.kind > CommandKind::Hold as u32 {
        return Err(Rejection::Value);
    }
    if c.reserved != 0 {
        return Err(Rejection::Reserved);
    }
    Ok(())
}
