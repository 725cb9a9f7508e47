//! Keyframes: the whole restorable state of a world after a step, so a run can
//! resume from a recording. The engine's own components are always saved;
//! behaviours add their per-robot state with [`SimBuilder::persist`].
//!
//! [`SimBuilder::persist`]: crate::plugin::SimBuilder::persist

use std::collections::BTreeMap;
use std::sync::Arc;

use bevy_ecs::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::collision::Contacts;
use crate::components::{Goal, GoalRef, Halted, Pose, PreviousPose, RobotId, Twist, VelocityCommand};
use crate::goals::{GoalRedraw, MovedGoal};
use crate::measures::Proximity;
use crate::measures::RobotMeasures;

/// One robot's engine state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    /// The robot's stable id.
    pub id: RobotId,
    /// Pose after the step.
    pub pose: Pose,
    /// Pose at the start of the step ([`PreviousPose`]).
    pub previous_pose: Pose,
    /// Actual velocity after limits.
    pub twist: Twist,
    /// The behaviour's last velocity command.
    pub command: VelocityCommand,
    /// Per-robot measures so far.
    pub measures: RobotMeasures,
    /// What the robot touches now and touched the step before.
    pub contacts: Contacts,
    /// Distances to obstacles and other robots after the last move.
    pub proximity: Proximity,
    /// Whether a collision has stopped the robot for good ([`Halted`]).
    pub halted: bool,
    /// The robot's goal, once it has moved on arrival (absent before, and for goals that stay).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moved_goal: Option<MovedGoal>,
}

/// The whole restorable state of a world after a step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Keyframe {
    /// Steps completed when the keyframe was taken.
    pub step: u64,
    /// The engine's state hash after that step.
    pub hash: u64,
    /// Every robot's engine state, in ascending id.
    pub robots: Vec<RobotState>,
    /// Persisted behaviour components: name -> (robot id, CBOR bytes), ascending id.
    pub behaviour_state: BTreeMap<String, Vec<(u32, Vec<u8>)>>,
    /// Persisted behaviour resources (swarm-wide state such as a formation's
    /// plan): name -> CBOR bytes. Absent in keyframes of scenes that have none.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub behaviour_resources: BTreeMap<String, Vec<u8>>,
}

/// Why a keyframe cannot be restored into a world.
#[derive(Debug, thiserror::Error)]
pub enum RestoreError {
    /// A robot of the scenario has no state in the keyframe.
    #[error("robot {0} is not in the keyframe")]
    MissingRobot(u32),
    /// The keyframe and the scenario have different robots.
    #[error("the keyframe has {keyframe} robots, the scenario {scenario}")]
    RobotCount {
        /// Robots in the keyframe.
        keyframe: usize,
        /// Robots in the scenario.
        scenario: usize,
    },
    /// A behaviour's saved resource does not decode.
    #[error("behaviour resource `{name}`: {source}")]
    BehaviourResource {
        /// The name the behaviour persisted it under.
        name: String,
        /// What the CBOR decoder said.
        #[source]
        source: ciborium::de::Error<std::io::Error>,
    },
    /// A behaviour's saved component does not decode.
    #[error("behaviour state `{name}`, robot {robot}: {source}")]
    BehaviourState {
        /// The name the behaviour persisted it under.
        name: String,
        /// The robot's id.
        robot: u32,
        /// What the CBOR decoder said.
        #[source]
        source: ciborium::de::Error<std::io::Error>,
    },
}

type CaptureFn = dyn Fn(&mut World) -> Vec<(u32, Vec<u8>)> + Send + Sync;
type CaptureResourceFn = dyn Fn(&World) -> Option<Vec<u8>> + Send + Sync;
type RestoreResourceFn = dyn Fn(&mut World, &[u8]) -> Result<(), ciborium::de::Error<std::io::Error>> + Send + Sync;
type RestoreFn =
    dyn Fn(&mut World, &[(u32, Vec<u8>)]) -> Result<(), (u32, ciborium::de::Error<std::io::Error>)> + Send + Sync;

/// Behaviour components saved in keyframes, by name.
#[derive(Resource, Clone, Default)]
pub struct PersistRegistry {
    entries: BTreeMap<String, (Arc<CaptureFn>, Arc<RestoreFn>)>,
    resources: BTreeMap<String, (Arc<CaptureResourceFn>, Arc<RestoreResourceFn>)>,
}

impl PersistRegistry {
    /// Saves component `C` of every robot in keyframes under `name`, and restores it from them.
    pub fn register<C: Component<Mutability = bevy_ecs::component::Mutable> + Serialize + DeserializeOwned>(
        &mut self,
        name: &str,
    ) {
        let capture: Arc<CaptureFn> = Arc::new(|world: &mut World| {
            let mut query = world.query::<(&RobotId, &C)>();
            let mut out: Vec<(u32, Vec<u8>)> = query
                .iter(world)
                .map(|(id, c)| {
                    let mut bytes = Vec::new();
                    ciborium::into_writer(c, &mut bytes).expect("writing CBOR to memory cannot fail");
                    (id.0, bytes)
                })
                .collect();
            out.sort_by_key(|(id, _)| *id);
            out
        });
        let restore: Arc<RestoreFn> = Arc::new(|world: &mut World, saved: &[(u32, Vec<u8>)]| {
            let by_id: BTreeMap<u32, &Vec<u8>> = saved.iter().map(|(id, b)| (*id, b)).collect();
            let mut query = world.query::<(&RobotId, &mut C)>();
            for (id, mut c) in query.iter_mut(world) {
                if let Some(bytes) = by_id.get(&id.0) {
                    *c = ciborium::from_reader(bytes.as_slice()).map_err(|e| (id.0, e))?;
                }
            }
            Ok(())
        });
        self.entries.insert(name.to_owned(), (capture, restore));
    }

    /// Saves the resource `R` under `name` whenever it differs from its
    /// default (a scene that never uses it keeps its keyframes unchanged).
    pub fn register_resource<R: Resource + Serialize + DeserializeOwned + Default + PartialEq>(&mut self, name: &str) {
        let capture: Arc<CaptureResourceFn> = Arc::new(|world: &World| {
            world.get_resource::<R>().filter(|r| **r != R::default()).map(|r| {
                let mut bytes = Vec::new();
                ciborium::into_writer(r, &mut bytes).expect("writing CBOR to memory cannot fail");
                bytes
            })
        });
        let restore: Arc<RestoreResourceFn> = Arc::new(|world: &mut World, bytes: &[u8]| {
            let value: R = ciborium::from_reader(bytes)?;
            world.insert_resource(value);
            Ok(())
        });
        self.resources.insert(name.to_owned(), (capture, restore));
    }
}

/// Captures the world's restorable state.
pub fn capture_keyframe(world: &mut World) -> Keyframe {
    let step = world.resource::<crate::schedule::SimClock>().step;
    let hash = crate::state_hash::state_hash(world);
    let mut query = world.query::<(
        &RobotId,
        &Pose,
        &PreviousPose,
        &Twist,
        &VelocityCommand,
        &RobotMeasures,
        &Contacts,
        &Proximity,
        Has<Halted>,
        Option<&GoalRef>,
    )>();
    let world_now: &World = world;
    let mut robots: Vec<RobotState> = query
        .iter(world_now)
        .map(
            |(id, pose, previous, twist, command, measures, contacts, proximity, halted, goal)| RobotState {
                id: *id,
                pose: *pose,
                previous_pose: previous.0,
                twist: *twist,
                command: *command,
                measures: *measures,
                contacts: contacts.clone(),
                proximity: *proximity,
                halted,
                moved_goal: goal.and_then(|g| {
                    let draws = world_now.get::<GoalRedraw>(g.0)?.draws;
                    let position = world_now.get::<Goal>(g.0)?.position;
                    (draws > 0).then_some(MovedGoal { position, draws })
                }),
            },
        )
        .collect();
    robots.sort_by_key(|r| r.id);
    let registry = world.get_resource::<PersistRegistry>().cloned().unwrap_or_default();
    let behaviour_state = registry
        .entries
        .iter()
        .map(|(name, (capture, _))| (name.clone(), capture(world)))
        // Only what the scene uses: a keyframe does not grow with every behaviour shipped.
        .filter(|(_, saved): &(String, Vec<(u32, Vec<u8>)>)| !saved.is_empty())
        .collect();
    let behaviour_resources = registry
        .resources
        .iter()
        .filter_map(|(name, (capture, _))| Some((name.clone(), capture(world)?)))
        .collect();
    Keyframe {
        step,
        hash,
        robots,
        behaviour_state,
        behaviour_resources,
    }
}

/// Puts a freshly built world (same scenario) into the keyframe's state.
pub fn restore_keyframe(world: &mut World, keyframe: &Keyframe) -> Result<(), RestoreError> {
    let by_id: BTreeMap<RobotId, &RobotState> = keyframe.robots.iter().map(|r| (r.id, r)).collect();
    let mut halt = Vec::new();
    let mut moved_goals = Vec::new();
    let mut query = world.query::<(
        Entity,
        Option<&GoalRef>,
        &RobotId,
        &mut Pose,
        &mut PreviousPose,
        &mut Twist,
        &mut VelocityCommand,
        &mut RobotMeasures,
        &mut Contacts,
        &mut Proximity,
    )>();
    let mut seen = 0;
    for (entity, goal, id, mut pose, mut previous, mut twist, mut command, mut measures, mut contacts, mut proximity) in
        query.iter_mut(world)
    {
        let Some(saved) = by_id.get(id) else {
            return Err(RestoreError::MissingRobot(id.0));
        };
        seen += 1;
        *pose = saved.pose;
        previous.0 = saved.previous_pose;
        *twist = saved.twist;
        *command = saved.command;
        *measures = saved.measures;
        *contacts = saved.contacts.clone();
        *proximity = saved.proximity;
        if saved.halted {
            halt.push(entity);
        }
        if let (Some(goal), Some(moved)) = (goal, saved.moved_goal) {
            moved_goals.push((goal.0, moved));
        }
    }
    if seen != keyframe.robots.len() {
        return Err(RestoreError::RobotCount {
            keyframe: keyframe.robots.len(),
            scenario: seen,
        });
    }
    for entity in halt {
        world.entity_mut(entity).insert(Halted);
    }
    for (entity, moved) in moved_goals {
        if let Some(mut goal) = world.get_mut::<Goal>(entity) {
            goal.position = moved.position;
        }
        if let Some(mut redraw) = world.get_mut::<GoalRedraw>(entity) {
            redraw.draws = moved.draws;
        }
    }
    let registry = world.get_resource::<PersistRegistry>().cloned().unwrap_or_default();
    for (name, (_, restore)) in &registry.entries {
        if let Some(saved) = keyframe.behaviour_state.get(name) {
            restore(world, saved).map_err(|(robot, source)| RestoreError::BehaviourState {
                name: name.clone(),
                robot,
                source,
            })?;
        }
    }
    for (name, (_, restore)) in &registry.resources {
        if let Some(saved) = keyframe.behaviour_resources.get(name) {
            restore(world, saved).map_err(|source| RestoreError::BehaviourResource {
                name: name.clone(),
                source,
            })?;
        }
    }
    world.resource_mut::<crate::schedule::SimClock>().step = keyframe.step;
    world
        .resource_mut::<crate::state_hash::StateHash>()
        .set_known(keyframe.hash);
    Ok(())
}
