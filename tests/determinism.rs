//! The same scenario and seed give the same state after every step, on any
//! thread count and in any spawn order.

mod common;

use common::*;
use swarmsim_engine::sim::{SimOptions, SpawnOrder};

#[test]
fn one_and_four_threads_give_identical_step_hashes() {
    let scenario = parse(&crowd(3000, 120));
    let one = step_hashes(
        &scenario,
        SimOptions {
            threads: 1,
            ..Default::default()
        },
    );
    let again = step_hashes(
        &scenario,
        SimOptions {
            threads: 1,
            ..Default::default()
        },
    );
    let four = step_hashes(
        &scenario,
        SimOptions {
            threads: 4,
            ..Default::default()
        },
    );
    assert_eq!(one.len(), 120);
    assert_eq!(first_difference(&one, &again), None, "two runs on one thread differ");
    assert_eq!(first_difference(&one, &four), None, "1 and 4 threads differ");
    // The hashes change as the robots move: a constant would also "match".
    assert!(one.windows(2).all(|w| w[0] != w[1]));
}

#[test]
fn spawn_order_does_not_change_results() {
    let scenario = parse(&crowd(400, 150));
    let base = step_hashes(&scenario, SimOptions::default());
    for order in [SpawnOrder::Reversed, SpawnOrder::Shuffled(1), SpawnOrder::Shuffled(2)] {
        let other = step_hashes(
            &scenario,
            SimOptions {
                spawn_order: order,
                ..Default::default()
            },
        );
        assert_eq!(
            first_difference(&base, &other),
            None,
            "spawn order {order:?} changed the run"
        );
    }
}

#[test]
fn a_different_seed_gives_a_different_run() {
    let a = parse(&crowd(50, 20));
    let b = parse(&crowd(50, 20).replace("seed = 11", "seed = 12"));
    assert_ne!(
        step_hashes(&a, SimOptions::default()),
        step_hashes(&b, SimOptions::default())
    );
}
