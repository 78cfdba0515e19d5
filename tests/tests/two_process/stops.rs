//! A process of the rig, or the whole rig, stopped (SIGSTOP: a debugger, Ctrl-Z) and continued:
//! the run goes on, nobody is blamed for time it was not running, and in lockstep the run is
//! still `simulate`'s bit for bit.

use super::*;

/// The arguments of a `zonoreach run` of the Dubins car in `mode` for `limit` seconds towards a
/// target it never reaches (the run ends at the time limit, exit 1), with `extra` after them.
fn far_dubins<'a>(mode: &'a str, run: &'a str, out: &'a str, limit: &'a str) -> Vec<&'a str> {
    vec![
        "run",
        "dubins",
        "--mode",
        mode,
        "--run-id",
        run,
        "--out",
        out,
        "--json",
        "--set",
        limit,
        "--set",
        "target=[40.0,0.0,0.0]",
    ]
}

/// Stops every process of `pids` (in order) for `stopped`, then continues them in the reverse
/// order.
fn stop_all_for(pids: &[u32], stopped: Duration) {
    for &pid in pids {
        assert!(zonoreach_transport::rt::signal(pid, libc::SIGSTOP));
    }
    std::thread::sleep(stopped);
    for &pid in pids.iter().rev() {
        assert!(zonoreach_transport::rt::signal(pid, libc::SIGCONT));
    }
}

/// `zonoreach simulate` of the same scenario: its trajectory hash.
fn simulate_hash(out: &Path, limit: &str) -> Value {
    let (ok, sim, e) = zonoreach(&[
        "simulate",
        "dubins",
        "--out",
        out.to_str().unwrap(),
        "--json",
        "--set",
        limit,
        "--set",
        "target=[40.0,0.0,0.0]",
    ]);
    assert!(ok, "{e}");
    sim["trajectory_sha256"].clone()
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn stopping_and_continuing_a_process_or_a_harmless_signal_does_not_end_the_run() {
    // Only a termination request (SIGINT, SIGTERM, SIGHUP) may end a run: a process stopped
    // and continued (a debugger, Ctrl-Z and fg), or a lone SIGCONT, SIGURG or SIGUSR1 (which
    // iceoryx2 catches), must not. In lockstep the run is then still `simulate`'s bit for bit.
    let d = temp_dir("harmless-signals");
    // Long enough that both processes are still running when the last signal is sent.
    for (mode, limit) in [("lockstep", "time_limit=10"), ("realtime", "time_limit=3")] {
        let run = run_id(&format!("harmless-{mode}"));
        let out = d.join(mode);
        let args = far_dubins(mode, &run, out.to_str().unwrap(), limit);
        let (launcher, children) = launch_under_way(&run, &args, 20);
        for &pid in &children {
            assert!(zonoreach_transport::rt::signal(pid, libc::SIGSTOP));
            std::thread::sleep(Duration::from_millis(200));
            assert!(zonoreach_transport::rt::signal(pid, libc::SIGCONT));
            for sig in [libc::SIGCONT, libc::SIGURG, libc::SIGUSR1, libc::SIGCHLD] {
                std::thread::sleep(Duration::from_millis(20));
                assert!(
                    zonoreach_transport::rt::signal(pid, sig),
                    "signal {sig} to {pid}"
                );
            }
        }
        let o = launcher.wait(Duration::from_secs(60));
        let err = String::from_utf8_lossy(&o.stderr);
        let s: Value = serde_json::from_slice(&o.stdout).unwrap();
        // Exit status 1: the run completed without reaching the target.
        assert_eq!(o.status.code(), Some(1), "{mode}: {err}");
        assert_eq!(s["status"], "time_limit", "{mode}: {s}");
        assert!(!err.contains("terminated by a signal"), "{mode}: {err}");
        if mode == "lockstep" {
            assert_eq!(s["trajectory_sha256"], simulate_hash(&out, limit));
        } else {
            // The stopped controller let the plant hold, then apply the safe command.
            assert!(
                s["run"]["ipc"]["periods_missed"].as_u64().unwrap() >= 10,
                "{s}"
            );
        }
        assert_clean(&run);
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_realtime_plant_that_was_stopped_restarts_its_schedule_and_blames_nobody() {
    // Stopped for 30 periods, the plant wakes with its deadlines long past. It restarts its
    // schedule from the state it publishes then, so the controller gets whole periods again:
    // the stop applies no safe command.
    let d = temp_dir("plant-stopped");
    let run = run_id("plant-stopped");
    let out = d.join("out");
    let args = far_dubins("realtime", &run, out.to_str().unwrap(), "time_limit=3");
    let (launcher, children) = launch_under_way(&run, &args, 20);
    stop_all_for(&children[..1], Duration::from_millis(300));
    let o = launcher.wait(Duration::from_secs(60));
    let err = String::from_utf8_lossy(&o.stderr);
    let s: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(s["status"], "time_limit", "{s}");
    let ipc = &s["run"]["ipc"];
    assert!(ipc["schedule_restarts"].as_u64().unwrap() >= 1, "{ipc}");
    assert!(ipc["schedule_lost_s"].as_f64().unwrap() >= 0.25, "{ipc}");
    // The plant was stopped at state 20 or later (t >= 0.2 s); a safe episode before it is the
    // controller's start-up (its first plans), one after it would be the blame.
    let episodes = ipc["safe_episodes"].as_array().unwrap();
    assert!(
        episodes.iter().all(|e| e["from_t"].as_f64().unwrap() < 0.2),
        "{ipc}"
    );
    assert!(err.contains("the schedule restarts from it"), "{err}");
    assert_clean(&run);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn the_whole_rig_stopped_for_longer_than_its_timeout_carries_on() {
    // Both children stopped for three times `--timeout-ms`, twice, and continued controller
    // first: each wakes long past its deadline, but the time it was stopped is nobody's
    // silence, so the run goes on to its time limit; in lockstep it is `simulate`'s.
    let d = temp_dir("rig-stopped");
    for mode in ["lockstep", "realtime"] {
        let run = run_id(&format!("rig-stopped-{mode}"));
        let out = d.join(mode);
        let limit = if mode == "lockstep" {
            "time_limit=8"
        } else {
            "time_limit=4"
        };
        let mut args = far_dubins(mode, &run, out.to_str().unwrap(), limit);
        args.extend(["--timeout-ms", "250"]);
        let (launcher, children) = launch_under_way(&run, &args, 20);
        for _ in 0..2 {
            stop_all_for(&children, Duration::from_millis(750));
            std::thread::sleep(Duration::from_millis(300));
        }
        let o = launcher.wait(Duration::from_secs(120));
        let err = String::from_utf8_lossy(&o.stderr);
        let s: Value = serde_json::from_slice(&o.stdout).unwrap_or(Value::Null);
        assert_eq!(o.status.code(), Some(1), "{mode}: {err}");
        assert_eq!(s["status"], "time_limit", "{mode}: {s}");
        if mode == "lockstep" {
            assert_eq!(s["trajectory_sha256"], simulate_hash(&out, limit));
        } else {
            let restarts = s["run"]["ipc"]["schedule_restarts"].as_u64().unwrap();
            assert!(restarts >= 2, "{s}");
        }
        assert_clean(&run);
    }
    std::fs::remove_dir_all(&d).unwrap();
}
