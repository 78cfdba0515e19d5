//! Moving targets: the double integrator and the Dubins car chase a target whose
//! centre moves on a known path (the `double-integrator-chase` and `dubins-chase` presets), with
//! the grid and the exact BRT backends. Each run must reach the moving ball, end inside the ball
//! where it is at the time of the last state, and take a time between the independent reference
//! (`zonoreach_baselines::intercept`) and [`FACTOR`] times it. The table of the
//! book prints with
//! `cargo test --release -p zonoreach-tests --test moving_target -- --nocapture`.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use zonoreach_baselines::intercept;
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_lab::experiment::{simulate_policy, target_distance};
use zonoreach_runtime::harness::PolicyChoice;

/// The controller is not time-optimal: its time to reach is at most this factor times the
/// reference (measured: 1.05 at most, the book).
const FACTOR: f64 = 1.15;

#[test]
fn the_chase_presets_intercept_between_the_reference_and_a_stated_factor_of_it() {
    println!(
        "| scenario | BRT backend | time to reach (s) | reference (s) | ratio | reference method |"
    );
    println!("|---|---|---|---|---|---|");
    for scenario in ["double-integrator-chase", "dubins-chase"] {
        for brt in ["grid", "exact"] {
            let set = [format!("zonoreach.brt.backend={brt}")];
            let config = ScenarioConfig::load(scenario, None, &set).unwrap();
            let e = simulate_policy(&config, PolicyChoice::ZonoReach).unwrap();
            let t = e
                .outcome
                .time_to_reach
                .unwrap_or_else(|| panic!("{scenario} {brt}: {:?}", e.outcome.status));
            // The run ended inside the ball where the target was at that time (not where it
            // started).
            let last = e.rows.last().unwrap();
            assert_eq!(last.t, t);
            let mut at_t = config.clone();
            at_t.target = config.target_at(t).unwrap();
            let n = config.x0.len();
            assert!(target_distance(&at_t, &last.x[..n]) <= config.target_radius);
            // Where the balls at 0 and t do not overlap, it is outside the first.
            if target_distance(&config, &at_t.target) > 2.0 * config.target_radius {
                assert!(target_distance(&config, &last.x[..n]) > config.target_radius);
            }
            let (reference, method) = intercept::reference(&config).unwrap().unwrap();
            // Not before what is possible: the double integrator's reference is the continuous
            // minimum (a lower bound of any sampled run); the Dubins car's is a direct search
            // (an upper bound of the discrete minimum), so its floor is the proven bound.
            let floor = if config.system.name() == "dubins" {
                intercept::dubins_lower_bound(&config).unwrap()
            } else {
                reference
            };
            println!(
                "| {scenario} | {brt} | {t:.2} | {reference:.3} | {:.3} | {method} |",
                t / reference
            );
            assert!(
                t >= floor - 1e-9,
                "{scenario} {brt}: {t} s before {floor} s"
            );
            assert!(
                t <= FACTOR * reference,
                "{scenario} {brt}: {t} s, more than {FACTOR} x {reference} s"
            );
        }
    }
}
