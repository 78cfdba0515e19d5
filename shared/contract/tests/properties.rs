//! Property tests where bad input enters the rig (proptest, fixed seed and case counts, so a
//! run is reproducible): arbitrary bytes as a `PlantState` or a `Command` (the validation never
//! panics, never accepts a non-finite value, and names the first rule broken), and arbitrary
//! `--set` strings for a scenario (a typed error or a valid configuration, never a panic).

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::cell::Cell;
use zonoreach_contract::ipc::{
    self, CONTRACT_VERSION, Command, CommandKind, MAGIC, PlantState, Rejection, SystemId,
};
use zonoreach_contract::scenario::ScenarioConfig;

/// A runner with a fixed seed: the same cases on every run.
fn runner(cases: u32) -> TestRunner {
    TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]),
    )
}

/// A value of `T` from raw bytes. Sound for the contract's messages: `repr(C)` structs of
/// integers and f64s, for which every bit pattern is a value.
fn from_bytes<T: Copy>(bytes: &[u8]) -> T {
    assert_eq!(bytes.len(), core::mem::size_of::<T>());
    // SAFETY: the length is checked; read_unaligned has no alignment requirement; every bit
    // pattern is a valid PlantState / Command (integer and f64 fields only).
    unsafe { core::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) }
}

/// Bytes that are mostly a valid message with a few fields scrambled, or fully random.
fn message_bytes<T: Copy>(valid: T) -> impl Strategy<Value = Vec<u8>> {
    let n = core::mem::size_of::<T>();
    // SAFETY: reading the bytes of a plain repr(C) value.
    let base: Vec<u8> =
        unsafe { core::slice::from_raw_parts((&raw const valid).cast::<u8>(), n) }.to_vec();
    prop_oneof![
        proptest::collection::vec(any::<u8>(), n),
        proptest::collection::vec((0..n, any::<u8>()), 0..6).prop_map(move |edits| {
            let mut b = base.clone();
            for (i, v) in edits {
                b[i] = v;
            }
            b
        }),
    ]
}

#[test]
fn arbitrary_bytes_as_a_state_are_classified_and_never_accepted_non_finite() {
    let system = SystemId::Pendulum;
    let valid = PlantState {
        header: ipc::Header::new(system, 5, 50_000_000),
        dim: 2,
        flags: 0,
        x: [0.1, -0.2, 0.0, 0.0],
    };
    let accepted = Cell::new(0u32);
    let by_reason: [Cell<u32>; ipc::REJECTIONS] = Default::default();
    let rules = ipc::StateRules {
        system,
        dim: 2,
        dt_ns: 10_000_000,
        mode: ipc::Mode::Realtime,
    };
    runner(4096)
        .run(
            &(message_bytes(valid), any::<Option<u8>>()),
            |(bytes, last)| {
                let s: PlantState = from_bytes(&bytes);
                let last = last.map(u64::from);
                match ipc::check_state(&s, &rules, last) {
                    Ok(()) => {
                        accepted.set(accepted.get() + 1);
                        prop_assert_eq!(s.header.magic, MAGIC);
                        prop_assert_eq!(s.header.version, CONTRACT_VERSION);
                        prop_assert_eq!(s.header.system, system as u16);
                        prop_assert_eq!(s.dim, 2);
                        prop_assert!(s.x[..2].iter().all(|v| v.is_finite()));
                        prop_assert!(last.is_none_or(|l| s.header.seq > l));
                        prop_assert_eq!(s.header.sim_time_ns, s.header.seq * 10_000_000);
                        prop_assert!(s.x[2..].iter().all(|v| v.to_bits() == 0));
                        prop_assert_eq!(s.flags & !PlantState::FLAGS_KNOWN, 0);
                    }
                    Err(r) => {
                        by_reason[r.index()].set(by_reason[r.index()].get() + 1);
                        // The reason is the first rule broken, in the contract's order
                        // (shared/IPC-CONTRACT.md, "Protocol", item 2), judged here apart.
                        let h = &s.header;
                        let first_broken = if h.magic != MAGIC {
                            Rejection::Magic
                        } else if h.version != CONTRACT_VERSION {
                            Rejection::Version
                        } else if h.system != system as u16 {
                            Rejection::System
                        } else if last.is_some_and(|l| h.seq <= l) {
                            Rejection::Sequence
                        } else if h.seq.checked_mul(10_000_000) != Some(h.sim_time_ns) {
                            Rejection::Time
                        } else if s.dim != 2 || !s.x[..2].iter().all(|v| v.is_finite()) {
                            Rejection::Value
                        } else {
                            Rejection::Reserved
                        };
                        prop_assert_eq!(r, first_broken);
                    }
                }
                Ok(())
            },
        )
        .unwrap();
    let by_reason = by_reason.map(|c| c.get());
    let accepted = accepted.get();
    println!("4096 states: {accepted} accepted, rejected by reason {by_reason:?}");
    assert!(accepted > 0 && by_reason.iter().filter(|&&n| n > 0).count() >= 3);
}

#[test]
fn arbitrary_bytes_as_a_command_are_classified_and_never_accepted_non_finite() {
    let system = SystemId::Dubins;
    let valid = Command {
        header: ipc::Header::new(system, 9, 90_000_000),
        kind: CommandKind::Apply as u32,
        reserved: 0,
        u: 0.5,
    };
    let accepted = Cell::new(0u32);
    runner(4096)
        .run(&message_bytes(valid), |bytes| {
            let c: Command = from_bytes(&bytes);
            if ipc::check_command(&c, system, 10_000_000).is_ok() {
                accepted.set(accepted.get() + 1);
                prop_assert!(c.u.is_finite());
                prop_assert!(c.kind <= CommandKind::Hold as u32);
                prop_assert_eq!(c.header.magic, MAGIC);
                prop_assert_eq!(c.reserved, 0);
                prop_assert!(
                    c.kind == CommandKind::Hold as u32
                        || c.header.seq.checked_mul(10_000_000) == Some(c.header.sim_time_ns)
                );
            }
            Ok(())
        })
        .unwrap();
    let accepted = accepted.get();
    println!("4096 commands: {accepted} accepted");
    assert!(accepted > 0);
}

/// Keys of the scenario, and values of every shape (numbers, huge and tiny, signs, NaN, words,
/// arrays, tables, broken TOML).
fn set_string() -> impl Strategy<Value = String> {
    let key = prop_oneof![
        Just("dt".to_owned()),
        Just("time_limit".to_owned()),
        Just("x0".to_owned()),
        Just("target".to_owned()),
        Just("target_radius".to_owned()),
        Just("model.u_max".to_owned()),
        Just("model.damping".to_owned()),
        Just("zonoreach.k".to_owned()),
        Just("zonoreach.n_c".to_owned()),
        Just("zonoreach.schedule.plan_delay".to_owned()),
        Just("zonoreach.brt.box_margin".to_owned()),
        Just("zonoreach.brt.backend".to_owned()),
        Just("zonoreach.chattering.mode".to_owned()),
        Just("zonoreach.schedule.replan".to_owned()),
        "[a-z_.]{1,20}",
    ];
    let value = prop_oneof![
        any::<f64>().prop_map(|v| format!("{v:e}")),
        any::<i64>().prop_map(|v| v.to_string()),
        Just("1e400".to_owned()),
        Just("nan".to_owned()),
        Just("-inf".to_owned()),
        Just("[0.1, 0.2]".to_owned()),
        Just("[1e308, 1e308, 1e308]".to_owned()),
        Just("{ a = 1 }".to_owned()),
        "[a-z-]{0,12}",
        "\\PC{0,16}",
    ];
    (key, value).prop_map(|(k, v)| format!("{k}={v}"))
}

#[test]
fn arbitrary_set_strings_give_a_typed_error_or_a_valid_configuration() {
    let valid = Cell::new(0u32);
    let refused = Cell::new(0u32);
    let t0 = std::time::Instant::now();
    runner(3000)
        .run(
            &(
                prop_oneof![
                    Just("double-integrator"),
                    Just("pendulum"),
                    Just("dubins"),
                    Just("quad-integrator")
                ],
                proptest::collection::vec(set_string(), 1..4),
            ),
            |(scenario, set)| {
                match ScenarioConfig::load(scenario, None, &set) {
                    Ok(c) => {
                        valid.set(valid.get() + 1);
                        // What load accepts is what validation accepts, and the model builds.
                        prop_assert!(c.model().is_ok());
                        prop_assert!(c.dt > 0.0 && c.dt.is_finite());
                        prop_assert!(c.time_limit / c.dt <= 1e6);
                        prop_assert!(c.zonoreach.n_c <= c.zonoreach.k);
                    }
                    Err(e) => {
                        refused.set(refused.get() + 1);
                        prop_assert!(!e.to_string().is_empty());
                    }
                }
                Ok(())
            },
        )
        .unwrap();
    let (valid, refused) = (valid.get(), refused.get());
    println!(
        "3000 --set lists: {valid} valid, {refused} refused with a typed error, in {:?}",
        t0.elapsed()
    );
    assert!(valid > 0 && refused > 0);
}
