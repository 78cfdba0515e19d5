use super::*;
use crate::ipc::{CommandKind, Header, SystemId};

#[test]
fn messages_round_trip_through_their_bytes_at_the_contract_offsets() {
    let s = PlantState {
        header: Header::new(SystemId::Dubins, 7, 70_000_000),
        dim: 3,
        flags: PlantState::FLAG_END,
        x: [1.5, -0.0, 3.0, 0.0],
    };
    let b = state_bytes(&s);
    assert_eq!(b.len(), 64);
    assert_eq!(&b[..4], b"ZRCH");
    assert_eq!(b[8], 7, "seq at offset 8");
    assert_eq!(b[24], 3, "dim at offset 24");
    assert_eq!(&b[32..40], &1.5f64.to_le_bytes(), "x at offset 32");
    assert!(parse_state(&b).unwrap().same_bytes(&s));
    assert_eq!(parse_state(&b[1..]), None);
    let c = Command {
        header: Header::new(SystemId::Dubins, 7, 70_000_000),
        kind: CommandKind::Finish as u32,
        reserved: 0,
        u: -0.25,
    };
    let b = command_bytes(&c);
    assert_eq!((b.len(), b[24]), (40, 1));
    assert_eq!(&b[32..], &(-0.25f64).to_le_bytes());
    assert_eq!(parse_command(&b), Some(c));
    let cfg = crate::scenario::ScenarioConfig::load("pendulum", None, &[]).unwrap();
    let d = RunDescription::of(&cfg, crate::ipc::Mode::Realtime, crate::ipc::Role::Plant).unwrap();
    let b = description_bytes(&d);
    assert_eq!(b.len(), 144);
    assert_eq!(&b[48..56], &d.dt.to_le_bytes(), "dt at offset 48");
    assert_eq!(&b[112..120], &d.x0[0].to_le_bytes(), "x0 at offset 112");
    assert_eq!(parse_description(&b), Some(d));
}

/// A directory of its own under the system's temporary directory, for one test.
fn temp(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("zonoreach-record-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn states(n: u64) -> Vec<(u64, Vec<u8>)> {
    (0..n)
        .map(|k| {
            let s = PlantState {
                header: Header::new(SystemId::DoubleIntegrator, k, k * 10_000_000),
                dim: 2,
                flags: 0,
                x: [0.5 - k as f64 * 0.125, 0.25, 0.0, 0.0],
            };
            (10 * k + 3, state_bytes(&s))
        })
        .collect()
}

/// Writes a recording of run `run` with `n` states (and no other message) into `dir`.
fn write_recording(dir: &Path, run: &str, n: u64) {
    for stream in Stream::ALL {
        let records = if stream == Stream::State {
            states(n)
        } else {
            vec![]
        };
        std::fs::write(stream.file(dir), layout::file_text(run, stream, &records)).unwrap();
    }
}

#[test]
fn a_file_in_the_recorders_form_reads_back_through_iceoryx2() {
    let d = temp("form");
    write_recording(&d, "run-1", 3);
    let r = read(&d).unwrap();
    assert_eq!(
        (r.run_id.as_str(), r.iceoryx2_version),
        ("run-1", [0, 10, 0])
    );
    assert_eq!(r.states.len(), 3);
    assert_eq!(r.states[2].at, Duration::from_millis(23));
    assert_eq!(state_bytes(&r.states[1].msg), states(3)[1].1);
    assert!(r.commands.is_empty() && r.plant_descriptions.is_empty());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn every_single_bit_flip_of_a_file_is_refused_or_changes_what_is_read() {
    // A flip in a message's bytes or a time is the replay's to find (it reads what the
    // recording says); a flip anywhere else (the header, the layout, the system header, the
    // form of the hex) is refused here, naming the file.
    let d = temp("flips");
    write_recording(&d, "flip", 1);
    let file = Stream::State.file(&d);
    let good = std::fs::read(&file).unwrap();
    let (want, _) = read_stream(&d, Stream::State, parse_state).unwrap();
    let mut refused = 0;
    for at in 0..good.len() {
        for bit in 0..8 {
            let mut b = good.clone();
            b[at] ^= 1 << bit;
            // The text's checks first, in memory; iceoryx2's reader for what they pass.
            let layout_ok = std::str::from_utf8(&b)
                .is_ok_and(|t| layout::check_layout(&file, t, Stream::State).is_ok());
            if !layout_ok {
                refused += 1;
                continue;
            }
            std::fs::write(&file, &b).unwrap();
            match read_stream(&d, Stream::State, parse_state) {
                Err(e) => {
                    assert_eq!(e.file, file);
                    refused += 1;
                }
                Ok((got, layout)) => {
                    let same = layout.run_id == "flip"
                        && layout.iceoryx2_version == [0, 10, 0]
                        && got.len() == want.len()
                        && got
                            .iter()
                            .zip(&want)
                            .all(|(g, w)| g.at == w.at && g.msg.same_bytes(&w.msg));
                    assert!(!same, "byte {at} bit {bit}: read back unchanged");
                }
            }
        }
    }
    assert!(refused > good.len() * 4, "{refused} refused");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_form_of_every_line_and_the_run_of_every_file_are_checked() {
    let d = temp("lines");
    write_recording(&d, "lines", 2);
    let file = Stream::State.file(&d);
    let good = std::fs::read_to_string(&file).unwrap();
    let cases: [(&str, &str, &str); 5] = [
        (
            "sys head: 00",
            "sys head: 01",
            "a recording's system header is 48 zero bytes",
        ),
        ("payload:  5a", "payload:  5A", "lowercase hex bytes"),
        ("payload:  5a 52", "payload:  5a  52", "lowercase hex bytes"),
        ("time:     3\n", "time:     03\n", "no leading zero"),
        (
            "alignment = 8\n\n[details.types.user",
            "alignment = 4\n\n[details.types.user",
            "the header's line 'alignment = 4' is not the one iceoryx2 writes",
        ),
    ];
    for (from, to, want) in cases {
        std::fs::write(&file, good.replacen(from, to, 1)).unwrap();
        let e = read(&d).unwrap_err();
        assert!(e.file == file && e.what.contains(want), "{to}: {e}");
    }
    std::fs::write(&file, &good).unwrap();
    let other = Stream::Command.file(&d);
    std::fs::write(&other, layout::file_text("other", Stream::Command, &[])).unwrap();
    let e = read(&d).unwrap_err();
    assert_eq!(e.file, other);
    assert!(
        e.what
            .contains("names run 'other', state.iox2's run 'lines'"),
        "{e}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}
