//! The `plant-sim` binary refuses bad input with a message naming the cause, before it touches
//! shared memory. (This test target also makes `cargo test --workspace` build the binary, which
//! the two-process tests of the `tests` crate start.)

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use std::process::Command;

fn plant_sim(args: &[&str]) -> (bool, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_plant-sim"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn bad_input_is_refused_with_the_cause() {
    let (ok, err) = plant_sim(&["cartpole", "--run-id", "x"]);
    assert!(!ok && err.contains("unknown scenario"), "{err}");
    let (ok, err) = plant_sim(&["pendulum"]);
    assert!(!ok && err.contains("usage"), "{err}");
    let (ok, err) = plant_sim(&["pendulum", "--run-id", "a/b"]);
    assert!(!ok && err.contains("run id"), "{err}");
    let (ok, err) = plant_sim(&["pendulum", "--run-id", "x", "--timeout-ms", "soon"]);
    assert!(!ok && err.contains("--timeout-ms"), "{err}");
    let (ok, err) = plant_sim(&["pendulum", "--run-id", "x", "--bogus"]);
    assert!(!ok && err.contains("--bogus"), "{err}");
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn help_explains_every_option_with_an_example() {
    for help in ["--help", "-h"] {
        let o = Command::new(env!("CARGO_BIN_EXE_plant-sim"))
            .args(["pendulum", help])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{help}");
        for option in [
            "--run-id",
            "--mode",
            "--max-missed",
            "--safe-u",
            "--quiet",
            "example",
        ] {
            assert!(text.contains(option), "{option} missing from {text}");
        }
    }
    let (ok, err) = plant_sim(&["pendulum", "--run-id", "x", "--bogus"]);
    assert!(!ok && err.contains("unknown option --bogus"), "{err}");
}
