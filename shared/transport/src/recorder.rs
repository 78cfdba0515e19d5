//! Recording a run as it happens, in iceoryx2's own record format (the file format and its
//! reader: `zonoreach_contract::record`): [`Recording`] writes the four streams of a run,
//! [`record_run`] is the recorder process's subscriber loop (`controller --record` runs it in a
//! child process, so nothing of it is on the controller's path).

use crate::endpoint;
use core::time::Duration;
use iceoryx2::prelude::SemanticString;
use iceoryx2_userland_record_and_replay::prelude::{
    DataRepresentation, FilePath, RawRecord, RecorderBuilder, RecorderCreateError,
    RecorderWriteError, ServiceTypes,
};
use iceoryx2_userland_record_and_replay::recorder::Recorder;
use std::path::{Path, PathBuf};
use std::time::Instant;
use zonoreach_contract::ipc::{self, Command, PlantState, RunDescription};
use zonoreach_contract::record::{
    SYSTEM_HEADER, Stream, command_bytes, description_bytes, state_bytes,
};

/// Why a recording could not be made or written (reading one back: [`zonoreach_contract::record::RecordError`]).
/// iceoryx2's errors are kept as they are.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The `--record` directory exists but could not be read.
    #[error("cannot read --record {}: {source}", dir.display())]
    ReadDir {
        /// The directory.
        dir: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// The `--record` directory exists and is not empty: give a new one.
    #[error("--record {}: the directory exists and is not empty; give a new one", dir.display())]
    NotEmpty {
        /// The directory.
        dir: PathBuf,
    },
    /// The `--record` directory could not be created.
    #[error("cannot create --record {}: {source}", dir.display())]
    CreateDir {
        /// The directory.
        dir: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// iceoryx2 does not take the record file's path.
    #[error("record file {}: {source:?}", path.display())]
    FilePath {
        /// The record file.
        path: PathBuf,
        /// iceoryx2's error.
        #[source]
        source: iceoryx2::prelude::SemanticStringError,
    },
    /// iceoryx2 could not create the record file (a full disk, no permission); what was
    /// created of the recording is removed.
    #[error(
        "cannot create the record file {}: {source:?}; {}",
        path.display(),
        discarded.words()
    )]
    CreateFile {
        /// The record file.
        path: PathBuf,
        /// iceoryx2's error.
        #[source]
        source: RecorderCreateError,
        /// What became of the recording's files.
        discarded: Discarded,
    },
    /// iceoryx2 could not write a record (a full disk): the recording would be incomplete, so
    /// it is removed (a recording is kept whole or not at all).
    #[error(
        "cannot write to the record file {}: {source:?}, after {} states, {} commands and {} \
         run descriptions; {}",
        path.display(),
        written[0],
        written[1],
        written[2] + written[3],
        discarded.words()
    )]
    Write {
        /// The record file.
        path: PathBuf,
        /// iceoryx2's error.
        #[source]
        source: RecorderWriteError,
        /// Records written before it, per stream ([`Stream::ALL`]).
        written: [u64; 4],
        /// What became of the recording's files.
        discarded: Discarded,
    },
    /// The run's services or the recorder's node could not be opened.
    #[error(transparent)]
    Endpoint(#[from] crate::endpoint::EndpointError),
    /// The run id cannot name the run's services.
    #[error(transparent)]
    RunId(#[from] ipc::InvalidRunId),
    /// iceoryx2 could not make the recorder's subscriber.
    #[error("the recorder cannot subscribe: {0:?}")]
    Subscribe(#[source] iceoryx2::port::subscriber::SubscriberCreateError),
    /// iceoryx2 could not receive a message for the recorder.
    #[error("the recorder cannot receive: {0:?}")]
    Receive(#[source] iceoryx2::port::ReceiveError),
}

/// What became of a recording that could not be written whole ([`Recording::discard`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Discarded {
    /// Its files (and the directory, which the recording had created) were removed.
    Removed {
        /// The directory.
        dir: PathBuf,
    },
    /// A file could not be removed: what is left is incomplete.
    Left {
        /// The directory.
        dir: PathBuf,
        /// The system's error.
        error: String,
    },
}

impl Discarded {
    /// In words, with what to do.
    #[must_use]
    pub fn words(&self) -> String {
        match self {
            Self::Removed { dir } => format!(
                "the incomplete recording {} was removed (a recording is kept whole or not at \
                 all): free space there or give another --record",
                dir.display()
            ),
            Self::Left { dir, error } => format!(
                "the recording {} is INCOMPLETE and could not be removed ({error}): delete it; \
                 `zonoreach replay` of it is not a replay of the run",
                dir.display()
            ),
        }
    }
}

/// Checks that `dir` can take a new recording: it does not exist or is an empty directory.
///
/// # Errors
/// [`RecordingError::ReadDir`] or [`RecordingError::NotEmpty`], naming the directory.
pub fn check_new_dir(dir: &Path) -> Result<(), RecordingError> {
    if dir.exists()
        && std::fs::read_dir(dir)
            .map_err(|source| RecordingError::ReadDir {
                dir: dir.to_path_buf(),
                source,
            })?
            .next()
            .is_some()
    {
        return Err(RecordingError::NotEmpty {
            dir: dir.to_path_buf(),
        });
    }
    Ok(())
}

/// The recorder of `stream` in the recording directory `dir`, for the service `name` of
/// payload `types`.
/// On failure, what was created of the recording is removed (with the directory if
/// `made_dir`).
fn recorder(
    dir: &Path,
    made_dir: bool,
    stream: Stream,
    (name, types): (iceoryx2::prelude::ServiceName, ServiceTypes),
) -> Result<Recorder, RecordingError> {
    let path = stream.file(dir);
    let fp = match FilePath::new(path.to_string_lossy().as_bytes()) {
        Ok(fp) => fp,
        Err(source) => return Err(RecordingError::FilePath { path, source }),
    };
    RecorderBuilder::new(&types)
        .data_representation(DataRepresentation::HumanReadable)
        .create(&fp, &name)
        .map_err(|source| RecordingError::CreateFile {
            path,
            source,
            discarded: discard(dir, made_dir),
        })
}

/// Removes the record files of [`Stream::ALL`] in `dir`, and `dir` itself if `made_dir`.
fn discard(dir: &Path, made_dir: bool) -> Discarded {
    let mut error = None;
    for s in Stream::ALL {
        match std::fs::remove_file(s.file(dir)) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => error = Some(e.to_string()),
        }
    }
    if made_dir
        && error.is_none()
        && let Err(e) = std::fs::remove_dir(dir)
    {
        error = Some(e.to_string());
    }
    let dir = dir.to_path_buf();
    match error {
        None => Discarded::Removed { dir },
        Some(error) => Discarded::Left { dir, error },
    }
}

/// A recording being written: one iceoryx2 recorder per stream. Written whole or not at
/// all: a record that cannot be written removes the recording ([`Recording::discard`]).
pub struct Recording {
    recorders: [Recorder; 4],
    start: Instant,
    dir: PathBuf,
    /// Whether [`Recording::create`] made the directory (then a discard removes it too).
    made_dir: bool,
    records: [u64; 4],
}

impl Recording {
    /// Creates the recording directory `dir` (it must not exist, or be empty) with one file
    /// per stream; `types[i]` are the iceoryx2 type details of the service of
    /// [`Stream::ALL`]`[i]` and `service[i]` its name.
    ///
    /// # Errors
    /// A [`RecordingError`] naming the directory or file.
    pub fn create(
        dir: &Path,
        services: [(iceoryx2::prelude::ServiceName, ServiceTypes); 4],
    ) -> Result<Self, RecordingError> {
        check_new_dir(dir)?;
        let made_dir = !dir.exists();
        std::fs::create_dir_all(dir).map_err(|source| RecordingError::CreateDir {
            dir: dir.to_path_buf(),
            source,
        })?;
        let [s, c, p, d] = Stream::ALL;
        let [s_svc, c_svc, p_svc, d_svc] = services;
        let recorders = [
            recorder(dir, made_dir, s, s_svc)?,
            recorder(dir, made_dir, c, c_svc)?,
            recorder(dir, made_dir, p, p_svc)?,
            recorder(dir, made_dir, d, d_svc)?,
        ];
        Ok(Self {
            recorders,
            start: Instant::now(),
            dir: dir.to_path_buf(),
            made_dir,
            records: [0; 4],
        })
    }

    /// Removes the recording's files, and its directory if [`Recording::create`] made it.
    pub fn discard(&self) -> Discarded {
        discard(&self.dir, self.made_dir)
    }

    /// The directory.
    #[must_use]
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Records written per stream, in the order of [`Stream::ALL`].
    #[must_use]
    pub fn records(&self) -> [u64; 4] {
        self.records
    }

    fn write(&mut self, stream: Stream, payload: &[u8]) -> Result<(), RecordingError> {
        let i = Stream::ALL.iter().position(|s| *s == stream).unwrap_or(0);
        let written = self.recorders[i].write(RawRecord {
            timestamp: self.start.elapsed(),
            system_header: &[0; SYSTEM_HEADER],
            user_header: &[],
            payload,
        });
        if let Err(source) = written {
            return Err(RecordingError::Write {
                path: stream.file(&self.dir),
                source,
                written: self.records,
                discarded: self.discard(),
            });
        }
        self.records[i] += 1;
        Ok(())
    }

    /// Records a state (as published, or as received).
    ///
    /// # Errors
    /// The file could not be written.
    pub fn state(&mut self, s: &PlantState) -> Result<(), RecordingError> {
        self.write(Stream::State, &state_bytes(s))
    }

    /// Records a command.
    ///
    /// # Errors
    /// The file could not be written.
    pub fn command(&mut self, c: &Command) -> Result<(), RecordingError> {
        self.write(Stream::Command, &command_bytes(c))
    }

    /// Records a run description (the stream follows its `role`).
    ///
    /// # Errors
    /// The file could not be written.
    pub fn description(&mut self, d: &RunDescription) -> Result<(), RecordingError> {
        let stream = if d.role == ipc::Role::Plant as u32 {
            Stream::PlantDescription
        } else {
            Stream::ControllerDescription
        };
        self.write(stream, &description_bytes(d))
    }
}

type Node = iceoryx2::prelude::Node<ipc::Transport>;
type Named = (iceoryx2::prelude::ServiceName, ServiceTypes);

/// Opens (or creates) the service `name` with the contract's settings, checked; the service
/// and its name and type details for a recorder.
fn recorded<T: core::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    node: &Node,
    name: &str,
) -> Result<(crate::endpoint::Service<T>, Named), RecordingError> {
    use iceoryx2::prelude::PortFactory as _;
    let svc = crate::endpoint::open_service::<T>(node, name)?;
    let m = svc.static_config().message_type_details();
    let types = ServiceTypes {
        payload: m.payload,
        user_header: m.user_header,
        system_header: m.header,
    };
    let named = (*svc.name(), types);
    Ok((svc, named))
}

/// Run `run_id`'s four services (state, command, plant description, controller description:
/// the order of [`Stream::ALL`]), opened for a recorder.
#[allow(clippy::type_complexity)]
fn open_all(
    node: &Node,
    run_id: &str,
) -> Result<
    (
        (crate::endpoint::Service<PlantState>, Named),
        (crate::endpoint::Service<Command>, Named),
        (crate::endpoint::Service<RunDescription>, Named),
        (crate::endpoint::Service<RunDescription>, Named),
    ),
    RecordingError,
> {
    let (state, command) = ipc::service_names(run_id)?;
    let (plant, controller) = ipc::description_service_names(run_id)?;
    Ok((
        recorded(node, &state)?,
        recorded(node, &command)?,
        recorded(node, &plant)?,
        recorded(node, &controller)?,
    ))
}

/// The names and iceoryx2 type details of run `run_id`'s four services, in the order of
/// [`Stream::ALL`], for [`Recording::create`] (each service opened, or created, with the
/// contract's settings and checked).
///
/// # Errors
/// A [`RecordingError`] naming the service.
pub fn services(node: &Node, run_id: &str) -> Result<[Named; 4], RecordingError> {
    let (s, c, p, d) = open_all(node, run_id)?;
    Ok([s.1, c.1, p.1, d.1])
}

/// A recorder's subscriber on `svc`, with the deepest queue.
fn subscriber<T: core::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    svc: &crate::endpoint::Service<T>,
) -> Result<iceoryx2::port::subscriber::Subscriber<ipc::Transport, T, ()>, RecordingError> {
    svc.subscriber_builder()
        .buffer_size(crate::endpoint::RECORDER_QUEUE)
        .create()
        .map_err(RecordingError::Subscribe)
}

/// What a recorder ([`record_run`]) wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecordSummary {
    /// Records per stream, in the order of [`Stream::ALL`].
    pub records: [u64; 4],
    /// States it never received (gaps in their sequence numbers: its queue overflowed),
    /// so the recording is incomplete; 0 for a complete one.
    pub states_missed: u64,
    /// Lockstep: answers it never received (gaps in the answered sequence numbers, which
    /// follow the states one by one); 0 for a complete recording and in realtime (where the
    /// controller skips states, so a gap says nothing).
    pub commands_missed: u64,
}

/// The recorder's poll interval: its queue of [`crate::endpoint::RECORDER_QUEUE`] per
/// service holds several milliseconds of a lockstep run.
pub const RECORDER_POLL: Duration = Duration::from_micros(50);

/// Records run `run_id` into the new directory `dir` as a subscriber of its own (node
/// `recorder-<run_id>`, apart from the plant and the controller): calls `ready` once it is
/// subscribed to all four services, then records every message it receives, polling every
/// [`RECORDER_POLL`], until a termination request (SIGINT, SIGTERM, SIGHUP) or until the run's
/// plant and controller have both left after the run started. Used by `controller --record`,
/// which runs it in a child process so that nothing of it is on the controller's path.
///
/// # Errors
/// A [`RecordingError`] naming the directory, file or service.
pub fn record_run(
    run_id: &str,
    dir: &Path,
    ready: impl FnOnce(),
) -> Result<RecordSummary, RecordingError> {
    check_new_dir(dir)?;
    let cfg = endpoint::config(run_id)?;
    let node = endpoint::node(&format!("recorder-{run_id}"), &cfg)?;
    let (s, c, p, d) = open_all(&node, run_id)?;
    let mut recording = Recording::create(dir, [s.1, c.1, p.1, d.1])?;
    let states = subscriber(&s.0)?;
    let commands = subscriber(&c.0)?;
    let plant_desc = subscriber(&p.0)?;
    let controller_desc = subscriber(&d.0)?;
    ready();
    let recv = RecordingError::Receive;
    let mut last_seq: Option<u64> = None;
    let mut missed = 0;
    let mut last_answer: Option<u64> = None;
    let mut answers_missed = 0;
    let mut lockstep = false;
    let mut started = false;
    let mut next_check = Instant::now();
    loop {
        let terminated = endpoint::wait(&node, RECORDER_POLL).is_err();
        while let Some(d) = plant_desc.receive().map_err(recv)? {
            recording.description(&d)?;
        }
        while let Some(d) = controller_desc.receive().map_err(recv)? {
            recording.description(&d)?;
            started = true;
            lockstep = d.mode == ipc::Mode::Lockstep.code();
        }
        while let Some(s) = states.receive().map_err(recv)? {
            let seq = s.header.seq;
            if let Some(l) = last_seq
                && seq > l + 1
            {
                missed += seq - l - 1;
            }
            last_seq = Some(last_seq.map_or(seq, |l| l.max(seq)));
            recording.state(&s)?;
        }
        while let Some(c) = commands.receive().map_err(recv)? {
            recording.command(&c)?;
            if lockstep && c.kind != ipc::CommandKind::Hold as u32 {
                let seq = c.header.seq;
                if let Some(l) = last_answer
                    && seq > l + 1
                {
                    answers_missed += seq - l - 1;
                }
                last_answer = Some(last_answer.map_or(seq, |l| l.max(seq)));
            }
        }
        if terminated {
            break;
        }
        if started && Instant::now() > next_check {
            next_check = Instant::now() + Duration::from_millis(50);
            let gone = |role: &str| {
                endpoint::peer(&cfg, &format!("{role}-{run_id}")) != Ok(endpoint::Peer::Alive)
            };
            if gone("plant") && gone("controller") {
                break;
            }
        }
    }
    Ok(RecordSummary {
        records: recording.records(),
        states_missed: missed,
        commands_missed: answers_missed,
    })
}
