//! Puts the build's git commit into `ZONOREACH_GIT_COMMIT` (summary.json's `git_commit`), with
//! `-dirty` when the work tree has changes; nothing outside a git checkout.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    if let Some(dir) = git(&["-C", root, "rev-parse", "--git-dir"]) {
        let dir = std::path::Path::new(root).join(dir);
        println!("cargo:rerun-if-changed={}", dir.join("HEAD").display());
        println!("cargo:rerun-if-changed={}", dir.join("index").display());
        println!("cargo:rerun-if-changed={}", dir.join("refs").display());
    }
    if let Some(commit) = git(&["-C", root, "rev-parse", "HEAD"]) {
        let dirty = git(&["-C", root, "status", "--porcelain", "--untracked-files=no"])
            .is_some_and(|s| !s.is_empty());
        let suffix = if dirty { "-dirty" } else { "" };
        println!("cargo:rustc-env=ZONOREACH_GIT_COMMIT={commit}{suffix}");
    }
}
