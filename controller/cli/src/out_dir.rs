//! Output directories: one command's result set per directory, never two runs mixed.
//!
//! A directory a command writes holds, besides the result files, a manifest
//! (`.zonoreach-result.json`: the command and the names of its files). The next command given
//! the same directory replaces that set as a whole: its own files go in, and every file of the
//! previous set that the new one lacks is removed. A directory holding anything else (files
//! not listed in a manifest) is refused before any work, unless `--force`, which clears it.

use clap::Args;
use serde::{Deserialize, Serialize};
use std::error::Error;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The manifest's name in a result directory.
pub const MANIFEST: &str = ".zonoreach-result.json";

/// The `--out` and `--force` arguments of every command that writes a result set.
#[derive(Debug, Clone, Args)]
pub struct OutArgs {
    /// Output directory (default out/<scenario>/<command>/). A directory holding the result of an
    /// earlier zonoreach command is replaced as a whole; one holding other files is refused.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Clear a non-empty output directory that holds files other than a zonoreach result.
    #[arg(long)]
    pub force: bool,
}

impl OutArgs {
    /// The directory: `--out`, else `out/<scenario>/<command>/`.
    pub fn dir(&self, scenario: &str, command: &str) -> PathBuf {
        self.out
            .clone()
            .unwrap_or_else(|| PathBuf::from("out").join(scenario).join(command))
    }

    /// Prepares the directory of `command` (see [`OutDir::prepare`]).
    ///
    /// # Errors
    /// As [`OutDir::prepare`].
    pub fn prepare(&self, scenario: &str, command: &'static str) -> Result<OutDir, Box<dyn Error>> {
        OutDir::prepare(&self.dir(scenario, command), self.force, command)
    }
}

/// The manifest of a result set.
#[derive(Debug, Serialize, Deserialize)]
struct Manifest {
    /// The command that wrote the set (`simulate`, `run`, `compare`, ...).
    command: String,
    /// The set's file names, relative to the directory.
    files: Vec<String>,
}

/// A prepared output directory: created, writable, and either empty or holding one earlier
/// result set (which [`OutDir::write_set`] replaces).
#[derive(Debug)]
pub struct OutDir {
    dir: PathBuf,
    command: &'static str,
    /// The earlier set: its command and files.
    previous: Option<Manifest>,
}

/// Names a command leaves in its directory only while it runs (temporaries, the reports of
/// `run`'s children) or that the directory's bookkeeping owns.
fn transient(name: &str) -> bool {
    name == MANIFEST
        || name == ".zonoreach-write-test"
        || name.starts_with(".controller-report-")
        || name.starts_with(".plant-report-")
        || (name.starts_with('.') && name.ends_with(".tmp"))
}

/// The names in `dir` (not recursive).
fn entries(dir: &Path) -> Result<Vec<String>, Box<dyn Error>> {
    let mut names = Vec::new();
    let list = std::fs::read_dir(dir)
        .map_err(|e| format!("cannot list output directory {}: {e}", dir.display()))?;
    for entry in list {
        let entry =
            entry.map_err(|e| format!("cannot list output directory {}: {e}", dir.display()))?;
        names.push(entry.file_name().to_string_lossy().into_owned());
    }
    names.sort();
    Ok(names)
}

/// Refuses to clear a directory that is the filesystem root, the home directory, or the
/// working directory or one of its ancestors.
fn check_clearable(dir: &Path) -> Result<(), Box<dyn Error>> {
    let canon = dir
        .canonicalize()
        .map_err(|e| format!("output directory {}: {e}", dir.display()))?;
    let cwd = std::env::current_dir()
        .ok()
        .and_then(|c| c.canonicalize().ok());
    let home = std::env::var_os("HOME").and_then(|h| PathBuf::from(h).canonicalize().ok());
    let protected = canon.parent().is_none()
        || home.as_deref() == Some(canon.as_path())
        || cwd.as_deref().is_some_and(|c| c.starts_with(&canon));
    if protected {
        return Err(format!(
            "--force will not clear {}: it is the root, the home or the working directory (or \
             holds it); give --out a directory of its own",
            dir.display()
        )
        .into());
    }
    Ok(())
}

/// Removes everything in `dir`.
fn clear(dir: &Path, names: &[String]) -> Result<(), Box<dyn Error>> {
    check_clearable(dir)?;
    for name in names {
        let p = dir.join(name);
        let removed = if p.is_dir() && !p.is_symlink() {
            std::fs::remove_dir_all(&p)
        } else {
            std::fs::remove_file(&p)
        };
        removed.map_err(|e| format!("--force: cannot remove {}: {e}", p.display()))?;
    }
    Ok(())
}

/// "a, b, c and 4 more".
fn some_of(names: &[String]) -> String {
    let shown: Vec<&str> = names.iter().take(3).map(String::as_str).collect();
    let mut s = shown.join(", ");
    if names.len() > shown.len() {
        s.push_str(&format!(" and {} more", names.len() - shown.len()));
    }
    s
}

impl OutDir {
    /// Creates `dir` if needed and checks it, before any work: it must be empty, hold only an
    /// earlier zonoreach result set (named by its manifest), or, with `force`, is cleared.
    ///
    /// # Errors
    /// `dir` is not a directory, cannot be created or written, holds other files (without
    /// `force`), or `force` would clear the root, home or working directory.
    pub fn prepare(
        dir: &Path,
        force: bool,
        command: &'static str,
    ) -> Result<OutDir, Box<dyn Error>> {
        if dir.exists() && !dir.is_dir() {
            return Err(format!(
                "output directory {} is a file; give --out a directory",
                dir.display()
            )
            .into());
        }
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create output directory {}: {e}", dir.display()))?;
        let names = entries(dir)?;
        let previous: Option<Manifest> = std::fs::read(dir.join(MANIFEST))
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok());
        let listed = |n: &String| previous.as_ref().is_some_and(|m| m.files.contains(n));
        let foreign: Vec<String> = names
            .iter()
            .filter(|n| !transient(n) && !listed(n))
            .cloned()
            .collect();
        let previous = if foreign.is_empty() {
            previous
        } else if force {
            clear(dir, &names)?;
            None
        } else {
            return Err(format!(
                "output directory {} holds files that are not a zonoreach result ({}); choose a \
                 new or empty --out, or add --force to clear it",
                dir.display(),
                some_of(&foreign)
            )
            .into());
        };
        let probe = dir.join(".zonoreach-write-test");
        std::fs::write(&probe, b"")
            .map_err(|e| format!("output directory {} is not writable: {e}", dir.display()))?;
        std::fs::remove_file(&probe)
            .map_err(|e| format!("output directory {}: {e}", dir.display()))?;
        Ok(OutDir {
            dir: dir.to_path_buf(),
            command,
            previous,
        })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// The directory, and whether an earlier result set in it was replaced, for a headline:
    /// `out/x/simulate` or `out/x/simulate (replacing the earlier simulate result)`.
    pub fn describe(&self) -> String {
        match &self.previous {
            Some(m) => format!(
                "{} (replacing the earlier {} result)",
                self.dir.display(),
                m.command
            ),
            None => self.dir.display().to_string(),
        }
    }

    /// Writes one result set: every file to a temporary name first (`.name.tmp`, synced), then
    /// each renamed into place; then the earlier set's files that this one lacks are removed and
    /// the manifest written. If a file cannot be written (a full disk), every temporary is
    /// removed, nothing of the new set is in place, and the error names the file.
    ///
    /// # Errors
    /// A file that cannot be written, put in place, or (of the earlier set) removed.
    pub fn write_set(&self, files: &[(&str, &[u8])]) -> Result<(), Box<dyn Error>> {
        let dir = &self.dir;
        let tmp = |name: &str| dir.join(format!(".{name}.tmp"));
        let remove_all = || {
            for (name, _) in files {
                let _ = std::fs::remove_file(tmp(name));
            }
        };
        for (name, bytes) in files {
            if let Err(e) = write_synced(&tmp(name), bytes) {
                remove_all();
                return Err(format!(
                    "cannot write {}: {e}; no file of this result was written (the directory \
                     keeps its previous files, if any)",
                    dir.join(name).display()
                )
                .into());
            }
        }
        for (name, _) in files {
            if let Err(e) = std::fs::rename(tmp(name), dir.join(name)) {
                remove_all();
                return Err(format!(
                    "cannot put {} in place: {e}; the directory's result files are incomplete",
                    dir.join(name).display()
                )
                .into());
            }
        }
        self.finish_set(files)
    }

    /// Removes the earlier set's files that the new one lacks, then writes the manifest.
    fn finish_set(&self, files: &[(&str, &[u8])]) -> Result<(), Box<dyn Error>> {
        let names: Vec<String> = files.iter().map(|(n, _)| (*n).to_string()).collect();
        if let Some(m) = &self.previous {
            for old in m.files.iter().filter(|f| !names.contains(f)) {
                let p = self.dir.join(old);
                match std::fs::remove_file(&p) {
                    Ok(()) => {}
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) => {
                        return Err(format!(
                            "cannot remove {} of the earlier result: {e}",
                            p.display()
                        )
                        .into());
                    }
                }
            }
        }
        let manifest = Manifest {
            command: self.command.to_string(),
            files: names,
        };
        let text = serde_json::to_string_pretty(&manifest)?;
        let tmp = self.dir.join(format!("{MANIFEST}.tmp"));
        write_synced(&tmp, text.as_bytes())
            .and_then(|()| std::fs::rename(&tmp, self.dir.join(MANIFEST)))
            .map_err(|e| format!("cannot write {}: {e}", self.dir.join(MANIFEST).display()))?;
        Ok(())
    }
}

/// Writes `bytes` to `path` and syncs it.
fn write_synced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = std::fs::File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("zonoreach-outdir-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_second_result_replaces_the_first_as_a_whole() {
        let d = scratch("replace");
        let first = OutDir::prepare(&d, false, "simulate").unwrap();
        first
            .write_set(&[("summary.json", b"1"), ("plot.png", b"png")])
            .unwrap();
        let second = OutDir::prepare(&d, false, "run").unwrap();
        assert!(
            second
                .describe()
                .contains("replacing the earlier simulate result")
        );
        second.write_set(&[("summary.json", b"2")]).unwrap();
        assert_eq!(std::fs::read(d.join("summary.json")).unwrap(), b"2");
        assert!(
            !d.join("plot.png").exists(),
            "the earlier set's plot.png stays"
        );
        let names = entries(&d).unwrap();
        assert_eq!(
            names,
            vec![MANIFEST.to_string(), "summary.json".to_string()]
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_directory_with_other_files_is_refused_unless_forced() {
        let d = scratch("foreign");
        std::fs::create_dir_all(d.join("sub")).unwrap();
        std::fs::write(d.join("notes.txt"), b"mine").unwrap();
        let e = OutDir::prepare(&d, false, "simulate")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("notes.txt") && e.contains("sub") && e.contains("--force"),
            "{e}"
        );
        assert!(d.join("notes.txt").exists());
        let out = OutDir::prepare(&d, true, "simulate").unwrap();
        assert!(entries(&d).unwrap().is_empty());
        out.write_set(&[("summary.json", b"1")]).unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn force_never_clears_the_working_directory_or_a_file_path() {
        let cwd = std::env::current_dir().unwrap();
        assert!(check_clearable(&cwd).is_err());
        let d = scratch("file");
        std::fs::write(&d, b"x").unwrap();
        let e = OutDir::prepare(&d, true, "simulate")
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a file"), "{e}");
        std::fs::remove_file(&d).unwrap();
    }
}
