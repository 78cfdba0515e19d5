//! The contract both ZonoReach processes compile against, and what a plant writer needs: the
//! IPC messages, their checks and the per-run service names ([`ipc`]), the run-description
//! handshake ([`handshake`]), recordings in iceoryx2's record format and their reader
//! ([`record`]), the scenario files and the registry of systems ([`scenario`]), the plant's
//! report ([`report`]), the plant's uncertainty settings ([`uncertainty`]) and the nearest-rank
//! percentiles both sides report ([`stats`]). The iceoryx2 endpoint, the recorder and the
//! real-time process options are the transport crate's (`zonoreach_transport`); the models and
//! the linear algebra are the core crate's (`zonoreach_core`).

pub mod handshake;
pub mod ipc;
pub mod record;
pub mod report;
pub mod scenario;
pub mod stats;
pub mod uncertainty;
