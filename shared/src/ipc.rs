//! The IPC contract between the plant process and the controller process (iceoryx2
//! publish-subscribe, zero-copy). Layout, units and meaning: `docs/ipc-contract.md` in the
//! README's words; the byte offsets are asserted at compile time below.
//!
//! Two services per run, named from the run id so two rigs on one host never collide:
//! `zonoreach/<run-id>/state` (plant -> controller, [`PlantState`]) and
//! `zonoreach/<run-id>/command` (controller -> plant, [`Command`]).

use iceoryx2::prelude::ZeroCopySend;

/// "ZRCH" little-endian: the first four bytes of every message.
pub const MAGIC: u32 = u32::from_le_bytes(*b"ZRCH");
/// Contract version; bumped on any layout or meaning change.
pub const CONTRACT_VERSION: u16 = 1;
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
    /// Simulated time of the state, k * dt, in nanoseconds.
    pub sim_time_ns: u64,
}

/// Plant state k (56 bytes).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("zonoreach.PlantState.v1")]
#[repr(C)]
pub struct PlantState {
    /// Header; `seq` = k.
    pub header: Header,
    /// State dimension n (<= 4); entries past n are 0.
    pub dim: u32,
    /// Bit flags: [`PlantState::FLAG_SAFE_COMMAND`] when the plant applied its safe command
    /// in the step that led here.
    pub flags: u32,
    /// The state x_k (SI units of the system: m, rad, m/s, rad/s).
    pub x: [f64; MAX_STATE_DIM],
}

impl PlantState {
    /// The plant applied its safe command in the last step (realtime mode, commands missing).
    pub const FLAG_SAFE_COMMAND: u32 = 1;
}

/// What a command asks of the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum CommandKind {
    /// Apply `u` for one step.
    Apply = 0,
    /// The run is over (target reached, unreachable or time limit): stop.
    Finish = 1,
    /// The controller rejected the state; hold (or apply the safe command).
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

/// Why a received message was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    /// Wrong magic.
    Magic,
    /// Another contract version.
    Version,
    /// Another system.
    System,
    /// A sequence number not after the last accepted one (out of order or repeated).
    Sequence,
    /// A NaN or infinite value, or a bad dimension or kind.
    Value,
}

impl Rejection {
    /// A short name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Magic => "wrong magic",
            Self::Version => "wrong contract version",
            Self::System => "wrong system id",
            Self::Sequence => "out-of-order or repeated sequence number",
            Self::Value => "non-finite or malformed value",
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

/// Checks a state message: header, sequence strictly after `last_seq`, dimension and finiteness.
///
/// # Errors
/// The first [`Rejection`] that applies.
pub fn check_state(
    s: &PlantState,
    system: SystemId,
    dim: usize,
    last_seq: Option<u64>,
) -> Result<(), Rejection> {
    check_header(&s.header, system)?;
    if last_seq.is_some_and(|l| s.header.seq <= l) {
        return Err(Rejection::Sequence);
    }
    if s.dim as usize != dim || s.x[..dim].iter().any(|v| !v.is_finite()) {
        return Err(Rejection::Value);
    }
    Ok(())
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

    #[test]
    fn validation_rejects_each_fault() {
        assert_eq!(check_state(&state(3), SystemId::Dubins, 3, Some(2)), Ok(()));
        let mut s = state(3);
        s.header.magic = 0;
        assert_eq!(
            check_state(&s, SystemId::Dubins, 3, None),
            Err(Rejection::Magic)
        );
        let mut s = state(3);
        s.header.version = 9;
        assert_eq!(
            check_state(&s, SystemId::Dubins, 3, None),
            Err(Rejection::Version)
        );
        assert_eq!(
            check_state(&state(3), SystemId::Pendulum, 3, None),
            Err(Rejection::System)
        );
        assert_eq!(
            check_state(&state(3), SystemId::Dubins, 3, Some(3)),
            Err(Rejection::Sequence)
        );
        assert_eq!(
            check_state(&state(2), SystemId::Dubins, 3, Some(3)),
            Err(Rejection::Sequence)
        );
        let mut s = state(4);
        s.x[1] = f64::NAN;
        assert_eq!(
            check_state(&s, SystemId::Dubins, 3, None),
            Err(Rejection::Value)
        );
        let mut s = state(4);
        s.x[2] = f64::INFINITY;
        assert_eq!(
            check_state(&s, SystemId::Dubins, 3, None),
            Err(Rejection::Value)
        );
        assert_eq!(
            check_state(&state(4), SystemId::Dubins, 2, None),
            Err(Rejection::Value)
        );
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

/// Opening the iceoryx2 side of a process.
pub mod endpoint {
    use iceoryx2::prelude::*;

    /// Removes the resources of iceoryx2 nodes whose processes died (a crashed earlier run
    /// leaves its shared memory behind otherwise). Returns how many were cleaned.
    pub fn cleanup_dead_nodes() -> usize {
        let mut cleaned = 0;
        let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
            if let NodeState::Dead(view) = state
                && view.try_remove_stale_resources().is_ok()
            {
                cleaned += 1;
            }
            CallbackProgression::Continue
        });
        cleaned
    }

    /// A node named `name` that turns SIGINT/SIGTERM into `node.wait` errors.
    ///
    /// # Errors
    /// The iceoryx2 error, as text.
    pub fn node(name: &str) -> Result<Node<ipc::Service>, String> {
        let name: NodeName = name
            .try_into()
            .map_err(|e| format!("node name {name}: {e:?}"))?;
        NodeBuilder::new()
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(|e| format!("cannot create the iceoryx2 node: {e:?}"))
    }
}
