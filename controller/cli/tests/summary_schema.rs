//! summary.json's JSON Schema and reference page: generated from the types, checked in, and
//! checked against what `simulate` and `compare` write in every kind of outcome.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

mod common;

use serde_json::Value;
use std::collections::BTreeSet;
use zonoreach_runtime::summary_schema::{summary_reference, summary_schema, summary_schema_text};

const SCHEMA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../book/src/summary.schema.json"
);
const REFERENCE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../book/src/summary-reference.md"
);

#[test]
fn the_checked_in_schema_and_reference_are_the_types() {
    let schema = summary_schema_text();
    let reference = summary_reference(&summary_schema());
    if std::env::var_os("ZONOREACH_BLESS").is_some() {
        std::fs::write(SCHEMA, &schema).unwrap();
        std::fs::write(REFERENCE, &reference).unwrap();
    }
    let bless =
        "rewrite them with `ZONOREACH_BLESS=1 cargo test -p zonoreach-cli --test summary_schema`";
    assert!(
        std::fs::read_to_string(SCHEMA).unwrap_or_default() == schema,
        "book/src/summary.schema.json is not the summary's types: {bless}"
    );
    assert!(
        std::fs::read_to_string(REFERENCE).unwrap_or_default() == reference,
        "book/src/summary-reference.md is not the summary's types: {bless}"
    );
    // The page has every top-level key and the nested ones of a two-process run.
    for key in [
        "schema_version",
        "git_commit",
        "time_to_reach_s",
        "run.ipc.rtt_us",
        "run.latency_us.cycle",
        "## `Percentiles`",
    ] {
        assert!(
            reference.contains(&format!("| `{key}` |")) || reference.contains(key),
            "{key}"
        );
    }
}

/// Every key path of a JSON value (objects recursed, lists by their first element).
fn paths(v: &Value, prefix: &str, out: &mut BTreeSet<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = format!("{prefix}{k}");
                out.insert(p.clone());
                // `settings` is the scenario (its own reference); its keys vary by system.
                if k != "settings" {
                    paths(x, &format!("{p}."), out);
                }
            }
        }
        Value::Array(a) => {
            if let Some(first) = a.first() {
                paths(first, prefix, out);
            }
        }
        _ => {}
    }
}

fn top_keys(v: &Value) -> BTreeSet<String> {
    v.as_object().unwrap().keys().cloned().collect()
}

fn simulate(name: &str, scenario: &str, extra: &[&str]) -> Value {
    let dir = std::env::temp_dir().join(format!("zonoreach-schema-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut args = vec![
        "simulate",
        scenario,
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend(extra);
    let (ok, v, err) = common::zonoreach(&args);
    assert!(ok, "{name}: {err}");
    let file: Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(file, v, "--json prints the file");
    std::fs::remove_dir_all(&dir).unwrap();
    v
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn what_simulate_and_compare_write_is_the_schema_with_every_key_in_every_outcome() {
    let validator = jsonschema::validator_for(&summary_schema()).unwrap();
    let reached = simulate("reached", "double-integrator", &[]);
    let outcomes = [
        ("reached", reached.clone()),
        (
            "time limit",
            simulate("limit", "double-integrator", &["--set", "time_limit=0.3"]),
        ),
        (
            "noisy plant",
            simulate(
                "noisy",
                "double-integrator",
                &[
                    "--set",
                    "plant.noise.kind=\"gaussian\"",
                    "--set",
                    "plant.noise.level=[0.001,0.001]",
                    "--set",
                    "plant.seed=3",
                ],
            ),
        ),
        (
            "planner",
            simulate("planner", "double-integrator", &["--replan", "planner"]),
        ),
        (
            "baseline",
            simulate("baseline", "double-integrator", &["--policy", "mpc"]),
        ),
        ("dubins", simulate("dubins", "dubins", &[])),
    ];
    for (name, v) in &outcomes {
        let errors: Vec<String> = validator
            .iter_errors(v)
            .map(|e| format!("{} at {}", e, e.instance_path()))
            .collect();
        assert!(errors.is_empty(), "{name}: {errors:?}");
        assert_eq!(
            top_keys(v),
            top_keys(&reached),
            "{name}: the same keys as a reached run"
        );
        assert_eq!(v["schema_version"], 1);
        assert_eq!(v["zonoreach_version"], env!("CARGO_PKG_VERSION"));
        assert!(v["git_commit"].is_string() || v["git_commit"].is_null());
        assert!(v["run"].is_null(), "{name}: one process");
    }
    // A run that did not reach has the reached run's keys, null where they do not apply.
    let limit = &outcomes[1].1;
    assert_eq!(limit["status"], "time_limit");
    assert!(limit["time_to_reach_s"].is_null() && limit["excess_over_min_time_s"].is_null());
    let mut a = BTreeSet::new();
    paths(&reached, "", &mut a);
    let mut b = BTreeSet::new();
    paths(limit, "", &mut b);
    assert_eq!(a, b, "nested keys of a reached and a time-limited run");
    // compare.json: one summary per policy, each the schema.
    let dir = std::env::temp_dir().join(format!("zonoreach-schema-{}-compare", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (ok, doc, err) = common::zonoreach(&[
        "compare",
        "double-integrator",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    for run in doc["runs"].as_array().unwrap() {
        assert!(validator.is_valid(run), "{}", run["policy"]);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
