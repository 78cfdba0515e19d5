//! The contract both ZonoReach processes compile against: the IPC messages and the per-run
//! iceoryx2 domain ([`ipc`]), the run-description handshake ([`handshake`]), the scenario files and the registry of systems ([`scenario`]), the
//! plant's report ([`report`]), real-time process options ([`rt`]) and the nearest-rank
//! percentiles both sides report ([`stats`]). The models and the
//! linear algebra are the core crate's (`zonoreach_core`).

pub mod handshake;
pub mod ipc;
pub mod record;
pub mod report;
pub mod rt;
pub mod scenario;
pub mod stats;
pub mod uncertainty;
