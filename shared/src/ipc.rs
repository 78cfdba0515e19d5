//! The IPC contract between the plant process and the controller process (iceoryx2
//! publish-subscribe, zero-copy). Layout, units and meaning: `shared/IPC-CONTRACT.md`; the
//! byte offsets are asserted at compile time below.
//!
//! Four services per run, named from the run id so two rigs on one host never collide:
//! `zonoreach/<run-id>/state` (plant -> controller, [`PlantState`]),
//! `zonoreach/<run-id>/command` (controller -> plant, [`Command`]), and the handshake's
//! `zonoreach/<run-id>/plant-description` and `zonoreach/<run-id>/controller-description`
//! ([`RunDescription`], each side's view of the run, compared by both before state 0).

use iceoryx2::prelude::ZeroCopySend;

/// The iceoryx2 service flavour of both processes: inter-process, shared memory.
pub type Transport = iceoryx2::service::ipc::Service;

/// "ZRCH" little-endian: the first four bytes of every message.
pub const MAGIC: u32 = u32::from_le_bytes(*b"ZRCH");
/// Contract version; bumped on any layout or meaning change. Version 2 added the run
/// description handshake ([`RunDescription`]); the state and command layouts (and their type
/// names, `*.v1`) are those of version 1.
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

/// The default start-up wait (ms): how long each side waits to hear from its peer (the plant:
/// for the controller's run description, then in lockstep for the first command, an answer, a
/// hold or a refused one; the controller: for the plant's run description), apart from the
/// in-run silence timeout (`--timeout-ms`, default 2000 ms).
pub const STARTUP_TIMEOUT_MS: u64 = 30_000;

/// The longest `--timeout-ms` or `--startup-timeout-ms` (one day): a longer wait is refused,
/// not left to overflow a deadline.
pub const MAX_TIMEOUT_MS: u64 = 86_400_000;

/// Parses the value `v` of the milliseconds option `flag` (`--timeout-ms`,
/// `--startup-timeout-ms`).
///
/// # Errors
/// A message naming the option unless `v` is a whole number of milliseconds up to
/// [`MAX_TIMEOUT_MS`].
pub fn parse_timeout_ms(flag: &str, v: &str) -> Result<core::time::Duration, String> {
    let ms: u64 = v
        .parse()
        .map_err(|_| format!("{flag} {v} is not a number of milliseconds"))?;
    if ms > MAX_TIMEOUT_MS {
        return Err(format!(
            "{flag} {v} is more than a day ({MAX_TIMEOUT_MS} ms); give at most that"
        ));
    }
    Ok(core::time::Duration::from_millis(ms))
}

/// How long a side waits for its peer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timeouts {
    /// Until the peer's first message (`--startup-timeout-ms`).
    pub startup: core::time::Duration,
    /// Between messages once the run is under way (`--timeout-ms`).
    pub silence: core::time::Duration,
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
        use crate::scenario::SystemKind;
        match kind {
            SystemKind::DoubleIntegrator => Self::DoubleIntegrator,
            SystemKind::Pendulum => Self::Pendulum,
            SystemKind::PendulumAsPrinted => Self::PendulumAsPrinted,
            SystemKind::Dubins => Self::Dubins,
            SystemKind::QuadIntegrator => Self::QuadIntegrator,
        }
    }
}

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
    /// [`dt_ns`] of the run's dt.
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

/// How the plant is paced (shared/IPC-CONTRACT.md): lockstep (it waits for the answer to each
/// state) or realtime (absolute deadlines every dt).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// The plant waits for the command that answers each state.
    Lockstep,
    /// The plant advances on the wall clock.
    Realtime,
}

impl Mode {
    /// From a `--mode` value.
    ///
    /// # Errors
    /// A message naming the two choices.
    pub fn parse(v: &str) -> Result<Self, String> {
        match v {
            "lockstep" => Ok(Self::Lockstep),
            "realtime" => Ok(Self::Realtime),
            _ => Err(format!("--mode {v}: choose lockstep or realtime")),
        }
    }

    /// The `--mode` value (and the reports' `mode`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Lockstep => "lockstep",
            Self::Realtime => "realtime",
        }
    }
}

/// The service names of a run: (state, command).
///
/// # Errors
/// A message if the run id is empty or has characters other than ASCII letters, digits, '-'
/// and '_' (or is longer than 64).
pub fn service_names(run_id: &str) -> Result<(String, String), String> {
    if run_id.is_empty()
        || run_id.len() > 64
        || !run_id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(format!(
            "run id '{run_id}' must be 1-64 characters of A-Z a-z 0-9 - _"
        ));
    }
    Ok((
        format!("zonoreach/{run_id}/state"),
        format!("zonoreach/{run_id}/command"),
    ))
}

/// The handshake's service names of a run: (plant's description, controller's description).
///
/// # Errors
/// As [`service_names`].
pub fn description_service_names(run_id: &str) -> Result<(String, String), String> {
    service_names(run_id)?;
    Ok((
        format!("zonoreach/{run_id}/plant-description"),
        format!("zonoreach/{run_id}/controller-description"),
    ))
}

pub use crate::handshake::{HandshakeError, Role, RunDescription};

#[cfg(test)]
mod tests {
    use super::*;

    fn state(seq: u64) -> PlantState {
        PlantState {
            header: Header::new(SystemId::Dubins, seq, seq * 10_000_000),
            dim: 3,
            flags: 0,
            x: [1.0, 2.0, 0.5, 0.0],
        }
    }

    const RT: StateRules = StateRules {
        system: SystemId::Dubins,
        dim: 3,
        dt_ns: 10_000_000,
        mode: Mode::Realtime,
    };
    const LOCKSTEP: StateRules = StateRules {
        mode: Mode::Lockstep,
        ..RT
    };

    #[test]
    fn validation_rejects_each_fault() {
        assert_eq!(check_state(&state(3), &RT, Some(2)), Ok(()));
        let mut s = state(3);
        s.header.magic = 0;
        assert_eq!(check_state(&s, &RT, None), Err(Rejection::Magic));
        let mut s = state(3);
        s.header.version = 9;
        assert_eq!(check_state(&s, &RT, None), Err(Rejection::Version));
        let pendulum = StateRules {
            system: SystemId::Pendulum,
            ..RT
        };
        assert_eq!(
            check_state(&state(3), &pendulum, None),
            Err(Rejection::System)
        );
        assert_eq!(
            check_state(&state(3), &RT, Some(3)),
            Err(Rejection::Sequence)
        );
        assert_eq!(
            check_state(&state(2), &RT, Some(3)),
            Err(Rejection::Sequence)
        );
        let mut s = state(4);
        s.x[1] = f64::NAN;
        assert_eq!(check_state(&s, &RT, None), Err(Rejection::Value));
        let mut s = state(4);
        s.x[2] = f64::INFINITY;
        assert_eq!(check_state(&s, &RT, None), Err(Rejection::Value));
        let two = StateRules { dim: 2, ..RT };
        assert_eq!(check_state(&state(4), &two, None), Err(Rejection::Value));
    }

    #[test]
    fn lockstep_needs_every_state_in_turn_from_zero() {
        // A state 1000 after the last one used to be accepted and end the run at once
        // (time_limit); in lockstep only k + 1 follows k, and the first state is 0.
        assert_eq!(check_state(&state(0), &LOCKSTEP, None), Ok(()));
        assert_eq!(check_state(&state(8), &LOCKSTEP, Some(7)), Ok(()));
        assert_eq!(
            check_state(&state(1007), &LOCKSTEP, Some(7)),
            Err(Rejection::Sequence)
        );
        assert_eq!(
            check_state(&state(3), &LOCKSTEP, None),
            Err(Rejection::Sequence)
        );
        assert_eq!(
            check_state(&state(7), &LOCKSTEP, Some(7)),
            Err(Rejection::Sequence)
        );
        // Realtime takes the newest state: a gap is allowed (counted by the controller).
        assert_eq!(check_state(&state(1007), &RT, Some(7)), Ok(()));
    }

    #[test]
    fn sim_time_is_one_formula_on_states_and_commands() {
        assert_eq!(dt_ns(0.01), 10_000_000);
        assert_eq!(dt_ns(0.05), 50_000_000);
        assert_eq!(sim_time_ns(3, 10_000_000), Some(30_000_000));
        assert_eq!(sim_time_ns(u64::MAX, 2), None);
        let mut s = state(3);
        s.header.sim_time_ns += 1;
        assert_eq!(check_state(&s, &RT, Some(2)), Err(Rejection::Time));
        // The same state at another dt (a plant at dt = 0.05 against a controller at 0.01).
        let other = StateRules {
            dt_ns: dt_ns(0.05),
            ..RT
        };
        assert_eq!(
            check_state(&state(3), &other, Some(2)),
            Err(Rejection::Time)
        );
        let c = Command {
            header: Header::new(SystemId::Dubins, 3, 30_000_000),
            kind: CommandKind::Apply as u32,
            reserved: 0,
            u: 0.5,
        };
        assert_eq!(check_command(&c, SystemId::Dubins, 10_000_000), Ok(()));
        assert_eq!(
            check_command(&c, SystemId::Dubins, 20_000_000),
            Err(Rejection::Time)
        );
    }

    #[test]
    fn padding_reserved_fields_and_unknown_flags_are_rejected() {
        let mut s = state(3);
        s.x[3] = f64::NAN;
        assert_eq!(check_state(&s, &RT, None), Err(Rejection::Reserved));
        let mut s = state(3);
        s.x[3] = -0.0;
        assert_eq!(check_state(&s, &RT, None), Err(Rejection::Reserved));
        let mut s = state(3);
        s.flags = PlantState::FLAG_END | 4;
        assert_eq!(check_state(&s, &RT, None), Err(Rejection::Reserved));
        let mut s = state(3);
        s.flags = PlantState::FLAGS_KNOWN;
        assert_eq!(check_state(&s, &RT, None), Ok(()));
        let c = Command {
            header: Header::new(SystemId::Dubins, 3, 30_000_000),
            kind: CommandKind::Apply as u32,
            reserved: 1,
            u: 0.5,
        };
        assert_eq!(
            check_command(&c, SystemId::Dubins, 10_000_000),
            Err(Rejection::Reserved)
        );
        // Every reason has its own key and name.
        let keys: std::collections::BTreeSet<_> = Rejection::ALL.iter().map(|r| r.key()).collect();
        assert_eq!(keys.len(), REJECTIONS);
    }

    #[test]
    fn an_exact_repeat_is_the_same_bytes_and_timeouts_are_bounded() {
        let s = state(3);
        assert!(s.same_bytes(&state(3)));
        let mut t = state(3);
        t.x[3] = -0.0;
        assert!(
            t == s && !t.same_bytes(&s),
            "-0.0 == 0.0 as floats, not as bytes"
        );
        let mut nan = state(3);
        nan.x[0] = f64::NAN;
        assert!(nan.same_bytes(&nan) && nan != nan);
        assert_eq!(
            parse_timeout_ms("--timeout-ms", "2000"),
            Ok(core::time::Duration::from_millis(2000))
        );
        let e = parse_timeout_ms("--startup-timeout-ms", "99999999999").unwrap_err();
        assert!(
            e.contains("--startup-timeout-ms") && e.contains("more than a day"),
            "{e}"
        );
        assert!(parse_timeout_ms("--timeout-ms", "2 s").is_err());
    }

    #[test]
    fn service_names_follow_the_run_id() {
        let (s, c) = service_names("rig-7").unwrap();
        assert_eq!(
            (s.as_str(), c.as_str()),
            ("zonoreach/rig-7/state", "zonoreach/rig-7/command")
        );
        assert!(service_names("").is_err());
        assert!(service_names("a/b").is_err());
        assert_eq!(&MAGIC.to_le_bytes(), b"ZRCH");
    }
}

/// Opening, watching and cleaning up the iceoryx2 side of a process.
//
// `release_domain` holds this module's one `unsafe` block (iceoryx2's removal of a domain's
// persistent node counter); its SAFETY comment says why no other process can be using it.
///
/// Every run is its own iceoryx2 *domain*: all files iceoryx2 creates for run `R` (shared memory
/// in `/dev/shm`, node and service records under `/tmp/iceoryx2`) start with the prefix
/// [`prefix`]`(R)` = `zr_<R>_`, so a run's leftovers can be found and removed without touching
/// any other iceoryx2 user on the host, and two rigs on one host never see each other.
pub mod endpoint {
    use core::sync::atomic::{AtomicBool, Ordering};
    use core::time::Duration;
    use iceoryx2::node::NodeView;
    use iceoryx2::prelude::*;
    use std::path::{Path as StdPath, PathBuf};
    use std::sync::{Arc, OnceLock};

    /// The iceoryx2 file prefix of run `run_id`: `zr_<run_id>_`.
    #[must_use]
    pub fn prefix(run_id: &str) -> String {
        format!("zr_{run_id}_")
    }

    /// The iceoryx2 configuration of run `run_id`: the library defaults with the run's prefix.
    ///
    /// # Errors
    /// A message if the run id is not valid (see [`super::service_names`]).
    pub fn config(run_id: &str) -> Result<Config, String> {
        super::service_names(run_id)?;
        let mut cfg = Config::global_config().clone();
        let p = prefix(run_id);
        cfg.global.prefix =
            FileName::new(p.as_bytes()).map_err(|e| format!("iceoryx2 prefix {p}: {e:?}"))?;
        Ok(cfg)
    }

    /// What the node list says about a peer node.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Peer {
        /// No node of that name exists in the run's domain.
        Absent,
        /// Its process is running.
        Alive,
        /// Its process died without cleaning up (killed); its resources are stale.
        Dead,
    }

    /// The state of the node called `name` in the domain of `cfg` (the first one found). This
    /// lists the domain's nodes, which allocates: call it when a peer has been silent, not in
    /// the steady-state cycle.
    ///
    /// # Errors
    /// iceoryx2's [`NodeListFailure`](iceoryx2::node::NodeListFailure): the list could not be
    /// read, which says nothing about the peer.
    pub fn peer(cfg: &Config, name: &str) -> Result<Peer, iceoryx2::node::NodeListFailure> {
        let mut found = Peer::Absent;
        Node::<ipc::Service>::list(cfg, |state| {
            let (view_name, state_is) = match &state {
                NodeState::Alive(v) => {
                    (v.details().as_ref().map(|d| d.name().clone()), Peer::Alive)
                }
                NodeState::Dead(v) => (v.details().as_ref().map(|d| d.name().clone()), Peer::Dead),
                _ => (None, Peer::Absent),
            };
            if view_name.is_some_and(|n| n.as_str() == name) {
                found = state_is;
                if found == Peer::Alive {
                    return CallbackProgression::Stop;
                }
            }
            CallbackProgression::Continue
        })?;
        Ok(found)
    }

    /// Removes the resources of the run's iceoryx2 nodes whose processes died (a killed process
    /// leaves its shared memory behind otherwise). Returns how many were cleaned.
    pub fn cleanup_dead_nodes(cfg: &Config) -> usize {
        let mut cleaned = 0;
        let _ = Node::<ipc::Service>::list(cfg, |state| {
            if let NodeState::Dead(view) = state
                && view.try_remove_stale_resources().is_ok()
            {
                cleaned += 1;
            }
            CallbackProgression::Continue
        });
        cleaned
    }

    /// Number of live nodes in the run's domain.
    #[must_use]
    pub fn alive_nodes(cfg: &Config) -> usize {
        let mut alive = 0;
        let _ = Node::<ipc::Service>::list(cfg, |state| {
            if matches!(state, NodeState::Alive(_)) {
                alive += 1;
            }
            CallbackProgression::Continue
        });
        alive
    }

    /// Called by a process after it dropped its node: cleans up dead nodes of the run and, if
    /// no node of the run is alive any more, removes the domain's last file (iceoryx2's
    /// persistent node counter, `<prefix>…node….global_mgmt` in `/dev/shm`). Returns whether
    /// the domain is now empty.
    pub fn release_domain(cfg: &Config) -> bool {
        cleanup_dead_nodes(cfg);
        if alive_nodes(cfg) > 0 {
            return false;
        }
        // SAFETY: iceoryx2 requires that no other process uses the domain; the domain is this
        // run's alone (its prefix is derived from the run id) and no node of it is alive. A
        // process of the run starting at this very instant would get a fresh counter, which
        // only matters for node ids already in use, of which there are none.
        let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(cfg) };
        leftover_files(cfg).is_empty()
    }

    /// Files of the run's domain still present in `/dev/shm` and under iceoryx2's root
    /// directory (`/tmp/iceoryx2`). Empty after a clean end.
    #[must_use]
    pub fn leftover_files(cfg: &Config) -> Vec<PathBuf> {
        let p = cfg.global.prefix.to_string();
        let mut out = Vec::new();
        let root = PathBuf::from(cfg.global.root_path().to_string());
        for dir in [StdPath::new("/dev/shm"), root.as_path()] {
            collect(dir, &p, &mut out, 0);
        }
        out
    }

    fn collect(dir: &StdPath, prefix: &str, out: &mut Vec<PathBuf>, depth: usize) {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return;
        };
        for e in rd.flatten() {
            let path = e.path();
            if e.file_name().to_string_lossy().starts_with(prefix) {
                out.push(path);
            } else if depth < 4 && path.is_dir() && dir != StdPath::new("/dev/shm") {
                collect(&path, prefix, out, depth + 1);
            }
        }
    }

    /// A node named `name` in the domain of `cfg`, with the process's termination flag
    /// registered ([`wait`]): SIGINT, SIGTERM and SIGHUP end the process's waits, so it can
    /// write its report and drop its ports and node before it exits.
    ///
    /// # Errors
    /// The iceoryx2 error, as text.
    pub fn node(name: &str, cfg: &Config) -> Result<Node<ipc::Service>, String> {
        let name: NodeName = name
            .try_into()
            .map_err(|e| format!("node name {name}: {e:?}"))?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(cfg)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(|e| format!("cannot create the iceoryx2 node: {e:?}"))?;
        // After the node, whose handlers (iceoryx2 catches SIGINT and SIGTERM, and also
        // SIGCONT, SIGURG, SIGTSTP, SIGUSR1, ... only to interrupt its sleep) are then chained
        // behind ours.
        termination_flag();
        Ok(node)
    }

    /// The process's termination flag, set by SIGINT, SIGTERM or SIGHUP and by nothing else
    /// (registered on first use).
    fn termination_flag() -> &'static AtomicBool {
        static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
        FLAG.get_or_init(|| {
            let flag = Arc::new(AtomicBool::new(false));
            for sig in [
                signal_hook::consts::SIGINT,
                signal_hook::consts::SIGTERM,
                signal_hook::consts::SIGHUP,
            ] {
                if let Err(e) = signal_hook::flag::register(sig, Arc::clone(&flag)) {
                    eprintln!("warning: cannot handle signal {sig}: {e}");
                }
            }
            flag
        })
    }

    /// Whether a termination request (SIGINT, SIGTERM, SIGHUP) has come. The first call
    /// registers the process's termination flag (as [`node`] does): call it at start-up in a
    /// process without a node, so those signals no longer kill it outright.
    #[must_use]
    pub fn termination_requested() -> bool {
        termination_flag().load(Ordering::Relaxed)
    }

    /// A wait ended by a termination request (SIGINT, SIGTERM, SIGHUP).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct Terminated;

    /// Sleeps for `d` on `node`; ends early, with [`Terminated`], only for a termination
    /// request. Any other signal (SIGCONT after the process was stopped and continued, SIGURG,
    /// SIGCHLD, ...) only cuts the sleep short, which then ends normally. (iceoryx2's own
    /// `Node::wait` reports every interrupted sleep as an error, and keeps only the last
    /// signal, so a SIGCONT right after a SIGTERM would hide it: the flag does not.)
    ///
    /// # Errors
    /// [`Terminated`].
    pub fn wait(node: &Node<ipc::Service>, d: Duration) -> Result<(), Terminated> {
        let r = node.wait(d);
        let flag = termination_flag().load(Ordering::Relaxed);
        if flag || matches!(r, Err(iceoryx2::node::NodeWaitFailure::TerminationRequest)) {
            return Err(Terminated);
        }
        Ok(())
    }

    /// An opened publish-subscribe service of the contract.
    pub type Service<T> =
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<super::Transport, T, ()>;

    /// A publisher on one of the contract's services.
    pub type Publisher<T> = iceoryx2::port::publisher::Publisher<super::Transport, T, ()>;

    /// Why a message could not be published (iceoryx2's own errors, kept as they are).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum PublishError {
        /// No sample could be loaned from the publisher's shared memory.
        Loan(iceoryx2::port::LoanError),
        /// The sample could not be delivered.
        Send(iceoryx2::port::SendError),
    }

    impl core::fmt::Display for PublishError {
        fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            match self {
                Self::Loan(e) => write!(f, "iceoryx2 could not loan a sample: {e:?}"),
                Self::Send(e) => write!(f, "iceoryx2 could not send the sample: {e:?}"),
            }
        }
    }

    impl core::error::Error for PublishError {}

    /// Publishes one message: a loan, a copy into shared memory, a send.
    ///
    /// # Errors
    /// iceoryx2's loan or send error.
    pub fn publish<T: core::fmt::Debug + ZeroCopySend>(
        publisher: &Publisher<T>,
        msg: T,
    ) -> Result<(), PublishError> {
        let sample = publisher.loan_uninit().map_err(PublishError::Loan)?;
        sample
            .write_payload(msg)
            .send()
            .map_err(PublishError::Send)?;
        Ok(())
    }

    /// The contract's settings of both services (shared/IPC-CONTRACT.md, "Services"), set
    /// explicitly by whichever side creates a service and checked by both after opening it
    /// (iceoryx2's own open accepts any service that supports *at least* what is asked).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct ServiceSettings {
        /// Samples a late subscriber receives on connecting.
        pub history_size: usize,
        /// Samples a subscriber's queue holds.
        pub subscriber_max_buffer_size: usize,
        /// A full queue drops its oldest sample (the newest state always arrives).
        pub safe_overflow: bool,
        /// Samples a subscriber may hold at once.
        pub subscriber_max_borrowed_samples: usize,
        /// Publishers of the service.
        pub max_publishers: usize,
        /// Subscribers of the service.
        pub max_subscribers: usize,
        /// Nodes that may open the service.
        pub max_nodes: usize,
    }

    /// The queue of the controller's state subscriber (and of both sides' description
    /// subscribers): two samples, the oldest dropped when full, so a controller that drains it
    /// answers the newest state (realtime).
    pub const PEER_QUEUE: usize = 2;

    /// The deepest queue ([`SERVICE_SETTINGS`]'s largest), of a recorder's subscribers and the
    /// plant's command subscriber: deep enough that one descheduled for a few milliseconds
    /// loses nothing.
    pub const RECORDER_QUEUE: usize = 64;

    /// The contract's service settings. Contract version 1 used iceoryx2 0.10's defaults;
    /// version 2 raises the subscribers' largest queue to [`RECORDER_QUEUE`] for recorders,
    /// and the peers ask for [`PEER_QUEUE`].
    pub const SERVICE_SETTINGS: ServiceSettings = ServiceSettings {
        history_size: 0,
        subscriber_max_buffer_size: RECORDER_QUEUE,
        safe_overflow: true,
        subscriber_max_borrowed_samples: 2,
        max_publishers: 2,
        max_subscribers: 8,
        max_nodes: 20,
    };

    /// Opens (or creates) the run's two services, `zonoreach/<run-id>/state` and
    /// `zonoreach/<run-id>/command`, with the contract's message types and
    /// [`SERVICE_SETTINGS`].
    ///
    /// # Errors
    /// A message naming the service; if it exists with another message type, the peer speaks
    /// another contract version, and the message says so; if it exists with other settings or
    /// another payload layout, the message names the setting and both values.
    pub fn services(
        node: &Node<ipc::Service>,
        run_id: &str,
    ) -> Result<(Service<super::PlantState>, Service<super::Command>), String> {
        let (state_name, command_name) = super::service_names(run_id)?;
        Ok((
            open_service(node, &state_name)?,
            open_service(node, &command_name)?,
        ))
    }

    /// Opens or creates the service `name` with payload `T` and [`SERVICE_SETTINGS`], then
    /// checks what it got ([`check_service`]).
    pub(crate) fn open_service<T: core::fmt::Debug + ZeroCopySend>(
        node: &Node<ipc::Service>,
        name: &str,
    ) -> Result<Service<T>, String> {
        let service_name: ServiceName = name
            .try_into()
            .map_err(|e| format!("service name {name}: {e:?}"))?;
        let c = SERVICE_SETTINGS;
        let service = node
            .service_builder(&service_name)
            .publish_subscribe::<T>()
            .history_size(c.history_size)
            .subscriber_max_buffer_size(c.subscriber_max_buffer_size)
            .enable_safe_overflow(c.safe_overflow)
            .subscriber_max_borrowed_samples(c.subscriber_max_borrowed_samples)
            .max_publishers(c.max_publishers)
            .max_subscribers(c.max_subscribers)
            .max_nodes(c.max_nodes)
            .open_or_create()
            .map_err(|e| format!("cannot open service {name}: {e:?}{}", open_hint(&e)))?;
        check_service(name, service.static_config())?;
        Ok(service)
    }

    /// What an open failure of a contract service means, for its message.
    fn open_hint(
        e: &iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError,
    ) -> String {
        use iceoryx2::service::builder::publish_subscribe::{
            PublishSubscribeOpenError as O, PublishSubscribeOpenOrCreateError as E,
        };
        let E::PublishSubscribeOpenError(o) = e else {
            return String::new();
        };
        let smaller = |setting: &str, ours: String| {
            format!(
                "; it exists with another {setting} than the contract's {ours} (a peer of \
                 contract version 1, or one that does not set the settings of \
                 IPC-CONTRACT.md, \"Services\"): stop it, remove the run's files and start \
                 again"
            )
        };
        let c = SERVICE_SETTINGS;
        match o {
            O::IncompatibleTypes => format!(
                "; it exists with another message type or layout: the peer speaks another \
                 contract version (this is version {}) or registered another type name, size \
                 or alignment",
                super::CONTRACT_VERSION
            ),
            O::DoesNotSupportRequestedMinBufferSize => smaller(
                "subscriber_max_buffer_size",
                c.subscriber_max_buffer_size.to_string(),
            ),
            O::DoesNotSupportRequestedMinHistorySize => {
                smaller("history_size", c.history_size.to_string())
            }
            O::DoesNotSupportRequestedMinSubscriberBorrowedSamples => smaller(
                "subscriber_max_borrowed_samples",
                c.subscriber_max_borrowed_samples.to_string(),
            ),
            O::DoesNotSupportRequestedAmountOfPublishers => {
                smaller("max_publishers", c.max_publishers.to_string())
            }
            O::DoesNotSupportRequestedAmountOfSubscribers => {
                smaller("max_subscribers", c.max_subscribers.to_string())
            }
            O::DoesNotSupportRequestedAmountOfNodes => {
                smaller("max_nodes", c.max_nodes.to_string())
            }
            O::IncompatibleOverflowBehavior => {
                smaller("enable_safe_overflow", c.safe_overflow.to_string())
            }
            _ => String::new(),
        }
    }

    /// The settings and the payload layout of an opened service against the contract's.
    fn check_service(
        name: &str,
        ps: &iceoryx2::service::static_config::publish_subscribe::StaticConfig,
    ) -> Result<(), String> {
        let c = SERVICE_SETTINGS;
        let got = ServiceSettings {
            history_size: ps.history_size(),
            subscriber_max_buffer_size: ps.subscriber_max_buffer_size(),
            safe_overflow: ps.has_safe_overflow(),
            subscriber_max_borrowed_samples: ps.subscriber_max_borrowed_samples(),
            max_publishers: ps.max_publishers(),
            max_subscribers: ps.max_subscribers(),
            max_nodes: ps.max_nodes(),
        };
        // Each setting against the contract's, the first that differs named with both values.
        macro_rules! same {
            ($($field:ident),*) => {$(
                if got.$field != c.$field {
                    return Err(format!(
                        "service {name} was created with {} = {}; the contract's is {} \
                         (shared/IPC-CONTRACT.md, \"Services\"): set every service setting as \
                         the contract lists it, remove the run's files and start again",
                        stringify!($field),
                        got.$field,
                        c.$field
                    ));
                }
            )*};
        }
        same!(
            history_size,
            subscriber_max_buffer_size,
            safe_overflow,
            subscriber_max_borrowed_samples,
            max_publishers,
            max_subscribers,
            max_nodes
        );
        let payload = ps.message_type_details().payload;
        let user_header = ps.message_type_details().user_header;
        if payload.alignment() != 8 || user_header.size() != 0 {
            return Err(format!(
                "service {name} was created with payload alignment {} and user header size {}; \
                 the contract's are 8 and 0 (a `repr(C)` struct with u64 and f64 fields, user \
                 header `()`)",
                payload.alignment(),
                user_header.size()
            ));
        }
        Ok(())
    }

    /// One side's ports of the handshake (shared/IPC-CONTRACT.md, "Handshake"): a publisher of
    /// its own description on its service and a subscriber to the peer's.
    pub struct Descriptions {
        mine: super::RunDescription,
        publisher: Publisher<super::RunDescription>,
        subscriber:
            iceoryx2::port::subscriber::Subscriber<super::Transport, super::RunDescription, ()>,
        peer_service: Service<super::RunDescription>,
    }

    impl Descriptions {
        /// Opens (or creates) both description services of run `run_id` with
        /// [`SERVICE_SETTINGS`] and makes this side's ports; `mine.role` says which side this
        /// is. A controller opens them before its command publisher, so a plant that sees a
        /// command publisher and no controller-description publisher knows it faces a
        /// version-1 controller.
        ///
        /// # Errors
        /// A message naming the service or port.
        pub fn open(
            node: &Node<ipc::Service>,
            run_id: &str,
            mine: super::RunDescription,
        ) -> Result<Self, String> {
            let (plant_name, controller_name) = super::description_service_names(run_id)?;
            let plant_svc = open_service::<super::RunDescription>(node, &plant_name)?;
            let controller_svc = open_service::<super::RunDescription>(node, &controller_name)?;
            let (own, peer) = if mine.role == super::Role::Plant as u32 {
                (plant_svc, controller_svc)
            } else {
                (controller_svc, plant_svc)
            };
            let publisher = own
                .publisher_builder()
                .create()
                .map_err(|e| format!("cannot create the run-description publisher: {e:?}"))?;
            let subscriber = peer
                .subscriber_builder()
                .buffer_size(PEER_QUEUE)
                .create()
                .map_err(|e| format!("cannot create the run-description subscriber: {e:?}"))?;
            Ok(Self {
                mine,
                publisher,
                subscriber,
                peer_service: peer,
            })
        }

        /// This side's description.
        #[must_use]
        pub fn mine(&self) -> &super::RunDescription {
            &self.mine
        }

        /// Publishes this side's description.
        ///
        /// # Errors
        /// iceoryx2's loan or send error.
        pub fn publish(&self) -> Result<(), PublishError> {
            publish(&self.publisher, self.mine)
        }

        /// The peer's next description, if one is waiting.
        ///
        /// # Errors
        /// iceoryx2's receive error.
        pub fn receive(
            &self,
        ) -> Result<Option<super::RunDescription>, iceoryx2::port::ReceiveError> {
            Ok(self.subscriber.receive()?.map(|s| *s))
        }

        /// Publishers on the peer's description service (a version-1 peer has none).
        #[must_use]
        pub fn peer_publishers(&self) -> usize {
            self.peer_service.dynamic_config().number_of_publishers()
        }

        /// The plant's side of the exchange: answers every controller description waiting with
        /// its own and judges each ([`crate::handshake::judge`]). Returns how many it answered.
        ///
        /// # Errors
        /// The first [`super::HandshakeError`] of a description it answered, or iceoryx2's
        /// failure, as text.
        pub fn answer(&self) -> Result<usize, String> {
            self.answer_with(&mut |_| Ok(()))
        }

        /// [`Descriptions::answer`], with every description received and published passed to
        /// `seen` (the recorder) as it goes.
        ///
        /// # Errors
        /// As [`Descriptions::answer`], and `seen`'s error.
        pub fn answer_with(
            &self,
            seen: &mut dyn FnMut(&super::RunDescription) -> Result<(), String>,
        ) -> Result<usize, String> {
            let mut answered = 0;
            while let Some(theirs) = self
                .receive()
                .map_err(|e| format!("iceoryx2 could not receive a run description: {e:?}"))?
            {
                seen(&theirs)?;
                // The answer goes out whatever the verdict: the controller names the same
                // difference from it.
                self.publish().map_err(|e| e.to_string())?;
                seen(&self.mine)?;
                answered += 1;
                crate::handshake::judge(&self.mine, &theirs).map_err(|e| e.to_string())?;
            }
            Ok(answered)
        }
    }

    /// Opens this process's node `role-<run_id>` after cleaning up dead nodes of the run; fails
    /// if a live node of the same name exists (the run id is in use by another rig).
    ///
    /// # Errors
    /// A message naming the cause.
    pub fn open(role: &str, run_id: &str) -> Result<(Config, Node<ipc::Service>), String> {
        let cfg = config(run_id)?;
        cleanup_dead_nodes(&cfg);
        let name = format!("{role}-{run_id}");
        let state = peer(&cfg, &name)
            .map_err(|e| format!("cannot list the nodes of run '{run_id}': {e:?}"))?;
        if state == Peer::Alive {
            return Err(format!(
                "run id '{run_id}' is in use: a live {role} of that run exists on this host; \
                 choose another --run-id or stop the other rig"
            ));
        }
        let node = node(&name, &cfg)?;
        Ok((cfg, node))
    }
}
