//! The scenario file format (TOML), as serde types. Unknown fields are errors
//! everywhere. Semantic checks live in `resolve/`.

use serde::Deserialize;

use crate::collision::CollisionResponse;
use crate::components::RobotModel;

pub type Vec2 = [f64; 2];

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    pub name: Option<String>,
    pub description: Option<String>,
    #[serde(default)]
    pub seed: u64,
    /// Step length, s.
    pub dt: f64,
    /// The run ends after this many steps at the latest.
    pub max_steps: u64,
    #[serde(default)]
    pub end_when: EndCondition,
    #[serde(default)]
    pub collision_response: CollisionResponse,
    /// Clearances and separations are measured exactly up to this distance, m;
    /// beyond it they read as "clear".
    #[serde(default = "default_horizon")]
    pub proximity_horizon: f64,
    pub arena: ArenaSpec,
    /// Values every robot starts from; a robot's own fields override them.
    #[serde(default)]
    pub defaults: RobotFields,
    #[serde(default)]
    pub robots: Vec<RobotFields>,
    #[serde(default)]
    pub robot_groups: Vec<RobotGroupSpec>,
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    #[serde(default)]
    pub obstacle_groups: Vec<ObstacleGroupSpec>,
}

/// When a run stops before `max_steps`.
#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum EndCondition {
    /// Every robot with a goal has reached it (or is halted by a collision).
    #[default]
    AllReached,
    /// Always run `max_steps`.
    MaxSteps,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct ArenaSpec {
    pub min: Vec2,
    pub max: Vec2,
    /// Whether the arena's edges are walls that robots collide with.
    #[serde(default = "yes")]
    pub walls: bool,
}

fn default_horizon() -> f64 {
    1.0
}

fn yes() -> bool {
    true
}

/// A robot's fields. In `[[robots]]`, `start` is required; in `[defaults]` and
/// a group's `robot` table, `start`, `goal` and `name` are not allowed.
#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct RobotFields {
    pub name: Option<String>,
    pub preset: Option<RobotModel>,
    /// Start position, m.
    pub start: Option<Vec2>,
    /// Start heading, rad, counter-clockwise from +x.
    pub heading: Option<f64>,
    pub goal: Option<Vec2>,
    pub goal_tolerance: Option<f64>,
    /// Behaviour table: `{ type = "go_to_goal", ...parameters }`.
    pub behaviour: Option<toml::Table>,
    /// Disc radius, m (the `disc` preset only).
    pub radius: Option<f64>,
    pub v_max: Option<f64>,
    pub omega_max: Option<f64>,
    pub accel_max: Option<f64>,
    pub alpha_max: Option<f64>,
    pub reverse: Option<bool>,
    pub priority: Option<f64>,
    /// Whether to mount the preset's sonar ring (default: yes for presets that have one).
    pub sonar: Option<bool>,
    /// The sonar model, field by field over `[defaults]`'s.
    pub sonar_model: Option<SonarModelSpec>,
}

/// Sonar settings; anything left out keeps its default (SPEC: 0.1-5 m, 15 deg, 5 rays).
#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct SonarModelSpec {
    pub min_range: Option<f64>,
    pub max_range: Option<f64>,
    /// Full cone width, degrees.
    pub cone: Option<f64>,
    pub rays: Option<u32>,
    /// Steps between readings.
    pub period: Option<u32>,
    /// Gaussian range noise (standard deviation), m.
    pub noise: Option<f64>,
    /// Chance a reading is lost, in [0, 1).
    pub dropout: Option<f64>,
    /// A custom ring replacing the preset's: [x m, y m, heading deg] per sonar.
    pub ring: Option<Vec<[f64; 3]>>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct RobotGroupSpec {
    /// Prefix for robot names: `<name>_<k>`.
    pub name: Option<String>,
    pub count: u32,
    pub layout: Layout,
    #[serde(default)]
    pub goals: GoalPattern,
    #[serde(default)]
    pub robot: RobotFields,
}

/// Where a group's robots start.
#[derive(Deserialize, Debug, Clone)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Layout {
    /// Evenly spaced on a circle, facing its centre.
    Circle { centre: Vec2, radius: f64 },
    /// Row by row from `origin`, `columns` per row.
    Grid {
        origin: Vec2,
        columns: u32,
        spacing: Vec2,
        heading: Option<f64>,
    },
    /// Uniformly at random in a box, without overlaps (seeded).
    Random { min: Vec2, max: Vec2 },
}

/// Where a group's robots go.
#[derive(Deserialize, Debug, Clone, Default)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum GoalPattern {
    /// No goals (behaviours such as coverage need none).
    #[default]
    None,
    /// The point opposite the start through the circle's centre (circle layout only).
    Antipodal,
    /// The start moved by a fixed offset.
    Offset { by: Vec2 },
    /// Uniformly at random in a box (seeded).
    Random {
        min: Vec2,
        max: Vec2,
        #[serde(default)]
        on_arrival: OnArrival,
    },
}

/// What a random goal does once its robot arrives.
#[derive(Deserialize, Debug, Clone, Copy, Default, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum OnArrival {
    /// The goal stays: the robot has arrived.
    #[default]
    Stay,
    /// The robot takes a new goal drawn in the same box, and drives on.
    Redraw,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObstacleSpec {
    /// A point on an obstacle's periphery (the seed cases' obstacles).
    Point {
        at: Vec2,
    },
    Disc {
        centre: Vec2,
        radius: f64,
    },
    /// A closed polygon given by its corners.
    Polygon {
        points: Vec<Vec2>,
    },
    /// An axis-aligned box.
    Rect {
        min: Vec2,
        max: Vec2,
    },
    /// A wall segment of zero thickness.
    Wall {
        from: Vec2,
        to: Vec2,
    },
}

#[derive(Deserialize, Debug, Clone)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObstacleGroupSpec {
    /// `count` discs with radii drawn from `radius = [lo, hi]`, placed uniformly in a box
    /// without overlapping each other (seeded).
    RandomDiscs {
        count: u32,
        radius: Vec2,
        min: Vec2,
        max: Vec2,
    },
}
