use super::*;

fn state(seq: u64) -> PlantState {
    PlantState {
        header: Header::new(SystemId::Dubins, seq, seq * 10_000_000),
        dim: 3,
        flags: 0,
        x: [1.0, 2.0, 0.5, 0.0],
    }
}

const RT: StateRules = StateRules {
    system: SystemId::Dubins,
    dim: 3,
    dt_ns: 10_000_000,
    mode: Mode::Realtime,
};
const LOCKSTEP: StateRules = StateRules {
    mode: Mode::Lockstep,
    ..RT
};

#[test]
fn validation_rejects_each_fault() {
    assert_eq!(check_state(&state(3), &RT, Some(2)), Ok(()));
    let mut s = state(3);
    s.header.magic = 0;
    assert_eq!(check_state(&s, &RT, None), Err(Rejection::Magic));
    let mut s = state(3);
    s.header.version = 9;
    assert_eq!(check_state(&s, &RT, None), Err(Rejection::Version));
    let pendulum = StateRules {
        system: SystemId::Pendulum,
        ..RT
    };
    assert_eq!(
        check_state(&state(3), &pendulum, None),
        Err(Rejection::System)
    );
    assert_eq!(
        check_state(&state(3), &RT, Some(3)),
        Err(Rejection::Sequence)
    );
    assert_eq!(
        check_state(&state(2), &RT, Some(3)),
        Err(Rejection::Sequence)
    );
    let mut s = state(4);
    s.x[1] = f64::NAN;
    assert_eq!(check_state(&s, &RT, None), Err(Rejection::Value));
    let mut s = state(4);
    s.x[2] = f64::INFINITY;
    assert_eq!(check_state(&s, &RT, None), Err(Rejection::Value));
    let two = StateRules { dim: 2, ..RT };
    assert_eq!(check_state(&state(4), &two, None), Err(Rejection::Value));
}

#[test]
fn lockstep_needs_every_state_in_turn_from_zero() {
    // A state 1000 after the last one used to be accepted and end the run at once
    // (time_limit); in lockstep only k + 1 follows k, and the first state is 0.
    assert_eq!(check_state(&state(0), &LOCKSTEP, None), Ok(()));
    assert_eq!(check_state(&state(8), &LOCKSTEP, Some(7)), Ok(()));
    assert_eq!(
        check_state(&state(1007), &LOCKSTEP, Some(7)),
        Err(Rejection::Sequence)
    );
    assert_eq!(
        check_state(&state(3), &LOCKSTEP, None),
        Err(Rejection::Sequence)
    );
    assert_eq!(
        check_state(&state(7), &LOCKSTEP, Some(7)),
        Err(Rejection::Sequence)
    );
    // Realtime takes the newest state: a gap is allowed (counted by the controller).
    assert_eq!(check_state(&state(1007), &RT, Some(7)), Ok(()));
}

#[test]
fn sim_time_is_one_formula_on_states_and_commands() {
    assert_eq!(dt_ns(0.01), 10_000_000);
    assert_eq!(dt_ns(0.05), 50_000_000);
    assert_eq!(sim_time_ns(3, 10_000_000), Some(30_000_000));
    assert_eq!(sim_time_ns(u64::MAX, 2), None);
    let mut s = state(3);
    s.header.sim_time_ns += 1;
    assert_eq!(check_state(&s, &RT, Some(2)), Err(Rejection::Time));
    // The same state at another dt (a plant at dt = 0.05 against a controller at 0.01).
    let other = StateRules {
        dt_ns: dt_ns(0.05),
        ..RT
    };
    assert_eq!(
        check_state(&state(3), &other, Some(2)),
        Err(Rejection::Time)
    );
    let c = Command {
        header: Header::new(SystemId::Dubins, 3, 30_000_000),
        kind: CommandKind::Apply as u32,
        reserved: 0,
        u: 0.5,
    };
    assert_eq!(check_command(&c, SystemId::Dubins, 10_000_000), Ok(()));
    assert_eq!(
        check_command(&c, SystemId::Dubins, 20_000_000),
        Err(Rejection::Time)
    );
}

#[test]
fn padding_reserved_fields_and_unknown_flags_are_rejected() {
    let mut s = state(3);
    s.x[3] = f64::NAN;
    assert_eq!(check_state(&s, &RT, None), Err(Rejection::Reserved));
    let mut s = state(3);
    s.x[3] = -0.0;
    assert_eq!(check_state(&s, &RT, None), Err(Rejection::Reserved));
    let mut s = state(3);
    s.flags = PlantState::FLAG_END | 4;
    assert_eq!(check_state(&s, &RT, None), Err(Rejection::Reserved));
    let mut s = state(3);
    s.flags = PlantState::FLAGS_KNOWN;
    assert_eq!(check_state(&s, &RT, None), Ok(()));
    let c = Command {
        header: Header::new(SystemId::Dubins, 3, 30_000_000),
        kind: CommandKind::Apply as u32,
        reserved: 1,
        u: 0.5,
    };
    assert_eq!(
        check_command(&c, SystemId::Dubins, 10_000_000),
        Err(Rejection::Reserved)
    );
    // Every reason has its own key and name.
    let keys: std::collections::BTreeSet<_> = Rejection::ALL.iter().map(|r| r.key()).collect();
    assert_eq!(keys.len(), REJECTIONS);
}

#[test]
fn an_exact_repeat_is_the_same_bytes_and_timeouts_are_bounded() {
    let s = state(3);
    assert!(s.same_bytes(&state(3)));
    let mut t = state(3);
    t.x[3] = -0.0;
    assert!(
        t == s && !t.same_bytes(&s),
        "-0.0 == 0.0 as floats, not as bytes"
    );
    let mut nan = state(3);
    nan.x[0] = f64::NAN;
    assert!(nan.same_bytes(&nan) && nan != nan);
    assert_eq!(
        parse_timeout_ms("--timeout-ms", "2000"),
        Ok(core::time::Duration::from_millis(2000))
    );
    let e = parse_timeout_ms("--startup-timeout-ms", "99999999999")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--startup-timeout-ms") && e.contains("more than a day"),
        "{e}"
    );
    assert!(parse_timeout_ms("--timeout-ms", "2 s").is_err());
    let zero = parse_timeout_ms("--timeout-ms", "0")
        .unwrap_err()
        .to_string();
    assert!(
        zero.contains("--timeout-ms 0") && zero.contains("at least 1"),
        "{zero}"
    );
}

#[test]
fn service_names_follow_the_run_id() {
    let (s, c) = service_names("rig-7").unwrap();
    assert_eq!(
        (s.as_str(), c.as_str()),
        ("zonoreach/rig-7/state", "zonoreach/rig-7/command")
    );
    assert!(service_names("").is_err());
    assert!(service_names("a/b").is_err());
    assert_eq!(&MAGIC.to_le_bytes(), b"ZRCH");
}

#[test]
fn a_time_limit_is_counted_in_whole_periods() {
    use super::periods_within;
    assert_eq!(periods_within(10.0, 0.01), 1000);
    assert_eq!(periods_within(0.3, 0.01), 30);
    assert_eq!(periods_within(2.5, 0.02), 125);
    assert_eq!(periods_within(0.305, 0.01), 30);
    // Far below any absolute tolerance in seconds.
    assert_eq!(periods_within(1e-10, 1e-12), 100);
    assert_eq!(periods_within(1e-296, 1e-300), 10_000);
    assert_eq!(periods_within(0.001, 0.01), 0);
    assert_eq!(periods_within(1e300, 1e-300), u64::MAX);
    // Brute force against the exact rule on small cases: the largest n with n dt <= T, with
    // T / dt within 1e-9 of a whole number taken as that number.
    for steps in 1..2000_u64 {
        for dt in [0.01, 0.02, 0.005, 0.1, 1e-3] {
            let t = steps as f64 * dt;
            assert_eq!(periods_within(t, dt), steps, "{t} / {dt}");
            assert_eq!(periods_within(t + 0.4 * dt, dt), steps, "{t} + 0.4 dt");
        }
    }
}
