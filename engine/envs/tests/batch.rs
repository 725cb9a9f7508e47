//! A batch repeats exactly: on any thread count, and world `i` alike in
//! batches of any size; a world that ends is reset on the next step.

mod common;

use common::{Buffers, config};
use swarmsim_envs::{Batch, BatchConfig};

/// Observations and rewards of `steps` steps under a fixed action pattern.
fn rollout(config: BatchConfig, steps: usize) -> (Vec<f32>, Vec<f32>, Vec<bool>) {
    let mut batch = Batch::new(swarmsim_runner::engine(), config).unwrap();
    let (n, a) = (batch.num_envs(), batch.num_agents());
    let mut out = Buffers::of(&batch);
    batch.reset(None, &mut out.obs).unwrap();
    let mut trace = (out.obs.clone(), Vec::new(), Vec::new());
    for step in 0..steps {
        // Each agent drives forward and turns by its own pattern.
        let actions: Vec<f64> = (0..n * a)
            .flat_map(|i| [0.6, (((i + step) % 7) as f64 - 3.0) * 0.4])
            .collect();
        out.step(&mut batch, &actions).unwrap();
        trace.0.extend_from_slice(&out.obs);
        trace.1.extend_from_slice(&out.rewards);
        trace.2.extend_from_slice(&out.truncated);
    }
    trace
}

#[test]
fn two_threads_give_the_same_batch_as_one_and_worlds_do_not_depend_on_batch_size() {
    let one = rollout(config(6, 1, Some(40)), 90);
    let two = rollout(config(6, 2, Some(40)), 90);
    assert!(one == two, "the thread count changed a batch");
    assert!(one.1.iter().any(|r| *r != 0.0), "rewards were all zero");
    // Worlds 0 and 1 of a batch of 2 are worlds 0 and 1 of the batch of 6.
    let small = rollout(config(2, 1, Some(40)), 90);
    let (a, d) = (10, 5 + 9 + 6);
    for step in 0..=90 {
        let big = &one.0[step * 6 * a * d..][..2 * a * d];
        assert_eq!(&small.0[step * 2 * a * d..][..2 * a * d], big, "step {step}");
    }
}

#[test]
fn a_truncated_world_resets_on_the_next_step_into_its_next_episode() {
    let mut batch = Batch::new(swarmsim_runner::engine(), config(2, 1, Some(5))).unwrap();
    let (n, a) = (2, batch.num_agents());
    let mut out = Buffers::of(&batch);
    batch.reset(None, &mut out.obs).unwrap();
    let first = out.obs.clone();
    let actions = vec![0.5; n * a * 2];
    for step in 1..=6 {
        out.step(&mut batch, &actions).unwrap();
        assert_eq!(out.truncated, vec![step == 5; n], "step {step}");
    }
    assert_eq!(batch.episode(0), Some(1));
    assert_eq!(batch.world(0).unwrap().step_count(), 0);
    assert_ne!(out.obs, first, "the next episode is seeded anew");
    assert!(out.rewards.iter().all(|r| *r == 0.0), "a reset step earns nothing");
}

#[test]
fn bad_actions_are_refused_with_the_place_named() {
    let mut batch = Batch::new(swarmsim_runner::engine(), config(2, 1, None)).unwrap();
    let (n, a) = (2, batch.num_agents());
    let mut out = Buffers::of(&batch);
    let mut actions = vec![0.1; n * a * 2];
    actions[2 * a + 3] = f64::NAN;
    let err = out.step(&mut batch, &actions).unwrap_err().to_string();
    assert!(err.contains("actions[1, 1, 1] is NaN"), "{err}");
    let none = Batch::new(
        swarmsim_runner::engine(),
        BatchConfig {
            scenario_text: std::fs::read_to_string(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../scenarios/showcase.toml"
            ))
            .unwrap(),
            ..config(1, 1, None)
        },
    );
    assert!(none.err().unwrap().to_string().contains("no robot has"));
}
