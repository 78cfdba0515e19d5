//! `zonoreach simulate` end to end: the paper's four scenarios (acceptance figures of the
//! closed-loop issue), determinism, and bad input.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

mod common;

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("zonoreach-sim-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn simulate(scenario: &str, dir: &std::path::Path, extra: &[&str]) -> (bool, Value, String) {
    let mut args = vec![
        "simulate",
        scenario,
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend(extra);
    common::zonoreach(&args)
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn double_integrator_reaches_within_1_60_s_and_is_deterministic() {
    let (d1, d2) = (out_dir("di1"), out_dir("di2"));
    let (ok, a, err) = simulate("double-integrator", &d1, &[]);
    assert!(ok, "{err}");
    assert_eq!(a["status"], "reached");
    let t = a["time_to_reach_s"].as_f64().unwrap();
    assert!(t <= 1.60 + 1e-9, "time to reach {t} s");
    assert!(t >= 1.535, "cannot beat the time-optimal 1.5354 s: {t}");
    let (ok, b, err) = simulate("double-integrator", &d2, &["--format", "png"]);
    assert!(ok, "{err}");
    assert_eq!(
        a["trajectory_sha256"], b["trajectory_sha256"],
        "two runs must be bit-identical"
    );
    // --format png: the figure as PNG in place of the SVG (its drawing is checked in the plot
    // module's tests).
    let png = std::fs::read(d2.join("plot.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(!d1.join("plot.png").exists(), "no PNG without --format png");
    assert!(!d2.join("plot.svg").exists(), "the PNG in place of the SVG");
    // The files are complete and consistent with the summary.
    let csv = std::fs::read_to_string(d1.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,x0,x1,u,x_int0,x_int1,value,replan"
    );
    assert_eq!(lines.count() as u64, a["steps"].as_u64().unwrap() + 1);
    let svg = std::fs::read_to_string(d1.join("plot.svg")).unwrap();
    assert!(
        svg.starts_with("<svg")
            && svg.trim_end().ends_with("</svg>")
            && svg.contains("x1 = velocity (m/s)")
            && svg.contains("time t (s)")
    );
    let on_disk: Value =
        serde_json::from_str(&std::fs::read_to_string(d1.join("summary.json")).unwrap()).unwrap();
    assert_eq!(on_disk, a);
    for key in [
        "scenario",
        "policy",
        "reached",
        "steps",
        "replans",
        "switches",
        "control_effort",
        "replan_us",
        "settings",
    ] {
        assert!(!a[key].is_null(), "summary.json lacks {key}");
    }
    assert!(a["replan_us"]["p99"].as_f64().unwrap() >= a["replan_us"]["p50"].as_f64().unwrap());
    std::fs::remove_dir_all(&d1).unwrap();
    std::fs::remove_dir_all(&d2).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn pendulum_reaches_within_0_60_s_without_overshoot() {
    let d = out_dir("pend");
    let (ok, v, err) = simulate("pendulum", &d, &[]);
    assert!(ok, "{err}");
    assert_eq!(v["status"], "reached");
    assert_eq!(v["pendulum_model"], "centre-of-mass");
    let t = v["time_to_reach_s"].as_f64().unwrap();
    assert!((0.481..=0.60 + 1e-9).contains(&t), "time to reach {t}");
    let csv = std::fs::read_to_string(d.join("trajectory.csv")).unwrap();
    let min_theta = csv
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .next()
                .map(|_| l.split(',').nth(1).unwrap().parse::<f64>().unwrap())
                .unwrap()
        })
        .fold(f64::INFINITY, f64::min);
    assert!(
        min_theta >= -0.05,
        "overshoot of theta = 0 by {}",
        -min_theta
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn the_exit_status_says_whether_the_run_reached() {
    // 0 reached; 1 ended without reaching (the results written); 2 an error.
    let code = |extra: &[&str]| {
        let d = out_dir("exit");
        let o = Command::new(env!("CARGO_BIN_EXE_zonoreach"))
            .args([
                "simulate",
                "double-integrator",
                "--brt",
                "exact",
                // Algorithm 1's plan, which gives up moving away.
                "--set",
                "zonoreach.plan.preset=paper",
                "--json",
                "--out",
            ])
            .arg(&d)
            .args(extra)
            .output()
            .unwrap();
        let v: Value = serde_json::from_slice(&o.stdout).unwrap_or(Value::Null);
        let _ = std::fs::remove_dir_all(&d);
        (o.status.code(), v["status"].as_str().map(str::to_owned))
    };
    assert_eq!(code(&[]), (Some(0), Some("reached".into())));
    // Moving away from [-1, -1]: the progress watch gives up at 0.5 s (minimum 3.32 s).
    assert_eq!(
        code(&["--set", "x0=[-1,-1]"]),
        (Some(1), Some("gave_up".into()))
    );
    // The same with 1 s allowed: the closed-form minimum from where it gave up (3.5 s) is more
    // than the 0.5 s left, a proof.
    assert_eq!(
        code(&["--set", "x0=[-1,-1]", "--set", "time_limit=1"]),
        (Some(1), Some("unreachable".into()))
    );
    assert_eq!(
        code(&["--set", "x0=[0.5,0.25]", "--set", "time_limit=0.5"]),
        (Some(1), Some("time_limit".into()))
    );
    assert_eq!(code(&["--set", "zonoreach.k=0"]), (Some(2), None));
    // 3: a failure during the run. Every setting is in range, but together they ask the grid
    // solver for more CFL steps than its limit at the first replan.
    let d = out_dir("exit3");
    let failed = Command::new(env!("CARGO_BIN_EXE_zonoreach"))
        .args(["simulate", "double-integrator", "--json", "--out"])
        .arg(&d)
        .args([
            "--set=zonoreach.plan.preset=paper",
            "--set=dt=2",
            "--set=time_limit=20",
            "--set=zonoreach.k=128",
            "--set=zonoreach.n_c=1",
            "--set=zonoreach.brt.horizon_factor=10",
            "--set=zonoreach.brt.cfl=0.05",
            "--set=zonoreach.brt.intermediate_radius=4e5",
            "--set=target_radius=4e5",
            "--set=x0=[1e6,0]",
        ])
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&d);
    let err = String::from_utf8_lossy(&failed.stderr);
    assert_eq!(failed.status.code(), Some(3), "{err}");
    assert!(err.contains("CFL condition needs"), "{err}");
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_proven_unreachable_run_says_why() {
    let d = out_dir("proof");
    let (ok, v, err) = simulate(
        "double-integrator",
        &d,
        &[
            "--brt",
            "exact",
            "--set",
            "zonoreach.plan.preset=paper",
            "--set",
            "x0=[-1,-1]",
            "--set",
            "time_limit=1",
        ],
    );
    assert!(ok, "{err}");
    assert_eq!(v["status"], "unreachable");
    let m = v["message"].as_str().unwrap();
    assert!(
        m.contains("unreachable within the time limit")
            && m.contains("minimum time from the state at t = 0.50 s is 3.519 s")
            && m.contains("gave up"),
        "{m}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn pendulum_as_printed_gives_up_with_the_reason() {
    let d = out_dir("printed");
    let (ok, v, err) = simulate(
        "pendulum-as-printed",
        &d,
        &["--set", "zonoreach.plan.preset=paper"],
    );
    assert!(ok, "{err}");
    assert_eq!(v["status"], "gave_up");
    assert_eq!(v["reached"], false);
    assert_eq!(v["pendulum_model"], "as-printed");
    let m = v["message"].as_str().unwrap();
    assert!(
        m.contains("gravity torque") && m.contains("torque limit") && m.contains("moved away"),
        "{m}"
    );
    assert!(
        v["replans"].as_u64().unwrap() <= 20,
        "bounded number of replans"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn dubins_reaches_the_target() {
    let d = out_dir("dubins");
    let (ok, v, err) = simulate("dubins", &d, &[]);
    assert!(ok, "{err}");
    assert_eq!(v["status"], "reached");
    assert!(v["time_to_reach_s"].as_f64().unwrap() < 5.0);
    let csv = std::fs::read_to_string(d.join("trajectory.csv")).unwrap();
    assert!(csv.starts_with("t,x0,x1,x2,u,x_int0,x_int1,x_int2,value,replan\n"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn chattering_filters_are_settings() {
    let d = out_dir("chatter");
    // Eq. (21)'s commands, which the filters act on: Algorithm 1's plan.
    let paper = ["--set", "zonoreach.plan.preset=paper"];
    let (ok, off, _) = simulate("double-integrator", &d, &paper);
    assert!(ok);
    let (ok, hyst, err) = simulate(
        "double-integrator",
        &d,
        &[
            &paper[..],
            &["--set", "zonoreach.chattering.mode=hysteresis"],
        ]
        .concat(),
    );
    assert!(ok, "{err}");
    assert_eq!(hyst["status"], "reached");
    assert!(hyst["switches"].as_u64().unwrap() < off["switches"].as_u64().unwrap());
    let (ok, lp, err) = simulate(
        "double-integrator",
        &d,
        &[&paper[..], &["--set", "zonoreach.chattering.mode=low-pass"]].concat(),
    );
    assert!(ok, "{err}");
    assert_eq!(lp["status"], "reached");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn bad_input_fails_before_any_work_and_leaves_nothing() {
    let cases: [(&str, &[&str], &str); 6] = [
        ("cartpole", &[], "unknown scenario"),
        (
            "double-integrator",
            &["--set", "target_radius=-1"],
            "target_radius",
        ),
        (
            "double-integrator",
            &["--set", "zonoreach.k=1000"],
            "zonoreach.k",
        ),
        ("double-integrator", &["--set", "x0=[nan, 0.0]"], "x0"),
        ("dubins", &["--set", "zonoreach.bogus=1"], "bogus"),
        (
            "pendulum",
            &["--set", "zonoreach.brt.scheme=weno9"],
            "weno9",
        ),
    ];
    for (i, (scenario, extra, needle)) in cases.iter().enumerate() {
        let d = out_dir(&format!("bad{i}"));
        let (ok, _, err) = simulate(scenario, &d, extra);
        assert!(!ok, "{scenario} {extra:?} should fail");
        assert!(
            err.contains(needle),
            "{extra:?}: '{err}' should mention {needle}"
        );
        assert!(
            !d.join("summary.json").exists(),
            "nothing that looks like a result"
        );
    }
    // A config file with an unknown key, and an unwritable output directory.
    let f = std::env::temp_dir().join(format!("zonoreach-bad-{}.toml", std::process::id()));
    std::fs::write(&f, "[zonoreach]\nk = 20\ngrid = 5\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_zonoreach"))
        .args(["simulate", "double-integrator", "--config"])
        .arg(&f)
        .output()
        .unwrap();
    std::fs::remove_file(&f).unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("grid"));
    let out = Command::new(env!("CARGO_BIN_EXE_zonoreach"))
        .args([
            "simulate",
            "double-integrator",
            "--out",
            "/proc/zonoreach-cannot-write",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("output directory"));
}

/// The three result files of a directory (missing ones as empty).
fn result_files(dir: &std::path::Path) -> Vec<Vec<u8>> {
    ["trajectory.csv", "plot.svg", "summary.json"]
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap_or_default())
        .collect()
}

/// Names starting with a dot in `dir` (temporaries), but `keep`.
fn temporaries(dir: &std::path::Path, keep: &str) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') && n != keep && n != ".zonoreach-result.json")
        .collect()
}

/// After a complete result, a second run whose files cannot be written leaves the first
/// result as it was (no mix of old and new files), no temporary file, and names the file.
fn second_run_fails_cleanly(d: &std::path::Path, keep: &str) {
    let longer = [
        "--set",
        "target=[60.0,0.0]",
        "--set",
        "target_radius=0.0001",
    ];
    let before = result_files(d);
    let dir = d.to_path_buf();
    let o = Command::new(env!("CARGO_BIN_EXE_zonoreach"))
        .args([
            "simulate",
            "double-integrator",
            "--out",
            dir.to_str().unwrap(),
        ])
        .args(longer)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(
        o.status.code(),
        Some(3),
        "a failed write is a run-time failure: {err}"
    );
    assert!(
        err.contains("cannot write") && err.contains(&d.display().to_string()),
        "{err}"
    );
    assert!(err.contains("no file of this result was written"), "{err}");
    assert_eq!(
        result_files(d),
        before,
        "the previous result must be intact"
    );
    let stray = temporaries(d, keep);
    assert!(stray.is_empty(), "{stray:?}");
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_failed_write_keeps_the_previous_result_whole() {
    // Injected: a directory where plot.svg's temporary file must go.
    let d = out_dir("write-fail");
    let (ok, _, err) = simulate("double-integrator", &d, &[]);
    assert!(ok, "{err}");
    std::fs::create_dir(d.join(".plot.svg.tmp")).unwrap();
    second_run_fails_cleanly(&d, ".plot.svg.tmp");
    std::fs::remove_dir_all(&d).unwrap();

    // A real full disk: a 128 KiB tmpfs (the first result takes about 40 KiB, the second
    // would need about 170 KiB), where the machine lets the test mount one (root).
    let m = out_dir("full-disk");
    std::fs::create_dir_all(&m).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=128k", "tmpfs"])
        .arg(&m)
        .output()
        .is_ok_and(|o| o.status.success());
    if !mounted {
        println!(
            "no tmpfs mount here (not root?): the full-disk case is covered by the injected failure only"
        );
        std::fs::remove_dir_all(&m).unwrap();
        return;
    }
    let (ok, _, err) = simulate("double-integrator", &m, &[]);
    let result = std::panic::catch_unwind(|| {
        assert!(ok, "{err}");
        second_run_fails_cleanly(&m, "");
    });
    let unmounted = Command::new("umount").arg(&m).status();
    assert!(
        unmounted.is_ok_and(|s| s.success()),
        "umount {}",
        m.display()
    );
    std::fs::remove_dir_all(&m).unwrap();
    if let Err(p) = result {
        std::panic::resume_unwind(p);
    }
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn scenario_prints_a_file_that_simulate_reads_back() {
    let dir = out_dir("scenario");
    std::fs::create_dir_all(&dir).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_zonoreach"))
        .args(["scenario", "pendulum", "--set", "zonoreach.k=20"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("[zonoreach.identify]") && text.contains("k = 20"),
        "{text}"
    );
    let file = dir.join("pendulum.toml");
    std::fs::write(&file, &text).unwrap();
    let (_, from_file, err) = simulate(
        "pendulum",
        &dir.join("a"),
        &["--config", file.to_str().unwrap()],
    );
    let (_, from_set, _) = simulate("pendulum", &dir.join("b"), &["--set", "zonoreach.k=20"]);
    assert_eq!(
        from_file["trajectory_sha256"], from_set["trajectory_sha256"],
        "{err}"
    );
    let bad = Command::new(env!("CARGO_BIN_EXE_zonoreach"))
        .args(["scenario", "pendulum", "--set", "zonoreach.kk=20"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("did you mean zonoreach.k?"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `zonoreach` with `args`: (exit status, stdout, stderr).
fn zonoreach_status(args: &[&str]) -> (Option<i32>, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_zonoreach"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn an_output_directory_holds_one_result_and_nothing_else() {
    let d = out_dir("one-result");
    let dir = d.to_str().unwrap();
    let (code, _, err) = zonoreach_status(&[
        "simulate",
        "double-integrator",
        "--out",
        dir,
        "--format",
        "png",
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(d.join("plot.png").exists());
    // A second result replaces the first as a whole: no stale plot.png beside it.
    let (code, out, err) = zonoreach_status(&[
        "simulate",
        "double-integrator",
        "--out",
        dir,
        "--set",
        "x0=[-0.5,0.3]",
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        out.contains("replacing the earlier simulate result"),
        "{out}"
    );
    assert!(
        !d.join("plot.png").exists(),
        "the earlier result's plot.png stayed"
    );
    assert!(d.join("summary.json").exists() && d.join("plot.svg").exists());
    // A bad --size is a usage error naming the form.
    let (code, _, err) = zonoreach_status(&[
        "simulate",
        "double-integrator",
        "--out",
        dir,
        "--size",
        "12x",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("WIDTHxHEIGHT"), "{err}");
    // A file that is not a zonoreach result: refused (exit 2), the file kept.
    std::fs::write(d.join("notes.txt"), b"mine").unwrap();
    let (code, _, err) = zonoreach_status(&["simulate", "double-integrator", "--out", dir]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("notes.txt") && err.contains("--force"),
        "{err}"
    );
    assert!(d.join("notes.txt").exists());
    // --force clears it first.
    let (code, _, err) =
        zonoreach_status(&["simulate", "double-integrator", "--out", dir, "--force"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!d.join("notes.txt").exists());
    assert!(d.join("summary.json").exists());
    std::fs::remove_dir_all(&d).unwrap();
}
