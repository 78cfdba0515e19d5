//! The ZonoReach controller around the real-time algorithm of `zonoreach_core`: the one closed
//! loop ([`closed_loop`]), the policies it runs ([`harness`]: ZonoReach and the [`baseline`]s),
//! plans off the control path ([`planner`]), the controller process's iceoryx2 port ([`node`])
//! and allocator ([`alloc`]), the typed reports ([`report`]), replays of recorded runs ([`replay`]), the in-process experiments
//! ([`experiment`]) and sweeps of many of them in parallel ([`sweep`]), plots, the `.npy` writer
//! and the latency tool.

pub mod alloc;
pub mod baseline;
pub mod closed_loop;
pub mod experiment;
pub mod harness;
pub mod latency;
pub mod node;
pub mod npy;
pub mod planner;
pub mod plot;
pub mod replay;
pub mod report;
pub mod sweep;

#[cfg(test)]
pub(crate) mod testutil;
