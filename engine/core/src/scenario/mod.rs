//! Scenarios: the TOML file format, its validation, and the resolved form the
//! simulation spawns from.
//!
//! TOML rather than RON: its parser keeps the span of every key and value, so a
//! semantic error (a start inside an obstacle, say) can point at the line of
//! the field, not just at the first syntax error; and it is the format Rust
//! users already write every day in `Cargo.toml`.

mod locate;
mod presets;
mod resolve;
mod schema;

pub use crate::collision::CollisionResponse;
pub use crate::sensing::SonarPose;
pub use locate::{FieldPath, Seg, line_col, locate};
pub use presets::{DEFAULT_DISC_RADIUS, Preset, preset};
pub use resolve::parse_scenario;
pub use schema::EndCondition;

use glam::DVec2;

use crate::components::{Footprint, Goal, KinematicLimits, Pose, RobotModel};
use crate::geometry::{Aabb, ObstacleShape};

/// Values given on the command line that take precedence over the file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Overrides {
    pub seed: Option<u64>,
    pub max_steps: Option<u64>,
}

/// Where a scenario came from: enough to report errors and to re-run it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScenarioSource {
    /// The file name as given (for messages).
    pub file: String,
    /// The exact text, stored in recordings so a file alone can be re-run.
    pub text: String,
}

/// A validated scenario, with groups expanded and presets applied.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub name: String,
    pub description: String,
    pub source: ScenarioSource,
    pub seed: u64,
    pub dt: f64,
    pub max_steps: u64,
    pub end_when: EndCondition,
    pub collision_response: CollisionResponse,
    pub proximity_horizon: f64,
    pub arena: Aabb,
    pub arena_walls: bool,
    /// `robots[i].id == i`.
    pub robots: Vec<RobotSetup>,
    /// `obstacles[i]` is obstacle id `i`.
    pub obstacles: Vec<ObstacleShape>,
}

/// One robot, ready to spawn.
#[derive(Clone, Debug)]
pub struct RobotSetup {
    pub id: u32,
    pub name: String,
    pub model: RobotModel,
    pub footprint: Footprint,
    pub limits: KinematicLimits,
    pub priority: f64,
    pub start: Pose,
    pub goal: Option<Goal>,
    pub behaviour: String,
    /// The behaviour table without its `type`.
    pub behaviour_params: toml::Table,
    pub sonar: Vec<SonarPose>,
    pub sonar_model: crate::sensing::SonarModel,
}

impl Scenario {
    /// The robots' largest circumradius.
    pub fn max_robot_radius(&self) -> f64 {
        self.robots
            .iter()
            .map(|r| r.footprint.circumradius())
            .fold(0.0, f64::max)
    }

    /// Straight-line start-to-goal distance of a robot (0 without a goal).
    pub fn straight_line(robot: &RobotSetup) -> f64 {
        robot.goal.map_or(0.0, |g| (g.position - robot.start.position).length())
    }
}

pub(crate) fn vec2(v: [f64; 2]) -> DVec2 {
    DVec2::new(v[0], v[1])
}
