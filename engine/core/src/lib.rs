//! # swarmsim-core
//!
//! The core of swarmsim: robots, goals, obstacles and sensors are ECS
//! entities (bevy_ecs); one fixed step is one run of a schedule whose phases
//! (sense, decide, act, integrate, measure, record) behaviours add systems to.
//! Randomness comes only from seeded ChaCha streams, and every step ends with a
//! state hash, so a scenario and seed reproduce a run to the bit.

pub mod capture;
mod clearance_table;
pub mod collision;
pub mod components;
pub mod error;
pub mod events;
pub mod geometry;
pub mod goals;
pub mod index;
pub mod kinematics;
mod lanes;
pub mod layers;
pub mod measures;
pub mod parallel;
pub mod plugin;
pub mod rng;
pub mod scenario;
pub mod schedule;
pub mod sensing;
pub mod sim;
pub mod spatial;
pub mod state_hash;
pub mod swarm_metrics;

pub use swarmsim_math as math;
pub use swarmsim_math::hashing;

/// What a behaviour usually needs.
pub mod prelude {
    pub use crate::components::*;
    pub use crate::events::{ContactWith, EventKind, SimEvent, StepEvents};
    pub use crate::geometry::{PlacedBody, rotate, unit, wrap_angle};
    pub use crate::index::{Arena, ObstacleIndex, RobotIndex};
    pub use crate::layers::{LayersWanted, VisualLayers};
    pub use crate::math;
    pub use crate::measures::RobotMeasures;
    pub use crate::parallel::for_each_item;
    pub use crate::plugin::{Behaviour, ParamError, SimBuilder, SimPlugin};
    pub use crate::rng::{EntityRng, SimSeed};
    pub use crate::schedule::{Phase, SimClock};
    pub use crate::sim::{CoreSystems, Engine, SimOptions, Simulation};
    pub use crate::swarm_metrics::SwarmMetrics;
    pub use bevy_ecs::prelude::*;
    pub use glam::DVec2;
}

pub use error::{EngineError, Result};
