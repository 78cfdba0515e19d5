//! Scenario configuration: the paper's experiments (Table 1) as presets, loadable from TOML,
//! overridable key by key, validated once before a run.
//!
//! A scenario file has the fields of [`ScenarioConfig`] (unknown keys are rejected); any field
//! may be omitted, and then the preset of the scenario named on the command line supplies it (a
//! file whose `system` names another scenario is refused).
//! Overrides use dotted paths: `zonoreach.k=60`, `x0=[0.4,0.2]`, `zonoreach.chattering.mode="low-pass"`.

// The parts: the registry of the systems (`registry.rs`), the configuration's types
// (`config.rs`), the presets (`presets.rs`), loading, merging and overrides (`load.rs`), the
// validation and its limits (`validate.rs`).

mod config;
mod file;
mod load;
mod moved;
mod presets;
mod reference;
mod registry;
mod systems;
mod validate;

pub use config::{ConfigError, ModelConfig, ScenarioConfig, TargetPathConfig, TargetPathKind};
pub use file::{LoadError, MAX_SCENARIO_FILE_BYTES, ScenarioFileError, read_scenario_file};
pub use moved::{MOVED, moved_to};
pub use presets::SCENARIOS;
pub use reference::settings_reference;
pub use registry::{FromModel, Model};
pub use systems::{Parameter, PresetSpec, SYSTEMS, SystemKind, SystemSpec};
pub use validate::{
    MAX_DT, MAX_FRT_STEPS, MAX_PARAMETER, MAX_RATE_DT, MAX_RATE_HORIZON, MAX_RUN_STEPS,
    MAX_STATE_ABS, TimeoutTooShort,
};

pub use crate::uncertainty::PlantConfig;

#[cfg(test)]
mod tests;
