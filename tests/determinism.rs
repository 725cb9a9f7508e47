//! The same scenario and seed give the same state after every step, on any
//! thread count and in any spawn order.

mod common;

use common::*;
use swarmsim_core::sim::{SimOptions, SpawnOrder};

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

#[test]
fn leaving_the_robot_index_unread_after_collisions_changes_nothing() {
    use swarmsim_core::index::RobotIndexReaders;
    use swarmsim_core::sim::Simulation;
    // Go-to-goal robots jam (collisions block) and nothing reads the index
    // between steps, so the engine skips moving them back in it.
    let scenario = parse(&crowd(400, 150));
    let engine = engine();
    let run = |force_update: bool| {
        let mut sim = Simulation::new(&engine, &scenario, SimOptions::default()).expect("starts");
        assert_eq!(*sim.world().resource::<RobotIndexReaders>(), RobotIndexReaders(false));
        if force_update {
            sim.world_mut().insert_resource(RobotIndexReaders(true));
        }
        let mut hashes = Vec::new();
        let mut moved_back = 0;
        while !sim.is_finished() {
            sim.step();
            hashes.push(sim.state_hash());
            moved_back += sim.world().resource::<swarmsim_core::index::RobotsMovedBack>().0.len();
        }
        (hashes, moved_back)
    };
    let (skipped, moved_back) = run(false);
    let (updated, _) = run(true);
    assert!(moved_back > 1000, "the scene should jam: {moved_back} moves back");
    assert_eq!(first_difference(&skipped, &updated), None);
}

#[test]
fn a_change_between_steps_leaves_the_last_steps_hash_alone() {
    use swarmsim_core::components::Pose;
    use swarmsim_core::sim::Simulation;
    // The hash is worked out when first read: an edit made through
    // `world_mut` before that read must not leak into the step before's hash.
    let scenario = parse(&crowd(50, 20));
    let engine = engine();
    let mut reference = Simulation::new(&engine, &scenario, SimOptions::default()).expect("starts");
    let mut edited = Simulation::new(&engine, &scenario, SimOptions::default()).expect("starts");
    for _ in 0..5 {
        reference.step();
        edited.step();
    }
    let world = edited.world_mut();
    let mut poses = world.query::<&mut Pose>();
    for mut pose in poses.iter_mut(world) {
        pose.position.x += 1.0;
    }
    assert_eq!(edited.state_hash(), reference.state_hash());
    edited.step();
    reference.step();
    assert_ne!(
        edited.state_hash(),
        reference.state_hash(),
        "the edit moved every robot"
    );
}
