use std::prelude::rust_2024::*;

use super::{RolloutChoice, Warm};

fn choice(nominal: usize, holds: bool, arrival: usize, distance: f64) -> RolloutChoice {
    RolloutChoice {
        stretch: 1,
        nominal,
        holds,
        arrival,
        distance,
        arrival_s: f64::INFINITY,
    }
}

#[test]
fn a_tube_that_holds_the_goal_wins_and_the_warm_start_keeps_its_hold() {
    let far = choice(1, false, 10, 0.5);
    let near = choice(2, false, 30, 0.2);
    let soon = choice(3, true, 20, 0.0);
    let late = choice(1, true, 40, 0.0);
    let warm = choice(0, true, 60, 0.0);
    // Neither holds: the closer one.
    assert!(near.better_than(&far) && !far.better_than(&near));
    // One holds: it wins, however far the other's closest approach.
    assert!(soon.better_than(&near) && !near.better_than(&soon));
    // Both hold: the sooner, unless the later one is the warm start.
    assert!(soon.better_than(&late) && !late.better_than(&soon));
    assert!(warm.better_than(&soon) && !soon.better_than(&warm));
    // Ties do not replace the tube kept first.
    assert!(!far.better_than(&far) && !soon.better_than(&soon));
}

#[test]
fn the_warm_start_carries_the_plan_on_from_the_new_state() {
    // Three inputs of two periods each, the new plan 3 periods after the old one's state.
    let mut inputs = [0.0; 8];
    inputs[..3].copy_from_slice(&[1.0, 2.0, 3.0]);
    let w = Warm::<8> {
        inputs,
        len: 3,
        after: None,
        stretch: 2,
        shift: 3,
    };
    // Periods 3, 4, 5, 6, ... of the old plan: inputs 2, 3, 3 (held past the end), ...
    let per_period: Vec<f64> = (0..5).map(|t| w.at(t, 1)).collect();
    assert_eq!(per_period, [2.0, 3.0, 3.0, 3.0, 3.0]);
    // At four periods a step: periods 3 and 7.
    assert_eq!((w.at(0, 4), w.at(1, 4)), (2.0, 3.0));
    // With the time-to-go metric, the middle input past the end.
    let w = Warm::<8> {
        after: Some(0.5),
        ..w
    };
    let per_period: Vec<f64> = (0..5).map(|t| w.at(t, 1)).collect();
    assert_eq!(per_period, [2.0, 3.0, 3.0, 0.5, 0.5]);
}

#[test]
fn ranked_by_time_to_go_the_warm_start_keeps_its_plan_within_the_margin() {
    let ranked = |nominal: usize, arrival_s: f64| RolloutChoice {
        arrival_s,
        ..choice(nominal, false, 10, 1.0)
    };
    let warm = ranked(0, 3.0);
    // Another nominal replaces the plan carried on only when sooner by the margin.
    assert!(!ranked(1, 3.0 - 0.5 * super::COMMIT_MARGIN_S).better_than(&warm));
    assert!(ranked(1, 3.0 - 2.0 * super::COMMIT_MARGIN_S).better_than(&warm));
    // The warm start replaces a held nominal when sooner at all.
    assert!(warm.better_than(&ranked(2, 3.0 + 1e-6)));
    assert!(!warm.better_than(&ranked(2, 3.0 - 1e-6)));
    // The warm start of a coarser stretch does not replace it within the margin either.
    let coarse = RolloutChoice {
        stretch: 4,
        ..ranked(0, 3.0 - 0.5 * super::COMMIT_MARGIN_S)
    };
    assert!(!coarse.better_than(&warm));
    // Between the held nominals, the sooner; the distance no longer decides.
    assert!(ranked(1, 2.0).better_than(&ranked(2, 2.5)));
    assert!(!ranked(2, 2.5).better_than(&ranked(1, 2.0)));
    // A tube that holds the goal still wins.
    assert!(choice(3, true, 50, 0.0).better_than(&ranked(1, 0.1)));
}
