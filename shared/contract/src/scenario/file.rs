//! Reading a scenario file (`--config FILE`): a regular file of bounded size, so that
//! `--config /dev/zero` or a FIFO is refused at once rather than read until memory runs out or
//! waited on for ever.

use std::io::Read;
use std::path::{Path, PathBuf};

/// The largest scenario file read (a complete scenario is about 3 KiB).
pub const MAX_SCENARIO_FILE_BYTES: u64 = 1 << 20;

/// Why a scenario file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioFileError {
    /// Not a regular file (a directory, a device such as `/dev/zero`, a FIFO).
    #[error("--config {}: not a regular file; give a TOML file", path.display())]
    NotAFile {
        /// The path given.
        path: PathBuf,
    },
    /// Larger than [`MAX_SCENARIO_FILE_BYTES`].
    #[error(
        "--config {}: {bytes} bytes, more than a scenario file holds (at most {max}); is it the \
         right file?",
        path.display(),
        max = MAX_SCENARIO_FILE_BYTES
    )]
    TooLarge {
        /// The path given.
        path: PathBuf,
        /// Its size.
        bytes: u64,
    },
    /// It could not be read.
    #[error("cannot read --config {}: {source}", path.display())]
    Read {
        /// The path given.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
}

/// The text of the scenario file at `path`.
///
/// # Errors
/// A [`ScenarioFileError`] naming the file: not a regular file, too large, unreadable or not
/// UTF-8.
pub fn read_scenario_file(path: &Path) -> Result<String, ScenarioFileError> {
    let read = |source| ScenarioFileError::Read {
        path: path.to_path_buf(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(read)?;
    if !meta.is_file() {
        return Err(ScenarioFileError::NotAFile {
            path: path.to_path_buf(),
        });
    }
    if meta.len() > MAX_SCENARIO_FILE_BYTES {
        return Err(ScenarioFileError::TooLarge {
            path: path.to_path_buf(),
            bytes: meta.len(),
        });
    }
    let mut text = String::new();
    std::fs::File::open(path)
        .map_err(read)?
        .take(MAX_SCENARIO_FILE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(read)?;
    if text.len() as u64 > MAX_SCENARIO_FILE_BYTES {
        return Err(ScenarioFileError::TooLarge {
            path: path.to_path_buf(),
            bytes: text.len() as u64,
        });
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_directories_and_huge_files_are_refused_by_name() {
        for p in ["/dev/zero", "/tmp"] {
            let e = read_scenario_file(Path::new(p)).unwrap_err().to_string();
            assert!(e.contains(p) && e.contains("not a regular file"), "{e}");
        }
        let big = std::env::temp_dir().join(format!("zr-big-{}.toml", std::process::id()));
        std::fs::write(&big, vec![b'#'; (MAX_SCENARIO_FILE_BYTES + 1) as usize]).unwrap();
        let e = read_scenario_file(&big).unwrap_err().to_string();
        assert!(e.contains("more than a scenario file holds"), "{e}");
        std::fs::write(&big, b"dt = 0.02\n").unwrap();
        assert_eq!(read_scenario_file(&big).unwrap(), "dt = 0.02\n");
        std::fs::remove_file(&big).unwrap();
        let e = read_scenario_file(Path::new("/nonexistent/x.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("cannot read --config /nonexistent/x.toml"),
            "{e}"
        );
    }
}

/// Why a scenario could not be loaded from its name, a `--config` file and `--set` values
/// ([`ScenarioConfig::load_from`]).
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The `--config` file could not be read.
    #[error(transparent)]
    File(#[from] ScenarioFileError),
    /// The scenario, the file's contents or a `--set` value is refused.
    #[error(transparent)]
    Config(#[from] super::ConfigError),
}

impl super::ScenarioConfig {
    /// The scenario `scenario` with the scenario file `config` (read by
    /// [`read_scenario_file`]) merged over its preset, then the `set` overrides
    /// ([`ScenarioConfig::load`](super::ScenarioConfig::load)): what every command's
    /// `SCENARIO [--config FILE] [--set KEY=VALUE ...]` means.
    ///
    /// # Errors
    /// A [`LoadError`] naming the file or the setting.
    pub fn load_from(
        scenario: &str,
        config: Option<&Path>,
        set: &[String],
    ) -> Result<Self, LoadError> {
        let text = config.map(read_scenario_file).transpose()?;
        Ok(Self::load(scenario, text.as_deref(), set)?)
    }
}
