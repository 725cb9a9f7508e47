//! Many independent worlds of one scenario, stepped together across threads.
//! World `i`'s episode `e` is seeded from (seed, i, e) alone, so a batch
//! repeats exactly whatever the thread count, and world `i` is the same in a
//! batch of any size. A world that ended is reset on the next step
//! (Gymnasium's next-step autoreset).

use rayon::prelude::*;
use swarmsim_core::hashing::StableHasher;
use swarmsim_core::prelude::*;
use swarmsim_core::scenario::{Overrides, Scenario};

use crate::agents::{Agent, agents_of, command_action};
use crate::error::EnvError;
use crate::observation::{ObservationLayout, ObservationSpec, goal_of};
use crate::reward::{RewardWeights, Track};

/// What a batch runs.
#[derive(Clone, Debug)]
pub struct BatchConfig {
    /// The scenario's text.
    pub scenario_text: String,
    /// The scenario's file name, for messages.
    pub file: String,
    /// How many worlds.
    pub num_envs: usize,
    /// The batch's seed.
    pub seed: u64,
    /// Threads the worlds are spread over.
    pub threads: usize,
    /// What each agent observes.
    pub observation: ObservationSpec,
    /// How a step is rewarded.
    pub reward: RewardWeights,
    /// Episode length in steps (the scenario's `max_steps` without it).
    pub max_steps: Option<u64>,
}

/// The caller's buffers one step writes: `num_envs * num_agents` rows.
pub struct StepBuffers<'a> {
    /// Observations, `num_envs * num_agents * obs_dim`.
    pub observations: &'a mut [f32],
    /// Rewards, `num_envs * num_agents`.
    pub rewards: &'a mut [f32],
    /// Whether each agent has reached its goal or been halted, `num_envs * num_agents`.
    pub terminated: &'a mut [bool],
    /// Whether each world hit its step limit, `num_envs`.
    pub truncated: &'a mut [bool],
}

/// One world of the batch and its episode bookkeeping.
struct EnvWorld {
    index: u64,
    sim: Simulation,
    agents: Vec<Agent>,
    tracks: Vec<Track>,
    episode: u64,
    ended: bool,
}

/// Independent worlds of one scenario with the same agents.
pub struct Batch {
    engine: Engine,
    config: BatchConfig,
    worlds: Vec<EnvWorld>,
    layout: ObservationLayout,
    agents: Vec<Agent>,
    max_steps: u64,
    pool: Option<rayon::ThreadPool>,
    /// Neither reset nor stepped since the worlds were built at episode 0:
    /// the first reset without a seed keeps them.
    pristine: bool,
}

/// The seed of world `index`'s episode `episode` in a batch seeded `seed`.
pub fn world_seed(seed: u64, index: u64, episode: u64) -> u64 {
    StableHasher::new(seed)
        .write_bytes(b"batch_world")
        .write_u64(index)
        .write_u64(episode)
        .finish()
}

impl Batch {
    /// Builds the worlds (each at the start of its first episode).
    pub fn new(engine: Engine, config: BatchConfig) -> Result<Self, EnvError> {
        if config.num_envs == 0 {
            return Err(EnvError::BadInput("num_envs must be at least 1".into()));
        }
        if config.threads == 0 {
            return Err(EnvError::BadInput("threads must be at least 1".into()));
        }
        config.observation.validate()?;
        config.reward.validate()?;
        // World 0 is built first: it tells the agents and the layout, and it is kept.
        let mut first = Self::build(&engine, &config, 0, 0)?;
        let agents = first.agents.clone();
        if agents.is_empty() {
            return Err(EnvError::NoAgents { file: config.file });
        }
        let layout = config.observation.layout(first.sim.world_mut(), &agents);
        let max_steps = first.sim.scenario().max_steps;
        let pool = if config.threads > 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(config.threads)
                    .build()
                    .map_err(|e| EnvError::BadInput(format!("cannot start {} threads: {e}", config.threads)))?,
            )
        } else {
            None
        };
        let mut batch = Self {
            engine,
            config,
            worlds: Vec::new(),
            layout,
            agents,
            max_steps,
            pool,
            pristine: true,
        };
        let per_task = batch.worlds_per_task();
        let rest = batch.in_pool(|engine, config| {
            (1..config.num_envs)
                .into_par_iter()
                .with_min_len(per_task)
                .map(|i| Self::build(engine, config, i as u64, 0))
                .collect::<Result<Vec<_>, _>>()
        })?;
        batch.worlds = std::iter::once(first).chain(rest).collect();
        Ok(batch)
    }

    fn build(engine: &Engine, config: &BatchConfig, index: u64, episode: u64) -> Result<EnvWorld, EnvError> {
        let overrides = Overrides {
            seed: Some(world_seed(config.seed, index, episode)),
            max_steps: config.max_steps,
        };
        let scenario: Scenario = engine.parse(&config.scenario_text, &config.file, overrides)?;
        let mut sim = Simulation::new(engine, &scenario, SimOptions::with_threads(1))?;
        let agents = agents_of(sim.world_mut());
        let tracks = agents
            .iter()
            .map(|a| {
                Track::new(
                    sim.world()
                        .get::<RobotMeasures>(a.entity)
                        .expect("robots have measures"),
                )
            })
            .collect();
        Ok(EnvWorld {
            index,
            sim,
            agents,
            tracks,
            episode,
            ended: false,
        })
    }

    /// The least worlds a task takes: all of them, on the calling thread,
    /// when the batch has one thread. Unsplit, a parallel loop runs where it
    /// is called; split, it would go to rayon's global pool of every core.
    fn worlds_per_task(&self) -> usize {
        if self.pool.is_some() { 1 } else { usize::MAX }
    }

    fn in_pool<R: Send>(&self, f: impl FnOnce(&Engine, &BatchConfig) -> R + Send) -> R {
        match &self.pool {
            Some(pool) => pool.install(|| f(&self.engine, &self.config)),
            None => f(&self.engine, &self.config),
        }
    }

    /// Worlds in the batch.
    pub fn num_envs(&self) -> usize {
        self.config.num_envs
    }

    /// Agents per world.
    pub fn num_agents(&self) -> usize {
        self.agents.len()
    }

    /// The agents of every world (world 0's, which all share).
    pub fn agents(&self) -> &[Agent] {
        &self.agents
    }

    /// The observation row's layout.
    pub fn layout(&self) -> &ObservationLayout {
        &self.layout
    }

    /// Episode length, steps.
    pub fn max_steps(&self) -> u64 {
        self.max_steps
    }

    /// World `i`'s simulation.
    pub fn world(&self, i: usize) -> Option<&Simulation> {
        self.worlds.get(i).map(|w| &w.sim)
    }

    /// World `i`'s simulation, to read its state.
    pub fn world_mut(&mut self, i: usize) -> Option<&mut Simulation> {
        self.worlds.get_mut(i).map(|w| &mut w.sim)
    }

    /// World `i`'s episode count (0 for the first).
    pub fn episode(&self, i: usize) -> Option<u64> {
        self.worlds.get(i).map(|w| w.episode)
    }

    /// Resets every world and writes the first observations. With `seed` the
    /// batch is re-seeded and every world starts its episode 0; without, every
    /// world starts its next episode (the first reset after building starts episode 0).
    pub fn reset(&mut self, seed: Option<u64>, observations: &mut [f32]) -> Result<(), EnvError> {
        self.check_len("observations", observations.len(), self.num_envs() * self.row_floats())?;
        if let Some(seed) = seed {
            self.config.seed = seed;
        }
        let next = seed.is_none() && !self.pristine;
        // The first reset without a seed finds every world already at its start.
        let rebuild = seed.is_some() || next;
        self.pristine = false;
        let row = self.row_floats();
        let mut worlds = std::mem::take(&mut self.worlds);
        let layout = &self.layout;
        let per_task = self.worlds_per_task();
        let result = self.in_pool(|engine, config| {
            worlds
                .par_iter_mut()
                .zip(observations.par_chunks_mut(row))
                .with_min_len(per_task)
                .try_for_each(|(world, obs)| {
                    if rebuild {
                        let episode = if next { world.episode + 1 } else { 0 };
                        *world = Self::build(engine, config, world.index, episode)?;
                    }
                    config
                        .observation
                        .observe(world.sim.world(), &world.agents, layout, obs);
                    Ok(())
                })
        });
        self.worlds = worlds;
        result
    }

    /// Steps every world with `actions` (per agent (v, omega), or (ux, uy) for a
    /// point-velocity robot; `num_envs * num_agents * 2`),
    /// resetting those that ended on the previous step instead.
    pub fn step(&mut self, actions: &[f64], out: StepBuffers<'_>) -> Result<(), EnvError> {
        let (n, a) = (self.num_envs(), self.num_agents());
        self.check_len("actions", actions.len(), n * a * 2)?;
        self.check_len("observations", out.observations.len(), n * self.row_floats())?;
        self.check_len("rewards", out.rewards.len(), n * a)?;
        self.check_len("terminated", out.terminated.len(), n * a)?;
        self.check_len("truncated", out.truncated.len(), n)?;
        if let Some(bad) = actions.iter().position(|v| !v.is_finite()) {
            return Err(EnvError::BadInput(format!(
                "actions[{}, {}, {}] is {}: actions must be finite numbers",
                bad / (2 * a),
                (bad / 2) % a,
                bad % 2,
                actions[bad]
            )));
        }
        self.pristine = false;
        let row = self.row_floats();
        let max_steps = self.max_steps;
        let layout = &self.layout;
        let mut worlds = std::mem::take(&mut self.worlds);
        let per_task = self.worlds_per_task();
        let result = self.in_pool(|engine, config| {
            worlds
                .par_iter_mut()
                .zip(actions.par_chunks(2 * a))
                .zip(out.observations.par_chunks_mut(row))
                .zip(out.rewards.par_chunks_mut(a))
                .zip(out.terminated.par_chunks_mut(a))
                .zip(out.truncated.par_iter_mut())
                .with_min_len(per_task)
                .try_for_each(|(((((world, actions), obs), rewards), terminated), truncated)| {
                    if world.ended {
                        *world = Self::build(engine, config, world.index, world.episode + 1)?;
                        rewards.fill(0.0);
                        terminated.fill(false);
                        *truncated = false;
                    } else {
                        step_world(world, actions, &config.reward, rewards, terminated);
                        *truncated = world.sim.step_count() >= max_steps;
                        world.ended = *truncated || terminated.iter().all(|t| *t);
                    }
                    config
                        .observation
                        .observe(world.sim.world(), &world.agents, layout, obs);
                    Ok(())
                })
        });
        self.worlds = worlds;
        result
    }

    /// Floats per world in the observation buffer.
    fn row_floats(&self) -> usize {
        self.num_agents() * self.layout.dim()
    }

    fn check_len(&self, what: &str, got: usize, want: usize) -> Result<(), EnvError> {
        if got == want {
            Ok(())
        } else {
            Err(EnvError::BadInput(format!(
                "{what} holds {got} numbers; {} worlds x {} agents need {want}",
                self.num_envs(),
                self.num_agents()
            )))
        }
    }
}

/// One step of one world: commands in, step, rewards and terminations out.
fn step_world(
    world: &mut EnvWorld,
    actions: &[f64],
    weights: &RewardWeights,
    rewards: &mut [f32],
    terminated: &mut [bool],
) {
    let sim_world = world.sim.world_mut();
    for (agent, action) in world.agents.iter().zip(actions.chunks_exact(2)) {
        // An agent that is done stands still: it has left the episode.
        let done = agent_done(sim_world, agent);
        let (a, b) = if done { (0.0, 0.0) } else { (action[0], action[1]) };
        command_action(sim_world, agent, a, b);
    }
    world.sim.step();
    let sim_world = world.sim.world();
    for (i, agent) in world.agents.iter().enumerate() {
        let measures = sim_world
            .get::<RobotMeasures>(agent.entity)
            .expect("robots have measures");
        let has_goal = goal_of(sim_world, agent.entity).is_some();
        rewards[i] = world.tracks[i].reward(weights, measures, has_goal) as f32;
        terminated[i] = agent_done(sim_world, agent);
    }
}

/// Whether an agent has reached its goal or been stopped by a collision.
fn agent_done(world: &World, agent: &Agent) -> bool {
    world.get::<RobotMeasures>(agent.entity).is_some_and(|m| m.reached) || world.get::<Halted>(agent.entity).is_some()
}
