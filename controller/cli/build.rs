//! Puts the commit the build was made at (`git rev-parse HEAD`) into `ZONOREACH_GIT_COMMIT`
//! (summary.json's `git_commit`); nothing outside a git checkout. Changes in the work tree are
//! not marked: the script reruns when HEAD moves, not on every edit.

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
        println!("cargo:rerun-if-changed={}", dir.join("refs").display());
        println!(
            "cargo:rerun-if-changed={}",
            dir.join("packed-refs").display()
        );
    }
    if let Some(commit) = git(&["-C", root, "rev-parse", "HEAD"]) {
        println!("cargo:rustc-env=ZONOREACH_GIT_COMMIT={commit}");
    }
}
