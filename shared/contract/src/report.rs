//! The reports the two processes write for the launcher (`--report FILE`, JSON), as Rust types
//! defined once: the plant's here, the controller's in the runtime crate (`zonoreach-runtime`). Reading a report
//! with an unknown or renamed field, or without a required one, is an error naming the field
//! (serde, `deny_unknown_fields`); an absent `Option` field reads as `None`.

use crate::ipc::{Mode, Rejection};
use crate::stats::Percentiles;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Rejected messages per reason, keyed by [`Rejection::key`].
pub type RejectedByReason = BTreeMap<String, u64>;

/// The per-reason map of the counters indexed by [`Rejection::index`].
#[must_use]
pub fn rejected_by_reason(counts: &[u64; crate::ipc::REJECTIONS]) -> RejectedByReason {
    Rejection::ALL
        .iter()
        .map(|r| (r.key().to_string(), counts[r.index()]))
        .collect()
}

/// How the plant's run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantStatus {
    /// The controller sent `Finish`.
    Finished,
    /// Realtime: the scenario's time limit.
    TimeLimit,
    /// A termination request (SIGINT, SIGTERM).
    Interrupted,
}

/// One period of the plant: the state it published and the command it applied.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantRow {
    /// Sequence number (step count).
    pub seq: u64,
    /// Simulated time seq dt (s).
    pub t: f64,
    /// The state published.
    pub x: [f64; 4],
    /// The command applied over the period (0 where none was: the last row).
    pub u: f64,
    /// Whether the safe command was applied.
    pub safe: bool,
    /// Whether the command answering this state arrived in time.
    pub answered: bool,
    /// Whether only a command answering an older state arrived.
    pub late: bool,
}

/// A stretch of periods under the safe command.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct SafeEpisode {
    /// First period under the safe command (s).
    pub from_t: f64,
    /// First period with commands again (s), if they returned.
    pub to_t: Option<f64>,
}

/// The plant's IPC figures: its report's and, as `ipc`, the two-process summary's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PlantFigures {
    /// Round trip from state publish to command receipt (µs).
    pub rtt_us: Percentiles,
    /// Commands that answered their state in time.
    pub commands_on_time: u64,
    /// Commands that answered an older state.
    pub commands_late: u64,
    /// Periods without the answer to their state (realtime).
    pub periods_missed: u64,
    /// `Hold` answers received (a rejected state).
    pub holds_received: u64,
    /// The safe command (`--safe-u`).
    pub safe_command: f64,
    /// Silent periods before the safe command (`--max-missed`).
    pub max_missed: u32,
    /// Periods under the safe command.
    pub safe_steps: u64,
    /// When the safe command was first applied (s).
    pub first_safe_t: Option<f64>,
    /// Every stretch under the safe command.
    pub safe_episodes: Vec<SafeEpisode>,
    /// Periods whose state was published after its deadline.
    pub deadline_overruns: u64,
    /// Realtime: times the plant restarted its schedule because it published a state more than
    /// half a period late (the plant itself was stopped or descheduled): the controller is not
    /// counted as missing periods the plant did not run.
    pub schedule_restarts: u64,
    /// Realtime: the time those restarts moved the schedule by (s): how far the plant's
    /// simulated time fell behind the wall clock.
    pub schedule_lost_s: f64,
    /// Commands rejected.
    pub rejected_commands: u64,
}

/// The plant process's report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantReport {
    /// Pacing.
    pub mode: Mode,
    /// How it ended.
    pub status: PlantStatus,
    /// Steps integrated.
    pub steps: u64,
    /// The period (s).
    pub dt: f64,
    /// The IPC figures.
    pub ipc: PlantFigures,
    /// Commands rejected, per reason.
    pub rejected_by_reason: RejectedByReason,
    /// Every period.
    pub rows: Vec<PlantRow>,
    /// The true state at the end (the rows hold the published states, which differ under
    /// `[plant.noise]`).
    #[serde(default)]
    pub true_final_state: Vec<f64>,
}

/// Why a report could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The value could not be serialised to JSON (a bug: every report type serialises).
    #[error("report {path}: {source}")]
    Serialize {
        /// The report file.
        path: String,
        /// serde_json's error.
        #[source]
        source: serde_json::Error,
    },
    /// The file (or its temporary file) could not be written: check the directory exists and
    /// is writable.
    #[error("cannot write --report {path}: {source}")]
    Write {
        /// The report file.
        path: String,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// Checked before the run: the file will not be writable.
    #[error("cannot write --report {path}: {source} (checked before the run)")]
    NotWritable {
        /// The report file.
        path: String,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// The report file could not be read.
    #[error("cannot read the report {}: {source}", path.display())]
    Read {
        /// The report file.
        path: std::path::PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// The report is not valid JSON of the expected type (the error names the field).
    #[error("the report {} is malformed: {source}", path.display())]
    Malformed {
        /// The report file.
        path: std::path::PathBuf,
        /// serde_json's error, naming the field.
        #[source]
        source: serde_json::Error,
    },
}

/// Writes `value` as JSON to `path` atomically (a temporary file, then a rename).
///
/// # Errors
/// [`ReportError::Serialize`] or [`ReportError::Write`], naming the file.
pub fn write_json<T: Serialize>(path: &str, value: &T) -> Result<(), ReportError> {
    let text = serde_json::to_string(value).map_err(|source| ReportError::Serialize {
        path: path.to_string(),
        source,
    })?;
    let tmp = format!("{path}.tmp");
    let written = std::fs::write(&tmp, text).and_then(|()| std::fs::rename(&tmp, path));
    written.map_err(|source| {
        // Nothing half-written is left behind.
        let _ = std::fs::remove_file(&tmp);
        ReportError::Write {
            path: path.to_string(),
            source,
        }
    })
}

/// Checks, before a run starts, that [`write_json`] will be able to write `path`: writes and
/// removes its temporary file.
///
/// # Errors
/// [`ReportError::NotWritable`], naming the file and the cause.
pub fn check_writable(path: &str) -> Result<(), ReportError> {
    if Path::new(path).is_dir() {
        return Err(ReportError::NotWritable {
            path: path.to_string(),
            source: std::io::Error::other("it is a directory; give a file name"),
        });
    }
    let tmp = format!("{path}.tmp");
    std::fs::write(&tmp, b"")
        .and_then(|()| std::fs::remove_file(&tmp))
        .map_err(|source| ReportError::NotWritable {
            path: path.to_string(),
            source,
        })
}

/// Reads a report written by [`write_json`].
///
/// # Errors
/// [`ReportError::Read`] naming the file or, for a malformed report,
/// [`ReportError::Malformed`] naming the file and the field.
pub fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, ReportError> {
    let text = std::fs::read_to_string(path).map_err(|source| ReportError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|source| ReportError::Malformed {
        path: path.to_path_buf(),
        source,
    })
}
