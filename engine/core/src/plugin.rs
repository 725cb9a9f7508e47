//! The extension point: plugins add systems to phases and register behaviours
//! by name, so a scenario's `behaviour = { type = "..." }` finds them.

use std::collections::BTreeMap;
use std::sync::Arc;

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::InternedSystemSet;
use bevy_ecs::system::ScheduleSystem;
use serde::de::DeserializeOwned;

use crate::schedule::Phase;

/// A parameter problem found while reading a behaviour table.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamError {
    /// The parameter at fault, when one is.
    pub field: Option<String>,
    /// What is wrong, in words.
    pub message: String,
}

impl ParamError {
    /// An error about the parameter `field`.
    pub fn field(field: &str, message: impl Into<String>) -> Self {
        Self {
            field: Some(field.to_owned()),
            message: message.into(),
        }
    }

    /// Checks that every named parameter is a finite number above 0.
    pub fn require_positive(params: &[(&str, f64)]) -> Result<(), ParamError> {
        for &(field, value) in params {
            if !(value.is_finite() && value > 0.0) {
                return Err(ParamError::field(
                    field,
                    format!("must be a finite number above 0, got {value}"),
                ));
            }
        }
        Ok(())
    }
}

/// A behaviour's per-robot parameters: read from the scenario's behaviour table
/// (all fields but `type`), checked, then inserted on the robot entity.
pub trait Behaviour: Component + Clone + DeserializeOwned + Send + Sync + 'static {
    /// The name scenarios use in `behaviour = { type = NAME }`.
    const NAME: &'static str;

    /// One-line description for `swarmsim list` and error messages.
    const SUMMARY: &'static str = "";

    /// Whether the behaviour's systems read other robots' positions from the
    /// [`crate::index::RobotIndex`]. In a scene where no robot's behaviour
    /// does (and no robot has sonar), the engine leaves the index as the
    /// contact check saw it rather than moving blocked robots back in it,
    /// and the index refuses to be read until the next step rebuilds it.
    const USES_ROBOT_INDEX: bool = true;

    /// Range checks beyond what serde's types catch.
    fn validate(&self) -> Result<(), ParamError> {
        Ok(())
    }

    /// Puts the behaviour on a robot. Override to add per-robot state too.
    fn spawn(&self, robot: &mut EntityWorldMut<'_>) {
        robot.insert(self.clone());
    }
}

type SpawnFn = Box<dyn Fn(&mut EntityWorldMut<'_>) + Send + Sync>;
type ParseFn = dyn Fn(&toml::Table) -> Result<SpawnFn, ParamError> + Send + Sync;

/// What the registry knows of a behaviour besides how to parse it.
#[derive(Clone)]
struct Registered {
    parse: Arc<ParseFn>,
    summary: &'static str,
    uses_robot_index: bool,
}

/// Name -> parser for every registered behaviour.
#[derive(Clone, Default)]
pub struct BehaviourRegistry {
    entries: BTreeMap<&'static str, Registered>,
}

impl BehaviourRegistry {
    /// Adds behaviour `B` under its [`Behaviour::NAME`], replacing any behaviour of that name.
    pub fn register<B: Behaviour>(&mut self) {
        let parse: Arc<ParseFn> = Arc::new(|table: &toml::Table| {
            let params: B = toml::Value::Table(table.clone())
                .try_into()
                .map_err(|e: toml::de::Error| {
                    let message = e.message().to_owned();
                    ParamError {
                        field: field_named_in(&message),
                        message,
                    }
                })?;
            params.validate()?;
            Ok(Box::new(move |robot: &mut EntityWorldMut<'_>| params.spawn(robot)) as SpawnFn)
        });
        self.entries.insert(
            B::NAME,
            Registered {
                parse,
                summary: B::SUMMARY,
                uses_robot_index: B::USES_ROBOT_INDEX,
            },
        );
    }

    /// Adds every behaviour of `other` (replacing any of the same name).
    pub fn extend(&mut self, other: BehaviourRegistry) {
        self.entries.extend(other.entries);
    }

    /// Every registered behaviour's name and summary, by name.
    pub fn names(&self) -> impl Iterator<Item = (&'static str, &'static str)> + '_ {
        self.entries.iter().map(|(name, b)| (*name, b.summary))
    }

    /// Whether the named behaviour reads the robot index ([`Behaviour::USES_ROBOT_INDEX`];
    /// true for a name not registered).
    pub fn uses_robot_index(&self, name: &str) -> bool {
        self.entries.get(name).is_none_or(|b| b.uses_robot_index)
    }

    /// Whether a behaviour of that name is registered.
    pub fn contains(&self, name: &str) -> bool {
        self.entries.contains_key(name)
    }

    /// Reads and checks a behaviour's parameters, returning what spawns it.
    pub fn parse(&self, name: &str, params: &toml::Table) -> Result<SpawnFn, ParamError> {
        let Some(Registered { parse, .. }) = self.entries.get(name) else {
            let known: Vec<&str> = self.entries.keys().copied().collect();
            return Err(ParamError {
                field: None,
                message: format!("unknown behaviour `{name}`; known behaviours: {}", known.join(", ")),
            });
        };
        parse(params)
    }
}

/// serde names the field in "unknown field `x`" and "missing field `x`" messages.
fn field_named_in(message: &str) -> Option<String> {
    for prefix in ["unknown field `", "missing field `", "duplicate field `"] {
        if let Some(rest) = message.split(prefix).nth(1) {
            return rest.split('`').next().map(str::to_owned);
        }
    }
    None
}

/// One `add_systems` call's place in its phase (see [`SimBuilder::add_systems`]).
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct Slot {
    phase: Phase,
    index: u32,
}

/// How many slots each phase has so far, while the schedule is assembled.
#[derive(Resource, Default)]
struct SlotCounts(std::collections::HashMap<Phase, u32>);

impl SlotCounts {
    fn next(&mut self, phase: Phase) -> u32 {
        let count = self.0.entry(phase).or_default();
        *count += 1;
        *count - 1
    }
}

/// What a plugin sees while the simulation is assembled.
pub struct SimBuilder<'a> {
    /// The world being assembled (plugins insert their resources here).
    pub world: &'a mut World,
    pub(crate) schedule: &'a mut Schedule,
    pub(crate) registry: &'a mut BehaviourRegistry,
}

impl SimBuilder<'_> {
    /// Registers a behaviour so scenarios can name it.
    pub fn behaviour<B: Behaviour>(&mut self) -> &mut Self {
        self.registry.register::<B>();
        self
    }

    /// Adds systems to a phase of the step schedule.
    ///
    /// Each call is one slot of the phase, run after the slots added before
    /// it (the core's first, then each plugin's in the engine's plugin order),
    /// so no two plugins' systems run in an order the schedule leaves open.
    pub fn add_systems<M>(&mut self, phase: Phase, systems: impl IntoScheduleConfigs<ScheduleSystem, M>) -> &mut Self {
        let index = self.world.get_resource_or_insert_with(SlotCounts::default).next(phase);
        let slot = Slot { phase, index };
        self.schedule.add_systems(systems.in_set(phase).in_set(slot));
        if index > 0 {
            self.schedule.configure_sets(slot.after(Slot {
                phase,
                index: index - 1,
            }));
        }
        self
    }

    /// Saves a behaviour's per-robot component in keyframes, so `resume` restores it.
    pub fn persist<C>(&mut self, name: &str) -> &mut Self
    where
        C: Component<Mutability = bevy_ecs::component::Mutable> + serde::Serialize + DeserializeOwned,
    {
        self.world
            .get_resource_or_insert_with(crate::capture::PersistRegistry::default)
            .register::<C>(name);
        self
    }

    /// Saves a behaviour's swarm-wide resource in keyframes, so `resume` restores it.
    pub fn persist_resource<R: Resource + serde::Serialize + DeserializeOwned + Default + PartialEq>(
        &mut self,
        name: &str,
    ) -> &mut Self {
        self.world
            .get_resource_or_insert_with(crate::capture::PersistRegistry::default)
            .register_resource::<R>(name);
        self
    }

    /// Configures system sets inside the step schedule (for a plugin's own sub-ordering).
    pub fn configure_sets<M>(&mut self, sets: impl IntoScheduleConfigs<InternedSystemSet, M>) -> &mut Self {
        self.schedule.configure_sets(sets);
        self
    }
}

/// A unit of functionality: behaviours, sensors, recorders.
pub trait SimPlugin: Send + Sync {
    /// Adds the plugin's behaviours, systems and resources to the simulation being assembled.
    fn build(&self, sim: &mut SimBuilder<'_>);
}
