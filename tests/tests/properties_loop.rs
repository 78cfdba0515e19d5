//! Arbitrary settings within their validated ranges run a short closed loop without an error
//! (proptest, fixed seed): every scenario, both BRT backends, both replan schedules, every
//! chattering filter, and every numeric setting drawn log-uniformly over the whole range the
//! validation accepts (sign included where it may be negative). A configuration the validation
//! accepts must not then fail inside the loop: no panic, no `error` status, a finite trajectory.
//! Combinations the validation refuses are counted (they must be refused with a message). Both
//! grid precisions are drawn.
//!
//! The run is cut to its first few steps (time_limit lowered to a few dt, which keeps a valid
//! configuration valid): the property is "the loop starts and replans", not arrival.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::cell::Cell;
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_lab::experiment::simulate_policy;
use zonoreach_runtime::closed_loop::Status;
use zonoreach_runtime::harness::PolicyChoice;

/// A value drawn log-uniformly in [10^lo, 10^hi].
fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo..=hi).prop_map(|e| 10f64.powf(e))
}

/// A magnitude in [1e-6, 1e6] with a random sign, or exactly zero.
fn signed() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => (log_uniform(-6.0, 6.0), any::<bool>()).prop_map(|(v, neg)| if neg { -v } else { v }),
        1 => Just(0.0),
    ]
}

fn vector(n: usize) -> impl Strategy<Value = String> {
    proptest::collection::vec(signed(), n).prop_map(|v| {
        let items: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
        format!("[{}]", items.join(","))
    })
}

fn settings() -> impl Strategy<Value = (&'static str, Vec<String>)> {
    let scenario = prop_oneof![
        Just(("double-integrator", 2, "grid")),
        Just(("double-integrator", 2, "exact")),
        Just(("pendulum", 2, "grid")),
        Just(("pendulum", 2, "exact")),
        Just(("pendulum-as-printed", 2, "exact")),
        Just(("dubins", 3, "grid")),
        Just(("dubins", 3, "exact")),
        Just(("quad-integrator", 4, "exact")),
    ];
    scenario.prop_flat_map(|(sc, n, brt)| {
        let states = (vector(n), vector(n), any::<bool>(), any::<bool>());
        let timing = (
            log_uniform(-4.0, 1.78),
            1usize..=128,
            0.0f64..=1.0,
            0.0f64..=1.0,
        );
        let model = (
            log_uniform(-6.0, 6.0),
            log_uniform(-6.0, 6.0),
            log_uniform(-6.0, 6.0),
            log_uniform(-6.0, 6.0),
            log_uniform(-6.0, 6.0),
            log_uniform(-6.0, 6.0),
        );
        let policy = (
            log_uniform(-6.0, 6.0),
            log_uniform(-6.0, 6.0),
            log_uniform(-6.0, 2.0),
            log_uniform(-6.0, 6.0),
            log_uniform(-3.0, 1.0),
            log_uniform(-1.3, 0.0),
            log_uniform(-6.0, 6.0),
            log_uniform(-6.0, 0.0),
            1usize..=64,
        );
        let modes = (
            prop_oneof![Just("off"), Just("hysteresis"), Just("low-pass")],
            prop_oneof![Just("inline"), Just("planner")],
            prop_oneof![Just("predicted"), Just("newest")],
            (prop_oneof![Just("f64"), Just("f32")], any::<bool>()),
            log_uniform(-6.0, 6.0),
            // Which groups of settings to change: all at once rarely passes the validation.
            (any::<bool>(), any::<bool>(), any::<bool>()),
        );
        (Just(sc), states, timing, model, policy, modes).prop_map(
            move |(sc, (x0, target, set_x0, set_target), t, m, p, md)| {
                let (dt, k, nc_frac, delay_frac) = t;
                let n_c = 1 + ((k - 1) as f64 * nc_frac) as usize;
                let delay = 1 + ((n_c - 1) as f64 * delay_frac) as usize;
                let (chat, replan, from, (precision, early_stop), radius, sets) = md;
                let (set_model, set_policy, set_dt) = sets;
                let mut set = vec![
                    format!("zonoreach.brt.backend={brt}"),
                    format!("zonoreach.k={k}"),
                    format!("zonoreach.n_c={n_c}"),
                    format!("zonoreach.schedule.plan_delay={delay}"),
                    format!("zonoreach.chattering.mode={chat}"),
                    format!("zonoreach.schedule.replan={replan}"),
                    format!("zonoreach.schedule.plan_from={from}"),
                    format!("zonoreach.brt.early_stop={early_stop}"),
                    format!("zonoreach.brt.precision={precision}"),
                    format!("target_radius={radius:e}"),
                ];
                if set_x0 {
                    set.push(format!("x0={x0}"));
                }
                if set_target {
                    set.push(format!("target={target}"));
                }
                if set_dt {
                    set.push(format!("dt={dt:e}"));
                }
                if set_model {
                    set.extend(model_settings(m));
                }
                if set_policy {
                    set.extend(policy_settings(p));
                }
                (sc, set)
            },
        )
    })
}

/// A case's `[model]` settings from its draws (u_max, mass, length, damping, gravity, speed).
fn model_settings(m: (f64, f64, f64, f64, f64, f64)) -> [String; 6] {
    let (u_max, mass, length, damping, gravity, speed) = m;
    [
        format!("model.u_max={u_max:e}"),
        format!("model.mass={mass:e}"),
        format!("model.length={length:e}"),
        format!("model.damping={damping:e}"),
        format!("model.gravity={gravity:e}"),
        format!("model.speed={speed:e}"),
    ]
}

/// A case's policy settings from its draws (in the order of [`settings`]' `policy` tuple).
fn policy_settings(p: (f64, f64, f64, f64, f64, f64, f64, f64, usize)) -> [String; 9] {
    let (r_int, r_exact, margin, min_box, factor, cfl, band, alpha, patience) = p;
    [
        format!("zonoreach.brt.intermediate_radius={r_int:e}"),
        format!("zonoreach.brt.exact_intermediate_radius={r_exact:e}"),
        format!("zonoreach.brt.box_margin={margin:e}"),
        format!("zonoreach.brt.min_box_extent={min_box:e}"),
        format!("zonoreach.brt.horizon_factor={factor:e}"),
        format!("zonoreach.brt.cfl={cfl:e}"),
        format!("zonoreach.chattering.hysteresis_band={band:e}"),
        format!("zonoreach.chattering.low_pass_alpha={alpha:e}"),
        format!("zonoreach.unreachable_patience={patience}"),
    ]
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn arbitrary_valid_settings_run_a_short_closed_loop_without_an_error() {
    let cases = 256;
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &[11; 32]),
    );
    let (ran, refused, steps) = (Cell::new(0u32), Cell::new(0u32), Cell::new(0usize));
    let t0 = std::time::Instant::now();
    runner
        .run(&settings(), |(scenario, set)| {
            // Algorithm 1's plan: the adaptive plan's rollout tubes at up to 128 steps and 16
            // stretches make a debug build's case take seconds (its own tests cover it).
            let set: Vec<String> = std::iter::once("zonoreach.plan.preset=paper".to_owned())
                .chain(set)
                .collect();
            let mut cfg = match ScenarioConfig::load(scenario, None, &set) {
                Ok(cfg) => cfg,
                Err(e) => {
                    prop_assert!(!e.message.is_empty());
                    refused.set(refused.get() + 1);
                    return Ok(());
                }
            };
            cfg.time_limit = cfg.time_limit.min(6.0 * cfg.dt);
            prop_assert!(cfg.validate().is_ok());
            let r = std::panic::catch_unwind(|| simulate_policy(&cfg, PolicyChoice::ZonoReach));
            prop_assert!(r.is_ok(), "{scenario} {set:?} panicked");
            let e = r.unwrap();
            prop_assert!(e.is_ok(), "{scenario} {set:?}: {:?}", e.err());
            let e = e.unwrap();
            prop_assert!(
                e.outcome.status != Status::Error,
                "{scenario} {set:?}: a valid configuration failed in the loop: {:?}",
                e.outcome.message
            );
            prop_assert!(
                e.rows.iter().all(|row| row.t.is_finite()
                    && row.u.is_finite()
                    && row.x.iter().all(|v| v.is_finite())),
                "{scenario} {set:?}: a non-finite row"
            );
            ran.set(ran.get() + 1);
            steps.set(steps.get() + e.rows.len());
            Ok(())
        })
        .unwrap();
    println!(
        "{cases} settings: {} ran without an error ({} steps in all), {} refused by the \
         validation with a message, in {:?}",
        ran.get(),
        steps.get(),
        refused.get(),
        t0.elapsed()
    );
    assert!(ran.get() > 32, "too few valid draws to say anything");
}
