//! From scenario text to a validated [`Scenario`]: parse, apply defaults and
//! presets, expand groups, and check every rule, collecting all problems with
//! the line of the field at fault. One file a concern: obstacles, robots
//! (with sonar and behaviour), groups (layouts and goal patterns), and the
//! checks across robots.

mod bins;
mod checks;
mod groups;
mod obstacles;
mod robots;

use crate::math;
use bins::Bins;

use crate::components::{Footprint, Goal, KinematicLimits, Pose, RobotModel};
use crate::error::{Issue, ScenarioIssues};
use crate::geometry::{Aabb, ObstacleShape, wrap_angle};
use crate::index::ObstacleIndex;
use crate::plugin::BehaviourRegistry;
use crate::rng::derive_stream;
use crate::scenario::locate::{FieldPath, line_col, locate};
use crate::scenario::presets::{DEFAULT_DISC_RADIUS, preset};
use crate::scenario::schema::{
    GoalPattern, Layout, ObstacleGroupSpec, ObstacleSpec, OnArrival, RobotFields, RobotGroupSpec, ScenarioFile,
    SonarModelSpec,
};
use crate::scenario::{Overrides, RobotSetup, Scenario, ScenarioSource, vec2};
use crate::sensing::{SonarModel, SonarPose};
use crate::spatial::UniformGrid;

/// Most robots, and most obstacles from groups, one scenario may hold.
pub const MAX_ROBOTS: usize = 1_000_000;
pub const MAX_GROUP_OBSTACLES: u32 = 1_000_000;

/// Goal tolerance when neither robot nor defaults give one, m.
pub const DEFAULT_GOAL_TOLERANCE: f64 = 0.1;

/// Parses and validates scenario `text` read from `file`.
pub fn parse_scenario(
    text: &str,
    file: &str,
    registry: &BehaviourRegistry,
    overrides: Overrides,
) -> Result<Scenario, ScenarioIssues> {
    let mut check = Checker {
        text,
        issues: Vec::new(),
    };
    let parsed: ScenarioFile = match toml::from_str(text) {
        Ok(parsed) => parsed,
        Err(e) => {
            let offset = e.span().map_or(0, |s| s.start);
            let (line, column) = line_col(text, offset);
            return Err(ScenarioIssues {
                file: file.to_owned(),
                issues: vec![Issue {
                    field: key_at(text, offset),
                    line,
                    column,
                    message: e.message().to_owned(),
                }],
            });
        }
    };
    let scenario = check.scenario(parsed, text, file, registry, overrides);
    if check.issues.is_empty() {
        Ok(scenario)
    } else {
        Err(ScenarioIssues {
            file: file.to_owned(),
            issues: check.issues,
        })
    }
}

/// The key written on the line at `offset` (for syntax errors, which carry no path).
fn key_at(text: &str, offset: usize) -> String {
    let start = text[..offset.min(text.len())].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("").trim();
    let key = line.split('=').next().unwrap_or("").trim();
    if key.is_empty() {
        "(syntax)".to_owned()
    } else {
        key.to_owned()
    }
}

struct Checker<'a> {
    text: &'a str,
    issues: Vec<Issue>,
}

fn root() -> FieldPath {
    FieldPath::root()
}

impl Checker<'_> {
    fn fail(&mut self, path: &FieldPath, message: impl Into<String>) {
        self.issues.push(Issue::at(self.text, path, message));
    }

    fn finite(&mut self, path: &FieldPath, values: &[f64]) -> bool {
        if values.iter().all(|v| v.is_finite()) {
            true
        } else {
            self.fail(path, "must be a finite number (not NaN or infinity)");
            false
        }
    }

    fn positive(&mut self, path: &FieldPath, value: f64, what: &str) -> bool {
        if value.is_finite() && value > 0.0 {
            true
        } else {
            self.fail(path, format!("{what} must be a finite number above 0, got {value}"));
            false
        }
    }

    fn scenario(
        &mut self,
        file_spec: ScenarioFile,
        text: &str,
        file: &str,
        registry: &BehaviourRegistry,
        overrides: Overrides,
    ) -> Scenario {
        let seed = overrides.seed.unwrap_or(file_spec.seed);
        let max_steps = overrides.max_steps.unwrap_or(file_spec.max_steps);
        self.positive(&root().key("dt"), file_spec.dt, "the step length dt");
        if max_steps == 0 {
            self.fail(&root().key("max_steps"), "must be at least 1");
        }
        if file_spec.dt > 60.0 {
            self.fail(
                &root().key("dt"),
                format!(
                    "a step of {} s is longer than this engine supports (60 s at most)",
                    file_spec.dt
                ),
            );
        }
        self.positive(
            &root().key("proximity_horizon"),
            file_spec.proximity_horizon,
            "the proximity horizon",
        );
        if let Some(name) = &file_spec.name {
            // The name becomes part of recording file names.
            if name.is_empty()
                || !name.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
                || name.starts_with('.')
            {
                self.fail(
                    &root().key("name"),
                    "use letters, digits, `_`, `-` and `.` only (it names the recording files)",
                );
            }
        }
        let arena = Aabb {
            min: vec2(file_spec.arena.min),
            max: vec2(file_spec.arena.max),
        };
        let arena_path = root().key("arena");
        if self.finite(&arena_path.key("min"), &[arena.min.x, arena.min.y])
            && self.finite(&arena_path.key("max"), &[arena.max.x, arena.max.y])
            && !(arena.min.x < arena.max.x && arena.min.y < arena.max.y)
        {
            self.fail(
                &arena_path.key("max"),
                "the arena's max corner must lie above and right of its min corner",
            );
        }

        let mut obstacles: Vec<ObstacleShape> = Vec::new();
        for (i, spec) in file_spec.obstacles.iter().enumerate() {
            if let Some(shape) = self.obstacle(&root().key("obstacles").index(i), spec) {
                obstacles.push(shape);
            }
        }
        for (g, spec) in file_spec.obstacle_groups.iter().enumerate() {
            self.obstacle_group(&root().key("obstacle_groups").index(g), spec, seed, g, &mut obstacles);
        }

        let obstacle_index = ObstacleIndex::new(&arena, obstacles.clone());
        let defaults = &file_spec.defaults;
        let defaults_path = root().key("defaults");
        let ctx = RobotContext {
            arena,
            walls: file_spec.arena.walls,
            obstacle_index: &obstacle_index,
            registry,
            defaults,
            defaults_path: &defaults_path,
            seed,
        };
        let mut robots: Vec<(RobotSetup, FieldPath)> = Vec::new();
        for (field, present) in [
            ("start", defaults.start.is_some()),
            ("goal", defaults.goal.is_some()),
            ("name", defaults.name.is_some()),
        ] {
            if present {
                self.fail(
                    &defaults_path.key(field),
                    format!("`{field}` is per robot and cannot be a default"),
                );
            }
        }
        for (i, own) in file_spec.robots.iter().enumerate() {
            let path = root().key("robots").index(i);
            let sources = Sources {
                own,
                own_path: &path,
                defaults,
                defaults_path: &defaults_path,
            };
            let id = robots.len() as u32;
            let Some(start) = own.start else {
                self.fail(&path, "a robot needs a `start = [x, y]`");
                continue;
            };
            let name = own.name.clone().unwrap_or_else(|| format!("robot_{id}"));
            let goal = own.goal.map(vec2);
            if let Some(robot) = self.robot(
                &ctx,
                &sources,
                id,
                name,
                vec2(start),
                own.heading.or(defaults.heading),
                goal,
            ) {
                robots.push((robot, path));
            }
        }
        for (g, group) in file_spec.robot_groups.iter().enumerate() {
            let path = root().key("robot_groups").index(g);
            self.group(&ctx, group, &path, g, &mut robots);
        }
        if file_spec.robots.is_empty() && file_spec.robot_groups.is_empty() {
            // Nothing could move: a cut-off or mistyped file, not a scene to simulate.
            self.fail(
                &root().key("robots"),
                "a scenario needs at least one robot: add a [[robots]] or [[robot_groups]] table",
            );
        }
        self.check_overlaps(&robots);
        self.check_names(&robots);

        Scenario {
            name: file_spec.name.unwrap_or_else(|| {
                std::path::Path::new(file)
                    .file_stem()
                    .map_or("scenario".into(), |s| s.to_string_lossy().into_owned())
            }),
            description: file_spec.description.unwrap_or_default(),
            source: ScenarioSource {
                file: file.to_owned(),
                text: text.to_owned(),
            },
            seed,
            dt: file_spec.dt,
            max_steps,
            end_when: file_spec.end_when,
            collision_response: file_spec.collision_response,
            proximity_horizon: file_spec.proximity_horizon,
            arena,
            arena_walls: file_spec.arena.walls,
            robots: robots.into_iter().map(|(r, _)| r).collect(),
            obstacles,
        }
    }
}

/// What every robot is checked against.
struct RobotContext<'a> {
    arena: Aabb,
    walls: bool,
    obstacle_index: &'a ObstacleIndex,
    registry: &'a BehaviourRegistry,
    /// The `[defaults]` table under every robot, and where it is written.
    defaults: &'a RobotFields,
    defaults_path: &'a FieldPath,
    /// The run's seed, for random layouts and goals.
    seed: u64,
}

/// A robot's own fields and the defaults beneath them, with their paths.
struct Sources<'a> {
    own: &'a RobotFields,
    own_path: &'a FieldPath,
    defaults: &'a RobotFields,
    defaults_path: &'a FieldPath,
}

impl Sources<'_> {
    /// Where a field's value was written: the robot's table if it has the field, else [defaults].
    fn path(&self, own_has_it: bool, field: &str) -> FieldPath {
        if own_has_it {
            self.own_path.key(field)
        } else {
            self.defaults_path.key(field)
        }
    }
}
