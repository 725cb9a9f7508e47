//! What the batch tests share: a batch of `rl_navigation`, and the buffers a step writes.
#![allow(dead_code)]

use swarmsim_envs::{Batch, BatchConfig, EnvError, ObservationSpec, RewardWeights, StepBuffers};

/// `num_envs` worlds of `rl_navigation` on `threads` threads, seed 11.
pub fn config(num_envs: usize, threads: usize, max_steps: Option<u64>) -> BatchConfig {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/rl_navigation.toml");
    BatchConfig {
        scenario_text: std::fs::read_to_string(file).unwrap(),
        file: file.into(),
        num_envs,
        seed: 11,
        threads,
        observation: ObservationSpec {
            sonar: false,
            k_robots: 3,
            k_obstacles: 2,
            ..ObservationSpec::default()
        },
        reward: RewardWeights::default(),
        max_steps,
    }
}

/// The observations, rewards and flags of one batch, as its steps write them.
pub struct Buffers {
    pub obs: Vec<f32>,
    pub rewards: Vec<f32>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
}

impl Buffers {
    /// Zeroed buffers of `batch`'s shape.
    pub fn of(batch: &Batch) -> Self {
        let (n, a, d) = (batch.num_envs(), batch.num_agents(), batch.layout().dim());
        Self {
            obs: vec![0.0; n * a * d],
            rewards: vec![0.0; n * a],
            terminated: vec![false; n * a],
            truncated: vec![false; n],
        }
    }

    /// One step of `batch` under `actions`, written here.
    pub fn step(&mut self, batch: &mut Batch, actions: &[f64]) -> Result<(), EnvError> {
        let out = StepBuffers {
            observations: &mut self.obs,
            rewards: &mut self.rewards,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
        };
        batch.step(actions, out)
    }
}
