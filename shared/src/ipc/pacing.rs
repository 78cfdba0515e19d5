//! The pacing of a run ([`Mode`]) and how long each side waits for its peer.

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
