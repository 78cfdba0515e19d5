//! Recordings (`zonoreach run --record`, `controller --record`) and their replay
//! (`zonoreach replay`): every scenario replays identically, a changed setting diverges at the
//! step an independent run says it must, a realtime run with late and missed periods replays
//! bit for bit, and a damaged recording is refused naming the file, record and byte offset.

use super::*;
use zonoreach_contract::record::{self, Recorded};

/// `zonoreach run <scenario> --record <rec>` with `extra` arguments; the run summary.
fn record_run(run: &str, scenario: &str, rec: &Path, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "run",
        scenario,
        "--run-id",
        run,
        "--record",
        rec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    let (ok, s, err) = zonoreach(&args);
    assert!(ok, "{scenario} {extra:?}: {err}");
    assert_clean(run);
    s
}

/// `zonoreach replay <scenario> <rec>` with `extra`: (success, replay.json, stderr).
fn replay(scenario: &str, rec: &Path, out: &Path, extra: &[&str]) -> (bool, Value, String) {
    let mut args = vec![
        "replay",
        scenario,
        rec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    zonoreach(&args)
}

/// The distinct states of a recording (exact repeats of state 0 removed) and its commands.
fn streams(r: &Recorded) -> (Vec<PlantState>, Vec<Command>) {
    let mut states: Vec<PlantState> = Vec::new();
    for s in &r.states {
        if states.last().is_none_or(|l| !l.same_bytes(&s.msg)) {
            states.push(s.msg);
        }
    }
    (states, r.commands.iter().map(|c| c.msg).collect())
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_recording_of_every_scenario_replays_identically() {
    let d = temp_dir("rec-every");
    for (scenario, extra) in [
        ("double-integrator", &[][..]),
        ("pendulum", &[]),
        ("pendulum-as-printed", &[]),
        ("dubins", &[]),
        ("quad-integrator", &[]),
        ("double-integrator", &["--policy", "time-optimal"]),
    ] {
        let tag = format!("{scenario}{}", extra.len());
        let rec = d.join(format!("rec-{tag}"));
        let s = record_run(
            &run_id(&format!("rec-{tag}")),
            scenario,
            &rec,
            &d.join(&tag),
            extra,
        );
        let r = record::read(&rec).unwrap();
        let (states, commands) = streams(&r);
        // Lockstep: one answer per state, in order, the last one `finish`.
        assert_eq!(states.len(), commands.len(), "{tag}");
        assert!(
            states
                .iter()
                .zip(&commands)
                .all(|(s, c)| s.header.seq == c.header.seq)
        );
        assert_eq!(
            commands.last().unwrap().kind,
            CommandKind::Finish as u32,
            "{tag}"
        );
        // One description each, or a few equal ones (the controller resends every 50 ms until
        // the plant's answer arrives, and each resend is answered).
        for descs in [&r.plant_descriptions, &r.controller_descriptions] {
            assert!(!descs.is_empty(), "{tag}");
            assert!(descs.iter().all(|d| d.msg == descs[0].msg), "{tag}");
        }
        let mut rp = vec![];
        if let Some(i) = extra.iter().position(|a| *a == "--policy") {
            rp.extend_from_slice(&extra[i..i + 2]);
        }
        let (ok, j, err) = replay(scenario, &rec, &d.join(format!("replay-{tag}")), &rp);
        assert!(ok, "{tag}: {err}");
        assert_eq!(j["identical"], true, "{tag}");
        assert_eq!(j["steps_compared"], commands.len(), "{tag}");
        assert_eq!(j["recorded_steps"], commands.len(), "{tag}");
        assert_eq!(
            s["steps"].as_u64().unwrap() + 1,
            commands.len() as u64,
            "{tag}"
        );
        // The plant's side: re-simulated under the recorded commands, every state the same.
        assert_eq!(j["plant"]["identical"], true, "{tag}");
        assert_eq!(j["plant"]["steps_compared"], states.len(), "{tag}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn the_controllers_recorder_sees_what_the_plant_recorded_and_allocates_nothing_in_the_controller() {
    // `controller --record` (a recorder child process, a third subscriber) against a plant
    // that records too: the same states and commands, byte for byte; the controller's
    // steady-state cycle still makes no heap allocation.
    let d = temp_dir("rec-both");
    let run = run_id("rec-both");
    let (plant_rec, controller_rec) = (d.join("plant"), d.join("controller"));
    let report = d.join("c.json");
    let plant = Proc::start(
        "plant-sim",
        &[
            "dubins",
            "--run-id",
            &run,
            "--record",
            plant_rec.to_str().unwrap(),
        ],
    );
    let controller = Proc::start(
        "controller",
        &[
            "dubins",
            "--run-id",
            &run,
            "--report",
            report.to_str().unwrap(),
            "--record",
            controller_rec.to_str().unwrap(),
        ],
    );
    let oc = controller.wait(Duration::from_secs(60));
    let op = plant.wait(Duration::from_secs(20));
    let ec = String::from_utf8_lossy(&oc.stderr);
    assert!(oc.status.success(), "{ec}");
    assert!(
        op.status.success(),
        "{}",
        String::from_utf8_lossy(&op.stderr)
    );
    assert!(
        ec.contains("recorded") && !ec.contains("INCOMPLETE"),
        "{ec}"
    );
    assert_clean(&run);
    let a = record::read(&plant_rec).unwrap();
    let b = record::read(&controller_rec).unwrap();
    let ((sa, ca), (sb, cb)) = (streams(&a), streams(&b));
    assert!(sa.len() > 100, "{} states", sa.len());
    assert_eq!(sa.len(), sb.len());
    assert!(sa.iter().zip(&sb).all(|(x, y)| x.same_bytes(y)));
    assert_eq!(ca, cb);
    assert_eq!(
        a.controller_descriptions
            .iter()
            .map(|t| t.msg)
            .collect::<Vec<_>>(),
        b.controller_descriptions
            .iter()
            .map(|t| t.msg)
            .collect::<Vec<_>>()
    );
    let j = json_file(&report);
    assert_eq!(j["alloc"]["allocations_after_init"], 0);
    assert_eq!(j["alloc"]["pool_fallbacks_after_init"], 0);
    let (ok, r, err) = replay("dubins", &controller_rec, &d.join("replay"), &[]);
    assert!(ok && r["identical"] == true, "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// The `u` column of a `simulate` trajectory.csv.
fn commands_of(csv: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "u").unwrap();
    lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect()
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_replay_with_a_changed_setting_reports_the_first_divergence_at_the_right_step() {
    // The recording is of Algorithm 1's plan with the default horizon k = 50; the replay runs
    // k = 40. Where the two
    // part is known independently: the first step at which `simulate` with k = 40 commands
    // another input than `simulate` with k = 50 (both see the same states until then).
    let d = temp_dir("rec-diverge");
    let rec = d.join("rec");
    record_run(
        &run_id("rec-diverge"),
        "double-integrator",
        &rec,
        &d.join("run"),
        &["--set", "zonoreach.plan.preset=paper"],
    );
    let u = |k: &str| {
        let out = d.join(format!("sim-{k}"));
        let (ok, _, err) = zonoreach(&[
            "simulate",
            "double-integrator",
            "--out",
            out.to_str().unwrap(),
            "--set",
            "zonoreach.plan.preset=paper",
            "--set",
            &format!("zonoreach.k={k}"),
        ]);
        assert!(ok, "{err}");
        commands_of(&out.join("trajectory.csv"))
    };
    let (u50, u40) = (u("50"), u("40"));
    let first = u50
        .iter()
        .zip(&u40)
        .position(|(a, b)| a.to_bits() != b.to_bits())
        .unwrap();
    let out = d.join("replay");
    let (code, j, err) = super::zonoreach_code(&[
        "replay",
        "double-integrator",
        rec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
        "--set",
        "zonoreach.plan.preset=paper",
        "--set",
        "zonoreach.k=40",
    ]);
    assert_eq!(code, Some(4), "a diverged replay exits 4: {err}");
    assert!(err.contains("first divergence at step"), "{err}");
    assert_eq!(j["identical"], false);
    let dv = &j["divergence"];
    assert_eq!(dv["step"], first);
    assert_eq!(dv["seq"], first);
    assert_eq!(j["steps_compared"], first);
    assert_eq!(
        dv["recorded"]["u"].as_f64().unwrap().to_bits(),
        u50[first].to_bits()
    );
    assert_eq!(
        dv["replayed"]["u"].as_f64().unwrap().to_bits(),
        u40[first].to_bits()
    );
    // The replay.json on disk is the one printed.
    let on_disk = json_file(&d.join("replay").join("replay.json"));
    assert_eq!(on_disk, j);
    // A setting the plant sees too is refused before anything runs, naming the field.
    let (ok, _, err) = replay(
        "double-integrator",
        &rec,
        &d.join("replay"),
        &["--set", "dt=0.02"],
    );
    assert!(
        !ok && err.contains("the recording is of another run: dt: recorded 0.01, this replay 0.02"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_realtime_run_with_late_and_missed_periods_replays_bit_for_bit() {
    // Realtime is not reproducible by running it again (the wall clock decides which state
    // each command answers), but its recording is: the replay answers the states the
    // controller answered and gives the commands it sent. The periods are shorter than a grid
    // replan (the double integrator's 101 x 101 grid, the Dubins car's 21^3), so the run has
    // late commands and missed periods (with Algorithm 1's plan, which solves the grid at
    // every replan).
    let d = temp_dir("rec-realtime");
    let paper = ["--set", "zonoreach.plan.preset=paper"];
    for (scenario, sets) in [
        (
            "double-integrator",
            &[paper[0], paper[1], "--set", "dt=0.002"][..],
        ),
        ("dubins", &[paper[0], paper[1], "--set", "dt=0.005"]),
    ] {
        let rec = d.join(format!("rec-{scenario}"));
        let mut extra = vec!["--mode", "realtime"];
        extra.extend_from_slice(sets);
        let s = record_run(
            &run_id(&format!("rec-rt-{scenario}")),
            scenario,
            &rec,
            &d.join(scenario),
            &extra,
        );
        let ipc = &s["run"]["ipc"];
        let (late, missed) = (
            ipc["commands_late"].as_u64().unwrap(),
            ipc["periods_missed"].as_u64().unwrap(),
        );
        assert!(
            late + missed > 0,
            "{scenario}: no late or missed period: {ipc}"
        );
        let r = record::read(&rec).unwrap();
        let (_, commands) = streams(&r);
        let (ok, j, err) = replay(scenario, &rec, &d.join(format!("replay-{scenario}")), sets);
        assert!(ok, "{scenario}: {err}");
        assert_eq!(j["mode"], "realtime");
        assert_eq!(j["identical"], true, "{scenario}");
        assert_eq!(j["steps_compared"], commands.len(), "{scenario}");
        println!(
            "{scenario} realtime: {late} late, {missed} missed, {} answers replayed identically",
            commands.len()
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// The byte offset of the start of the line holding byte `at`.
fn line_start(text: &str, at: usize) -> usize {
    text[..at].rfind('\n').map_or(0, |i| i + 1)
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_truncated_or_corrupted_recording_is_refused_naming_the_file_record_and_offset() {
    let d = temp_dir("rec-damaged");
    let rec = d.join("rec");
    record_run(
        &run_id("rec-damaged"),
        "double-integrator",
        &rec,
        &d.join("run"),
        &[],
    );
    let state = std::fs::read_to_string(rec.join("state.iox2")).unwrap();
    let records = state.matches("\ntime:     ").count();
    let damaged = |tag: &str, file: &str, text: &str| {
        let dir = d.join(tag);
        std::fs::create_dir_all(&dir).unwrap();
        for f in std::fs::read_dir(&rec).unwrap() {
            let f = f.unwrap();
            std::fs::copy(f.path(), dir.join(f.file_name())).unwrap();
        }
        std::fs::write(dir.join(file), text).unwrap();
        let e = record::read(&dir).unwrap_err();
        assert!(e.file.ends_with(file), "{tag}: {e}");
        let (ok, _, err) = replay("double-integrator", &dir, &d.join("replay"), &[]);
        assert!(!ok && err.contains(&e.to_string()), "{tag}: {err}");
        e
    };

    // Cut inside the last record's payload line.
    let cut = state.len() - 30;
    let e = damaged("truncated", "state.iox2", &state[..cut]);
    assert_eq!(e.offset as usize, line_start(&state, cut));
    assert_eq!(e.record, Some(records as u64 - 1));
    assert!(e.what.contains("truncated"), "{e}");
    // Cut after a whole record but before its closing blank line.
    let end_of_payload = state.len() - 1;
    let e = damaged("no-blank", "state.iox2", &state[..end_of_payload]);
    assert_eq!(e.offset as usize, end_of_payload);
    assert!(e.what.contains("truncated"), "{e}");

    // A payload hex digit of record 5 replaced.
    let at = state.match_indices("payload:  ").nth(5).unwrap().0;
    let mut bad = state.clone().into_bytes();
    bad[at + 10] = b'z';
    let e = damaged("hex", "state.iox2", std::str::from_utf8(&bad).unwrap());
    assert_eq!((e.offset as usize, e.record), (at, Some(5)));
    assert!(e.what.contains("64 hex bytes"), "{e}");

    // A byte dropped from record 7's payload.
    let at = state.match_indices("payload:  ").nth(7).unwrap().0;
    let text = format!("{}{}", &state[..at + 10], &state[at + 13..]);
    let e = damaged("short", "state.iox2", &text);
    assert_eq!((e.offset as usize, e.record), (at, Some(7)));

    // A time that goes backwards.
    let at = state.match_indices("time:     ").nth(9).unwrap().0;
    let line_end = at + state[at..].find('\n').unwrap();
    let text = format!("{}time:     0{}", &state[..at], &state[line_end..]);
    let before = state.match_indices("time:     ").nth(8).unwrap().0;
    let t8: u64 = state[before + 10..]
        .lines()
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(t8 > 0, "record 8 is at time 0: 0 would not go backwards");
    let e = damaged("time", "state.iox2", &text);
    assert_eq!((e.offset as usize, e.record), (at, Some(9)));

    // Another payload type in the header, and a missing file.
    let e = damaged(
        "type",
        "state.iox2",
        &state.replace("zonoreach.PlantState.v1", "zonoreach.PlantState.v9"),
    );
    assert!(
        e.what.contains("zonoreach.PlantState.v1 of 64 bytes"),
        "{e}"
    );
    let commands = std::fs::read_to_string(rec.join("command.iox2")).unwrap();
    let at = commands.match_indices("payload:  ").nth(10).unwrap().0;
    let e = damaged("command-cut", "command.iox2", &commands[..at + 20]);
    assert_eq!((e.offset as usize, e.record), (at, Some(10)));
    assert!(e.what.contains("truncated"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_recorded_state_the_plant_does_not_reproduce_is_named_unless_controller_only() {
    // One bit of state 20's position changed in the recording: the re-simulated plant parts
    // from it exactly there. `--controller-only` replays only the controller's side.
    let d = temp_dir("rec-plant");
    let rec = d.join("rec");
    record_run(
        &run_id("rec-plant"),
        "double-integrator",
        &rec,
        &d.join("run"),
        &[],
    );
    let r = record::read(&rec).unwrap();
    let state = std::fs::read_to_string(rec.join("state.iox2")).unwrap();
    let records: Vec<usize> = state.match_indices("payload:  ").map(|(i, _)| i).collect();
    // The record of state 20 (state 0 may have been published more than once).
    let k = r
        .states
        .iter()
        .position(|s| s.msg.header.seq == 20)
        .unwrap();
    // x[0] is bytes 32..40 of the payload, little-endian: flip the lowest bit of byte 32.
    let at = records[k] + 10 + 32 * 3;
    let byte = u8::from_str_radix(&state[at..at + 2], 16).unwrap() ^ 1;
    let text = format!("{}{byte:02x}{}", &state[..at], &state[at + 2..]);
    std::fs::write(rec.join("state.iox2"), text).unwrap();
    let (_, j, err) = replay("double-integrator", &rec, &d.join("replay"), &[]);
    assert_eq!(j["plant"]["identical"], false, "{err}");
    assert_eq!(j["plant"]["divergence"]["seq"], 20);
    assert_eq!(j["plant"]["steps_compared"], 20);
    assert_eq!(j["identical"], false);
    let recorded = j["plant"]["divergence"]["recorded"][0].as_f64().unwrap();
    let resimulated = j["plant"]["divergence"]["resimulated"][0].as_f64().unwrap();
    assert_eq!(
        recorded.to_bits() ^ resimulated.to_bits(),
        1,
        "one bit apart"
    );
    let (_, j, _) = replay(
        "double-integrator",
        &rec,
        &d.join("replay"),
        &["--controller-only"],
    );
    assert!(j["plant"].is_null());
    std::fs::remove_dir_all(&d).unwrap();
}
