//! What the recorders draw that does not change during a run (arena, obstacles,
//! goals, bodies), and the shapes both recorders use.

use glam::DVec2;
use swarmsim_core::math;

use super::foxglove::{self as fg, LineType};
use swarmsim_core::capture::frame::StepFrame;
use swarmsim_core::components::Footprint;
use swarmsim_core::geometry::{Aabb, ObstacleShape, rotate};
use swarmsim_core::scenario::Scenario;

/// Robots that get a frame of their own on `/tf` (the first by id, as Rerun's
/// per-robot series): a frame per robot of a big swarm would be most of the
/// Foxglove data, and nobody follows a thousand frames.
pub const MAX_ROBOT_FRAMES: usize = 64;

/// One robot's fixed facts.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotInfo {
    /// The robot's id.
    pub id: u32,
    /// The robot's name in the scenario.
    pub name: String,
    /// The robot's body outline.
    pub footprint: Footprint,
    /// Where its goal is, m, if it has one that stays put (goals that move
    /// on arrival are in every frame's `goal_x`/`goal_y` columns).
    pub goal: Option<DVec2>,
}

/// The static part of a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneInfo {
    /// The scenario's name.
    pub name: String,
    /// Simulation time step, s.
    pub dt: f64,
    /// The scenario's step limit.
    pub max_steps: u64,
    /// The arena's bounds, m.
    pub arena: Aabb,
    /// Every obstacle, in id order.
    pub obstacles: Vec<ObstacleShape>,
    /// `robots[id]`.
    pub robots: Vec<RobotInfo>,
}

/// Colours, RGBA.
pub const ROBOT_COLOR: [u8; 4] = [60, 140, 230, 255];
/// Colour of a halted robot.
pub const HALTED_COLOR: [u8; 4] = [220, 60, 50, 255];
/// Colour of a robot that has reached its goal.
pub const REACHED_COLOR: [u8; 4] = [60, 180, 90, 255];
/// A robot's colours: moving, halted, arrived.
const ROBOT_COLORS: [[u8; 4]; 3] = [ROBOT_COLOR, HALTED_COLOR, REACHED_COLOR];
/// Colour of obstacles.
pub const OBSTACLE_COLOR: [u8; 4] = [120, 120, 120, 255];
/// Colour of goal markers.
pub const GOAL_COLOR: [u8; 4] = [250, 190, 40, 255];
/// Colour of the arena's edge.
pub const ARENA_COLOR: [u8; 4] = [200, 200, 200, 255];
/// Height of the robots' heading ticks, just above their 0.2 m bodies.
const HEADING_Z: f64 = 0.22;

impl SceneInfo {
    /// The static facts of scenario `s`.
    pub fn from_scenario(s: &Scenario) -> Self {
        Self {
            name: s.name.clone(),
            dt: s.dt,
            max_steps: s.max_steps,
            arena: s.arena,
            obstacles: s.obstacles.clone(),
            robots: s
                .robots
                .iter()
                .map(|r| RobotInfo {
                    id: r.id,
                    name: r.name.clone(),
                    footprint: r.footprint,
                    goal: r.goal.filter(|_| r.goal_redraw.is_none()).map(|g| g.position),
                })
                .collect(),
        }
    }

    /// Steps between pictures on the Foxglove channels: 10 Hz of simulation
    /// time for up to 200 robots, then fewer, so a big swarm's scene messages stay at
    /// about 2,000 robot poses per simulated second. The state channel keeps every step.
    pub fn visual_every(&self) -> u64 {
        let hz = (2000.0 / self.robots.len().max(1) as f64).min(10.0);
        ((1.0 / hz / self.dt).round() as u64).max(1)
    }

    /// Colour of a robot in a frame: halted red, arrived green, else blue.
    pub fn robot_color(frame: &StepFrame, k: usize) -> [u8; 4] {
        ROBOT_COLORS[Self::robot_shade(frame, k)]
    }

    /// Which of [`ROBOT_COLORS`] a robot takes in a frame.
    fn robot_shade(frame: &StepFrame, k: usize) -> usize {
        if frame.robots.halted[k] {
            1
        } else if frame.robots.reached[k] {
            2
        } else {
            0
        }
    }

    /// The arena edge as a closed ring.
    pub fn arena_ring(&self) -> Vec<DVec2> {
        let (a, b) = (self.arena.min, self.arena.max);
        vec![a, DVec2::new(b.x, a.y), b, DVec2::new(a.x, b.y)]
    }

    fn static_entity(&self, time: fg::Timestamp) -> fg::SceneEntity {
        let mut e = fg::entity("static", time);
        let line = |points: &[DVec2], closed: bool, color: [u8; 4], thickness: f64| {
            let kind = if closed {
                LineType::LineLoop
            } else {
                LineType::LineStrip
            };
            fg::line(kind, points, 0.0, thickness, color)
        };
        e.lines.push(line(&self.arena_ring(), true, ARENA_COLOR, 0.03));
        for shape in &self.obstacles {
            match shape {
                ObstacleShape::Point(p) => e
                    .spheres
                    .push(fg::sphere(*p, fg::vector(0.08, 0.08, 0.08), OBSTACLE_COLOR)),
                ObstacleShape::Disc { centre, radius } => e.cylinders.push(fg::cylinder(
                    fg::planar_pose(centre.x, centre.y, 0.15, 0.0),
                    2.0 * radius,
                    0.3,
                    fg::rgba(OBSTACLE_COLOR),
                )),
                ObstacleShape::Polygon(ring) => e.lines.push(line(ring, true, OBSTACLE_COLOR, 0.05)),
                ObstacleShape::Segment(a, b) => e.lines.push(line(&[*a, *b], false, OBSTACLE_COLOR, 0.05)),
            }
        }
        for robot in &self.robots {
            if let Some(g) = robot.goal {
                e.spheres.push(fg::sphere(g, fg::vector(0.12, 0.12, 0.02), GOAL_COLOR));
            }
        }
        e
    }

    /// The arena, obstacles and goals, sent once.
    pub fn static_update(&self, time: fg::Timestamp) -> fg::SceneUpdate {
        fg::SceneUpdate {
            deletions: Vec::new(),
            entities: vec![self.static_entity(time)],
        }
    }

    /// Robot bodies, headings and behaviour layers at one step, built as
    /// messages: what [`Self::encode_dynamic_update`] is checked against.
    #[cfg(test)]
    pub fn dynamic_update(&self, frame: &StepFrame, time: fg::Timestamp) -> fg::SceneUpdate {
        let mut bodies = GatheredBodies {
            entity: fg::entity("robots", time),
            headings: Self::headings_line(),
        };
        bodies.entity.cylinders.reserve(frame.robots.len());
        bodies.headings.points.reserve(2 * frame.robots.len());
        self.draw_robots(frame, &mut bodies);
        let GatheredBodies { mut entity, headings } = bodies;
        entity.lines.push(headings);
        let mut entities = vec![entity];
        entities.extend(self.other_entities(frame, time));
        fg::SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }

    /// Robot bodies, headings and behaviour layers at one step, encoded into
    /// `buffer`. The robots go straight into `fields` (kept between calls)
    /// rather than into messages first: the same bytes at a fraction of the work.
    pub fn encode_dynamic_update<'a>(
        &self,
        frame: &StepFrame,
        time: fg::Timestamp,
        fields: &mut fg::PrimitiveFields,
        buffer: &'a mut Vec<u8>,
    ) -> &'a [u8] {
        fields.clear();
        self.draw_robots(frame, fields);
        fg::encode_scene_update_with(
            &fg::entity("robots", time),
            fields,
            &Self::headings_line(),
            self.other_entities(frame, time),
            buffer,
        )
    }

    /// The line the robots' heading ticks are points of; the ticks' height is
    /// the line's pose, so each point leaves its z out.
    fn headings_line() -> fg::LinePrimitive {
        fg::line(LineType::LineList, &[], HEADING_Z, 0.03, [255, 255, 255, 255])
    }

    /// Each robot's body (a cylinder or a cube) and heading tick, in frame order.
    fn draw_robots(&self, frame: &StepFrame, out: &mut impl DrawBodies) {
        let r = &frame.robots;
        let palette = ROBOT_COLORS.map(fg::rgba);
        // Most robots share a body size: its rounded size is worked out once.
        let mut disc_size: Option<(u64, fg::Vector3)> = None;
        for k in 0..r.len() {
            let info = &self.robots[r.id[k] as usize];
            let color = palette[Self::robot_shade(frame, k)];
            let (x, y, h) = (r.x[k], r.y[k], r.heading[k]);
            let reach = match info.footprint {
                Footprint::Disc { radius } => {
                    let size = match disc_size {
                        Some((bits, size)) if bits == radius.to_bits() => size,
                        _ => {
                            let size = fg::vector(2.0 * radius, 2.0 * radius, 0.2);
                            disc_size = Some((radius.to_bits(), size));
                            size
                        }
                    };
                    out.cylinder(fg::CylinderPrimitive {
                        pose: Some(fg::upright(x, y, 0.1)),
                        size: Some(size),
                        bottom_scale: 1.0,
                        top_scale: 1.0,
                        color: Some(color),
                    });
                    radius
                }
                Footprint::Rect {
                    front,
                    back,
                    half_width,
                } => {
                    let centre = DVec2::new(x, y) + rotate(DVec2::new(0.5 * (front - back), 0.0), h);
                    out.cube(fg::CubePrimitive {
                        pose: Some(fg::planar_pose(centre.x, centre.y, 0.1, h)),
                        size: Some(fg::vector(front + back, 2.0 * half_width, 0.2)),
                        color: Some(color),
                    });
                    front
                }
            };
            // Headings as one line list for the whole swarm: a tick from the centre forwards.
            let tip = DVec2::new(x, y) + swarmsim_core::geometry::unit(h) * (1.3 * reach);
            out.point(fg::point(x, y, 0.0));
            out.point(fg::point(tip.x, tip.y, 0.0));
        }
    }

    /// The moving goals and the behaviour layers, an entity each.
    fn other_entities(&self, frame: &StepFrame, time: fg::Timestamp) -> Vec<fg::SceneEntity> {
        let r = &frame.robots;
        let mut entities = Vec::new();
        if !r.goal_x.is_empty() {
            let mut goals = fg::entity("goals", time);
            for (&x, &y) in r.goal_x.iter().zip(&r.goal_y).filter(|(x, _)| x.is_finite()) {
                goals
                    .spheres
                    .push(fg::sphere(DVec2::new(x, y), fg::vector(0.12, 0.12, 0.02), GOAL_COLOR));
            }
            entities.push(goals);
        }
        for (name, layer) in &frame.layers.0 {
            let mut e = fg::entity(&format!("layers/{name}"), time);
            for (origin, vector, color) in &layer.arrows {
                let length = vector.length();
                if length > 0.0 && length.is_finite() {
                    e.arrows.push(fg::ArrowPrimitive {
                        pose: Some(fg::planar_pose(
                            origin.x,
                            origin.y,
                            0.25,
                            math::atan2(vector.y, vector.x),
                        )),
                        shaft_length: 0.8 * length,
                        shaft_diameter: 0.02,
                        head_length: 0.2 * length,
                        head_diameter: 0.06,
                        color: Some(fg::rgba(*color)),
                    });
                }
            }
            for (points, closed, color) in &layer.strips {
                let kind = if *closed {
                    LineType::LineLoop
                } else {
                    LineType::LineStrip
                };
                e.lines.push(fg::line(kind, points, 0.02, 0.02, *color));
            }
            for (p, radius, color) in &layer.points {
                let d = 2.0 * radius;
                e.spheres.push(fg::sphere(*p, fg::vector(d, d, d), *color));
            }
            entities.push(e);
        }
        entities
    }

    /// `world` -> `robot_<id>` for the first [`MAX_ROBOT_FRAMES`] robots by id.
    pub fn transforms(&self, frame: &StepFrame, time: fg::Timestamp) -> fg::FrameTransforms {
        let r = &frame.robots;
        fg::FrameTransforms {
            transforms: (0..r.len().min(MAX_ROBOT_FRAMES))
                .map(|k| fg::FrameTransform {
                    timestamp: Some(time),
                    parent_frame_id: "world".into(),
                    child_frame_id: format!("robot_{}", r.id[k]),
                    translation: Some(fg::vector(r.x[k], r.y[k], 0.0)),
                    rotation: Some(fg::yaw(r.heading[k])),
                })
                .collect(),
        }
    }
}

/// Where [`SceneInfo::draw_robots`] puts each robot's primitives.
trait DrawBodies {
    fn cylinder(&mut self, c: fg::CylinderPrimitive);
    fn cube(&mut self, c: fg::CubePrimitive);
    fn point(&mut self, p: fg::Point3);
}

/// The robots as messages: an entity of bodies, and the line of their ticks.
#[cfg(test)]
struct GatheredBodies {
    entity: fg::SceneEntity,
    headings: fg::LinePrimitive,
}

#[cfg(test)]
impl DrawBodies for GatheredBodies {
    fn cylinder(&mut self, c: fg::CylinderPrimitive) {
        self.entity.cylinders.push(c);
    }
    fn cube(&mut self, c: fg::CubePrimitive) {
        self.entity.cubes.push(c);
    }
    fn point(&mut self, p: fg::Point3) {
        self.headings.points.push(p);
    }
}

impl DrawBodies for fg::PrimitiveFields {
    fn cylinder(&mut self, c: fg::CylinderPrimitive) {
        fg::PrimitiveFields::cylinder(self, &c);
    }
    fn cube(&mut self, c: fg::CubePrimitive) {
        fg::PrimitiveFields::cube(self, &c);
    }
    fn point(&mut self, p: fg::Point3) {
        fg::PrimitiveFields::point(self, &p);
    }
}

/// Whether an event is shown as a warning (collisions) rather than as information.
pub fn is_warning(event: &swarmsim_core::capture::frame::EventRecord) -> bool {
    event.kind == "collision"
}

/// A robot's outline in the world (a ring of points), for viewers without oriented shapes.
pub fn outline(footprint: &Footprint, position: DVec2, heading: f64) -> Vec<DVec2> {
    match footprint.corners(position, heading) {
        Some(c) => c.to_vec(),
        None => {
            let r = footprint.circumradius();
            (0..16)
                .map(|i| position + r * swarmsim_core::geometry::unit(std::f64::consts::TAU * i as f64 / 16.0))
                .collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmsim_core::geometry::Aabb;

    /// Robots of 25 kinds: discs of three sizes (one size beyond the tail
    /// cache's reach when `many_sizes`) and rectangles.
    fn scene(n: u32, many_sizes: bool) -> SceneInfo {
        SceneInfo {
            name: "test".into(),
            dt: 0.05,
            max_steps: 10,
            arena: Aabb {
                min: DVec2::ZERO,
                max: DVec2::splat(10.0),
            },
            obstacles: Vec::new(),
            robots: (0..n)
                .map(|id| RobotInfo {
                    id,
                    name: format!("r{id}"),
                    footprint: match id % 5 {
                        4 => Footprint::Rect {
                            front: 0.3,
                            back: 0.1,
                            half_width: 0.2,
                        },
                        k if many_sizes => Footprint::Disc {
                            radius: 0.05 + 0.001 * f64::from(id) + 0.01 * f64::from(k),
                        },
                        k => Footprint::Disc {
                            radius: [0.1, 0.25, 0.1, 0.4][k as usize],
                        },
                    },
                    goal: None,
                })
                .collect(),
        }
    }

    /// A frame of `n` robots in a scrambled id order, with values that test
    /// the zero rule (0 and -0), unfinished values and every colour.
    fn frame(n: u32, goals: bool) -> StepFrame {
        let mut f = StepFrame {
            step: 30,
            time: 1.5,
            ..StepFrame::default()
        };
        let r = &mut f.robots;
        let value = |k: u32| [0.0, -0.0, 1.5, -2.25e-9, 1e6, 123.456, -7.0, f64::NAN][k as usize % 8];
        for k in 0..n {
            r.id.push((k * 7) % n);
            r.x.push(value(k));
            r.y.push(value(k + 3));
            r.heading.push(value(k + 5));
            r.halted.push(k % 3 == 1);
            r.reached.push(k % 4 == 2);
            if goals {
                r.goal_x.push(if k % 6 == 0 { f64::NAN } else { value(k + 1) });
                r.goal_y.push(value(k + 2));
            }
        }
        if goals {
            f.layers.arrow("f2", DVec2::ONE, DVec2::new(0.5, -0.25), [1, 2, 3, 4]);
            f.layers.layer("empty");
        }
        f
    }

    #[test]
    fn robots_written_straight_are_the_bytes_of_the_update_built_as_messages() {
        let mut fields = fg::PrimitiveFields::default();
        let (mut theirs, mut ours) = (Vec::new(), Vec::new());
        for (n, goals, many_sizes) in [
            (0, false, false),
            (1, true, false),
            (40, false, true),
            (997, true, false),
        ] {
            let s = scene(n.max(1), many_sizes);
            let f = frame(n, goals);
            let time = fg::time_from_nanos(1_500_000_000);
            fg::encode_scene_update(s.dynamic_update(&f, time), &mut theirs);
            // Twice with the same fields: what the first update leaves must not leak.
            for _ in 0..2 {
                s.encode_dynamic_update(&f, time, &mut fields, &mut ours);
                assert!(ours == theirs, "{n} robots, goals {goals}, many sizes {many_sizes}");
            }
        }
    }
}
