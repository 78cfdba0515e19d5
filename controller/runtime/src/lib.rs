//! The ZonoReach controller runtime around the real-time algorithm of `zonoreach_core`: the one
//! closed loop ([`closed_loop`]), the policies it runs ([`harness`]: ZonoReach and the
//! baselines of `zonoreach_baselines`), plans off the control path ([`planner`]), the
//! controller process's iceoryx2 port ([`node`]) and allocator ([`alloc`]), the typed reports
//! ([`report`]) and the trajectory they keep ([`trajectory`]).
//!
//! The `controller` binary is this crate's: it links neither the plant simulator, nor a
//! plotter, nor the lab's parallel sweeps (ARCHITECTURE.md, "Crates").

pub mod alloc;
pub mod closed_loop;
pub mod harness;
pub mod node;
pub mod planner;
pub mod report;
#[cfg(feature = "schema")]
pub mod summary_schema;
pub mod trajectory;
