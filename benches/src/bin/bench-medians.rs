//! Prints the median of every criterion benchmark found under `target/criterion` (or the
//! directory given as the first argument), one line per benchmark, sorted by name:
//!
//! ```text
//! cargo run -p zonoreach-benches --bin bench-medians
//! ```
//!
//! Criterion's console line shows a confidence interval of the mean; the median is in each
//! benchmark's `new/estimates.json`, which is what this reads.

use std::path::{Path, PathBuf};

fn collect(dir: &Path, out: &mut Vec<(String, f64)>, root: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if !path.is_dir() {
            continue;
        }
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if name == "new" {
            let median = std::fs::read_to_string(path.join("estimates.json"))
                .ok()
                .and_then(|text| serde_json::from_str::<serde_json::Value>(&text).ok())
                .and_then(|v| v["median"]["point_estimate"].as_f64());
            if let Some(m) = median {
                let id = dir
                    .strip_prefix(root)
                    .unwrap_or(dir)
                    .to_string_lossy()
                    .into_owned();
                out.push((id, m));
            }
        } else if name != "report" && name != "base" {
            collect(&path, out, root);
        }
    }
}

fn human(ns: f64) -> String {
    if ns >= 1e6 {
        format!("{:.3} ms", ns / 1e6)
    } else if ns >= 1e3 {
        format!("{:.2} µs", ns / 1e3)
    } else {
        format!("{ns:.1} ns")
    }
}

fn main() {
    let root = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            // The workspace target directory, from this crate's manifest directory.
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/criterion")
        });
    let mut rows = Vec::new();
    collect(&root, &mut rows, &root);
    if rows.is_empty() {
        eprintln!(
            "no criterion results under {}; run `cargo bench -p zonoreach-benches` first",
            root.display()
        );
        std::process::exit(1);
    }
    rows.sort_by(|a, b| a.0.cmp(&b.0));
    for (name, ns) in rows {
        println!("{name:<60} median {}", human(ns));
    }
}
