//! The contract both ZonoReach processes compile against, and what a plant writer needs: the
//! IPC messages, their checks and the per-run service names ([`ipc`]), the run-description
//! handshake ([`handshake`]), recordings in iceoryx2's record format and their reader
//! ([`record`]), the scenario files and the registry of systems ([`scenario`]), the plant's
//! report ([`report`]), the plant's uncertainty settings ([`uncertainty`]) and the nearest-rank
//! percentiles both sides report ([`stats`]). The iceoryx2 endpoint, the recorder and the
//! real-time process options are the transport crate's (`zonoreach_transport`); the models and
//! the linear algebra are the core crate's (`zonoreach_core`).
//!
//! # Loading a scenario
//! [`scenario::ScenarioConfig::load`] takes a preset by name, then a scenario file's text
//! (TOML, every key optional), then `--set KEY=VALUE` overrides, and validates the result; both
//! processes of a run load the same one:
//!
//! ```
//! use zonoreach_contract::scenario::{ScenarioConfig, SystemKind};
//!
//! let cfg = ScenarioConfig::load("double-integrator", None, &[])?;
//! assert_eq!(cfg.system, SystemKind::DoubleIntegrator);
//! assert_eq!((cfg.x0.as_slice(), cfg.dt, cfg.target_radius), (&[0.5, 0.25][..], 0.01, 0.1));
//! // A file's keys over the preset, then the overrides over both.
//! let file = "dt = 0.02\n[model]\nu_max = 2.0\n";
//! let set = ["x0=[0.4, 0.0]".to_string()];
//! let cfg = ScenarioConfig::load("double-integrator", Some(file), &set)?;
//! assert_eq!((cfg.dt, cfg.model.u_max, cfg.x0.as_slice()), (0.02, 2.0, &[0.4, 0.0][..]));
//! // Unknown scenarios and keys are errors, as are values out of range.
//! assert!(ScenarioConfig::load("no-such-system", None, &[]).is_err());
//! assert!(ScenarioConfig::load("double-integrator", Some("dtt = 0.02"), &[]).is_err());
//! assert!(ScenarioConfig::load("double-integrator", None, &["dt=-1".to_string()]).is_err());
//! # Ok::<(), zonoreach_contract::scenario::ConfigError>(())
//! ```

pub mod handshake;
pub mod ipc;
pub mod record;
pub mod report;
pub mod scenario;
pub mod stats;
pub mod uncertainty;
