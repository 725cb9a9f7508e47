//! From scenario text to a validated [`Scenario`]: parse, apply defaults and
//! presets, expand groups, and check every rule, collecting all problems with
//! the line of the field at fault.

use crate::math;
use glam::DVec2;
use rand::Rng;

use super::locate::{FieldPath, line_col, locate};
use super::presets::{DEFAULT_DISC_RADIUS, SonarPose, preset};
use super::schema::{
    GoalPattern, Layout, ObstacleGroupSpec, ObstacleSpec, RobotFields, RobotGroupSpec, ScenarioFile, SonarModelSpec,
};
use super::{Overrides, RobotSetup, Scenario, ScenarioSource, vec2};
use crate::components::{Footprint, Goal, KinematicLimits, Pose, RobotModel};
use crate::error::{Issue, ScenarioIssues};
use crate::geometry::{Aabb, ObstacleShape, wrap_angle};
use crate::index::ObstacleIndex;
use crate::plugin::BehaviourRegistry;
use crate::rng::derive_stream;
use crate::sensing::SonarModel;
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
        let (line, column) = line_col(self.text, locate(self.text, path));
        self.issues.push(Issue {
            field: path.to_string(),
            line,
            column,
            message: message.into(),
        });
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
        let ctx = RobotContext {
            arena,
            walls: file_spec.arena.walls,
            obstacle_index: &obstacle_index,
            registry,
        };
        let mut robots: Vec<(RobotSetup, FieldPath)> = Vec::new();
        let defaults = &file_spec.defaults;
        let defaults_path = root().key("defaults");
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
            self.group(&ctx, group, &path, defaults, &defaults_path, seed, g, &mut robots);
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

    fn obstacle(&mut self, path: &FieldPath, spec: &ObstacleSpec) -> Option<ObstacleShape> {
        let shape = match spec {
            ObstacleSpec::Point { at } => self
                .finite(&path.key("at"), at)
                .then(|| ObstacleShape::Point(vec2(*at)))?,
            ObstacleSpec::Disc { centre, radius } => {
                let ok = self.finite(&path.key("centre"), centre);
                (self.positive(&path.key("radius"), *radius, "a disc's radius") && ok).then(|| ObstacleShape::Disc {
                    centre: vec2(*centre),
                    radius: *radius,
                })?
            }
            ObstacleSpec::Polygon { points } => {
                let ring: Vec<DVec2> = points.iter().map(|p| vec2(*p)).collect();
                let flat: Vec<f64> = points.iter().flatten().copied().collect();
                if !self.finite(&path.key("points"), &flat) {
                    return None;
                }
                if ring.len() < 3 || polygon_area(&ring).abs() < 1e-12 {
                    self.fail(
                        &path.key("points"),
                        "a polygon needs at least 3 corners enclosing a non-zero area",
                    );
                    return None;
                }
                ObstacleShape::Polygon(ring)
            }
            ObstacleSpec::Rect { min, max } => {
                if !(self.finite(&path.key("min"), min) && self.finite(&path.key("max"), max)) {
                    return None;
                }
                if !(min[0] < max[0] && min[1] < max[1]) {
                    self.fail(
                        &path.key("max"),
                        "a rect's max corner must lie above and right of its min corner",
                    );
                    return None;
                }
                ObstacleShape::Polygon(vec![
                    DVec2::new(min[0], min[1]),
                    DVec2::new(max[0], min[1]),
                    DVec2::new(max[0], max[1]),
                    DVec2::new(min[0], max[1]),
                ])
            }
            ObstacleSpec::Wall { from, to } => {
                if !(self.finite(&path.key("from"), from) && self.finite(&path.key("to"), to)) {
                    return None;
                }
                if from == to {
                    self.fail(&path.key("to"), "a wall needs two different end points");
                    return None;
                }
                ObstacleShape::Segment(vec2(*from), vec2(*to))
            }
        };
        Some(shape)
    }

    fn obstacle_group(
        &mut self,
        path: &FieldPath,
        spec: &ObstacleGroupSpec,
        seed: u64,
        group: usize,
        obstacles: &mut Vec<ObstacleShape>,
    ) {
        let ObstacleGroupSpec::RandomDiscs {
            count,
            radius,
            min,
            max,
        } = spec;
        let (lo, hi) = (radius[0], radius[1]);
        let ok_r = self.positive(&path.key("radius"), lo, "the smallest radius");
        if ok_r && !(hi.is_finite() && hi >= lo) {
            self.fail(
                &path.key("radius"),
                "radius = [smallest, largest] needs largest >= smallest",
            );
            return;
        }
        let Some(area) = self.region(path, *min, *max) else {
            return;
        };
        if !ok_r {
            return;
        }
        // Discs cannot cover more than about 90% of a box: fail at once instead of searching for ages.
        let least_area = f64::from(*count) * std::f64::consts::PI * lo * lo;
        if *count > MAX_GROUP_OBSTACLES || least_area > 0.9 * area.size().x * area.size().y {
            self.fail(
                &path.key("count"),
                format!("{count} discs of radius {lo} m or more cannot fit in the box"),
            );
            return;
        }
        let mut rng = derive_stream(seed, group as u64, "obstacle_group");
        let mut placed: Vec<(DVec2, f64)> = Vec::new();
        let mut bins = Bins::new(2.0 * hi);
        let attempts = 200 * (*count as usize) + 1000;
        for _ in 0..attempts {
            if placed.len() == *count as usize {
                break;
            }
            let r = if hi > lo { rng.random_range(lo..hi) } else { lo };
            let c = DVec2::new(
                rng.random_range(area.min.x..area.max.x),
                rng.random_range(area.min.y..area.max.y),
            );
            let clear = bins.near(c).all(|k| {
                let (pc, pr) = placed[k];
                (pc - c).length() > pr + r
            });
            if clear {
                bins.insert(c, placed.len());
                placed.push((c, r));
            }
        }
        if placed.len() < *count as usize {
            self.fail(
                &path.key("count"),
                format!("only {} of {count} discs fit without overlapping", placed.len()),
            );
        }
        obstacles.extend(
            placed
                .into_iter()
                .map(|(centre, radius)| ObstacleShape::Disc { centre, radius }),
        );
    }

    /// A non-empty box given as `min`/`max` under `path`.
    fn region(&mut self, path: &FieldPath, min: [f64; 2], max: [f64; 2]) -> Option<Aabb> {
        if !(self.finite(&path.key("min"), &min) && self.finite(&path.key("max"), &max)) {
            return None;
        }
        if !(min[0] < max[0] && min[1] < max[1]) {
            self.fail(
                &path.key("max"),
                "the box's max corner must lie above and right of its min corner",
            );
            return None;
        }
        if !((max[0] - min[0]).is_finite() && (max[1] - min[1]).is_finite()) {
            self.fail(&path.key("max"), "the box is too large to sample from");
            return None;
        }
        Some(Aabb {
            min: vec2(min),
            max: vec2(max),
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn robot(
        &mut self,
        ctx: &RobotContext<'_>,
        src: &Sources<'_>,
        id: u32,
        name: String,
        start: DVec2,
        heading: Option<f64>,
        goal: Option<DVec2>,
    ) -> Option<RobotSetup> {
        let issues_before = self.issues.len();
        let (own, defaults) = (src.own, src.defaults);
        let model = own.preset.or(defaults.preset).unwrap_or(RobotModel::Disc);
        let base = preset(model);
        let footprint = match (model, own.radius.or(defaults.radius)) {
            (RobotModel::Disc, r) => {
                let radius = r.unwrap_or(DEFAULT_DISC_RADIUS);
                self.positive(&src.path(own.radius.is_some(), "radius"), radius, "radius");
                Footprint::Disc { radius }
            }
            (_, Some(_)) => {
                self.fail(
                    &src.path(own.radius.is_some(), "radius"),
                    format!(
                        "`radius` applies to the disc preset only; the {} preset has a fixed body",
                        model.name()
                    ),
                );
                base.footprint
            }
            (_, None) => base.footprint,
        };
        let mut number = |field: &str, own_value: Option<f64>, default_value: Option<f64>| {
            let value = own_value.or(default_value);
            if let Some(v) = value {
                self.positive(&src.path(own_value.is_some(), field), v, field);
            }
            value
        };
        let limits = KinematicLimits {
            v_max: number("v_max", own.v_max, defaults.v_max).unwrap_or(base.v_max),
            omega_max: number("omega_max", own.omega_max, defaults.omega_max).unwrap_or(base.omega_max),
            accel_max: number("accel_max", own.accel_max, defaults.accel_max).unwrap_or(f64::INFINITY),
            alpha_max: number("alpha_max", own.alpha_max, defaults.alpha_max).unwrap_or(f64::INFINITY),
            reverse: own.reverse.or(defaults.reverse).unwrap_or(false),
        };
        let priority = number("priority", own.priority, defaults.priority).unwrap_or(1.0);
        let tolerance =
            number("goal_tolerance", own.goal_tolerance, defaults.goal_tolerance).unwrap_or(DEFAULT_GOAL_TOLERANCE);
        let heading = heading.unwrap_or(0.0);
        let start_path = src.own_path.key("start");
        if !self.finite(&start_path, &[start.x, start.y]) || !self.finite(&src.own_path.key("heading"), &[heading]) {
            return None;
        }
        let start_pose = Pose {
            position: start,
            heading: wrap_angle(heading),
        };
        self.check_start(ctx, &start_path, &footprint, &start_pose);
        let goal = match goal {
            Some(g) => {
                let goal_path = src.own_path.key("goal");
                if self.finite(&goal_path, &[g.x, g.y]) {
                    self.check_goal(ctx, &goal_path, &footprint, g);
                }
                Some(Goal { position: g, tolerance })
            }
            None => None,
        };
        let (behaviour, behaviour_params) = self.behaviour(ctx, src)?;
        let (sonar_model, ring) = self.sonar_model(src);
        let sonar = if !own.sonar.or(defaults.sonar).unwrap_or(true) {
            Vec::new()
        } else {
            ring.unwrap_or(base.sonar)
        };
        (self.issues.len() == issues_before).then_some(RobotSetup {
            id,
            name,
            model,
            footprint,
            limits,
            priority,
            start: start_pose,
            goal,
            behaviour,
            behaviour_params,
            sonar,
            sonar_model,
        })
    }

    /// The sonar model, the robot's fields over `[defaults]`'s, and a custom ring if given.
    fn sonar_model(&mut self, src: &Sources<'_>) -> (SonarModel, Option<Vec<SonarPose>>) {
        let empty = SonarModelSpec::default();
        let own = src.own.sonar_model.as_ref().unwrap_or(&empty);
        let defaults = src.defaults.sonar_model.as_ref().unwrap_or(&empty);
        let mut model = SonarModel::default();
        let path = |field: &str, own_has: bool| {
            src.path(src.own.sonar_model.is_some() && own_has, "sonar_model")
                .key(field)
        };
        let mut pick =
            |field: &str, a: Option<f64>, b: Option<f64>, ok: fn(f64) -> bool, rule: &str, slot: &mut f64| {
                if let Some(v) = a.or(b) {
                    if ok(v) {
                        *slot = v;
                    } else {
                        self.fail(&path(field, a.is_some()), format!("{field} {rule}, got {v}"));
                    }
                }
            };
        pick(
            "min_range",
            own.min_range,
            defaults.min_range,
            |v| v.is_finite() && v >= 0.0,
            "must be a finite distance >= 0",
            &mut model.min_range,
        );
        pick(
            "max_range",
            own.max_range,
            defaults.max_range,
            |v| v.is_finite() && v > 0.0,
            "must be a finite distance above 0",
            &mut model.max_range,
        );
        let mut cone = model.cone.to_degrees();
        pick(
            "cone",
            own.cone,
            defaults.cone,
            |v| (0.0..=180.0).contains(&v),
            "must be a width in degrees between 0 and 180",
            &mut cone,
        );
        model.cone = cone.to_radians();
        pick(
            "noise",
            own.noise,
            defaults.noise,
            |v| v.is_finite() && v >= 0.0,
            "must be a standard deviation >= 0",
            &mut model.noise,
        );
        pick(
            "dropout",
            own.dropout,
            defaults.dropout,
            |v| (0.0..1.0).contains(&v),
            "must be a probability in [0, 1)",
            &mut model.dropout,
        );
        for (field, a, b, slot) in [
            ("rays", own.rays, defaults.rays, &mut model.rays),
            ("period", own.period, defaults.period, &mut model.period),
        ] {
            if let Some(v) = a.or(b) {
                if (1..=64).contains(&v) || (field == "period" && v >= 1) {
                    *slot = v;
                } else {
                    self.fail(
                        &path(field, a.is_some()),
                        format!("{field} must be at least 1 (rays at most 64), got {v}"),
                    );
                }
            }
        }
        if model.min_range >= model.max_range {
            self.fail(
                &path("max_range", own.max_range.is_some()),
                format!(
                    "max_range ({}) must exceed min_range ({})",
                    model.max_range, model.min_range
                ),
            );
        }
        let ring = own.ring.as_ref().or(defaults.ring.as_ref()).map(|ring| {
            let ring_path = path("ring", own.ring.is_some());
            if ring.is_empty() || ring.iter().flatten().any(|v| !v.is_finite()) {
                self.fail(&ring_path, "must list at least one finite [x, y, heading_deg] mount");
            }
            ring.iter()
                .map(|m| SonarPose {
                    offset: DVec2::new(m[0], m[1]),
                    heading: m[2].to_radians(),
                })
                .collect()
        });
        (model, ring)
    }

    fn behaviour(&mut self, ctx: &RobotContext<'_>, src: &Sources<'_>) -> Option<(String, toml::Table)> {
        let path = src.path(src.own.behaviour.is_some(), "behaviour");
        let Some(table) = src.own.behaviour.as_ref().or(src.defaults.behaviour.as_ref()) else {
            self.fail(
                &src.own_path.key("behaviour"),
                "no behaviour: give `behaviour = { type = \"...\" }` here or in [defaults]",
            );
            return None;
        };
        let Some(kind) = table.get("type").and_then(toml::Value::as_str) else {
            self.fail(&path, "the behaviour table needs `type = \"<behaviour name>\"`");
            return None;
        };
        let mut params = table.clone();
        params.remove("type");
        match ctx.registry.parse(kind, &params) {
            Ok(_) => Some((kind.to_owned(), params)),
            Err(e) => {
                let at = match &e.field {
                    Some(field) => path.key(field),
                    None if !ctx.registry.contains(kind) => path.key("type"),
                    None => path.clone(),
                };
                self.fail(&at, format!("behaviour `{kind}`: {}", e.message));
                None
            }
        }
    }

    fn check_start(&mut self, ctx: &RobotContext<'_>, path: &FieldPath, body: &Footprint, pose: &Pose) {
        let p = pose.position;
        if !ctx.arena.contains(p) {
            self.fail(path, format!("start ({}, {}) is outside the arena", p.x, p.y));
            return;
        }
        if ctx.walls && !body_inside(&ctx.arena, body, pose) {
            self.fail(path, format!("a robot at ({}, {}) overlaps the arena wall", p.x, p.y));
        }
        let mut inside = None;
        ctx.obstacle_index
            .for_each_near(Aabb::around(p, body.circumradius()), |k, shape| {
                if inside.is_none() && shape.distance_to_body(body, p, pose.heading) <= 0.0 {
                    inside = Some(k.0);
                }
            });
        if let Some(k) = inside {
            self.fail(
                path,
                format!("start ({}, {}) is inside or touching obstacle {k}", p.x, p.y),
            );
        }
    }

    fn check_goal(&mut self, ctx: &RobotContext<'_>, path: &FieldPath, body: &Footprint, goal: DVec2) {
        if !ctx.arena.contains(goal) {
            self.fail(path, format!("goal ({}, {}) is outside the arena", goal.x, goal.y));
            return;
        }
        // A robot parked at the goal must fit in every heading it might arrive with.
        let half_width = match *body {
            Footprint::Disc { radius } => radius,
            Footprint::Rect {
                front,
                back,
                half_width,
            } => front.min(back).min(half_width),
        };
        let mut inside = None;
        ctx.obstacle_index
            .for_each_near(Aabb::around(goal, half_width), |k, shape| {
                if inside.is_none() && shape.distance_to_point(goal) < half_width {
                    inside = Some(k.0);
                }
            });
        if let Some(k) = inside {
            self.fail(
                path,
                format!(
                    "goal ({}, {}) is inside obstacle {k} or too close for the robot's body",
                    goal.x, goal.y
                ),
            );
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn group(
        &mut self,
        ctx: &RobotContext<'_>,
        group: &RobotGroupSpec,
        path: &FieldPath,
        defaults: &RobotFields,
        defaults_path: &FieldPath,
        seed: u64,
        g: usize,
        robots: &mut Vec<(RobotSetup, FieldPath)>,
    ) {
        let template_path = path.key("robot");
        for (field, present) in [
            ("start", group.robot.start.is_some()),
            ("goal", group.robot.goal.is_some()),
            ("name", group.robot.name.is_some()),
        ] {
            if present {
                self.fail(
                    &template_path.key(field),
                    format!("`{field}` comes from the group's layout and goals"),
                );
            }
        }
        if group.count == 0 {
            self.fail(&path.key("count"), "a group needs at least 1 robot");
            return;
        }
        if robots.len() + group.count as usize > MAX_ROBOTS {
            self.fail(
                &path.key("count"),
                format!("a scenario may hold at most {MAX_ROBOTS} robots"),
            );
            return;
        }
        let n = group.count as usize;
        let layout_path = path.key("layout");
        let mut rng = derive_stream(seed, g as u64, "robot_group");
        let body_radius = match group.robot.preset.or(defaults.preset).unwrap_or(RobotModel::Disc) {
            RobotModel::Disc => group.robot.radius.or(defaults.radius).unwrap_or(DEFAULT_DISC_RADIUS),
            model => preset(model).footprint.circumradius(),
        };
        let (starts, centre): (Vec<(DVec2, f64)>, Option<DVec2>) = match &group.layout {
            Layout::Circle { centre, radius } => {
                if !(self.finite(&layout_path.key("centre"), centre)
                    & self.positive(&layout_path.key("radius"), *radius, "the circle's radius"))
                {
                    return;
                }
                let c = vec2(*centre);
                let starts = (0..n)
                    .map(|k| {
                        let a = std::f64::consts::TAU * k as f64 / n as f64;
                        let p = c + DVec2::new(math::cos(a), math::sin(a)) * *radius;
                        (p, wrap_angle(a + std::f64::consts::PI))
                    })
                    .collect();
                (starts, Some(c))
            }
            Layout::Grid {
                origin,
                columns,
                spacing,
                heading,
            } => {
                let ok =
                    self.finite(&layout_path.key("origin"), origin) & self.finite(&layout_path.key("spacing"), spacing);
                if *columns == 0 {
                    self.fail(&layout_path.key("columns"), "a grid needs at least 1 column");
                    return;
                }
                if !ok {
                    return;
                }
                let h = heading.unwrap_or(0.0);
                let starts = (0..n)
                    .map(|k| {
                        let (row, col) = ((k / *columns as usize) as f64, (k % *columns as usize) as f64);
                        (
                            DVec2::new(origin[0] + col * spacing[0], origin[1] + row * spacing[1]),
                            h,
                        )
                    })
                    .collect();
                (starts, None)
            }
            Layout::Random { min, max } => {
                let Some(area) = self.region(&layout_path, *min, *max) else {
                    return;
                };
                let Some(starts) = random_layout(&mut rng, area, n, body_radius, robots, ctx.obstacle_index) else {
                    self.fail(
                        &path.key("count"),
                        format!("{n} robots do not fit in the layout box without overlapping"),
                    );
                    return;
                };
                (starts, None)
            }
        };
        let goals_path = path.key("goals");
        let goals: Vec<Option<DVec2>> = match &group.goals {
            GoalPattern::None => vec![None; n],
            GoalPattern::Antipodal => {
                let Some(c) = centre else {
                    self.fail(&goals_path, "antipodal goals need a circle layout");
                    return;
                };
                starts.iter().map(|(p, _)| Some(2.0 * c - *p)).collect()
            }
            GoalPattern::Offset { by } => {
                if !self.finite(&goals_path.key("by"), by) {
                    return;
                }
                starts.iter().map(|(p, _)| Some(*p + vec2(*by))).collect()
            }
            GoalPattern::Random { min, max } => {
                let Some(area) = self.region(&goals_path, *min, *max) else {
                    return;
                };
                let mut goals = Vec::with_capacity(n);
                for _ in 0..n {
                    // Goals land clear of obstacles, with room for the body.
                    let goal = (0..1000).find_map(|_| {
                        let g = DVec2::new(
                            rng.random_range(area.min.x..area.max.x),
                            rng.random_range(area.min.y..area.max.y),
                        );
                        let mut clear = true;
                        ctx.obstacle_index
                            .for_each_near(Aabb::around(g, 1.1 * body_radius), |_, shape| {
                                clear &= shape.distance_to_point(g) > 1.1 * body_radius;
                            });
                        clear.then_some(g)
                    });
                    let Some(goal) = goal else {
                        self.fail(&goals_path, "no room for a goal clear of obstacles in this box");
                        return;
                    };
                    goals.push(Some(goal));
                }
                goals
            }
        };
        let prefix = group.name.clone().unwrap_or_else(|| format!("group{g}"));
        let sources = Sources {
            own: &group.robot,
            own_path: &template_path,
            defaults,
            defaults_path,
        };
        let issues_before = self.issues.len();
        for (k, ((start, heading), goal)) in starts.into_iter().zip(goals).enumerate() {
            let id = robots.len() as u32;
            let heading = group.robot.heading.or(defaults.heading).or(Some(heading));
            // Positions come from the layout: report them against the layout, once.
            let mut sub = Checker {
                text: self.text,
                issues: Vec::new(),
            };
            let robot = sub.robot(ctx, &sources, id, format!("{prefix}_{k}"), start, heading, goal);
            if let Some(first) = sub.issues.into_iter().next() {
                if self.issues.len() == issues_before {
                    let at = if first.field.ends_with(".start") || first.field.ends_with(".goal") {
                        let (line, column) = line_col(self.text, locate(self.text, &layout_path));
                        Issue {
                            field: layout_path.to_string(),
                            line,
                            column,
                            message: format!("robot {k}: {}", first.message),
                        }
                    } else {
                        first
                    };
                    self.issues.push(at);
                }
                continue;
            }
            if let Some(robot) = robot {
                robots.push((robot, path.clone()));
            }
        }
    }

    fn check_overlaps(&mut self, robots: &[(RobotSetup, FieldPath)]) {
        if robots.is_empty() {
            return;
        }
        let max_r = robots
            .iter()
            .map(|(r, _)| r.footprint.circumradius())
            .fold(0.0, f64::max);
        let bounds = Aabb::of_points(&robots.iter().map(|(r, _)| r.start.position).collect::<Vec<_>>());
        let mut grid = UniformGrid::new(bounds.expanded(1.0), (2.0 * max_r).max(1e-3));
        grid.rebuild(robots.iter().map(|(r, _)| Aabb::around(r.start.position, 0.0)));
        let mut reported = 0;
        for (i, (a, path)) in robots.iter().enumerate() {
            let mut clash = None;
            grid.for_each_in(Aabb::around(a.start.position, 2.0 * max_r), |j| {
                let b = &robots[j as usize].0;
                if (j as usize) < i
                    && clash.is_none()
                    && a.footprint.distance_to_body(
                        a.start.position,
                        a.start.heading,
                        &b.footprint,
                        b.start.position,
                        b.start.heading,
                    ) <= 0.0
                {
                    clash = Some(b.name.clone());
                }
            });
            if let Some(other) = clash {
                let in_group = path.0.first() == Some(&super::Seg::Key("robot_groups".into()));
                let field = if in_group {
                    path.key("layout")
                } else {
                    path.key("start")
                };
                self.fail(
                    &field,
                    format!("robot `{}` overlaps robot `{other}` at the start", a.name),
                );
                reported += 1;
                if reported == 10 {
                    break;
                }
            }
        }
    }

    fn check_names(&mut self, robots: &[(RobotSetup, FieldPath)]) {
        let mut seen = std::collections::BTreeMap::new();
        for (r, path) in robots {
            if let Some(first) = seen.insert(r.name.as_str(), r.id) {
                self.fail(
                    &path.key("name"),
                    format!("the name `{}` is already used by robot {first}", r.name),
                );
            }
        }
    }
}

/// What every robot is checked against.
struct RobotContext<'a> {
    arena: Aabb,
    walls: bool,
    obstacle_index: &'a ObstacleIndex,
    registry: &'a BehaviourRegistry,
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

fn body_inside(arena: &Aabb, body: &Footprint, pose: &Pose) -> bool {
    match body.corners(pose.position, pose.heading) {
        Some(corners) => corners.iter().all(|c| arena.contains(*c)),
        None => {
            let r = body.circumradius();
            Aabb {
                min: arena.min + DVec2::splat(r),
                max: arena.max - DVec2::splat(r),
            }
            .contains(pose.position)
        }
    }
}

fn polygon_area(ring: &[DVec2]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|i| ring[i].x * ring[(i + 1) % n].y - ring[(i + 1) % n].x * ring[i].y)
        .sum::<f64>()
        / 2.0
}

/// Rejection-samples `n` start positions in `area`, clear of obstacles and of robots placed so far.
fn random_layout(
    rng: &mut impl Rng,
    area: Aabb,
    n: usize,
    radius: f64,
    existing: &[(RobotSetup, FieldPath)],
    obstacle_index: &ObstacleIndex,
) -> Option<Vec<(DVec2, f64)>> {
    let body = Footprint::Disc { radius };
    let mut points: Vec<DVec2> = existing.iter().map(|(r, _)| r.start.position).collect();
    let first_new = points.len();
    let existing_max = existing
        .iter()
        .map(|(r, _)| r.footprint.circumradius())
        .fold(radius, f64::max);
    let mut bins = Bins::new(2.0 * existing_max + radius);
    for (k, p) in points.iter().enumerate() {
        bins.insert(*p, k);
    }
    let mut out = Vec::with_capacity(n);
    let mut attempts = 0usize;
    // A small margin keeps robots from starting in contact.
    let gap = 0.05 * radius;
    while out.len() < n {
        attempts += 1;
        if attempts > 200 * n + 1000 {
            return None;
        }
        let p = DVec2::new(
            rng.random_range(area.min.x..area.max.x),
            rng.random_range(area.min.y..area.max.y),
        );
        let heading = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let mut clear = bins.near(p).all(|k| {
            let other_r = if k < first_new {
                existing[k].0.footprint.circumradius()
            } else {
                radius
            };
            (points[k] - p).length() > radius + other_r + gap
        });
        obstacle_index.for_each_near(Aabb::around(p, radius + gap), |_, shape| {
            clear &= shape.distance_to_body(&body, p, heading) > gap;
        });
        if clear {
            bins.insert(p, points.len());
            points.push(p);
            out.push((p, heading));
        }
    }
    Some(out)
}

/// Points binned into square cells, grown one point at a time (for placing
/// random layouts; the simulation's own index is rebuilt whole each step).
struct Bins {
    cell: f64,
    cells: std::collections::HashMap<(i64, i64), Vec<usize>>,
}

impl Bins {
    /// `cell` must be at least the largest distance a query cares about.
    fn new(cell: f64) -> Self {
        Self {
            cell: cell.max(1e-6),
            cells: std::collections::HashMap::new(),
        }
    }

    fn key(&self, p: DVec2) -> (i64, i64) {
        ((p.x / self.cell).floor() as i64, (p.y / self.cell).floor() as i64)
    }

    fn insert(&mut self, p: DVec2, item: usize) {
        let key = self.key(p);
        self.cells.entry(key).or_default().push(item);
    }

    /// Items in the 3 x 3 cells around `p` (their order does not matter to callers).
    fn near(&self, p: DVec2) -> impl Iterator<Item = usize> + '_ {
        let (cx, cy) = self.key(p);
        (-1..=1)
            .flat_map(move |dy| (-1..=1).map(move |dx| (cx + dx, cy + dy)))
            .filter_map(|k| self.cells.get(&k))
            .flatten()
            .copied()
    }
}
