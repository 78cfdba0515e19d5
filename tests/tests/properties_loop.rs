//! Arbitrary settings within their validated ranges run a short closed loop without a panic
//! (proptest, fixed seed): every scenario, both BRT backends where they apply, both replan
//! schedules, every chattering filter, horizons and plan delays across their ranges. A run may
//! end in any status, including `error` with a message (e.g. a BRT box too large for its grid),
//! but never in a panic, and its trajectory is finite.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::cell::Cell;
use zonoreach_controller::closed_loop::Status;
use zonoreach_controller::experiment::simulate_policy;
use zonoreach_controller::harness::PolicyChoice;
use zonoreach_shared::scenario::ScenarioConfig;

fn settings() -> impl Strategy<Value = (&'static str, Vec<String>)> {
    let scenario = prop_oneof![
        Just(("double-integrator", "grid")),
        Just(("double-integrator", "exact")),
        Just(("pendulum", "exact")),
        Just(("pendulum", "grid")),
        Just(("dubins", "exact")),
        Just(("quad-integrator", "exact")),
    ];
    (
        scenario,
        1usize..=128,
        0.0f64..=1.0,
        0.0f64..=1.0,
        prop_oneof![Just("off"), Just("hysteresis"), Just("low-pass")],
        prop_oneof![Just("inline"), Just("planner")],
        prop_oneof![Just("predicted"), Just("newest")],
        0.0f64..=1.0,
        -1.0f64..=1.0,
    )
        .prop_map(
            |((sc, brt), k, nc_frac, delay_frac, chat, replan, from, margin, x0_shift)| {
                let n_c = 1 + ((k - 1) as f64 * nc_frac) as usize;
                let delay = 1 + ((n_c.min(k) - 1) as f64 * delay_frac) as usize;
                let set = vec![
                    format!("zonoreach.brt={brt}"),
                    format!("zonoreach.k={k}"),
                    format!("zonoreach.n_c={n_c}"),
                    format!("zonoreach.plan_delay={delay}"),
                    format!("zonoreach.chattering={chat}"),
                    format!("zonoreach.replan={replan}"),
                    format!("zonoreach.plan_from={from}"),
                    format!("zonoreach.box_margin={margin}"),
                    // Short runs: the property is "no panic", not arrival.
                    "time_limit=0.3".to_owned(),
                    format!("target_radius={}", 0.05 + 0.1 * x0_shift.abs()),
                ];
                (sc, set)
            },
        )
}

#[test]
fn arbitrary_valid_settings_run_a_short_closed_loop_without_a_panic() {
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases: 128,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &[11; 32]),
    );
    let (ran, errors, refused) = (Cell::new(0u32), Cell::new(0u32), Cell::new(0u32));
    let t0 = std::time::Instant::now();
    runner
        .run(&settings(), |(scenario, set)| {
            let Ok(cfg) = ScenarioConfig::load(scenario, None, &set) else {
                // A combination the validation refuses (e.g. the grid backend's k limits).
                refused.set(refused.get() + 1);
                return Ok(());
            };
            let r = std::panic::catch_unwind(|| simulate_policy(&cfg, PolicyChoice::ZonoReach));
            prop_assert!(r.is_ok(), "{scenario} {set:?} panicked");
            match r.unwrap() {
                Ok(e) => {
                    ran.set(ran.get() + 1);
                    if e.outcome.status == Status::Error {
                        errors.set(errors.get() + 1);
                        prop_assert!(e.outcome.message.is_some());
                    }
                    prop_assert!(
                        e.rows.iter().all(|row| row.t.is_finite()
                            && row.u.is_finite()
                            && row.x.iter().all(|v| v.is_finite())),
                        "{scenario} {set:?}: a non-finite row"
                    );
                }
                Err(msg) => {
                    errors.set(errors.get() + 1);
                    prop_assert!(!msg.is_empty());
                }
            }
            Ok(())
        })
        .unwrap();
    println!(
        "128 settings: {} ran ({} of them ended in error, with a message), {} refused by \
         validation, in {:?}",
        ran.get(),
        errors.get(),
        refused.get(),
        t0.elapsed()
    );
    assert!(ran.get() > 24);
}
