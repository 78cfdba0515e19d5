//! The checks of a human-readable record file's text, before iceoryx2's reader parses it: the
//! header is the one iceoryx2's recorder writes for the stream (the service of a valid run id,
//! the iceoryx2 version, the contract's payload type, the `()` user header, iceoryx2's system
//! header), and every record is in the form the recorder writes, byte for byte: a `time:` line
//! (whole ms, no leading zeros, not before the previous record's), a `sys head:` line of
//! [`SYSTEM_HEADER`] zero bytes, an empty `usr head:` line, a `payload:` line of the
//! message's bytes (lowercase hex, each byte followed by one space) and a blank line.

use super::{RecordError, SYSTEM_HEADER, Stream};
use std::path::Path;

/// The marker line after which the records of a human-readable file start.
const DATA_START: &str = "### Recorded Data Start ###";

/// What [`check_layout`] read of a file: its run id, the iceoryx2 version that wrote it and
/// its number of records.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct Layout {
    /// The run id its service is named from (`zonoreach/<run-id>/<service>`).
    pub run_id: String,
    /// The iceoryx2 version in its header (major, minor, patch).
    pub iceoryx2_version: [u16; 3],
    /// The records it holds.
    pub records: u64,
}

/// Checks the layout of the human-readable record file `text` of `stream` (the module's
/// rules), ending after a complete record.
pub(super) fn check_layout(file: &Path, text: &str, stream: Stream) -> Result<Layout, RecordError> {
    let (mut pos, run_id, iceoryx2_version) = check_header(file, text, stream)?;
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
    Ok(Layout {
        run_id,
        iceoryx2_version,
        records: record,
    })
}

/// The [`RecordError`] of `file` at byte `offset` ([`check_layout`]'s faults).
pub(super) fn layout_error(
    file: &Path,
    offset: usize,
    record: Option<u64>,
    what: String,
) -> RecordError {
    RecordError {
        file: file.to_path_buf(),
        offset: offset as u64,
        record,
        what,
    }
}

/// The header iceoryx2's recorder writes for `stream` of run `run_id` with iceoryx2
/// `major.minor.patch` (the TOML of its `RecordHeader`, two newlines and the [`DATA_START`]
/// line).
fn expected_header(run_id: &str, version: [&str; 3], stream: Stream) -> String {
    let (type_name, size) = stream.payload();
    let [major, minor, patch] = version;
    format!(
        "service_name = \"zonoreach/{run_id}/{service}\"\n\
         \n\
         [iceoryx2_version]\n\
         major = {major}\n\
         minor = {minor}\n\
         patch = {patch}\n\
         \n\
         [details]\n\
         file_format_version = 1\n\
         messaging_pattern = \"PublishSubscribe\"\n\
         \n\
         [details.types.payload]\n\
         variant = \"FixedSize\"\n\
         type_name = \"{type_name}\"\n\
         size = {size}\n\
         alignment = 8\n\
         \n\
         [details.types.user_header]\n\
         variant = \"FixedSize\"\n\
         type_name = \"()\"\n\
         size = 0\n\
         alignment = 1\n\
         \n\
         [details.types.system_header]\n\
         variant = \"FixedSize\"\n\
         type_name = \"iceoryx2::service::header::publish_subscribe::Header\"\n\
         size = {SYSTEM_HEADER}\n\
         alignment = 8\n\
         \n\
         \n\
         {DATA_START}\n",
        service = stream.service(),
    )
}

/// The value of the header's line `key = <n>` (the iceoryx2 version's parts): a u16 as TOML
/// writes it (digits, no leading zero), or `None`.
fn version_part(header: &str, key: &str) -> Option<u16> {
    let v = header
        .lines()
        .find_map(|l| l.strip_prefix(key)?.strip_prefix(" = "))?;
    v.parse::<u16>().ok().filter(|n| n.to_string() == v)
}

/// Checks the header of the record file `text` of `stream`: its service (of a valid run id),
/// its payload type, then every byte of it against the header iceoryx2 writes
/// ([`expected_header`]). Returns the offset of the first record, just after the
/// [`DATA_START`] line, the run id and the iceoryx2 version.
fn check_header(
    file: &Path,
    text: &str,
    stream: Stream,
) -> Result<(usize, String, [u16; 3]), RecordError> {
    let err = |offset: usize, what: String| layout_error(file, offset, None, what);
    let Some(start) = text.find(DATA_START) else {
        return Err(err(
            0,
            format!(
                "no '{DATA_START}' line: not a human-readable iceoryx2 record file, or its \
                 header is cut off"
            ),
        ));
    };
    let header = &text[..start];
    let (type_name, size) = stream.payload();
    let service_line = header.lines().next().unwrap_or("");
    let run_id = service_line
        .strip_prefix("service_name = \"zonoreach/")
        .and_then(|r| r.strip_suffix(&format!("/{}\"", stream.service())));
    let Some(run_id) = run_id else {
        return Err(err(
            0,
            format!(
                "the header's first line is '{}', not the service zonoreach/<run-id>/{}",
                short(service_line),
                stream.service()
            ),
        ));
    };
    if let Err(e) = crate::ipc::service_names(run_id) {
        return Err(err(
            0,
            format!("the header's service is not of a valid run: {e}"),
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
            format!("the payload type is not {type_name} of {size} bytes"),
        ));
    }
    let version = ["major", "minor", "patch"].map(|k| version_part(header, k));
    let shown = version.map(|v| v.map_or_else(|| "?".to_string(), |v| v.to_string()));
    let want = expected_header(run_id, shown.each_ref().map(String::as_str), stream);
    let got = &text[..text.len().min(want.len())];
    if got != want {
        let at = got
            .bytes()
            .zip(want.bytes())
            .position(|(a, b)| a != b)
            .unwrap_or(got.len());
        let line = |t: &str| {
            let from = line_start(t.as_bytes(), at.min(t.len()));
            short(t[from..].lines().next().unwrap_or("")).to_string()
        };
        return Err(err(
            line_start(text.as_bytes(), at.min(text.len())),
            format!(
                "the header's line '{}' is not the one iceoryx2 writes for this stream ('{}'): \
                 the file is corrupted",
                line(text),
                line(&want)
            ),
        ));
    }
    // The header is the expected one, so every part of the version was read.
    let version = version.map(|v| v.unwrap_or(0));
    Ok((want.len(), run_id.to_string(), version))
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
    let err = |offset: usize, what: String| layout_error(file, offset, Some(record), what);
    for (i, (prefix, bytes)) in fields.iter().enumerate() {
        let rest = &text[pos..];
        let Some(end) = rest.find('\n') else {
            return Err(err(
                pos,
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
                format!(
                    "expected a line starting '{prefix}', found '{}'",
                    short(line)
                ),
            ));
        };
        let checked = match i {
            0 => check_time(value, last_time),
            1 => check_hex_bytes(value, prefix, *bytes).and_then(|()| check_zeros(value, prefix)),
            _ => check_hex_bytes(value, prefix, *bytes),
        };
        checked.map_err(|what| err(pos, what.to_string()))?;
        pos += end + 1;
    }
    // The blank line that ends a record.
    match text[pos..].find('\n') {
        Some(0) => Ok(pos + 1),
        Some(_) => Err(err(
            pos,
            "expected the blank line that ends a record".into(),
        )),
        None => Err(err(
            pos,
            format!(
                "the file ends inside record {record} (its closing blank line is missing): the \
                 recording is truncated"
            ),
        )),
    }
}

/// What is wrong with a line of a record ([`check_record`]'s faults, the `what` of a
/// [`RecordError`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
enum LineFault {
    /// The time is not a whole number of ms as the recorder writes it.
    #[error("the time '{}' is not a whole number of ms (digits, no leading zero)", short(.value))]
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
    /// A line of hex bytes is not in the recorder's form.
    #[error(
        "the '{}' line is not in the form iceoryx2's recorder writes (lowercase hex bytes, each \
         followed by one space): '{}'",
        .line.trim_end(),
        short(.value)
    )]
    NotCanonical {
        /// The line's prefix.
        line: String,
        /// The line's value.
        value: String,
    },
    /// The system header holds a nonzero byte.
    #[error(
        "the '{}' line holds a nonzero byte: a recording's system header is {SYSTEM_HEADER} zero \
         bytes (IPC-CONTRACT.md, \"Recordings\"): '{}'",
        .line.trim_end(),
        short(.value)
    )]
    SystemHeader {
        /// The line's prefix.
        line: String,
        /// The line's value.
        value: String,
    },
}

/// Checks a record's time `value`: a whole number of ms as the recorder writes it, not before
/// `last_time`, which it then becomes.
fn check_time(value: &str, last_time: &mut u64) -> Result<(), LineFault> {
    let Some(t) = value
        .parse::<u64>()
        .ok()
        .filter(|t| value.bytes().all(|b| b.is_ascii_digit()) && t.to_string() == value)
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

/// Checks that the `value` of a record's line `prefix` holds exactly `bytes` hex bytes, in the
/// recorder's form: two lowercase hex digits and a space per byte.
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
    let canonical = value.len() == 3 * bytes
        && value.as_bytes().chunks(3).all(|c| {
            c[..2]
                .iter()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(b))
                && c[2] == b' '
        });
    if !canonical {
        return Err(LineFault::NotCanonical {
            line: prefix.to_string(),
            value: value.to_string(),
        });
    }
    Ok(())
}

/// Checks that the hex bytes `value` of a record's line `prefix` are all zero.
fn check_zeros(value: &str, prefix: &str) -> Result<(), LineFault> {
    if value.split_whitespace().all(|t| t == "00") {
        Ok(())
    } else {
        Err(LineFault::SystemHeader {
            line: prefix.to_string(),
            value: value.to_string(),
        })
    }
}

/// The offset of the start of the line holding byte `at`.
pub(super) fn line_start(bytes: &[u8], at: usize) -> usize {
    bytes[..at]
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1)
}

/// `s`, cut after 40 characters.
pub(super) fn short(s: &str) -> String {
    if s.len() > 40 {
        format!(
            "{}...",
            &s[..s.char_indices().nth(40).map_or(s.len(), |(i, _)| i)]
        )
    } else {
        s.to_string()
    }
}

/// The text of a record file of `stream` of run `run_id` holding `records` (time in ms and
/// payload), as iceoryx2's recorder (0.10.0) writes it: for the format's tests.
#[cfg(test)]
pub(super) fn file_text(run_id: &str, stream: Stream, records: &[(u64, Vec<u8>)]) -> String {
    let hex = |b: &[u8]| b.iter().map(|b| format!("{b:02x} ")).collect::<String>();
    let mut t = expected_header(run_id, ["0", "10", "0"], stream);
    for (ms, payload) in records {
        t.push_str(&format!(
            "time:     {ms}\nsys head: {}\nusr head: \npayload:  {}\n\n",
            hex(&[0; SYSTEM_HEADER]),
            hex(payload)
        ));
    }
    t
}
