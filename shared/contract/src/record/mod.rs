//! Recordings of a run in iceoryx2's own record format (the
//! `iceoryx2-userland-record-and-replay` crate, human-readable representation), which iceoryx2's
//! `iox2 service replay` reads too.
//!
//! A recording is a directory with one file per service of the contract (the format holds one
//! service per file): `state.iox2`, `command.iox2`, `plant-description.iox2` and
//! `controller-description.iox2`. Each record is one message as the contract lays it out
//! (little-endian, `repr(C)`), with the time since the recording started (the format keeps
//! milliseconds) and a zeroed system header (iceoryx2's own per-sample header is not part of
//! the contract, and `iox2` does not replay it).
//!
//! This module is the format: the streams, the messages' bytes and the reader. Writing one
//! while the run goes is the transport crate's (`zonoreach_transport::recorder`).
//!
//! Reading ([`read`]) checks every byte of every file before it is used: the header is the one
//! iceoryx2's recorder writes for the stream (the service `zonoreach/<run-id>/<stream>`, the
//! contract's payload type and size, the `()` user header, iceoryx2's system header), every
//! record is in the recorder's form (a whole-ms `time:` not before the previous record's, a
//! `sys head:` of 48 zero bytes, an empty `usr head:`, the payload's bytes in lowercase hex,
//! each followed by one space, a blank line), the file ends after a complete record, and the
//! four files name the same run. The crate's reader takes a file cut inside its last record
//! for a shorter complete one and names no position; [`read`] names the file, the record and
//! the byte offset of the first thing wrong. What the messages say is the replay's to judge
//! (`zonoreach_lab::replay`: every field against what the live controller checks and does).

mod bytes;
mod layout;

pub use bytes::{
    command_bytes, description_bytes, parse_command, parse_description, parse_state, state_bytes,
};

use crate::ipc::{Command, PlantState, RunDescription};
use core::time::Duration;
use iceoryx2::prelude::SemanticString;
use iceoryx2_userland_record_and_replay::prelude::{DataRepresentation, FilePath, ReplayerOpener};
use layout::{check_layout, line_start};
use std::path::{Path, PathBuf};

/// The size of iceoryx2's publish-subscribe system header (recorded as zeros).
pub const SYSTEM_HEADER: usize = 48;

/// The contract's message streams, one record file each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// `zonoreach/<run-id>/state`.
    State,
    /// `zonoreach/<run-id>/command`.
    Command,
    /// `zonoreach/<run-id>/plant-description`.
    PlantDescription,
    /// `zonoreach/<run-id>/controller-description`.
    ControllerDescription,
}

impl Stream {
    /// Every stream.
    pub const ALL: [Self; 4] = [
        Self::State,
        Self::Command,
        Self::PlantDescription,
        Self::ControllerDescription,
    ];

    /// The last part of its service name (`zonoreach/<run-id>/<this>`).
    #[must_use]
    pub fn service(self) -> &'static str {
        match self {
            Self::State => "state",
            Self::Command => "command",
            Self::PlantDescription => "plant-description",
            Self::ControllerDescription => "controller-description",
        }
    }

    /// Its file in a recording directory: `<service>.iox2`.
    #[must_use]
    pub fn file(self, dir: &Path) -> PathBuf {
        dir.join(format!("{}.iox2", self.service()))
    }

    /// The contract's payload type name and size on it.
    #[must_use]
    pub fn payload(self) -> (&'static str, usize) {
        match self {
            Self::State => (
                "zonoreach.PlantState.v1",
                core::mem::size_of::<PlantState>(),
            ),
            Self::Command => ("zonoreach.Command.v1", core::mem::size_of::<Command>()),
            Self::PlantDescription | Self::ControllerDescription => (
                "zonoreach.RunDescription.v2",
                core::mem::size_of::<RunDescription>(),
            ),
        }
    }
}

/// Why a recording could not be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordError {
    /// The file.
    pub file: PathBuf,
    /// The byte offset of the first thing wrong (of the line it is on).
    pub offset: u64,
    /// The record (0 first), if the fault is in one.
    pub record: Option<u64>,
    /// What is wrong.
    pub what: String,
}

impl core::fmt::Display for RecordError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}: at byte offset {}", self.file.display(), self.offset)?;
        if let Some(r) = self.record {
            write!(f, " (record {r})")?;
        }
        write!(f, ": {}", self.what)
    }
}

impl core::error::Error for RecordError {}

/// One recorded message and when it was recorded (ms resolution).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timed<T> {
    /// Time since the recording started.
    pub at: Duration,
    /// The message.
    pub msg: T,
}

/// A recording read back.
#[derive(Debug, Clone, Default)]
pub struct Recorded {
    /// The run id its services are named from (the same in every file).
    pub run_id: String,
    /// The iceoryx2 version that wrote it (major, minor, patch; the same in every file).
    pub iceoryx2_version: [u16; 3],
    /// The states, in the order recorded.
    pub states: Vec<Timed<PlantState>>,
    /// The commands, in the order recorded.
    pub commands: Vec<Timed<Command>>,
    /// The plant's run descriptions.
    pub plant_descriptions: Vec<Timed<RunDescription>>,
    /// The controller's run descriptions.
    pub controller_descriptions: Vec<Timed<RunDescription>>,
}

/// Reads one stream's file: its layout checked ([`check_layout`]), then its records through
/// iceoryx2's replayer, each parsed with `parse`; with the run id its header names.
fn read_stream<T>(
    dir: &Path,
    stream: Stream,
    parse: fn(&[u8]) -> Option<T>,
) -> Result<(Vec<Timed<T>>, layout::Layout), RecordError> {
    let file = stream.file(dir);
    let fail = |offset, what: String| RecordError {
        file: file.clone(),
        offset,
        record: None,
        what,
    };
    let bytes = std::fs::read(&file).map_err(|e| fail(0, format!("cannot read it: {e}")))?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        let at = e.valid_up_to();
        RecordError {
            file: file.clone(),
            offset: line_start(&bytes, at) as u64,
            record: None,
            what: format!(
                "byte {at} is not text (a human-readable record file is ASCII): the file is \
                 corrupted"
            ),
        }
    })?;
    let layout = check_layout(&file, text, stream)?;
    let n = layout.records;
    let fp = FilePath::new(file.to_string_lossy().as_bytes())
        .map_err(|e| fail(0, format!("not a path iceoryx2 takes: {e:?}")))?;
    let mut replayer = ReplayerOpener::new(&fp)
        .data_representation(DataRepresentation::HumanReadable)
        .open()
        .map_err(|e| fail(0, format!("iceoryx2 cannot open it: {e:?}")))?;
    let mut out = Vec::with_capacity(n as usize);
    while let Some(r) = replayer.next_record().map_err(|e| {
        fail(
            0,
            format!("iceoryx2 cannot read record {}: {e:?}", out.len()),
        )
    })? {
        let Some(msg) = parse(&r.payload) else {
            return Err(RecordError {
                file: file.clone(),
                offset: 0,
                record: Some(out.len() as u64),
                what: format!("a payload of {} bytes", r.payload.len()),
            });
        };
        out.push(Timed {
            at: r.timestamp,
            msg,
        });
    }
    if out.len() as u64 != n {
        return Err(fail(
            0,
            format!(
                "iceoryx2 read {} records of the {n} the file holds",
                out.len()
            ),
        ));
    }
    Ok((out, layout))
}

/// Reads the recording in `dir` (every stream's file, checked; all four of one run).
///
/// ```
/// use zonoreach_contract::ipc::{Header, PlantState, SystemId};
/// use zonoreach_contract::record::{Stream, parse_state, read, state_bytes};
///
/// // A record's payload is the message's bytes as the contract lays them out.
/// let s = PlantState {
///     header: Header::new(SystemId::DoubleIntegrator, 7, 70_000_000),
///     dim: 2,
///     flags: 0,
///     x: [0.5, -0.25, 0.0, 0.0],
/// };
/// let bytes = state_bytes(&s);
/// assert_eq!((bytes.len(), &bytes[..4]), (64, &b"ZRCH"[..]));
/// assert!(parse_state(&bytes).is_some_and(|r| r.same_bytes(&s)));
/// // Every file is checked before it is read: the error names the file, the byte offset and
/// // what is wrong.
/// let dir = std::env::temp_dir().join(format!("zonoreach-doc-record-{}", std::process::id()));
/// std::fs::create_dir_all(&dir)?;
/// let e = read(&dir).unwrap_err();
/// assert!(e.file.ends_with("state.iox2") && e.what.starts_with("cannot read it"));
/// std::fs::write(Stream::State.file(&dir), "not a record file\n")?;
/// let e = read(&dir).unwrap_err();
/// assert_eq!((e.file, e.offset, e.record), (Stream::State.file(&dir), 0, None));
/// assert!(e.what.contains("not a human-readable iceoryx2 record file"));
/// std::fs::remove_dir_all(&dir)?;
/// # Ok::<(), std::io::Error>(())
/// ```
///
/// # Errors
/// A [`RecordError`] naming the file, the byte offset and the record.
pub fn read(dir: &Path) -> Result<Recorded, RecordError> {
    let (states, s) = read_stream(dir, Stream::State, parse_state)?;
    let (commands, c) = read_stream(dir, Stream::Command, parse_command)?;
    let (plant_descriptions, p) = read_stream(dir, Stream::PlantDescription, parse_description)?;
    let (controller_descriptions, d) =
        read_stream(dir, Stream::ControllerDescription, parse_description)?;
    let streams = [
        Stream::Command,
        Stream::PlantDescription,
        Stream::ControllerDescription,
    ];
    for (stream, other) in streams.into_iter().zip([c, p, d]) {
        let what = if other.run_id != s.run_id {
            format!(
                "its header names run '{}', state.iox2's run '{}': the files are of different \
                 runs",
                other.run_id, s.run_id
            )
        } else if other.iceoryx2_version != s.iceoryx2_version {
            let v = |v: [u16; 3]| format!("{}.{}.{}", v[0], v[1], v[2]);
            format!(
                "its header names iceoryx2 {}, state.iox2's {}: the files were written by \
                 different recorders",
                v(other.iceoryx2_version),
                v(s.iceoryx2_version)
            )
        } else {
            continue;
        };
        return Err(RecordError {
            file: stream.file(dir),
            offset: 0,
            record: None,
            what,
        });
    }
    Ok(Recorded {
        run_id: s.run_id,
        iceoryx2_version: s.iceoryx2_version,
        states,
        commands,
        plant_descriptions,
        controller_descriptions,
    })
}

#[cfg(test)]
mod tests;
