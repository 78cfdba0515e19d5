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
//! Reading ([`read`]) checks every file before it is used: the header names the service and
//! the contract's payload type and size, every record has the format's four lines with the
//! right lengths, and the file ends after a complete record. The crate's reader takes a file
//! cut inside its last record for a shorter complete one and names no position; [`read`] names
//! the file, the record and the byte offset of the first thing wrong.

use crate::ipc::{Command, Header, MAX_STATE_DIM, PlantState, RunDescription};
use core::time::Duration;
use iceoryx2::prelude::SemanticString;
use iceoryx2_userland_record_and_replay::prelude::{DataRepresentation, FilePath, ReplayerOpener};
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

fn header_bytes(h: &Header, out: &mut Vec<u8>) {
    out.extend_from_slice(&h.magic.to_le_bytes());
    out.extend_from_slice(&h.version.to_le_bytes());
    out.extend_from_slice(&h.system.to_le_bytes());
    out.extend_from_slice(&h.seq.to_le_bytes());
    out.extend_from_slice(&h.sim_time_ns.to_le_bytes());
}

/// A state's bytes as the contract lays them out.
#[must_use]
pub fn state_bytes(s: &PlantState) -> Vec<u8> {
    let mut b = Vec::with_capacity(64);
    header_bytes(&s.header, &mut b);
    b.extend_from_slice(&s.dim.to_le_bytes());
    b.extend_from_slice(&s.flags.to_le_bytes());
    for v in s.x {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

/// A command's bytes as the contract lays them out.
#[must_use]
pub fn command_bytes(c: &Command) -> Vec<u8> {
    let mut b = Vec::with_capacity(40);
    header_bytes(&c.header, &mut b);
    b.extend_from_slice(&c.kind.to_le_bytes());
    b.extend_from_slice(&c.reserved.to_le_bytes());
    b.extend_from_slice(&c.u.to_le_bytes());
    b
}

/// A run description's bytes as the contract lays them out.
#[must_use]
pub fn description_bytes(d: &RunDescription) -> Vec<u8> {
    let mut b = Vec::with_capacity(144);
    header_bytes(&d.header, &mut b);
    for v in [d.role, d.mode, d.dim, d.reserved] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&d.dt_ns.to_le_bytes());
    for v in [d.dt, d.u_min, d.u_max] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    for v in d.params.iter().chain(&d.x0) {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

/// Little-endian fields read in order from a message's bytes.
struct Fields<'a>(&'a [u8]);

impl Fields<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0; N];
        out.copy_from_slice(&self.0[..N]);
        self.0 = &self.0[N..];
        out
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
    fn header(&mut self) -> Header {
        Header {
            magic: self.u32(),
            version: self.u16(),
            system: self.u16(),
            seq: self.u64(),
            sim_time_ns: self.u64(),
        }
    }
}

/// A state from its contract bytes (`None` unless exactly 64 bytes).
#[must_use]
pub fn parse_state(b: &[u8]) -> Option<PlantState> {
    (b.len() == 64).then(|| {
        let mut f = Fields(b);
        PlantState {
            header: f.header(),
            dim: f.u32(),
            flags: f.u32(),
            x: core::array::from_fn::<f64, MAX_STATE_DIM, _>(|_| f.f64()),
        }
    })
}

/// A command from its contract bytes (`None` unless exactly 40 bytes).
#[must_use]
pub fn parse_command(b: &[u8]) -> Option<Command> {
    (b.len() == 40).then(|| {
        let mut f = Fields(b);
        Command {
            header: f.header(),
            kind: f.u32(),
            reserved: f.u32(),
            u: f.f64(),
        }
    })
}

/// A run description from its contract bytes (`None` unless exactly 144 bytes).
#[must_use]
pub fn parse_description(b: &[u8]) -> Option<RunDescription> {
    (b.len() == 144).then(|| {
        let mut f = Fields(b);
        RunDescription {
            header: f.header(),
            role: f.u32(),
            mode: f.u32(),
            dim: f.u32(),
            reserved: f.u32(),
            dt_ns: f.u64(),
            dt: f.f64(),
            u_min: f.f64(),
            u_max: f.f64(),
            params: core::array::from_fn(|_| f.f64()),
            x0: core::array::from_fn(|_| f.f64()),
        }
    })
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
    /// The states, in the order recorded.
    pub states: Vec<Timed<PlantState>>,
    /// The commands, in the order recorded.
    pub commands: Vec<Timed<Command>>,
    /// The plant's run descriptions.
    pub plant_descriptions: Vec<Timed<RunDescription>>,
    /// The controller's run descriptions.
    pub controller_descriptions: Vec<Timed<RunDescription>>,
}

/// The marker line after which the records of a human-readable file start.
const DATA_START: &str = "### Recorded Data Start ###";

/// Checks the layout of the human-readable record file `text` of `stream`: the header's
/// service and payload type, then records of four lines (`time:`, `sys head:`, `usr head:`,
/// `payload:`) and a blank line, with hex bytes of the right counts, ending after a complete
/// record. Returns the number of records.
fn check_layout(file: &Path, text: &str, stream: Stream) -> Result<u64, RecordError> {
    let mut pos = check_header(file, text, stream)?;
    let (_, size) = stream.payload();
    let fields: [(&str, usize); 4] = [
        ("time:     ", 0),
        ("sys head: ", SYSTEM_HEADER),
        ("usr head: ", 0),
        ("payload:  ", size),
    ];
    let mut record = 0u64;
    let mut last_time = 0u64;
    while pos < text.len() {
        pos = check_record(file, text, pos, record, &fields, &mut last_time)?;
        record += 1;
    }
    Ok(record)
}

/// The [`RecordError`] of `file` at byte `offset` ([`check_layout`]'s faults).
fn layout_error(file: &Path, offset: usize, record: Option<u64>, what: String) -> RecordError {
    RecordError {
        file: file.to_path_buf(),
        offset: offset as u64,
        record,
        what,
    }
}

/// Checks the header of the record file `text` of `stream` (its service and payload type).
/// Returns the offset of the first record, just after the [`DATA_START`] line.
fn check_header(file: &Path, text: &str, stream: Stream) -> Result<usize, RecordError> {
    let err =
        |offset: usize, record: Option<u64>, what: String| layout_error(file, offset, record, what);
    let Some(start) = text.find(DATA_START) else {
        return Err(err(
            0,
            None,
            format!(
                "no '{DATA_START}' line: not a human-readable iceoryx2 record file, or its \
                 header is cut off"
            ),
        ));
    };
    let header = &text[..start];
    let (type_name, size) = stream.payload();
    let service_line = header.lines().next().unwrap_or("");
    if !(service_line.starts_with("service_name = \"zonoreach/")
        && service_line.ends_with(&format!("/{}\"", stream.service())))
    {
        return Err(err(
            0,
            None,
            format!(
                "the header's first line is '{service_line}', not the service \
                 zonoreach/<run-id>/{}",
                stream.service()
            ),
        ));
    }
    let payload_at = header.find("[details.types.payload]").unwrap_or(0);
    let payload = &header[payload_at..];
    let want_name = format!("type_name = \"{type_name}\"");
    let want_size = format!("size = {size}");
    if !payload.lines().take(5).any(|l| l == want_name)
        || !payload.lines().take(5).any(|l| l == want_size)
    {
        return Err(err(
            payload_at,
            None,
            format!("the payload type is not {type_name} of {size} bytes"),
        ));
    }
    let mut pos = start + DATA_START.len();
    if text[pos..].starts_with('\n') {
        pos += 1;
    }
    Ok(pos)
}

/// Checks record number `record` of `text`, starting at byte `pos`: its lines of `fields`
/// (prefix and hex byte count; the first is the time, not before `last_time`, which it
/// updates) and the blank line that ends it. Returns the offset just after the record.
fn check_record(
    file: &Path,
    text: &str,
    mut pos: usize,
    record: u64,
    fields: &[(&str, usize); 4],
    last_time: &mut u64,
) -> Result<usize, RecordError> {
    let err =
        |offset: usize, record: Option<u64>, what: String| layout_error(file, offset, record, what);
    for (i, (prefix, bytes)) in fields.iter().enumerate() {
        let rest = &text[pos..];
        let Some(end) = rest.find('\n') else {
            return Err(err(
                pos,
                Some(record),
                format!(
                    "the file ends inside record {record} (its '{}' line is cut off): the \
                     recording is truncated",
                    prefix.trim_end()
                ),
            ));
        };
        let line = &rest[..end];
        let Some(value) = line.strip_prefix(prefix) else {
            return Err(err(
                pos,
                Some(record),
                format!(
                    "expected a line starting '{prefix}', found '{}'",
                    short(line)
                ),
            ));
        };
        let checked = if i == 0 {
            check_time(value, last_time)
        } else {
            check_hex_bytes(value, prefix, *bytes)
        };
        checked.map_err(|what| err(pos, Some(record), what.to_string()))?;
        pos += end + 1;
    }
    // The blank line that ends a record.
    match text[pos..].find('\n') {
        Some(0) => pos += 1,
        Some(_) => {
            return Err(err(
                pos,
                Some(record),
                "expected the blank line that ends a record".into(),
            ));
        }
        None => {
            return Err(err(
                pos,
                Some(record),
                format!(
                    "the file ends inside record {record} (its closing blank line is \
                     missing): the recording is truncated"
                ),
            ));
        }
    }
    Ok(pos)
}

/// What is wrong with a line of a record ([`check_record`]'s faults, the `what` of a
/// [`RecordError`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
enum LineFault {
    /// The time is not a whole number of ms.
    #[error("the time '{}' is not a whole number of ms", short(.value))]
    TimeNotWhole {
        /// The time's text.
        value: String,
    },
    /// The time goes back.
    #[error("the time {time} ms is before the previous record's {last} ms")]
    TimeBackwards {
        /// The record's time (ms).
        time: u64,
        /// The previous record's (ms).
        last: u64,
    },
    /// A line of hex bytes holds the wrong count, or not hex bytes.
    #[error("the '{}' line should hold {bytes} hex bytes; it holds '{}'", .line.trim_end(), short(.value))]
    HexBytes {
        /// The line's prefix.
        line: String,
        /// The bytes it should hold.
        bytes: usize,
        /// The line's value.
        value: String,
    },
}

/// Checks a record's time `value`: a whole number of ms, not before `last_time`, which it
/// then becomes.
fn check_time(value: &str, last_time: &mut u64) -> Result<(), LineFault> {
    let Some(t) = value
        .parse::<u64>()
        .ok()
        .filter(|_| value.bytes().all(|b| b.is_ascii_digit()))
    else {
        return Err(LineFault::TimeNotWhole {
            value: value.to_string(),
        });
    };
    if t < *last_time {
        return Err(LineFault::TimeBackwards {
            time: t,
            last: *last_time,
        });
    }
    *last_time = t;
    Ok(())
}

/// Checks that the `value` of a record's line `prefix` holds exactly `bytes` hex bytes.
fn check_hex_bytes(value: &str, prefix: &str, bytes: usize) -> Result<(), LineFault> {
    let tokens: Vec<&str> = value.split_whitespace().collect();
    if tokens.len() != bytes
        || !tokens
            .iter()
            .all(|t| t.len() == 2 && t.bytes().all(|b| b.is_ascii_hexdigit()))
    {
        return Err(LineFault::HexBytes {
            line: prefix.to_string(),
            bytes,
            value: value.to_string(),
        });
    }
    Ok(())
}

/// The offset of the start of the line holding byte `at`.
fn line_start(bytes: &[u8], at: usize) -> usize {
    bytes[..at]
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1)
}

fn short(s: &str) -> String {
    if s.len() > 40 {
        format!(
            "{}...",
            &s[..s.char_indices().nth(40).map_or(s.len(), |(i, _)| i)]
        )
    } else {
        s.to_string()
    }
}

/// Reads one stream's file: its layout checked ([`check_layout`]), then its records through
/// iceoryx2's replayer, each parsed with `parse`.
fn read_stream<T>(
    dir: &Path,
    stream: Stream,
    parse: fn(&[u8]) -> Option<T>,
) -> Result<Vec<Timed<T>>, RecordError> {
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
    let n = check_layout(&file, text, stream)?;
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
    Ok(out)
}

/// Reads the recording in `dir` (every stream's file, checked).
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
    Ok(Recorded {
        states: read_stream(dir, Stream::State, parse_state)?,
        commands: read_stream(dir, Stream::Command, parse_command)?,
        plant_descriptions: read_stream(dir, Stream::PlantDescription, parse_description)?,
        controller_descriptions: read_stream(
            dir,
            Stream::ControllerDescription,
            parse_description,
        )?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ipc::{CommandKind, SystemId};

    #[test]
    fn messages_round_trip_through_their_bytes_at_the_contract_offsets() {
        let s = PlantState {
            header: Header::new(SystemId::Dubins, 7, 70_000_000),
            dim: 3,
            flags: PlantState::FLAG_END,
            x: [1.5, -0.0, 3.0, 0.0],
        };
        let b = state_bytes(&s);
        assert_eq!(b.len(), 64);
        assert_eq!(&b[..4], b"ZRCH");
        assert_eq!(b[8], 7, "seq at offset 8");
        assert_eq!(b[24], 3, "dim at offset 24");
        assert_eq!(&b[32..40], &1.5f64.to_le_bytes(), "x at offset 32");
        assert!(parse_state(&b).unwrap().same_bytes(&s));
        assert_eq!(parse_state(&b[1..]), None);
        let c = Command {
            header: Header::new(SystemId::Dubins, 7, 70_000_000),
            kind: CommandKind::Finish as u32,
            reserved: 0,
            u: -0.25,
        };
        let b = command_bytes(&c);
        assert_eq!((b.len(), b[24]), (40, 1));
        assert_eq!(&b[32..], &(-0.25f64).to_le_bytes());
        assert_eq!(parse_command(&b), Some(c));
        let cfg = crate::scenario::ScenarioConfig::load("pendulum", None, &[]).unwrap();
        let d =
            RunDescription::of(&cfg, crate::ipc::Mode::Realtime, crate::ipc::Role::Plant).unwrap();
        let b = description_bytes(&d);
        assert_eq!(b.len(), 144);
        assert_eq!(&b[48..56], &d.dt.to_le_bytes(), "dt at offset 48");
        assert_eq!(&b[112..120], &d.x0[0].to_le_bytes(), "x0 at offset 112");
        assert_eq!(parse_description(&b), Some(d));
    }
}
