//! ZonoReach's lab, on top of the runtime: the paper's experiments in-process
//! ([`experiment`], with the plant in this process: [`in_process`]) and sweeps of many of them
//! in parallel ([`sweep`]), plots ([`plot`]) and the `.npy` writer ([`npy`]), replays of
//! recorded runs ([`replay`]), the baselines' weight sweep ([`tune`]) and the latency tool
//! ([`latency`]). The `zonoreach` command (`zonoreach-cli`) drives it.

pub mod experiment;
pub mod in_process;
pub mod latency;
pub mod npy;
pub mod plot;
pub mod replay;
pub mod sweep;
pub mod tune;
