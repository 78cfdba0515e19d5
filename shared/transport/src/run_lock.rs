//! A run id taken exclusively: the launcher holds `zonoreach-run-<id>.lock` (in the system's
//! temporary directory) under an exclusive `flock` for the whole run, so a second launcher with
//! the same run id, started even at the same instant, is refused by name before it starts a
//! child. The kernel drops the lock when its holder exits, however it exits.

use std::fs::File;
use std::io::{Read, Seek, Write};
use std::os::unix::fs::MetadataExt;
use std::os::unix::io::AsRawFd;
use std::path::PathBuf;

/// Why a run id could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum RunLockError {
    /// Another process holds the run id.
    #[error(
        "run id '{run_id}' is in use: another zonoreach run of that id is under way{holder}; \
         choose another --run-id or wait for it to end"
    )]
    InUse {
        /// The run id.
        run_id: String,
        /// ` (pid N)` when the holder wrote its pid, else empty.
        holder: String,
    },
    /// The lock file could not be made or locked.
    #[error("cannot take run id '{run_id}' ({path}): {source}")]
    Io {
        /// The run id.
        run_id: String,
        /// The lock file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// An exclusively held run id; released (and its file removed) on drop.
#[derive(Debug)]
pub struct RunLock {
    file: File,
    path: PathBuf,
}

/// The lock file of `run_id`.
#[must_use]
pub fn lock_path(run_id: &str) -> PathBuf {
    std::env::temp_dir().join(format!("zonoreach-run-{run_id}.lock"))
}

/// `flock(LOCK_EX | LOCK_NB)`: whether the lock was taken (`false`: someone holds it).
fn try_flock(file: &File) -> std::io::Result<bool> {
    // SAFETY: flock on a file descriptor this process owns has no memory preconditions.
    let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r == 0 {
        return Ok(true);
    }
    let e = std::io::Error::last_os_error();
    if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
        Ok(false)
    } else {
        Err(e)
    }
}

impl RunLock {
    /// Takes `run_id` for this process, or says who has it.
    ///
    /// # Errors
    /// [`RunLockError::InUse`] when another process holds it, [`RunLockError::Io`] when the
    /// lock file cannot be made.
    pub fn take(run_id: &str) -> Result<Self, RunLockError> {
        let path = lock_path(run_id);
        let io = |source| RunLockError::Io {
            run_id: run_id.to_string(),
            path: path.display().to_string(),
            source,
        };
        // A holder removes the file as it releases it: a lock taken on a file that is no longer
        // at the path is the released one; open the path again.
        for _ in 0..16 {
            let mut file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(io)?;
            if !try_flock(&file).map_err(io)? {
                let mut pid = String::new();
                let _ = file.read_to_string(&mut pid);
                let pid = pid.trim();
                return Err(RunLockError::InUse {
                    run_id: run_id.to_string(),
                    holder: if pid.is_empty() {
                        String::new()
                    } else {
                        format!(" (pid {pid})")
                    },
                });
            }
            let held = file.metadata().map_err(io)?;
            match std::fs::metadata(&path) {
                Ok(now) if now.ino() == held.ino() && now.dev() == held.dev() => {
                    file.set_len(0).map_err(io)?;
                    file.rewind().map_err(io)?;
                    write!(file, "{}", std::process::id()).map_err(io)?;
                    return Ok(Self { file, path });
                }
                _ => {}
            }
        }
        Err(io(std::io::Error::other(
            "the lock file kept being replaced",
        )))
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // Removed while still locked, so whoever opens the path next makes a new file.
        let _ = std::fs::remove_file(&self.path);
        let _ = self.file.set_len(0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_id_is_taken_once_and_free_again_after_release() {
        let id = format!("lock-test-{}", std::process::id());
        let held = RunLock::take(&id).unwrap();
        let e = RunLock::take(&id).unwrap_err().to_string();
        assert!(
            e.contains("is in use") && e.contains(&format!("pid {}", std::process::id())),
            "{e}"
        );
        drop(held);
        assert!(!lock_path(&id).exists());
        let again = RunLock::take(&id).unwrap();
        drop(again);
    }
}
