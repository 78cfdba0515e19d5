//! The names of a run's services and the prefix of its iceoryx2 files.

/// A run id that cannot name a run's services: give 1-64 characters of ASCII letters, digits,
/// '-' and '_'.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("run id '{run_id}' must be 1-64 characters of A-Z a-z 0-9 - _")]
pub struct InvalidRunId {
    /// The run id given.
    pub run_id: String,
}

/// The service names of a run: (state, command).
///
/// ```
/// use zonoreach_contract::ipc::{description_service_names, prefix, service_names};
///
/// let (state, command) = service_names("demo-1")?;
/// assert_eq!((state.as_str(), command.as_str()), ("zonoreach/demo-1/state", "zonoreach/demo-1/command"));
/// let (plant, controller) = description_service_names("demo-1")?;
/// assert_eq!(plant, "zonoreach/demo-1/plant-description");
/// assert_eq!(controller, "zonoreach/demo-1/controller-description");
/// // The run's iceoryx2 files all start with its prefix.
/// assert_eq!(prefix("demo-1"), "zr_demo-1_");
/// assert!(service_names("a/b").is_err() && service_names("").is_err());
/// # Ok::<(), zonoreach_contract::ipc::InvalidRunId>(())
/// ```
///
/// # Errors
/// [`InvalidRunId`] if the run id is empty or has characters other than ASCII letters, digits,
/// '-' and '_' (or is longer than 64).
pub fn service_names(run_id: &str) -> Result<(String, String), InvalidRunId> {
    if run_id.is_empty()
        || run_id.len() > 64
        || !run_id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(InvalidRunId {
            run_id: run_id.to_string(),
        });
    }
    Ok((
        format!("zonoreach/{run_id}/state"),
        format!("zonoreach/{run_id}/command"),
    ))
}

/// The handshake's service names of a run: (plant's description, controller's description).
///
/// # Errors
/// As [`service_names`].
pub fn description_service_names(run_id: &str) -> Result<(String, String), InvalidRunId> {
    service_names(run_id)?;
    Ok((
        format!("zonoreach/{run_id}/plant-description"),
        format!("zonoreach/{run_id}/controller-description"),
    ))
}

/// The iceoryx2 file prefix of run `run_id`: `zr_<run_id>_`.
#[must_use]
pub fn prefix(run_id: &str) -> String {
    format!("zr_{run_id}_")
}
