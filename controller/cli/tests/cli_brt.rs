//! `zonoreach brt` end to end: JSON summary, .npy dump, and typed errors with a non-zero exit.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use std::process::Command;

fn zonoreach() -> Command {
    Command::new(env!("CARGO_BIN_EXE_zonoreach"))
}

fn unique_path(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("zonoreach-cli-{}-{name}", std::process::id()))
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn json_summary_queries_and_npy_dump() {
    let dump = unique_path("v.npy");
    let out = zonoreach()
        .args([
            "brt",
            "--system",
            "double-integrator",
            "--at",
            "0,0",
            "--target",
            "0,0",
        ])
        .args([
            "--radius",
            "0.1",
            "--lo=-1,-1",
            "--hi",
            "1,1",
            "--nodes",
            "51",
        ])
        .args([
            "--horizon",
            "0.5",
            "--scheme",
            "weno5",
            "--integrator",
            "rk3",
            "--cfl",
            "0.75",
        ])
        .args([
            "--query", "0.5,0.25", "--query", "0.1,-0.1", "--query", "3,0", "--json",
        ])
        .arg("--dump")
        .arg(&dump)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["nodes"], serde_json::json!([51, 51]));
    assert_eq!(v["steps"], 34);
    assert!(v["solve_ms"].as_f64().unwrap() > 0.0);
    let q = v["queries"].as_array().unwrap();
    assert_eq!(q.len(), 3);
    assert_eq!(q[0]["in_tube"], false);
    assert_eq!(q[1]["in_tube"], true);
    assert!(
        q[2]["error"]
            .as_str()
            .unwrap()
            .contains("outside the grid box")
    );
    let u = q[0]["u"].as_f64().unwrap();
    assert!(u == 1.0 || u == -1.0);
    // The .npy file: 128-byte header for this shape, then 51 * 51 float64.
    let bytes = std::fs::read(&dump).unwrap();
    std::fs::remove_file(&dump).unwrap();
    assert_eq!(&bytes[..6], b"\x93NUMPY");
    let hl = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert!(
        std::str::from_utf8(&bytes[10..10 + hl])
            .unwrap()
            .contains("(51, 51)")
    );
    assert_eq!(bytes.len(), 10 + hl + 51 * 51 * 8);
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn three_dimensional_explicit_model() {
    let out = zonoreach()
        .args([
            "brt",
            "--a",
            "0,0,-0.5;0,0,0.866;0,0,0",
            "--b",
            "0,0,1",
            "--u-min=-1",
            "--u-max",
            "1",
        ])
        .args([
            "--target",
            "0,0,0",
            "--radius",
            "0.1",
            "--lo=-0.5,-0.5,-0.5",
            "--hi",
            "0.5,0.5,0.5",
        ])
        .args([
            "--nodes",
            "21",
            "--horizon",
            "0.2",
            "--query",
            "0.05,0,0",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["nodes"], serde_json::json!([21, 21, 21]));
    assert!(v["queries"][0]["value"].as_f64().unwrap() < 0.0);
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn bad_input_fails_with_a_message_and_nonzero_exit() {
    let base = [
        "brt",
        "--system",
        "double-integrator",
        "--at",
        "0,0",
        "--target",
        "0,0",
    ];
    let cases: [(Vec<&str>, &str); 7] = [
        (grid_args("0", "--lo=-1,-1", "1,1", "51", "0.5"), "radius"),
        (
            grid_args("0.1", "--lo=-1,-1", "1,1", "300", "0.5"),
            "at most 68921 nodes",
        ),
        (grid_args("0.1", "--lo=1,-1", "1,1", "51", "0.5"), "axis 0"),
        (grid_args("0.1", "--lo=-1,-1", "1,1", "51", "-1"), "horizon"),
        (
            [
                grid_args("0.1", "--lo=-1,-1", "1,1", "51", "0.5"),
                vec!["--cfl", "2"],
            ]
            .concat(),
            "CFL",
        ),
        (grid_args("0.1", "--lo=-1,-1,0", "1,1", "51", "0.5"), "--lo"),
        (
            grid_args("0.1", "--lo=-1,-1", "1,x", "51", "0.5"),
            "not a number",
        ),
    ];
    for (extra, needle) in cases {
        let out = zonoreach().args(base).args(&extra).output().unwrap();
        assert!(!out.status.success(), "{extra:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(needle),
            "{extra:?}: '{err}' should mention '{needle}'"
        );
    }
    let out = zonoreach()
        .args(base)
        .args(grid_args("0.1", "--lo=-1,-1", "1,1", "51", "0.5"))
        .args(["--dump", "/nonexistent-dir/v.npy"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot write --dump"));
}

/// The grid arguments of a `brt` run: `--radius`, the `--lo=` token as given, `--hi`,
/// `--nodes` and `--horizon`, in that order.
fn grid_args(
    radius: &'static str,
    lo: &'static str,
    hi: &'static str,
    nodes: &'static str,
    horizon: &'static str,
) -> Vec<&'static str> {
    vec![
        "--radius",
        radius,
        lo,
        "--hi",
        hi,
        "--nodes",
        nodes,
        "--horizon",
        horizon,
    ]
}
