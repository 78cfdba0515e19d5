//! What is wrong with a sweep ([`SweepError`]) and its limits.

use std::fmt;

/// The most runs (starts x seeds x policies) one sweep may hold.
pub const MAX_SWEEP_RUNS: u64 = 100_000;

/// The largest seed: `plant.seed` is a TOML integer, at most 2^63 - 1.
pub const MAX_SEED: u64 = i64::MAX as u64;

/// What is wrong with a sweep, naming the flag.
#[derive(Debug, Clone, PartialEq)]
pub enum SweepError {
    /// A bad `--starts` (syntax, axis count, N = 0, LO > HI, a non-finite number, a start the
    /// scenario refuses).
    Starts(String),
    /// A bad `--seeds` (syntax, an empty set, a seed that is not an unsigned integer or is too
    /// large).
    Seeds(String),
    /// A bad `--policy`: the spec and what is wrong with it.
    Policy {
        /// The `--policy` value.
        spec: String,
        /// What is wrong.
        message: String,
    },
    /// A bad `--threads`.
    Threads(String),
    /// The scenario, `--config` or a `--set` does not load.
    Config(String),
    /// More runs than [`MAX_SWEEP_RUNS`].
    TooManyRuns {
        /// Starts.
        starts: u64,
        /// Seeds.
        seeds: u64,
        /// Policies.
        policies: u64,
    },
    /// The thread pool could not be made.
    Pool(String),
    /// `--compare-one-thread`: the one-thread rows differ from the parallel ones.
    NotIdentical(String),
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Starts(m) => write!(f, "--starts: {m}"),
            Self::Seeds(m) => write!(f, "--seeds: {m}"),
            Self::Policy { spec, message } => write!(f, "--policy '{spec}': {message}"),
            Self::Threads(m) => write!(f, "--threads: {m}"),
            Self::Config(m) => write!(f, "{m}"),
            Self::TooManyRuns {
                starts,
                seeds,
                policies,
            } => {
                let runs = starts
                    .checked_mul(*seeds)
                    .and_then(|r| r.checked_mul(*policies))
                    .map_or_else(|| "more than 2^64".to_string(), |r| r.to_string());
                write!(
                    f,
                    "more runs than a sweep can hold: {starts} starts (--starts) x {seeds} seeds \
                     (--seeds) x {policies} policies (--policy) = {runs} runs; a sweep holds at \
                     most {MAX_SWEEP_RUNS}"
                )
            }
            Self::Pool(m) => write!(f, "cannot start the thread pool: {m}"),
            Self::NotIdentical(m) => write!(
                f,
                "--compare-one-thread: the one-thread sweep differs from the parallel one: {m}"
            ),
        }
    }
}

impl std::error::Error for SweepError {}

pub(super) fn starts_err(m: impl Into<String>) -> SweepError {
    SweepError::Starts(m.into())
}

pub(super) fn seeds_err(m: impl Into<String>) -> SweepError {
    SweepError::Seeds(m.into())
}
