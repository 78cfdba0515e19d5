//! The pacing of a run ([`Mode`]) and how long each side waits for its peer.

/// The default start-up wait (ms): how long each side waits to hear from its peer (the plant:
/// for the controller's run description, then in lockstep for the first command, an answer, a
/// hold or a refused one; the controller: for the plant's run description), apart from the
/// in-run silence timeout (`--timeout-ms`, default 2000 ms).
pub const STARTUP_TIMEOUT_MS: u64 = 30_000;

/// The longest `--timeout-ms` or `--startup-timeout-ms` (one day): a longer wait is refused,
/// not left to overflow a deadline.
pub const MAX_TIMEOUT_MS: u64 = 86_400_000;

/// Why the value of a milliseconds option (`--timeout-ms`, `--startup-timeout-ms`) was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TimeoutError {
    /// Not a whole number of milliseconds.
    #[error("{flag} {value} is not a number of milliseconds")]
    NotANumber {
        /// The option.
        flag: String,
        /// The value given.
        value: String,
        /// Why it does not parse.
        #[source]
        source: core::num::ParseIntError,
    },
    /// Longer than [`MAX_TIMEOUT_MS`]: give at most that.
    #[error("{flag} {value} is more than a day ({MAX_TIMEOUT_MS} ms); give at most that")]
    TooLong {
        /// The option.
        flag: String,
        /// The value given.
        value: String,
    },
    /// Zero: every wait would end at once; give at least 1 ms.
    #[error("{flag} 0: a wait of 0 ms ends at once; give at least 1")]
    Zero {
        /// The option.
        flag: String,
    },
}

/// The whole periods of `dt` in `time_limit`, counted as an integer: `time_limit / dt` rounded
/// to the nearest whole number when it is within a relative 1e-9 of it (a limit of 10 s at
/// dt = 0.01 s is 1,000 periods, whatever the rounding of 10 / 0.01), else rounded down. The
/// closed loop ends at the first state past it, so the number of steps never depends on an
/// absolute tolerance in seconds (which a dt of 1e-12 s would be far below). 0 for a limit
/// below one period; saturates at `u64::MAX`.
#[must_use]
pub fn periods_within(time_limit: f64, dt: f64) -> u64 {
    let r = time_limit / dt;
    if !(r.is_finite() && r > 0.0) {
        return if r == f64::INFINITY { u64::MAX } else { 0 };
    }
    let n = r.round();
    let whole = if (r - n).abs() <= 1e-9 * n.max(1.0) {
        n
    } else {
        r.floor()
    };
    // A float in [0, 2^64) converts exactly to its integer part; larger saturates.
    whole as u64
}

/// Parses the value `v` of the milliseconds option `flag` (`--timeout-ms`,
/// `--startup-timeout-ms`).
///
/// # Errors
/// A [`TimeoutError`] naming the option unless `v` is a whole number of milliseconds from 1 up
/// to [`MAX_TIMEOUT_MS`].
pub fn parse_timeout_ms(flag: &str, v: &str) -> Result<core::time::Duration, TimeoutError> {
    let ms: u64 = v.parse().map_err(|source| TimeoutError::NotANumber {
        flag: flag.to_string(),
        value: v.to_string(),
        source,
    })?;
    if ms == 0 {
        return Err(TimeoutError::Zero {
            flag: flag.to_string(),
        });
    }
    if ms > MAX_TIMEOUT_MS {
        return Err(TimeoutError::TooLong {
            flag: flag.to_string(),
            value: v.to_string(),
        });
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

/// A `--mode` value that is neither `lockstep` nor `realtime`: choose one of them.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--mode {value}: choose lockstep or realtime")]
pub struct UnknownMode {
    /// The value given.
    pub value: String,
}

/// How the plant is paced (shared/IPC-CONTRACT.md): lockstep (it waits for the answer to each
/// state) or realtime (absolute deadlines every dt).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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
    /// [`UnknownMode`], naming the two choices.
    pub fn parse(v: &str) -> Result<Self, UnknownMode> {
        match v {
            "lockstep" => Ok(Self::Lockstep),
            "realtime" => Ok(Self::Realtime),
            _ => Err(UnknownMode {
                value: v.to_string(),
            }),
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
