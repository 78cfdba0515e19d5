//! `zonoreach latency`: a two-process ping-pong on each transport and wait mode, and bad input
//! refused before anything starts. (Speed is measured by `cargo bench`, not asserted here.)

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

mod common;
use common::zonoreach;

#[test]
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
