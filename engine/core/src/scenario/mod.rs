//! Scenarios: the TOML file format, its validation, and the resolved form the
//! simulation spawns from.
//!
//! TOML rather than RON: its parser keeps the span of every key and value, so a
//! semantic error (a start inside an obstacle, say) can point at the line of
//! the field, not just at the first syntax error; and it is the format Rust
//! users already write every day in `Cargo.toml`.

mod locate;
mod params;
mod presets;
mod resolve;
mod schema;

pub use crate::collision::CollisionResponse;
pub use crate::sensing::SonarPose;
pub use locate::{FieldPath, Seg, line_col, locate};
pub use params::{apply_parameters, parse_path};
pub use presets::{DEFAULT_DISC_RADIUS, Preset, preset};
pub use resolve::parse_scenario;
pub use schema::EndCondition;

use glam::DVec2;

use crate::components::{Footprint, Goal, KinematicLimits, Pose, RobotModel};
use crate::geometry::{Aabb, ObstacleShape};

/// Values given on the command line that take precedence over the file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Overrides {
    /// Seed in place of the file's `seed`.
    pub seed: Option<u64>,
    /// Step limit in place of the file's `max_steps`.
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
    /// The scenario's name (the file's `name`, else its file stem); it names the recording files.
    pub name: String,
    /// Free-text description (empty when the file gives none).
    pub description: String,
    /// The file name and exact text the scenario was read from.
    pub source: ScenarioSource,
    /// Seed of every random stream in the run (the command line's over the file's).
    pub seed: u64,
    /// Step length, s.
    pub dt: f64,
    /// The run ends after this many steps at the latest.
    pub max_steps: u64,
    /// When the run stops before `max_steps`.
    pub end_when: EndCondition,
    /// What a collision does to the robot.
    pub collision_response: CollisionResponse,
    /// Distance up to which clearances and separations are measured exactly, m.
    pub proximity_horizon: f64,
    /// The arena's extent in the world frame, m.
    pub arena: Aabb,
    /// Whether the arena's edges are walls that robots collide with.
    pub arena_walls: bool,
    /// `robots[i].id == i`.
    pub robots: Vec<RobotSetup>,
    /// `obstacles[i]` is obstacle id `i`.
    pub obstacles: Vec<ObstacleShape>,
}

/// One robot, ready to spawn.
#[derive(Clone, Debug)]
pub struct RobotSetup {
    /// Stable robot id: the robot's index in the scenario.
    pub id: u32,
    /// Unique name (given, else `robot_<id>`, or `<group>_<k>` in a group).
    pub name: String,
    /// The preset the robot is built from.
    pub model: RobotModel,
    /// Body in the robot's own frame.
    pub footprint: Footprint,
    /// Velocity and acceleration limits.
    pub limits: KinematicLimits,
    /// Task priority; higher clears its way first (1 unless given).
    pub priority: f64,
    /// Start pose, heading wrapped to (-pi, pi].
    pub start: Pose,
    /// The goal point and tolerance, if the robot has one.
    pub goal: Option<Goal>,
    /// Where the goal's next positions come from, if it moves on once reached.
    pub goal_redraw: Option<crate::goals::GoalRedraw>,
    /// Name of the registered behaviour that drives the robot.
    pub behaviour: String,
    /// The behaviour table without its `type`.
    pub behaviour_params: toml::Table,
    /// Sonar mounts in ring order, robot frame (empty without a ring).
    pub sonar: Vec<SonarPose>,
    /// The model every sonar on the ring shares.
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
