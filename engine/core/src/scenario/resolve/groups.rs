//! Robot groups: a template robot repeated over a layout, with goals from a pattern.

use glam::DVec2;
use rand::Rng;

use crate::goals::{GoalRedraw, draw_clear_point};

use super::*;

impl Checker<'_> {
    pub(super) fn group(
        &mut self,
        ctx: &RobotContext<'_>,
        group: &RobotGroupSpec,
        path: &FieldPath,
        g: usize,
        robots: &mut Vec<(RobotSetup, FieldPath)>,
    ) {
        let (defaults, defaults_path, seed) = (ctx.defaults, ctx.defaults_path, ctx.seed);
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
        let mut redraw = None;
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
            GoalPattern::Random { min, max, on_arrival } => {
                let Some(area) = self.region(&goals_path, *min, *max) else {
                    return;
                };
                let mut goals = Vec::with_capacity(n);
                for _ in 0..n {
                    // Goals land clear of obstacles, with room for the body.
                    let Some(goal) = draw_clear_point(&mut rng, area, 1.1 * body_radius, ctx.obstacle_index) else {
                        self.fail(&goals_path, "no room for a goal clear of obstacles in this box");
                        return;
                    };
                    goals.push(Some(goal));
                }
                redraw = (*on_arrival == OnArrival::Redraw).then_some(GoalRedraw {
                    area,
                    clearance: 1.1 * body_radius,
                    draws: 0,
                });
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
            if let Some(mut robot) = robot {
                robot.goal_redraw = robot.goal.and(redraw);
                robots.push((robot, path.clone()));
            }
        }
    }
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
