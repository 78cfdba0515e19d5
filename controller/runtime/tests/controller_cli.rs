//! The `controller` binary refuses bad input with a message naming the cause, before it touches
//! shared memory. (This test target also makes `cargo test --workspace` build the binary, which
//! the two-process tests of the `tests` crate start.)

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use std::process::Command;

fn controller(args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_controller"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn bad_input_is_refused_with_the_cause() {
    let report = std::env::temp_dir().join(format!("controller-cli-{}.json", std::process::id()));
    let report = report.to_str().unwrap();
    let (code, err) = controller(&["cartpole", "--run-id", "x", "--report", report]);
    assert!(
        code == Some(2) && err.contains("unknown scenario 'cartpole'"),
        "{err}"
    );
    let (code, err) = controller(&["pendulum"]);
    assert!(
        code == Some(2) && err.contains("usage: controller"),
        "{err}"
    );
    let (code, err) = controller(&["pendulum", "--run-id", "a/b", "--report", report]);
    assert!(code == Some(2) && err.contains("run id 'a/b'"), "{err}");
    let (code, err) = controller(&["pendulum", "--bogus"]);
    assert!(
        code == Some(2) && err.contains("unknown option --bogus") && err.contains("--help"),
        "{err}"
    );
    for help in ["--help", "-h"] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_controller"))
            .arg(help)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{help}");
        assert!(
            text.contains("usage: controller") && text.contains("example"),
            "{text}"
        );
    }
    assert!(
        !std::path::Path::new(report).exists(),
        "no report for refused input"
    );
}
