//! `zonoreach latency`: a two-process ping-pong on each transport and wait mode, and bad input
//! refused before anything starts. (Speed is measured by `cargo bench`, not asserted here.)

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

mod common;
use common::zonoreach;

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn every_transport_and_wait_mode_ping_pongs_without_allocating() {
    for t in ["iceoryx2", "uds", "udp"] {
        for w in ["spin", "block"] {
            let (ok, r, err) = zonoreach(&[
                "latency",
                "--transport",
                t,
                "--wait",
                w,
                "--iterations",
                "300",
                "--warmup",
                "50",
                "--json",
            ]);
            assert!(ok, "{t} {w}: {err}");
            assert_eq!(r["iterations"], 300, "{r}");
            assert_eq!(
                (r["transport"].as_str(), r["wait"].as_str()),
                (Some(t), Some(w))
            );
            let q: Vec<f64> = ["p50_us", "p90_us", "p99_us", "p999_us", "max_us"]
                .iter()
                .map(|k| r[k].as_f64().unwrap())
                .collect();
            assert!(
                q[0] > 0.0 && q.windows(2).all(|w| w[0] <= w[1]),
                "{t} {w}: {q:?}"
            );
            assert_eq!(r["heap_allocations_while_measuring"], 0, "{t} {w}: {r}");
        }
    }
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn bad_latency_and_real_time_options_are_refused_up_front() {
    let cases: [(&[&str], &str); 6] = [
        (
            &["latency", "--transport", "tcp"],
            "unknown transport 'tcp'",
        ),
        (&["latency", "--wait", "sleep"], "unknown wait mode 'sleep'"),
        (&["latency", "--iterations", "0"], "at least 1"),
        (&["latency", "--cpu", "4096"], "this machine has CPUs"),
        (
            &["run", "pendulum", "--cpu", "4096", "--out", "/tmp/zr-never"],
            "this machine has CPUs",
        ),
        (
            &[
                "run",
                "pendulum",
                "--rt-priority",
                "500",
                "--out",
                "/tmp/zr-never",
            ],
            "SCHED_FIFO priorities are",
        ),
    ];
    for (args, msg) in cases {
        let (ok, _, err) = zonoreach(args);
        assert!(!ok && err.contains(msg), "{args:?}: {err}");
    }
    assert!(!std::path::Path::new("/tmp/zr-never/summary.json").exists());
}

/// The pids whose parent is `parent`.
fn children_of(parent: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        if let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) {
            // pid (comm) state ppid ...
            let rest = stat.rsplit(')').next().unwrap_or("");
            let ppid = rest
                .split_whitespace()
                .nth(1)
                .and_then(|p| p.parse::<u32>().ok());
            if ppid == Some(parent) {
                out.push(pid);
            }
        }
    }
    out
}

fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
        !s.rsplit(')')
            .next()
            .unwrap_or("")
            .trim_start()
            .starts_with('Z')
    })
}

fn shm_files_of(pid: u32) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(&format!("zr_lat-{pid}_")))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_killed_or_interrupted_latency_run_takes_its_echo_process_and_files_with_it() {
    for sig in [libc::SIGKILL, libc::SIGINT, libc::SIGTERM] {
        let mut parent = std::process::Command::new(env!("CARGO_BIN_EXE_zonoreach"))
            .args(["latency", "--iterations", "1000000000"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let pid = parent.id();
        let t0 = std::time::Instant::now();
        let echo = loop {
            if let Some(&c) = children_of(pid).first() {
                break c;
            }
            assert!(
                t0.elapsed() < std::time::Duration::from_secs(20),
                "no echo process"
            );
            std::thread::sleep(std::time::Duration::from_millis(10));
        };
        // Measuring.
        std::thread::sleep(std::time::Duration::from_millis(300));
        assert!(zonoreach_transport::rt::signal(pid, sig));
        let status = parent.wait().unwrap();
        assert!(!status.success());
        let mut err = String::new();
        std::io::Read::read_to_string(&mut parent.stderr.take().unwrap(), &mut err).unwrap();
        if sig != libc::SIGKILL {
            assert!(err.contains("termination request"), "signal {sig}: {err}");
        }
        let t1 = std::time::Instant::now();
        while (alive(echo) || !shm_files_of(pid).is_empty())
            && t1.elapsed() < std::time::Duration::from_secs(5)
        {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        assert!(
            !alive(echo),
            "signal {sig}: the echo process {echo} outlived its parent"
        );
        let left = shm_files_of(pid);
        assert!(left.is_empty(), "signal {sig}: {left:?}");
        println!(
            "signal {sig}: echo and files gone {:?} after the parent ended",
            t1.elapsed()
        );
    }
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_closed_stdout_ends_quietly_without_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    for args in [
        &["simulate", "double-integrator", "--json", "--out"][..],
        &[
            "brt",
            "--system",
            "double-integrator",
            "--at",
            "0,0",
            "--target",
            "0,0",
            "--radius",
            "0.1",
            "--lo=-1,-1",
            "--hi",
            "1,1",
            "--nodes",
            "21",
            "--horizon",
            "0.2",
        ][..],
    ] {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_zonoreach"));
        cmd.args(args);
        if args[0] == "simulate" {
            cmd.arg(std::env::temp_dir().join(format!("zonoreach-pipe-{}", std::process::id())));
        }
        let mut child = cmd
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // The reader goes away before anything is printed (`... | head -c0`).
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_ne!(o.status.code(), Some(101), "{args:?}: {err}");
        assert!(
            o.status.success() || o.status.signal() == Some(libc::SIGPIPE),
            "{args:?}: {:?} {err}",
            o.status
        );
    }
    let _ = std::fs::remove_dir_all(
        std::env::temp_dir().join(format!("zonoreach-pipe-{}", std::process::id())),
    );
}
