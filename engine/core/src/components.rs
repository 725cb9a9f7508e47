//! The components that make up robots, goals, obstacles and sensors.
//!
//! Every entity that takes part in a result carries a stable id component
//! (`RobotId`, `GoalId`, `ObstacleId`); systems order by those ids, never by
//! `Entity` or query order, so spawn order never changes a result.

use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::geometry::unit;

pub use crate::geometry::{Footprint, ObstacleShape};

/// Stable robot id: the robot's index in the scenario (explicit robots first,
/// then groups in file order).
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize)]
pub struct RobotId(pub u32);

/// Human-readable robot name from the scenario (defaults to `robot_<id>`).
#[derive(Component, Clone, Debug, PartialEq, Eq)]
pub struct RobotName(pub String);

/// Planar pose in the world frame.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[require(Facing)]
pub struct Pose {
    /// Position in the world frame, m.
    pub position: DVec2,
    /// Heading in radians, counter-clockwise from +x, kept in (-pi, pi].
    pub heading: f64,
}

/// The unit vector along a heading, kept with the heading it was worked out
/// for. The integration keeps it for the heading it leaves, so the next
/// step's steering and move read it instead of working out the same sine and
/// cosine again. A pose written anywhere else only leaves it stale, and a
/// stale one is never used: [`Self::unit`] checks the heading bit for bit.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Facing {
    heading: f64,
    unit: DVec2,
}

impl Default for Facing {
    fn default() -> Self {
        Self::new(0.0)
    }
}

impl Facing {
    /// The unit vector along `heading`, kept.
    pub fn new(heading: f64) -> Self {
        Self {
            heading,
            unit: unit(heading),
        }
    }

    /// The unit vector along `heading`: the kept one when it was worked out for that heading, else worked out now.
    #[inline]
    pub fn unit(&self, heading: f64) -> DVec2 {
        if self.heading.to_bits() == heading.to_bits() {
            self.unit
        } else {
            unit(heading)
        }
    }

    /// Keeps the unit vector along `heading` (no work when it is the one kept).
    #[inline]
    pub fn follow(&mut self, heading: f64) {
        if self.heading.to_bits() != heading.to_bits() {
            *self = Self::new(heading);
        }
    }
}

/// The pose at the start of the current step (for path length and for undoing a blocked move).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PreviousPose(pub Pose);

/// The robot's actual velocity after limits, in its own frame.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Twist {
    /// Forward speed, m/s.
    pub v: f64,
    /// Turn rate, rad/s.
    pub omega: f64,
}

/// What the behaviour asks for this step; the engine applies limits when integrating.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VelocityCommand {
    /// Requested forward speed, m/s.
    pub v: f64,
    /// Requested turn rate, rad/s.
    pub omega: f64,
}

/// The robot's body in its own frame.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Body(pub Footprint);

/// Velocity and acceleration limits. Infinite acceleration means none.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct KinematicLimits {
    /// Top forward speed, m/s.
    pub v_max: f64,
    /// Top turn rate, rad/s.
    pub omega_max: f64,
    /// Largest forward acceleration, m/s^2.
    pub accel_max: f64,
    /// Largest angular acceleration, rad/s^2.
    pub alpha_max: f64,
    /// Whether the robot may drive backwards (unicycle robots usually may; behaviours decide).
    pub reverse: bool,
}

/// Task priority (the F2 method's Tp); higher clears its way first.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Priority(pub f64);

/// Which model preset the robot was built from.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RobotModel {
    /// The Amigo: a 0.33 m by 0.28 m box with eight sonars.
    Amigo,
    /// The Pioneer P3-DX: a 0.511 m by 0.425 m box, origin at the wheel axle, with sixteen sonars.
    P3dx,
    /// A disc of the scenario's `radius` (0.2 m unless given), without sonar.
    Disc,
}

impl RobotModel {
    /// The preset's name as scenarios write it (`amigo`, `p3dx`, `disc`).
    pub fn name(self) -> &'static str {
        match self {
            RobotModel::Amigo => "amigo",
            RobotModel::P3dx => "p3dx",
            RobotModel::Disc => "disc",
        }
    }
}

/// Name of the behaviour that drives this robot (as written in the scenario).
#[derive(Component, Clone, Debug, PartialEq, Eq)]
pub struct BehaviourName(pub String);

/// Links a robot to the goal entity it is heading for.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct GoalRef(pub Entity);

/// Stable goal id (the owning robot's id for per-robot goals).
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct GoalId(pub u32);

/// A place a robot should reach.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Goal {
    /// Goal point in the world frame, m.
    pub position: DVec2,
    /// A robot is at the goal when its origin is within this distance.
    pub tolerance: f64,
}

/// Stable obstacle id: the obstacle's index in the scenario.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize)]
pub struct ObstacleId(pub u32);

/// A static obstacle.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct Obstacle(pub ObstacleShape);

/// Marks a robot stopped for good by a collision (collision response `stop`).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Halted;

/// What kind of sensor a mount carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SensorKind {
    /// An ultrasonic range sensor on the robot's sonar ring.
    Sonar,
}

/// A sensor entity, spawned as a child of its robot (`ChildOf`), with its pose
/// in the robot's frame.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct SensorMount {
    /// The kind of sensor mounted.
    pub kind: SensorKind,
    /// Index on the robot's ring, 0-based (reports number them from 1).
    pub index: u16,
    /// Mount position in the robot frame, m.
    pub offset: DVec2,
    /// Mount heading in the robot frame, rad.
    pub heading: f64,
}
