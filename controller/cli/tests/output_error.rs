//! The output-error refinement of the identified fits (`identify.output_error`) in
//! closed loop, on the Dubins car under the uncertainty issue's sensor noise and speed mismatch,
//! with no model (the controller is told only the noise's standard deviations).

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_lab::experiment::simulate;
use zonoreach_runtime::closed_loop::Status;

/// Seeds 0-9 on the exact backend: the runs that reach, and the median over runs of each run's
/// p50 relative error of A_d against the model's exact ZOH at the same state and input.
fn noisy_dubins(output_error: usize) -> (usize, f64) {
    let mut reached = 0;
    let mut errors = Vec::new();
    for seed in 0..10 {
        let set: Vec<String> = [
            "zonoreach.model=identified",
            "zonoreach.brt.backend=exact",
            "zonoreach.identify.noise=[0.005773502691896258,0.005773502691896258,0.011547005383792516]",
            "plant.noise.kind=uniform",
            "plant.noise.level=[0.01,0.01,0.02]",
            "plant.mismatch.speed=1.1",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([
            format!("plant.seed={seed}"),
            format!("zonoreach.identify.output_error={output_error}"),
        ])
        .collect();
        let e = simulate(&ScenarioConfig::load("dubins", None, &set).unwrap()).unwrap();
        reached += usize::from(e.outcome.status == Status::Reached);
        let identify = e.identify.unwrap();
        // Refined at the replans after the first few, none failing.
        assert_eq!(identify.refined_fits > 0, output_error > 0, "seed {seed}");
        assert_eq!(identify.refine_failures, 0, "seed {seed}");
        errors.push(identify.accuracy.unwrap().a_d.p50);
    }
    errors.sort_by(f64::total_cmp);
    (reached, (errors[4] + errors[5]) / 2.0)
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn the_output_error_refinement_makes_the_noisy_dubins_cars_fits_more_accurate() {
    // Measured: 2 of 10 reach with the equation-error fit alone (A_d's error 4.1 %), 7 with
    // three Gauss-Newton steps (1.5 %); the book, "The output-error refinement".
    let (ee_reached, ee) = noisy_dubins(0);
    let (oe_reached, oe) = noisy_dubins(3);
    eprintln!(
        "noisy Dubins, exact, no model: equation error {ee_reached}/10 reach, A_d error {ee:.4}; \
         output error {oe_reached}/10, {oe:.4}"
    );
    assert!(
        oe < 0.6 * ee,
        "A_d error: output error {oe}, equation error {ee}"
    );
    assert!(
        oe_reached >= ee_reached + 3,
        "reached: output error {oe_reached}, equation error {ee_reached}"
    );
}

/// Seeds 0-9 on the grid backend with the output-error refinement, from the preset's start and
/// its mirror image: the runs that reach, of 20.
fn noisy_dubins_both_starts(extra: &[&str]) -> usize {
    let mut reached = 0;
    for x0 in [
        "[-2,0.5,0.5235987755982989]",
        "[-2,-0.5,-0.5235987755982989]",
    ] {
        for seed in 0..10 {
            let set: Vec<String> = [
                "zonoreach.model=identified",
                "zonoreach.brt.backend=grid",
                "zonoreach.identify.noise=[0.005773502691896258,0.005773502691896258,0.011547005383792516]",
                "zonoreach.identify.output_error=3",
                "plant.noise.kind=uniform",
                "plant.noise.level=[0.01,0.01,0.02]",
                "plant.mismatch.speed=1.1",
            ]
            .iter()
            .chain(extra)
            .map(|s| s.to_string())
            .chain([format!("plant.seed={seed}"), format!("x0={x0}")])
            .collect();
            let e = simulate(&ScenarioConfig::load("dubins", None, &set).unwrap()).unwrap();
            reached += usize::from(e.outcome.status == Status::Reached);
        }
    }
    reached
}

#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored"]
fn held_state_columns_and_a_longer_start_up_make_more_noisy_dubins_runs_reach() {
    // Measured: 15 of 20 reach with the refinement alone, 19 with A_d's state columns held at
    // the identity for the first 46 transitions after an 8-step start-up (the book, "Held state
    // columns"): the first fits then cannot turn the car the wrong way on noise in A_d.
    let refined = noisy_dubins_both_starts(&[]);
    let held = noisy_dubins_both_starts(&[
        "zonoreach.identify.state_after=46",
        "zonoreach.identify.startup_steps=8",
    ]);
    eprintln!("noisy Dubins, grid, no model, both starts: refined {refined}/20, held {held}/20");
    assert!(held >= 18, "held: {held} of 20 reach");
    assert!(held >= refined + 3, "held {held}, refined alone {refined}");
}
