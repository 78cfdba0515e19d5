//! The replay against recordings made in this process (fast, hermetic): the plant library and
//! the policy in one closed loop, through a port that publishes and records exactly what the
//! plant process would (its states and flags, the commands in the order it receives them, both
//! run descriptions; in realtime with a scripted controller that misses states, answers some
//! late, and falls silent long enough for the safe command). Every corruption the live
//! controller or the plant would notice must keep the replay from saying "identical".

use super::*;
use core::time::Duration;
use zonoreach_contract::ipc::{Command, Header, PlantState, SystemId, command_for};
use zonoreach_contract::record::Timed;
use zonoreach_core::{DoubleIntegrator, Dynamics, Vector};
use zonoreach_plant_sim::Plant;
use zonoreach_runtime::closed_loop::{Incoming, PlantPort, RunLog, control_loop};
use zonoreach_runtime::harness::{self, PolicyChoice};

/// The realtime controller's script: which states reach it, which answers are late.
#[derive(Clone, Copy)]
struct Script {
    /// Whether state k reaches the controller.
    delivered: fn(u64) -> bool,
    /// Whether the answer to state k arrives after the next deadline.
    late: fn(u64) -> bool,
}

/// The realtime script of these tests: every fourth state lost, states 40-55 lost (16 silent
/// periods: the safe command from the tenth), every fifth answer late.
const SCRIPT: Script = Script {
    delivered: |k| k % 4 != 3 && !(40..56).contains(&k),
    late: |k| k % 5 == 2,
};

/// The plant's safe command and its patience (plant-sim's defaults).
const SAFE_U: f64 = 0.0;
const MAX_MISSED: u32 = 10;

/// The plant process in this process, recording what it publishes and receives.
struct PlantProcess<D: Dynamics> {
    plant: Plant<D>,
    system: SystemId,
    dt_ns: u64,
    mode: Mode,
    script: Script,
    end_seq: u64,
    rec: Recorded,
    finished: bool,
    held: f64,
    silent: u32,
    safe_last: bool,
    late: Option<Command>,
}

impl<D: Dynamics> PlantProcess<D> {
    fn at(&self) -> Duration {
        Duration::from_millis(self.plant.steps() * self.dt_ns / 1_000_000)
    }

    /// Publishes (records) state k; realtime: with the safe and end flags.
    fn publish_state(&mut self) -> (u64, D::State, bool) {
        let k = self.plant.steps();
        let x = self.plant.measured();
        let end = self.mode == Mode::Realtime && k >= self.end_seq;
        let safe = u32::from(self.safe_last) * PlantState::FLAG_SAFE_COMMAND;
        let flags = safe | (u32::from(end) * PlantState::FLAG_END);
        let mut m = PlantState {
            header: Header::new(self.system, k, k * self.dt_ns),
            dim: D::State::DIM as u32,
            flags,
            x: [0.0; 4],
        };
        for i in 0..D::State::DIM {
            m.x[i] = x[i];
        }
        let at = self.at();
        self.rec.states.push(Timed { at, msg: m });
        (k, x, end)
    }

    fn receive_command(&mut self, c: Command) {
        let at = self.at();
        self.rec.commands.push(Timed { at, msg: c });
    }

    /// Realtime: the end of the period of the last state, which received `answer` (and the
    /// late answer before it, if any): the plant's choice of input, and its step.
    fn end_period(&mut self, answer: Option<Command>) {
        let late = self.late.take();
        late.into_iter()
            .chain(answer)
            .for_each(|c| self.receive_command(c));
        let u = answer.or(late).map(|c| c.u);
        if let Some(u) = u {
            self.held = u;
            self.silent = 0;
        } else {
            self.silent += 1;
        }
        self.safe_last = self.silent >= MAX_MISSED;
        let applied = if self.safe_last { SAFE_U } else { self.held };
        self.plant.step(applied).unwrap();
    }
}

impl<D: Dynamics> PlantPort<D::State> for PlantProcess<D> {
    type Error = core::convert::Infallible;
    type Failure = core::convert::Infallible;

    fn receive(&mut self) -> Result<Incoming<D::State, Self::Failure>, Self::Error> {
        loop {
            if self.finished {
                return Ok(Incoming::Interrupted);
            }
            let (seq, x, end) = self.publish_state();
            if self.mode == Mode::Lockstep {
                if seq == 0 {
                    // Until it is answered, the plant publishes state 0 again.
                    self.publish_state();
                }
                return Ok(Incoming::State { seq, x });
            }
            if end {
                self.finished = true;
                return Ok(Incoming::End { seq, x });
            }
            if (self.script.delivered)(seq) {
                return Ok(Incoming::State { seq, x });
            }
            self.end_period(None);
        }
    }

    fn publish(&mut self, seq: u64, kind: CommandKind, u: f64) -> Result<(), Self::Error> {
        let c = command_for(self.system, self.dt_ns, seq, kind, u);
        if kind == CommandKind::Finish {
            self.late
                .take()
                .into_iter()
                .for_each(|l| self.receive_command(l));
            self.receive_command(c);
            self.finished = true;
        } else if self.mode == Mode::Lockstep {
            self.receive_command(c);
            self.plant.step(u).unwrap();
        } else if (self.script.late)(seq) {
            self.end_period(None);
            self.late = Some(c);
        } else {
            self.end_period(Some(c));
        }
        Ok(())
    }
}

fn config(set: &[&str]) -> ScenarioConfig {
    let set: Vec<String> = set.iter().map(|s| (*s).to_string()).collect();
    ScenarioConfig::load("double-integrator", None, &set).unwrap()
}

fn model(cfg: &ScenarioConfig) -> DoubleIntegrator {
    DoubleIntegrator::new(cfg.model.u_max).unwrap()
}

/// A recording of the double integrator's run of `cfg` with `policy` at `mode`.
fn record(cfg: &ScenarioConfig, policy: &str, mode: Mode) -> Recorded {
    let mut p = harness::build(model(cfg), cfg, PolicyChoice::parse(policy).unwrap()).unwrap();
    let describe = |role| Timed {
        at: Duration::ZERO,
        msg: RunDescription::of(cfg, mode, role).unwrap(),
    };
    let mut port = PlantProcess {
        plant: Plant::<DoubleIntegrator>::for_scenario(cfg).unwrap(),
        system: SystemId::of(cfg.system),
        dt_ns: zonoreach_contract::ipc::dt_ns(cfg.dt),
        mode,
        script: SCRIPT,
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        end_seq: (cfg.time_limit / cfg.dt).ceil() as u64,
        rec: Recorded {
            run_id: "fast".into(),
            iceoryx2_version: [0, 10, 0],
            plant_descriptions: vec![describe(Role::Plant)],
            controller_descriptions: vec![describe(Role::Controller)],
            ..Recorded::default()
        },
        finished: false,
        held: SAFE_U,
        silent: 0,
        safe_last: false,
        late: None,
    };
    let mut log = RunLog::for_run(cfg.time_limit, cfg.dt, cfg.zonoreach.n_c);
    let Ok(_) = control_loop(
        p.as_mut(),
        &mut port,
        cfg.dt,
        cfg.time_limit,
        &mut log,
        &mut (),
    );
    port.rec
}

/// `zonoreach replay` on `rec`: the descriptions checked, the controller's side and the plant's.
fn replay_all(
    rec: &Recorded,
    cfg: &ScenarioConfig,
    policy: &str,
) -> Result<ReplayReport, ReplayError> {
    let mode = check_scenario(rec, cfg)?;
    let mut p = harness::build(model(cfg), cfg, PolicyChoice::parse(policy).unwrap()).unwrap();
    let mut r = replay(p.as_mut(), rec, cfg, mode)?;
    let plant = replay_plant(model(cfg), rec, cfg, mode, SAFE_U)?;
    r.identical &= plant.identical;
    r.plant = Some(plant);
    Ok(r)
}

/// The three recordings of these tests: lockstep; realtime until the target; realtime until
/// the time limit (the end flag).
fn recordings() -> [(Recorded, ScenarioConfig); 3] {
    let cfg = config(&[]);
    let short = config(&["time_limit=0.9"]);
    [
        (record(&cfg, "time-optimal", Mode::Lockstep), cfg.clone()),
        (record(&cfg, "time-optimal", Mode::Realtime), cfg),
        (record(&short, "time-optimal", Mode::Realtime), short),
    ]
}

#[test]
fn unchanged_recordings_replay_identically_lockstep_and_realtime() {
    for (rec, cfg) in recordings() {
        let r = replay_all(&rec, &cfg, "time-optimal").unwrap();
        let answers = rec.commands.iter().filter(|c| c.msg.kind != 2).count();
        assert!(r.identical, "{}", r.summary());
        assert_eq!((r.steps_compared, r.recorded_steps), (answers, answers));
        assert!(r.recording_complete);
        assert_eq!(r.states_checked, rec.states.len());
        let plant = r.plant.as_ref().unwrap();
        // Lockstep: state 0 was published twice.
        let distinct = rec.states.len() - usize::from(r.mode == Mode::Lockstep);
        assert_eq!(plant.steps_compared, distinct, "{}", r.summary());
    }
    // The realtime script did what it says: missed states, late answers, the safe command,
    // and (the short run) the end flag.
    let [_, (rt, _), (short, _)] = recordings();
    assert!(
        rt.states
            .iter()
            .any(|s| s.msg.flags & PlantState::FLAG_SAFE_COMMAND != 0)
    );
    assert!(rt.commands.len() < rt.states.len() * 3 / 4);
    assert_eq!(
        rt.commands.last().unwrap().msg.kind,
        CommandKind::Finish as u32
    );
    assert_ne!(
        short.states.last().unwrap().msg.flags & PlantState::FLAG_END,
        0
    );
    // The zonoreach policy too (lockstep).
    let cfg = config(&[]);
    let rec = record(&cfg, "zonoreach", Mode::Lockstep);
    let r = replay_all(&rec, &cfg, "zonoreach").unwrap();
    assert!(r.identical, "{}", r.summary());
}

/// `rec` with state record `i` changed by `spoil`.
fn with_state(rec: &Recorded, i: usize, spoil: impl Fn(&mut PlantState)) -> Recorded {
    let mut r = rec.clone();
    spoil(&mut r.states[i].msg);
    r
}

/// `rec` with command record `i` changed by `spoil`.
fn with_command(rec: &Recorded, i: usize, spoil: impl Fn(&mut Command)) -> Recorded {
    let mut r = rec.clone();
    spoil(&mut r.commands[i].msg);
    r
}

/// The record number of the first state `seq` in `rec`.
fn state_record(rec: &Recorded, seq: u64) -> usize {
    rec.states
        .iter()
        .position(|s| s.msg.header.seq == seq)
        .unwrap()
}

/// Whether a recorded command answers or holds state `seq`.
fn answered(rec: &Recorded, seq: u64) -> bool {
    rec.commands.iter().any(|c| c.msg.header.seq == seq)
}

type Spoil = fn(&mut PlantState);

/// The header, dimension, flag and padding faults the controller rejects: the spoil, the
/// words of the reason, the report's key and the field the plant's side names.
const STATE_FAULTS: [(Spoil, &str, &str, &str); 9] = [
    (
        |s| s.header.magic ^= 1,
        "magic 0x4843525b, not the contract's 0x4843525a",
        "magic",
        "magic",
    ),
    (
        |s| s.header.version = 3,
        "contract version 3, not 2",
        "version",
        "version",
    ),
    (
        |s| s.header.system = 2,
        "system pendulum (id 2), not this run's double-integrator (id 1)",
        "system",
        "system",
    ),
    (|s| s.header.seq += 1, "seq ", "sequence", "seq"),
    (
        |s| s.header.sim_time_ns += 1,
        "not seq * dt_ns",
        "time",
        "sim_time_ns",
    ),
    (|s| s.dim = 3, "dim 3, not this run's 2", "value", "dim"),
    (
        |s| s.flags |= 4,
        "flags 0x4: bit(s) 0x4 unknown",
        "reserved",
        "flags",
    ),
    (
        |s| s.x[3] = 1e-300,
        "x[3] = 1e-300 (bits 0x01a56e1fc2f8f359) past dim 2",
        "reserved",
        "x[3]",
    ),
    (
        |s| s.x[1] = f64::NAN,
        "x[1] = NaN, not finite",
        "value",
        "x[1]",
    ),
];

#[test]
fn a_state_the_live_controller_rejects_diverges_naming_the_field_lockstep() {
    let [(rec, cfg), ..] = recordings();
    let i = state_record(&rec, 20);
    assert_eq!(i, 21, "state 0 was published twice");
    for (spoil, words, key, field) in STATE_FAULTS {
        let r = replay_all(&with_state(&rec, i, spoil), &cfg, "time-optimal").unwrap();
        assert!(!r.identical);
        let d = r.divergence.as_ref().unwrap();
        assert!(
            d.reason.contains(words) && d.reason.contains(&format!("[{key}]")),
            "{words}: {}",
            r.summary()
        );
        assert!(
            d.reason.contains("state.iox2 record 21 (seq "),
            "{}",
            d.reason
        );
        assert_eq!(
            (d.step, d.state_record, d.command_record),
            (20, Some(i), Some(20))
        );
        assert_eq!(d.replayed.unwrap().kind, "hold");
        assert_eq!(d.recorded.unwrap().kind, "apply");
        let p = r.plant.as_ref().unwrap().divergence.as_ref().unwrap();
        assert_eq!((p.record, p.field.as_str()), (i, field), "{}", p.reason);
    }
    // What the controller accepts and the plant does not publish: x[0] one bit off, the safe
    // flag (lockstep never sets it). The plant's side names them.
    let spoils: [(Spoil, &str); 2] = [
        (|s| s.x[0] = f64::from_bits(s.x[0].to_bits() ^ 1), "x[0]"),
        (|s| s.flags |= PlantState::FLAG_SAFE_COMMAND, "flags"),
    ];
    for (spoil, field) in spoils {
        let r = replay_all(&with_state(&rec, i, spoil), &cfg, "time-optimal").unwrap();
        assert!(!r.identical, "{field}");
        let p = r.plant.unwrap();
        let d = p.divergence.unwrap();
        assert_eq!((d.seq, d.field.as_str(), p.steps_compared), (20, field, 20));
        assert!(
            d.reason.starts_with(&format!("{field}: recorded ")),
            "{}",
            d.reason
        );
    }
    // The end flag: the live controller ends the run there, without answering.
    let r = replay_all(
        &with_state(&rec, i, |s| s.flags |= PlantState::FLAG_END),
        &cfg,
        "time-optimal",
    )
    .unwrap();
    let d = r.divergence.unwrap();
    assert!(
        d.reason.contains("carries the end flag") && d.replayed.is_none(),
        "{}",
        d.reason
    );
    // A changed state 0 repeat is not a repeat: lockstep takes state 1 next.
    let r = replay_all(&with_state(&rec, 1, |s| s.x[1] = 0.5), &cfg, "time-optimal").unwrap();
    let d = r.divergence.unwrap();
    assert!(
        d.reason.contains("lockstep takes state 1 next [sequence]"),
        "{}",
        d.reason
    );
}

#[test]
fn a_rejected_realtime_state_diverges_whether_or_not_it_was_answered() {
    let [_, (rec, cfg), (short, short_cfg)] = recordings();
    let seqs = 60..rec.states.len() as u64;
    let answered_seq = seqs.clone().find(|&k| answered(&rec, k)).unwrap();
    let unanswered_seq = seqs.clone().find(|&k| !answered(&rec, k)).unwrap();
    for (seq, was_answered) in [(answered_seq, true), (unanswered_seq, false)] {
        let i = state_record(&rec, seq);
        for (spoil, words, key, field) in STATE_FAULTS {
            // Realtime takes any later seq: a state one later is off in its time.
            let moved = key == "sequence";
            let (words, key) = if moved {
                ("not seq * dt_ns", "time")
            } else {
                (words, key)
            };
            let r = replay_all(&with_state(&rec, i, spoil), &cfg, "time-optimal").unwrap();
            assert!(!r.identical, "{words}");
            let d = r.divergence.as_ref().unwrap();
            assert!(
                d.reason.contains(words) && d.reason.contains(&format!("[{key}]")),
                "{}",
                d.reason
            );
            assert_eq!(d.state_record, Some(i));
            assert_eq!(d.replayed.unwrap().kind, "hold");
            // (A state given another seq is taken for the state of that seq.)
            let unanswered = d.reason.contains("the recording has no hold for it");
            assert!(moved || unanswered != was_answered, "{}", d.reason);
            let p = r.plant.as_ref().unwrap().divergence.as_ref().unwrap();
            assert_eq!((p.record, p.field.as_str()), (i, field), "{}", p.reason);
        }
        // x[0] one bit off: the controller may well answer the same (bang-bang), the plant
        // cannot have published it.
        let flip = |s: &mut PlantState| s.x[0] = f64::from_bits(s.x[0].to_bits() ^ 1);
        let r = replay_all(&with_state(&rec, i, flip), &cfg, "time-optimal").unwrap();
        assert!(!r.identical);
        let d = r.plant.unwrap().divergence.unwrap();
        assert_eq!((d.seq, d.field.as_str()), (seq, "x[0]"));
        assert!(d.reason.contains("under none of the"), "{}", d.reason);
    }
    // The safe flag taken off a state the safe command led to, or put on one it did not.
    let safe = rec
        .states
        .iter()
        .position(|s| s.msg.flags & PlantState::FLAG_SAFE_COMMAND != 0)
        .unwrap();
    for i in [safe, safe + 30] {
        let spoil = |s: &mut PlantState| s.flags ^= PlantState::FLAG_SAFE_COMMAND;
        let r = replay_all(&with_state(&rec, i, spoil), &cfg, "time-optimal").unwrap();
        assert!(!r.identical, "{i}");
        assert_eq!(r.plant.unwrap().divergence.unwrap().record, i);
    }
    // The end flag taken off the last state, or put on one before it.
    let last = short.states.len() - 1;
    for (i, field) in [(last, "flags"), (last - 5, "flags")] {
        let spoil = |s: &mut PlantState| s.flags ^= PlantState::FLAG_END;
        let r = replay_all(&with_state(&short, i, spoil), &short_cfg, "time-optimal").unwrap();
        assert!(!r.identical, "{i}");
        let d = r.plant.unwrap().divergence.unwrap();
        assert_eq!((d.record, d.field.as_str()), (i, field));
    }
}

#[test]
fn every_field_of_a_recorded_command_is_compared() {
    type SpoilC = fn(&mut Command);
    let cases: [(SpoilC, &str); 8] = [
        (|c| c.header.magic ^= 1 << 31, "magic"),
        (|c| c.header.version = 1, "version"),
        (|c| c.header.system = 4, "system"),
        (|c| c.header.seq += 1, "seq"),
        (|c| c.header.sim_time_ns ^= 1, "sim_time_ns"),
        (|c| c.kind = CommandKind::Finish as u32, "kind"),
        (|c| c.reserved = 1, "reserved"),
        (|c| c.u = f64::from_bits(c.u.to_bits() ^ 1), "u"),
    ];
    let [(lockstep, cfg), (rt, rt_cfg), _] = recordings();
    for (rec, cfg) in [(&lockstep, &cfg), (&rt, &rt_cfg)] {
        for (spoil, field) in cases {
            let j = 30;
            let r = replay_all(&with_command(rec, j, spoil), cfg, "time-optimal").unwrap();
            assert!(!r.identical, "{field}");
            let d = r.divergence.unwrap();
            assert!(
                d.reason.starts_with("command.iox2 record "),
                "{field}: {}",
                d.reason
            );
            if !(field == "seq" && r.mode == Mode::Realtime) {
                // (A realtime answer to another state is that state's answer, off in its time.)
                assert!(
                    d.reason
                        .starts_with(&format!("command.iox2 record {j}: {field}: ")),
                    "{}",
                    d.reason
                );
            }
        }
    }
    // A recorded hold where this build's controller answers.
    let spoil = |c: &mut Command| {
        c.kind = CommandKind::Hold as u32;
        c.u = 0.0;
    };
    let r = replay_all(&with_command(&lockstep, 30, spoil), &cfg, "time-optimal").unwrap();
    let d = r.divergence.unwrap();
    assert!(
        d.reason
            .contains("the recorded controller rejected state 30 (hold)"),
        "{}",
        d.reason
    );
}

#[test]
fn every_field_of_a_recorded_run_description_is_judged_as_the_handshake_judges_it() {
    type SpoilD = fn(&mut RunDescription);
    let cases: [(SpoilD, &str); 22] = [
        (|d| d.header.magic ^= 1, "magic"),
        (|d| d.header.version = 3, "version"),
        (|d| d.header.system = 2, "system"),
        (|d| d.header.seq = 1, "seq"),
        (|d| d.header.sim_time_ns = 1, "sim_time_ns"),
        (|d| d.role = 3, "role"),
        (|d| d.mode = 2, "mode"),
        (|d| d.dim = 3, "dim"),
        (|d| d.reserved = 1, "reserved"),
        (|d| d.dt_ns += 1, "dt_ns"),
        (|d| d.dt = f64::from_bits(d.dt.to_bits() ^ 1), "dt"),
        (|d| d.u_min = -2.0, "u_min"),
        (|d| d.u_max = 2.0, "u_max"),
        (|d| d.params[0] = 1.0, "mass"),
        (|d| d.params[1] = 1.0, "length"),
        (|d| d.params[2] = -0.0, "damping"),
        (|d| d.params[3] = 9.81, "gravity"),
        (|d| d.params[4] = 1.0, "speed"),
        (|d| d.x0[0] = 0.5000000000000001, "x0[0]"),
        (|d| d.x0[1] = -0.25, "x0[1]"),
        (|d| d.x0[2] = 1.0, "x0[2]"),
        (|d| d.x0[3] = -0.0, "x0[3]"),
    ];
    let [(rec, cfg), ..] = recordings();
    for (spoil, field) in cases {
        for plant in [true, false] {
            let mut r = rec.clone();
            let d = if plant {
                &mut r.plant_descriptions[0].msg
            } else {
                &mut r.controller_descriptions[0].msg
            };
            spoil(d);
            let e = check_scenario(&r, &cfg).unwrap_err().to_string();
            // A controller description's mode is the replay's (the plant's then differs).
            let file = if plant || field == "mode" {
                "plant"
            } else {
                "controller"
            };
            assert!(
                e.contains(&format!("{field}: recorded "))
                    || e.contains(&format!(" has {field} = ")),
                "{file} {field}: {e}"
            );
            assert!(
                e.contains(&format!("{file}-description.iox2 record 0")),
                "{e}"
            );
        }
    }
    let mut r = rec.clone();
    r.plant_descriptions[0].msg.dt_ns += 1;
    assert_eq!(
        check_scenario(&r, &cfg).unwrap_err().to_string(),
        "the recording's plant described another run: dt_ns: recorded 10000001, this replay \
         10000000 (plant-description.iox2 record 0); the live controller of this scenario ends \
         such a run at the handshake (\"run description mismatch: dt_ns: plant 10000001, \
         controller 10000000\")"
    );
    // Every record is judged, not only the first.
    let mut r = rec.clone();
    let mut second = r.plant_descriptions[0];
    second.msg.dt = 0.02;
    r.plant_descriptions.push(second);
    let e = check_scenario(&r, &cfg).unwrap_err().to_string();
    assert!(
        e.contains("dt: recorded 0.02, this replay 0.01 (plant-description.iox2 record 1)"),
        "{e}"
    );
    // None: the live controller never started.
    let mut r = rec;
    r.plant_descriptions.clear();
    assert!(matches!(
        check_scenario(&r, &cfg),
        Err(ReplayError::NoPlantDescription)
    ));
}

/// Every single-bit flip of the messages of `records` (states) and `commands` of `rec`, and of
/// its run descriptions: the replay refuses the recording or does not say identical.
fn every_flip_is_found(rec: &Recorded, cfg: &ScenarioConfig, states: &[usize], commands: &[usize]) {
    use zonoreach_contract::record::{
        command_bytes, description_bytes, parse_command, parse_description, parse_state,
        state_bytes,
    };
    let flips = |bytes: Vec<u8>| {
        (0..bytes.len() * 8).map(move |b| {
            let mut f = bytes.clone();
            f[b / 8] ^= 1 << (b % 8);
            f
        })
    };
    // Not identical: the plant's side (quick) or else the controller's (a replay) differs.
    let found = |r: &Recorded| {
        check_scenario(r, cfg).map_or(true, |mode| {
            replay_plant(model(cfg), r, cfg, mode, SAFE_U).is_ok_and(|p| !p.identical) || {
                let choice = PolicyChoice::parse("time-optimal").unwrap();
                let mut p = harness::build(model(cfg), cfg, choice).unwrap();
                replay(p.as_mut(), r, cfg, mode).map_or(true, |r| !r.identical)
            }
        })
    };
    for &i in states {
        for f in flips(state_bytes(&rec.states[i].msg)) {
            let r = with_state(rec, i, |s| *s = parse_state(&f).unwrap());
            assert!(found(&r), "state record {i}: {:?}", parse_state(&f));
        }
    }
    for &i in commands {
        for f in flips(command_bytes(&rec.commands[i].msg)) {
            let r = with_command(rec, i, |c| *c = parse_command(&f).unwrap());
            assert!(found(&r), "command record {i}: {:?}", parse_command(&f));
        }
    }
    for plant in [true, false] {
        let d = if plant {
            &rec.plant_descriptions[0]
        } else {
            &rec.controller_descriptions[0]
        };
        for f in flips(description_bytes(&d.msg)) {
            let mut r = rec.clone();
            let spoiled = parse_description(&f).unwrap();
            if plant {
                r.plant_descriptions[0].msg = spoiled;
            } else {
                r.controller_descriptions[0].msg = spoiled;
            }
            assert!(check_scenario(&r, cfg).is_err(), "{spoiled:?}");
        }
    }
}

#[test]
fn every_single_bit_flip_of_a_message_is_found() {
    // Short runs: lockstep from near the target, realtime to a time limit of 0.9 s (through
    // the safe command, to the end flag).
    let near = config(&["x0=[0.2, 0.1]"]);
    let lockstep = record(&near, "time-optimal", Mode::Lockstep);
    let last = lockstep.states.len() - 1;
    assert!(last < 80, "{last} states");
    every_flip_is_found(
        &lockstep,
        &near,
        &[1, 21, last],
        &[30, lockstep.commands.len() - 1],
    );
    // Realtime: an answered state, one the controller never saw, one the safe command led to,
    // and the end state.
    let short = config(&["time_limit=0.9"]);
    let rt = record(&short, "time-optimal", Mode::Realtime);
    let a = state_record(&rt, (60..).find(|&k| answered(&rt, k)).unwrap());
    let u = state_record(&rt, (60..).find(|&k| !answered(&rt, k)).unwrap());
    let safe = rt
        .states
        .iter()
        .rposition(|s| s.msg.flags & PlantState::FLAG_SAFE_COMMAND != 0)
        .unwrap();
    let end = rt.states.len() - 1;
    every_flip_is_found(&rt, &short, &[a, u, safe, end], &[30]);
}
