//! How the ZonoReach processes meet: the iceoryx2 endpoint of a run (its per-run domain, the
//! services of the contract, liveness and clean-up: [`endpoint`]), the recorder of a run in
//! iceoryx2's record format ([`recorder`]), the real-time options of a process (CPU pinning,
//! SCHED_FIFO, mlockall, signals, children tied to their launcher: [`rt`]), the command line both
//! rig processes share ([`rig_args`]), a run id held exclusively ([`run_lock`]) and timeouts
//! that count only the time a process was running ([`awake`]). The messages themselves are the
//! contract crate's (`zonoreach_contract`).

pub mod awake;
pub mod endpoint;
pub mod recorder;
pub mod rig_args;
pub mod rt;
pub mod run_lock;
