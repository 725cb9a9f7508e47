//! One robot: its preset, body, limits, sonar ring and behaviour, with its start and goal checked against the scene.

use glam::DVec2;

use super::*;

impl Checker<'_> {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn robot(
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
            goal_redraw: None,
            behaviour,
            behaviour_params,
            sonar,
            sonar_model,
        })
    }

    /// The sonar model, the robot's fields over `[defaults]`'s, and a custom ring if given.
    pub(super) fn sonar_model(&mut self, src: &Sources<'_>) -> (SonarModel, Option<Vec<SonarPose>>) {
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

    pub(super) fn behaviour(&mut self, ctx: &RobotContext<'_>, src: &Sources<'_>) -> Option<(String, toml::Table)> {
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

    pub(super) fn check_start(&mut self, ctx: &RobotContext<'_>, path: &FieldPath, body: &Footprint, pose: &Pose) {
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

    pub(super) fn check_goal(&mut self, ctx: &RobotContext<'_>, path: &FieldPath, body: &Footprint, goal: DVec2) {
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
