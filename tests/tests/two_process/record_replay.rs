//! Recordings (`zonoreach run --record`, `controller --record`) and their replay
//! (`zonoreach replay`): every scenario replays identically, a changed setting diverges at the
//! step an independent run says it must, a realtime run with late and missed periods replays
//! bit for bit, a damaged recording is refused naming the file, record and byte offset, and a
//! changed field of any message (a copy of a real recording, changed at the contract's byte
//! offsets) never replays identical: a state or command diverges (exit 4) with the field named,
//! a run description is refused (exit 2) naming the field and both values.

use super::*;
use std::path::PathBuf;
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
        // Every recorded state went through the controller's checks; no state was rejected.
        assert_eq!(j["states_checked"], r.states.len(), "{tag}");
        assert_eq!(j["holds_compared"], 0, "{tag}");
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
        // The plant's side: every state the plant's step under a command it had received.
        assert_eq!(j["plant"]["identical"], true, "{scenario}: {err}");
        assert_eq!(j["plant"]["steps_compared"], r.states.len(), "{scenario}");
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

/// A copy, in `dir`, of the recording `rec` with the bits `mask` of byte `byte` of the payload
/// of record `record` of `file` flipped (the byte offsets of IPC-CONTRACT.md, section 3).
fn flipped(rec: &Path, dir: &Path, file: &str, record: usize, byte: usize, mask: u8) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    for f in std::fs::read_dir(rec).unwrap() {
        let f = f.unwrap();
        std::fs::copy(f.path(), dir.join(f.file_name())).unwrap();
    }
    let text = std::fs::read_to_string(rec.join(file)).unwrap();
    let at = text.match_indices("payload:  ").nth(record).unwrap().0 + 10 + 3 * byte;
    let b = u8::from_str_radix(&text[at..at + 2], 16).unwrap() ^ mask;
    let text = format!("{}{b:02x}{}", &text[..at], &text[at + 2..]);
    std::fs::write(dir.join(file), text).unwrap();
    dir.to_path_buf()
}

/// `zonoreach replay` of `rec` with `extra`: (exit status, stderr).
fn replay_code(scenario: &str, rec: &Path, out: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let mut args = vec![
        "replay",
        scenario,
        rec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let (code, _, err) = super::zonoreach_code(&args);
    (code, err)
}

/// A change of one message of a recording: the file, the record, the payload byte, the bits
/// flipped, the exit status the replay must end with and the words its message must hold.
type Change<'a> = (&'a str, usize, usize, u8, i32, &'a str);

/// Replays a changed copy of `rec` (in `dir`) for every change of `changes`.
fn replay_changes(scenario: &str, rec: &Path, dir: &Path, extra: &[&str], changes: &[Change]) {
    for (n, &(file, record, byte, mask, code, words)) in changes.iter().enumerate() {
        let copy = flipped(
            rec,
            &dir.join(format!("copy-{n}")),
            file,
            record,
            byte,
            mask,
        );
        let (got, err) = replay_code(scenario, &copy, &dir.join(format!("out-{n}")), extra);
        assert_eq!(got, Some(code), "{file} record {record} byte {byte}: {err}");
        assert!(
            err.contains(words),
            "{file} record {record} byte {byte}: {err}"
        );
    }
}

/// A deterministic pseudo-random sequence (a 64-bit LCG's high bits).
struct Lcg(u64);

impl Lcg {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 33) % n as u64) as usize
    }
}

/// Six single-bit flips of `rec`'s messages at pseudo-random records, bytes and bits (seeded
/// by `seed`), none of which may replay identical: a divergence (exit 4) or a refusal (2).
fn random_flips(scenario: &str, rec: &Path, dir: &Path, extra: &[&str], seed: u64) {
    let r = record::read(rec).unwrap();
    let files = [
        ("state.iox2", r.states.len(), 64),
        ("command.iox2", r.commands.len(), 40),
        ("plant-description.iox2", r.plant_descriptions.len(), 144),
        (
            "controller-description.iox2",
            r.controller_descriptions.len(),
            144,
        ),
    ];
    let mut rng = Lcg(seed);
    for n in 0..6 {
        // Mostly states and commands, as many as a run has.
        let (file, records, size) = files[[0, 0, 1, 1, 2, 3][rng.below(6)]];
        let (record, byte, bit) = (rng.below(records), rng.below(size), rng.below(8));
        let copy = flipped(
            rec,
            &dir.join(format!("flip-{n}")),
            file,
            record,
            byte,
            1 << bit,
        );
        let (code, err) = replay_code(scenario, &copy, &dir.join(format!("flip-out-{n}")), extra);
        assert!(
            matches!(code, Some(2 | 4)),
            "{file} record {record} byte {byte} bit {bit} replayed {code:?}: {err}"
        );
    }
}

/// The changes of a lockstep double-integrator recording whose state 20 is record `k`: (file,
/// record, byte, bits, exit status, words).
fn lockstep_changes(k: usize) -> Vec<Change<'static>> {
    // A state: each field the controller checks (a divergence: the live controller answers
    // hold), then what only the plant's side sees.
    let state: [(usize, u8, &str); 9] = [
        (
            0,
            0x01,
            "magic 0x4843525b, not the contract's 0x4843525a (\"ZRCH\") [magic]",
        ),
        (4, 0x01, "contract version 3, not 2 [version]"),
        (
            6,
            0x02,
            "system pendulum-as-printed (id 3), not this run's double-integrator",
        ),
        (
            16,
            0x01,
            "sim_time_ns 200000001, not seq * dt_ns = 200000000 [time]",
        ),
        (24, 0x01, "dim 3, not this run's 2 [value]"),
        (
            28,
            0x04,
            "flags 0x4: bit(s) 0x4 unknown (the contract defines bits 0 and 1)",
        ),
        (
            56,
            0x01,
            "x[3] = 5e-324 (bits 0x0000000000000001) past dim 2",
        ),
        (32, 0x01, "(seq 20) is not the plant's: x[0]: recorded "),
        (
            28,
            0x01,
            "(seq 20) is not the plant's: flags: recorded 0x1, the plant's 0x0",
        ),
    ];
    // The plant's run description (the live controller refuses the run at the handshake), the
    // controller's (the recording is of another run): refused before anything runs.
    let plant: [(usize, u8, &str); 6] = [
        (
            40,
            0x01,
            "plant described another run: dt_ns: recorded 10000001, this replay 10000000",
        ),
        (
            48,
            0x01,
            "dt: recorded 0.009999999999999998, this replay 0.01",
        ),
        (
            70,
            0x10,
            "u_max: recorded 0.5, this replay 1.0 (plant-description.iox2 record 0)",
        ),
        (
            112,
            0x01,
            "x0[0]: recorded 0.5000000000000001, this replay 0.5",
        ),
        (24, 0x02, "the plant's run description has role = 3"),
        (36, 0x01, "the plant's run description has reserved = 1"),
    ];
    let controller = "another run: dt_ns: recorded 10000001, this replay 10000000 (controller-";
    // A command: every field compared with this build's.
    let command: [(usize, u8, &str); 4] = [
        (
            16,
            0x01,
            "record 30: sim_time_ns: recorded 300000001, this build's controller 300000000",
        ),
        (39, 0x80, "command.iox2 record 30: u: recorded "),
        (
            0,
            0x01,
            "command.iox2 record 30: magic: recorded 0x4843525b",
        ),
        (
            28,
            0x01,
            "command.iox2 record 30: reserved: recorded 1, this build's controller 0",
        ),
    ];
    let mut changes: Vec<Change> = Vec::new();
    changes.extend(state.map(|(b, m, w)| ("state.iox2", k, b, m, 4, w)));
    changes.extend(plant.map(|(b, m, w)| ("plant-description.iox2", 0, b, m, 2, w)));
    changes.push(("controller-description.iox2", 0, 40, 0x01, 2, controller));
    changes.extend(command.map(|(b, m, w)| ("command.iox2", 30, b, m, 4, w)));
    changes
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_changed_field_of_a_lockstep_recording_never_replays_identical() {
    let d = temp_dir("rec-fields");
    let rec = d.join("rec");
    let scenario = "double-integrator";
    record_run(&run_id("rec-fields"), scenario, &rec, &d.join("run"), &[]);
    let r = record::read(&rec).unwrap();
    // The record of state 20 (state 0 may have been published more than once).
    let k = r.states.iter().position(|s| s.msg.header.seq == 20);
    replay_changes(scenario, &rec, &d, &[], &lockstep_changes(k.unwrap()));
    // The system header of a record (not a message, but 48 zero bytes in a recording).
    let copy = flipped(&rec, &d.join("sys-head"), "state.iox2", 0, 0, 0);
    let text = std::fs::read_to_string(copy.join("state.iox2")).unwrap();
    let text = text.replacen("sys head: 00", "sys head: 01", 1);
    std::fs::write(copy.join("state.iox2"), text).unwrap();
    let (code, err) = replay_code(scenario, &copy, &d.join("out-sys"), &[]);
    assert!(
        code == Some(2) && err.contains("system header is 48 zero bytes"),
        "{err}"
    );
    random_flips(scenario, &rec, &d, &[], 37);
    // The unchanged recording still replays identically.
    let (code, err) = replay_code(scenario, &rec, &d.join("out-same"), &[]);
    assert_eq!(code, Some(0), "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_changed_field_of_a_realtime_recording_never_replays_identical() {
    // Realtime at dt = 2 ms with Algorithm 1's grid replans: late commands, missed periods and
    // states the controller never saw (no command answers or holds them).
    let d = temp_dir("rec-rt-fields");
    let rec = d.join("rec");
    let scenario = "double-integrator";
    let sets = ["--set", "zonoreach.plan.preset=paper", "--set", "dt=0.002"];
    let mut extra = vec!["--mode", "realtime"];
    extra.extend_from_slice(&sets);
    record_run(
        &run_id("rec-rt-fields"),
        scenario,
        &rec,
        &d.join("run"),
        &extra,
    );
    let r = record::read(&rec).unwrap();
    let answered = |k: u64| r.commands.iter().any(|c| c.msg.header.seq == k);
    let seqs = 20..r.states.len() as u64;
    let Some(unseen) = seqs.clone().find(|&k| !answered(k)) else {
        panic!("every state was answered: no missed state to change");
    };
    let seen = seqs.clone().find(|&k| answered(k)).unwrap();
    let at = |k: u64| r.states.iter().position(|s| s.msg.header.seq == k).unwrap();
    let s = "state.iox2";
    let changes: [Change; 5] = [
        (
            s,
            at(unseen),
            0,
            0x01,
            4,
            "[magic]; the live controller answers it with hold, and the \
            recording has no hold for it",
        ),
        (
            s,
            at(unseen),
            32,
            0x01,
            4,
            "is not the plant's: x[0]: recorded ",
        ),
        (
            s,
            at(unseen),
            28,
            0x02,
            4,
            "is not the plant's: flags: recorded 0x2, the plant's 0x0",
        ),
        (s, at(seen), 16, 0x01, 4, "not seq * dt_ns"),
        (
            s,
            at(seen),
            40,
            0x01,
            4,
            "is not the plant's: x[1]: recorded ",
        ),
    ];
    replay_changes(scenario, &rec, &d, &sets, &changes);
    random_flips(scenario, &rec, &d, &sets, 4);
    let (code, err) = replay_code(scenario, &rec, &d.join("out-same"), &sets);
    assert_eq!(code, Some(0), "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// Mounts a tmpfs of `size` at `dir` (root only); false where the machine does not allow it.
fn mount_tmpfs(dir: &Path, size: &str) -> bool {
    std::fs::create_dir_all(dir).unwrap();
    std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
        .arg(dir)
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn a_recording_that_cannot_be_written_whole_is_removed_and_said_so() {
    // A 64 KiB tmpfs: a double-integrator recording takes about 75 KiB, so the disk fills
    // during the run; filled beforehand, the first record file cannot even be created.
    let d = temp_dir("record-full-disk");
    let disk = d.join("disk");
    if !mount_tmpfs(&disk, "64k") {
        println!("no tmpfs mount here (not root?): the full-disk recording is not tried");
        std::fs::remove_dir_all(&d).unwrap();
        return;
    }
    let result = std::panic::catch_unwind(|| {
        for (case, fill) in [("during the run", 0), ("before the run", 64 * 1024)] {
            let filler = disk.join("fill");
            if fill > 0 {
                // As much as fits: the write stops at the full disk.
                let _ = std::fs::write(&filler, vec![0u8; fill]);
            }
            let run = run_id("record-full");
            let rec = disk.join("rec");
            let out = d.join("out");
            let args = [
                "run",
                "double-integrator",
                "--run-id",
                &run,
                "--record",
                rec.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ];
            let (code, _, err) = zonoreach_code(&args);
            assert_eq!(code, Some(3), "{case}: {err}");
            assert!(err.contains("cannot "), "{case}: {err}");
            assert!(
                err.contains("the incomplete recording") && err.contains("was removed"),
                "{case}: {err}"
            );
            assert!(!rec.exists(), "{case}: {} is left", rec.display());
            assert_clean(&run);
            let _ = std::fs::remove_file(&filler);
        }
    });
    let unmounted = std::process::Command::new("umount").arg(&disk).status();
    assert!(
        unmounted.is_ok_and(|s| s.success()),
        "umount {}",
        disk.display()
    );
    std::fs::remove_dir_all(&d).unwrap();
    if let Err(p) = result {
        std::panic::resume_unwind(p);
    }
}
