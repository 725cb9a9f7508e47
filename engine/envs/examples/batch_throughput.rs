//! Agent-steps per second of a batch of worlds, observations included (the
//! Python VectorEnv's work without Python): `cargo run --release -p
//! swarmsim-envs --example batch_throughput -- [scenario.toml] [worlds] [threads] [steps]`.

use std::time::Instant;

use swarmsim_envs::{Batch, BatchConfig, ObservationSpec, RewardWeights, StepBuffers};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let default = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/rl_navigation.toml");
    let file = args.get(1).map_or(default, String::as_str);
    let worlds: usize = args.get(2).map_or(1000, |a| a.parse().expect("worlds"));
    let threads: usize = args.get(3).map_or(1, |a| a.parse().expect("threads"));
    let steps: usize = args.get(4).map_or(200, |a| a.parse().expect("steps"));
    let config = BatchConfig {
        scenario_text: std::fs::read_to_string(file).expect("scenario file"),
        file: file.into(),
        num_envs: worlds,
        seed: 0,
        threads,
        observation: ObservationSpec {
            k_robots: 3,
            k_obstacles: 3,
            ..ObservationSpec::default()
        },
        reward: RewardWeights::default(),
        max_steps: None,
    };
    let mut batch = Batch::new(swarmsim_runner::engine(), config).expect("batch");
    let (n, a, d) = (batch.num_envs(), batch.num_agents(), batch.layout().dim());
    let mut obs = vec![0.0; n * a * d];
    let (mut rewards, mut terminated, mut truncated) = (vec![0.0; n * a], vec![false; n * a], vec![false; n]);
    batch.reset(Some(0), &mut obs).expect("reset");
    let actions: Vec<f64> = (0..n * a).flat_map(|i| [0.8, ((i % 5) as f64 - 2.0) * 0.5]).collect();
    let started = Instant::now();
    for _ in 0..steps {
        let out = StepBuffers {
            observations: &mut obs,
            rewards: &mut rewards,
            terminated: &mut terminated,
            truncated: &mut truncated,
        };
        batch.step(&actions, out).expect("step");
    }
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "{worlds} worlds x {a} agents, {threads} thread(s), {steps} steps: {:.0} agent-steps/s",
        (n * a * steps) as f64 / seconds
    );
}
