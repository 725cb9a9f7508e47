//! A step's complete record, columnar: what the MCAP state channel stores
//! and what every recorder (MCAP, Rerun, export) draws from.

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::collision::Proximity;
use crate::components::{Halted, Pose, RobotId, Twist, VelocityCommand};
use crate::events::{EventKind, SimEvent, StepEvents};
use crate::layers::VisualLayers;
use crate::measures::RobotMeasures;
use crate::schedule::SimClock;
use crate::state_hash::StateHash;

/// Per-robot columns, all of one length, in ascending robot id.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RobotColumns {
    pub id: Vec<u32>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub heading: Vec<f64>,
    pub v: Vec<f64>,
    pub omega: Vec<f64>,
    pub command_v: Vec<f64>,
    pub command_omega: Vec<f64>,
    pub path_length: Vec<f64>,
    pub distance_to_goal: Vec<f64>,
    /// Current clearance to obstacles (infinite beyond the proximity horizon).
    pub clearance: Vec<f64>,
    pub min_clearance: Vec<f64>,
    pub collisions: Vec<u32>,
    pub reached: Vec<bool>,
    pub halted: Vec<bool>,
}

impl RobotColumns {
    pub fn len(&self) -> usize {
        self.id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }
}

/// An event as recorded.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    pub robot: u32,
    /// `goal_reached`, `collision`, `mode_switch` or `note`.
    pub kind: String,
    pub text: String,
}

impl From<&SimEvent> for EventRecord {
    fn from(e: &SimEvent) -> Self {
        let kind = match e.kind {
            EventKind::GoalReached => "goal_reached",
            EventKind::Collision { .. } => "collision",
            EventKind::ModeSwitch { .. } => "mode_switch",
            EventKind::Note(_) => "note",
        };
        Self {
            robot: e.robot.0,
            kind: kind.to_owned(),
            text: e.describe(),
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepFrame {
    pub step: u64,
    /// Simulation time at the end of the step, s.
    pub time: f64,
    /// The engine's state hash after the step.
    pub hash: u64,
    pub robots: RobotColumns,
    pub events: Vec<EventRecord>,
    pub layers: VisualLayers,
}

type FrameQuery = (
    &'static RobotId,
    &'static Pose,
    &'static Twist,
    &'static VelocityCommand,
    &'static RobotMeasures,
    &'static Proximity,
    Has<Halted>,
);

/// Reads frames out of a world; keeps its query state between steps.
pub struct FrameCapture {
    query: QueryState<FrameQuery>,
    order: Vec<usize>,
}

impl FrameCapture {
    pub fn new(world: &mut World) -> Self {
        Self {
            query: world.query::<FrameQuery>(),
            order: Vec::new(),
        }
    }

    pub fn capture(&mut self, world: &World) -> StepFrame {
        let clock = world.resource::<SimClock>();
        let rows: Vec<_> = self.query.iter(world).collect();
        self.order.clear();
        self.order.extend(0..rows.len());
        self.order.sort_unstable_by_key(|&i| rows[i].0);
        let mut r = RobotColumns::default();
        for &i in &self.order {
            let (id, pose, twist, command, m, proximity, halted) = rows[i];
            r.id.push(id.0);
            r.x.push(pose.position.x);
            r.y.push(pose.position.y);
            r.heading.push(pose.heading);
            r.v.push(twist.v);
            r.omega.push(twist.omega);
            r.command_v.push(command.v);
            r.command_omega.push(command.omega);
            r.path_length.push(m.path_length);
            r.distance_to_goal.push(m.distance_to_goal);
            r.clearance.push(proximity.clearance);
            r.min_clearance.push(m.min_clearance);
            r.collisions.push(m.collisions);
            r.reached.push(m.reached);
            r.halted.push(halted);
        }
        StepFrame {
            step: clock.step,
            time: clock.time(),
            hash: world.resource::<StateHash>().0,
            robots: r,
            events: world.resource::<StepEvents>().0.iter().map(EventRecord::from).collect(),
            layers: world.get_resource::<VisualLayers>().cloned().unwrap_or_default(),
        }
    }
}
