//! Assembling and stepping a simulation.

use std::sync::Arc;

use bevy_ecs::prelude::*;
use rand::seq::SliceRandom;

use crate::collision::{CollisionPolicy, Contacts, ProximityHorizon, detect_contacts, respond_to_collisions};
use crate::components::*;
use crate::error::{EngineError, Result, ScenarioIssues};
use crate::events::{StepEvents, sort_step_events};
use crate::geometry::Aabb;
use crate::index::{
    Arena, ObstacleIndex, RobotIndex, RobotIndexReaders, RobotsMovedBack, index_robots, reindex_after_collisions,
};
use crate::kinematics::integrate_unicycles;
use crate::layers::{LayersWanted, VisualLayers};
use crate::measures::{Proximity, RobotMeasures, update_measures};
use crate::parallel::StepPool;
use crate::plugin::{BehaviourRegistry, SimBuilder, SimPlugin};
use crate::rng::{SimSeed, derive_stream};
use crate::scenario::{EndCondition, Overrides, RobotSetup, Scenario, parse_scenario};
use crate::schedule::{Phase, SimClock, new_step_schedule};
use crate::state_hash::StateHash;

/// The engine's own systems: integration, collisions, measures, the event order.
pub struct CorePlugin;

/// Sub-ordering of the engine's systems inside the phases it shares with behaviours.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CoreSystems {
    /// Index, contacts, collision response and measures: before behaviours' measures.
    Measure,
    /// Event sort: before recorders.
    Fingerprint,
}

impl SimPlugin for CorePlugin {
    fn build(&self, sim: &mut SimBuilder<'_>) {
        sim.persist::<crate::sensing::SonarReadings>("sonar_readings")
            .persist::<crate::sensing::SonarRng>("sonar_rng")
            .persist_resource::<crate::swarm_metrics::SwarmMetrics>("swarm_metrics")
            .add_systems(
                Phase::Sense,
                (crate::sensing::read_sonars, crate::sensing::draw_sonars).chain(),
            )
            .add_systems(Phase::Integrate, integrate_unicycles)
            .add_systems(
                Phase::Measure,
                (
                    index_robots,
                    detect_contacts,
                    respond_to_collisions,
                    reindex_after_collisions,
                    update_measures,
                )
                    .chain()
                    .in_set(CoreSystems::Measure),
            )
            .add_systems(Phase::Record, sort_step_events.in_set(CoreSystems::Fingerprint));
    }
}

/// The set of plugins a simulation is built from, and the behaviour names they register.
#[derive(Clone)]
pub struct Engine {
    plugins: Vec<Arc<dyn SimPlugin>>,
    /// The behaviours each plugin registers (empty for the core's).
    registers: Vec<Vec<&'static str>>,
    registry: BehaviourRegistry,
}

impl Engine {
    /// An engine with the core plugin and `plugins`, in that order.
    pub fn new(plugins: Vec<Arc<dyn SimPlugin>>) -> Self {
        let mut all: Vec<Arc<dyn SimPlugin>> = vec![Arc::new(CorePlugin)];
        all.extend(plugins);
        // Build once on a scratch world to learn the behaviour names for validation.
        let mut world = World::new();
        let mut schedule = new_step_schedule();
        let mut registry = BehaviourRegistry::default();
        let mut registers = Vec::new();
        for plugin in &all {
            let mut own = BehaviourRegistry::default();
            plugin.build(&mut SimBuilder {
                world: &mut world,
                schedule: &mut schedule,
                registry: &mut own,
            });
            registers.push(own.names().map(|(name, _)| name).collect());
            registry.extend(own);
        }
        Self {
            plugins: all,
            registers,
            registry,
        }
    }

    /// Whether a simulation of `scenario` needs `plugin`'s systems: the core's
    /// always, a behaviour's only when some robot of the scene has it. A
    /// step then runs only the systems that can act, which keeps small worlds
    /// (a learning batch's) cheap; systems over no entities change nothing,
    /// so results are the same either way.
    fn needed(&self, plugin: usize, scenario: &Scenario) -> bool {
        let names = &self.registers[plugin];
        names.is_empty() || scenario.robots.iter().any(|r| names.contains(&r.behaviour.as_str()))
    }

    /// Every behaviour the engine's plugins register.
    pub fn registry(&self) -> &BehaviourRegistry {
        &self.registry
    }

    /// Parses and validates a scenario's text.
    pub fn parse(&self, text: &str, file: &str, overrides: Overrides) -> Result<Scenario> {
        parse_scenario(text, file, &self.registry, overrides).map_err(EngineError::Scenario)
    }

    /// Parses and validates a scenario's text with `params` (dotted paths and
    /// values, see [`crate::scenario::apply_parameters`]) set in it first.
    pub fn parse_with_parameters(
        &self,
        text: &str,
        file: &str,
        overrides: Overrides,
        params: &[(String, toml::Value)],
    ) -> Result<Scenario> {
        if params.is_empty() {
            return self.parse(text, file, overrides);
        }
        let text = crate::scenario::apply_parameters(text, file, params).map_err(EngineError::Scenario)?;
        self.parse(&text, &format!("{file} (with parameters)"), overrides)
    }

    /// Reads, parses and validates a scenario file.
    pub fn load(&self, path: &std::path::Path, overrides: Overrides) -> Result<Scenario> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| EngineError::Read {
            file: file.clone(),
            source,
        })?;
        let text = String::from_utf8(bytes).map_err(|e| {
            EngineError::Scenario(ScenarioIssues {
                file: file.clone(),
                issues: vec![crate::error::Issue {
                    field: "(file)".into(),
                    line: 1,
                    column: 1,
                    message: format!(
                        "not UTF-8 text (invalid byte at offset {})",
                        e.utf8_error().valid_up_to()
                    ),
                }],
            })
        })?;
        self.parse(&text, &file, overrides)
    }
}

/// The order robots are spawned in. Results never depend on it; tests use the
/// other orders to prove that.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SpawnOrder {
    /// The default: the scenario's robots in spatial order ([`spatial_spawn_key`]).
    #[default]
    Scenario,
    /// The scenario's robots in reverse file order.
    Reversed,
    /// The scenario's robots shuffled by this seed.
    Shuffled(u64),
}

/// How a simulation runs: worker threads and spawn order (neither changes a result).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimOptions {
    /// Worker threads for systems' data parallelism (1 runs everything on the calling thread).
    pub threads: usize,
    /// The order robots are spawned in.
    pub spawn_order: SpawnOrder,
}

impl SimOptions {
    /// Default options on `threads` worker threads.
    pub fn with_threads(threads: usize) -> Self {
        Self {
            threads,
            ..Self::default()
        }
    }
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            threads: 1,
            spawn_order: SpawnOrder::Scenario,
        }
    }
}

/// A running simulation: the world, its step schedule and its thread pool.
pub struct Simulation {
    world: World,
    schedule: Schedule,
    pool: Option<StepPool>,
    scenario: Arc<Scenario>,
}

impl Simulation {
    /// Builds the world for `scenario` from `engine`'s plugins and spawns its obstacles and robots.
    /// Fails when a robot's behaviour parameters do not parse or the thread pool cannot start.
    pub fn new(engine: &Engine, scenario: &Scenario, options: SimOptions) -> Result<Self> {
        let mut world = World::new();
        let mut schedule = new_step_schedule();
        let mut registry = BehaviourRegistry::default();
        world.insert_resource(SimClock {
            step: 0,
            dt: scenario.dt,
        });
        world.insert_resource(SimSeed(scenario.seed));
        world.insert_resource(Arena {
            bounds: scenario.arena,
            walls: scenario.arena_walls,
        });
        world.insert_resource(
            ObstacleIndex::new(&scenario.arena, scenario.obstacles.clone()).with_reach(
                scenario.max_robot_radius() + scenario.proximity_horizon,
                scenario.max_robot_radius(),
            ),
        );
        world.insert_resource(RobotIndex::new(
            &scenario.arena,
            scenario.robots.len(),
            scenario.max_robot_radius(),
        ));
        world.insert_resource(CollisionPolicy(scenario.collision_response));
        world.insert_resource(ProximityHorizon(scenario.proximity_horizon));
        world.insert_resource(RobotsMovedBack::default());
        world.insert_resource(StepEvents::default());
        world.insert_resource(StateHash::default());
        world.insert_resource(VisualLayers::default());
        world.insert_resource(crate::swarm_metrics::SwarmMetrics::default());
        world.insert_resource(LayersWanted(false));
        for (i, plugin) in engine.plugins.iter().enumerate() {
            if !engine.needed(i, scenario) {
                continue;
            }
            plugin.build(&mut SimBuilder {
                world: &mut world,
                schedule: &mut schedule,
                registry: &mut registry,
            });
        }
        for (id, shape) in scenario.obstacles.iter().enumerate() {
            world.spawn((ObstacleId(id as u32), Obstacle(shape.clone())));
        }
        let mut order: Vec<&RobotSetup> = scenario.robots.iter().collect();
        match options.spawn_order {
            SpawnOrder::Scenario => order.sort_by_key(|r| spatial_spawn_key(r, &scenario.arena)),
            SpawnOrder::Reversed => order.reverse(),
            SpawnOrder::Shuffled(seed) => order.shuffle(&mut derive_stream(seed, 0, "spawn_order")),
        }
        for robot in order {
            spawn_robot(&mut world, &registry, robot, scenario.seed)?;
        }
        let index_read = scenario
            .robots
            .iter()
            .any(|r| !r.sonar.is_empty() || registry.uses_robot_index(&r.behaviour));
        world.insert_resource(RobotIndexReaders(index_read));
        // The index must describe the start before the first Sense phase reads it.
        world.run_system_cached(index_robots)?;
        let pool = if options.threads > 1 {
            Some(StepPool::new(options.threads).map_err(|source| EngineError::Threads {
                threads: options.threads,
                source,
            })?)
        } else {
            None
        };
        Ok(Self {
            world,
            schedule,
            pool,
            scenario: Arc::new(scenario.clone()),
        })
    }

    /// Advances the world by one step.
    pub fn step(&mut self) {
        self.world.resource_mut::<StepEvents>().0.clear();
        self.world.resource_mut::<VisualLayers>().clear();
        self.world.resource_mut::<StateHash>().forget();
        self.world.resource_mut::<SimClock>().step += 1;
        let (schedule, world) = (&mut self.schedule, &mut self.world);
        let robots = self.scenario.robots.len();
        match &self.pool {
            Some(pool) => pool.run_step(robots, || schedule.run(world)),
            None => crate::parallel::sequentially(|| schedule.run(world)),
        }
    }

    /// Puts the world into a keyframe's state (same scenario), ready to step on from it.
    pub fn restore(&mut self, keyframe: &crate::capture::Keyframe) -> Result<()> {
        crate::capture::restore_keyframe(&mut self.world, keyframe)?;
        self.world.run_system_cached(index_robots)?;
        Ok(())
    }

    /// Completed steps.
    pub fn step_count(&self) -> u64 {
        self.world.resource::<SimClock>().step
    }

    /// Simulation time after the completed steps, s.
    pub fn time(&self) -> f64 {
        self.world.resource::<SimClock>().time()
    }

    /// Hash of the state after the last step (worked out on the run's pool when first asked).
    pub fn state_hash(&self) -> u64 {
        // Known already (every read after the first in a step): no trip to the pool.
        if let Some(hash) = self.world.resource::<StateHash>().known() {
            return hash;
        }
        in_pool(&self.pool, || crate::state_hash::state_hash(&self.world))
    }

    /// The scenario being run.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The world, to read its state.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The world, to change its state between steps.
    pub fn world_mut(&mut self) -> &mut World {
        // The hash is of the state the step left, so it is fixed before that state can change.
        self.state_hash();
        &mut self.world
    }

    /// Whether the run is over: `max_steps` done, or (with `end_when = "all_reached"`)
    /// every robot with a goal has reached it or is halted.
    pub fn is_finished(&mut self) -> bool {
        if self.step_count() >= self.scenario.max_steps {
            return true;
        }
        if self.scenario.end_when == EndCondition::MaxSteps {
            return false;
        }
        let mut any_goal = false;
        let mut query = self.world.query::<(&RobotMeasures, Option<&GoalRef>, Has<Halted>)>();
        for (m, goal, halted) in query.iter(&self.world) {
            if goal.is_some() {
                any_goal = true;
                if !m.reached && !halted {
                    return false;
                }
            }
        }
        any_goal
    }

    /// Per-robot results, in id order.
    pub fn summaries(&mut self) -> Vec<RobotSummary> {
        let dt = self.scenario.dt;
        let mut query = self
            .world
            .query::<(&RobotId, &RobotName, &RobotMeasures, Has<Halted>)>();
        let mut rows: Vec<RobotSummary> = query
            .iter(&self.world)
            .map(|(id, name, m, halted)| RobotSummary {
                id: *id,
                name: name.0.clone(),
                measures: *m,
                time_to_goal: m.steps_to_goal.map(|s| s as f64 * dt),
                halted,
            })
            .collect();
        rows.sort_by_key(|r| r.id);
        rows
    }
}

/// One robot's results at the end of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotSummary {
    /// The robot's stable id.
    pub id: RobotId,
    /// The robot's name from the scenario.
    pub name: String,
    /// Its per-robot measures.
    pub measures: RobotMeasures,
    /// Simulation time at which it first reached its goal, s (`None` while it has not).
    pub time_to_goal: Option<f64>,
    /// Whether a collision has stopped it for good.
    pub halted: bool,
}

/// Runs `f` on the simulation's pool, or on the calling thread when it has none.
fn in_pool<R: Send>(pool: &Option<StepPool>, f: impl FnOnce() -> R + Send) -> R {
    match pool {
        Some(pool) => pool.install(f),
        None => crate::parallel::sequentially(f),
    }
}

/// Side of the cells that set the spawn order, m.
const SPAWN_CELL: f64 = 4.0;

/// Robots are spawned cell by cell (rows of [`SPAWN_CELL`] squares over the
/// start positions), so storage order follows space: consecutive robots' neighbour
/// queries read the same cells, which keeps big swarms' neighbour data in cache.
/// Results never depend on the order (a test spawns in other orders); ties keep
/// scenario order, as the sort is stable.
fn spatial_spawn_key(robot: &RobotSetup, arena: &Aabb) -> (u64, u64) {
    let cell = (robot.start.position - arena.min) / SPAWN_CELL;
    // Saturating casts: a start outside the arena (already refused) cannot panic here.
    (cell.y.max(0.0) as u64, cell.x.max(0.0) as u64)
}

fn spawn_robot(world: &mut World, registry: &BehaviourRegistry, robot: &RobotSetup, seed: u64) -> Result<()> {
    let goal = robot.goal.map(|goal| {
        let mut goal = world.spawn((GoalId(robot.id), goal));
        if let Some(redraw) = robot.goal_redraw {
            goal.insert(redraw);
        }
        goal.id()
    });
    let mut entity = world.spawn((
        (
            RobotId(robot.id),
            RobotName(robot.name.clone()),
            robot.model,
            BehaviourName(robot.behaviour.clone()),
        ),
        (
            robot.start,
            PreviousPose(robot.start),
            Twist::default(),
            VelocityCommand::default(),
        ),
        (Body(robot.footprint), robot.limits, Priority(robot.priority)),
        (
            Contacts::default(),
            Proximity::default(),
            RobotMeasures::new(Scenario::straight_line(robot)),
        ),
    ));
    if let Some(goal) = goal {
        entity.insert(GoalRef(goal));
    }
    // Validated when the scenario was parsed, so this only fails on a registry mismatch.
    let spawn = registry
        .parse(&robot.behaviour, &robot.behaviour_params)
        .map_err(|e| EngineError::Behaviour {
            robot: robot.id,
            behaviour: robot.behaviour.clone(),
            message: e.message,
        })?;
    spawn(&mut entity);
    if !robot.sonar.is_empty() {
        entity.insert((
            robot.sonar_model,
            crate::sensing::SonarRing::new(robot.sonar.clone(), &robot.sonar_model),
            crate::sensing::SonarReadings {
                ranges: vec![robot.sonar_model.max_range; robot.sonar.len()],
                step: 0,
            },
            crate::sensing::SonarRng(derive_stream(seed, u64::from(robot.id), "sonar")),
        ));
    }
    let robot_entity = entity.id();
    for (index, mount) in robot.sonar.iter().enumerate() {
        world.spawn((
            SensorMount {
                kind: SensorKind::Sonar,
                index: index as u16,
                offset: mount.offset,
                heading: mount.heading,
            },
            ChildOf(robot_entity),
        ));
    }
    Ok(())
}
