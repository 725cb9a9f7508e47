//! What an agent sees, as one row of `f32`: its own velocity, its goal's
//! distance and bearing, its sonar ranges, and the k nearest robots and
//! obstacle points in its body frame. Rows are written into a caller's buffer.

use swarmsim_core::prelude::*;
use swarmsim_core::sensing::{SonarModel, SonarReadings};

use crate::agents::Agent;
use crate::error::EnvError;

/// Which parts an observation row has.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObservationSpec {
    /// Own forward speed and turn rate.
    pub velocity: bool,
    /// Goal distance and the bearing's sine and cosine (zeros without a goal).
    pub goal: bool,
    /// Every sonar's range (robots without sonar read their maximum range).
    pub sonar: bool,
    /// The nearest robots within `radius`: (x, y, present) each, body frame.
    pub k_robots: usize,
    /// The nearest obstacle points within `radius`: (x, y, present) each, body frame.
    pub k_obstacles: usize,
    /// How far neighbours are seen, m.
    pub radius: f64,
}

impl Default for ObservationSpec {
    fn default() -> Self {
        Self {
            velocity: true,
            goal: true,
            sonar: false,
            k_robots: 0,
            k_obstacles: 0,
            radius: 5.0,
        }
    }
}

/// The columns of an observation row for a given world: names and bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct ObservationLayout {
    /// One name per column.
    pub names: Vec<String>,
    /// Each column's lowest value.
    pub low: Vec<f32>,
    /// Each column's highest value.
    pub high: Vec<f32>,
    /// Sonar columns per row.
    pub sonars: usize,
    /// The sonar range that pads a shorter ring, m.
    pub sonar_max_range: f64,
}

impl ObservationLayout {
    /// Columns per row.
    pub fn dim(&self) -> usize {
        self.names.len()
    }

    fn push(&mut self, name: String, low: f64, high: f64) {
        self.names.push(name);
        self.low.push(low as f32);
        self.high.push(high as f32);
    }
}

impl ObservationSpec {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), EnvError> {
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(EnvError::BadInput(format!(
                "observation radius must be a finite number above 0, got {}",
                self.radius
            )));
        }
        if self.k_robots > 64 || self.k_obstacles > 64 {
            return Err(EnvError::BadInput(
                "observation k_robots and k_obstacles are at most 64".into(),
            ));
        }
        Ok(())
    }

    /// The row layout for `agents` of `world`: bounds from the widest limits among them.
    pub fn layout(&self, world: &mut World, agents: &[Agent]) -> ObservationLayout {
        let mut layout = ObservationLayout {
            names: Vec::new(),
            low: Vec::new(),
            high: Vec::new(),
            sonars: 0,
            sonar_max_range: 0.0,
        };
        let v_max = agents.iter().map(|a| a.limits.v_max).fold(0.0, f64::max);
        let omega_max = agents.iter().map(|a| a.limits.omega_max).fold(0.0, f64::max);
        if self.velocity {
            layout.push("v".into(), -v_max, v_max);
            layout.push("omega".into(), -omega_max, omega_max);
        }
        if self.goal {
            let arena = world.resource::<Arena>().bounds;
            layout.push("goal_distance".into(), 0.0, arena.size().length());
            layout.push("goal_sin".into(), -1.0, 1.0);
            layout.push("goal_cos".into(), -1.0, 1.0);
        }
        if self.sonar {
            for agent in agents {
                if let Some(readings) = world.get::<SonarReadings>(agent.entity) {
                    layout.sonars = layout.sonars.max(readings.ranges.len());
                }
                if let Some(model) = world.get::<SonarModel>(agent.entity) {
                    layout.sonar_max_range = layout.sonar_max_range.max(model.max_range);
                }
            }
            for i in 0..layout.sonars {
                layout.push(format!("sonar_{i}"), 0.0, layout.sonar_max_range);
            }
        }
        for (kind, k) in [("robot", self.k_robots), ("obstacle", self.k_obstacles)] {
            for i in 0..k {
                layout.push(format!("{kind}_{i}_x"), -self.radius, self.radius);
                layout.push(format!("{kind}_{i}_y"), -self.radius, self.radius);
                layout.push(format!("{kind}_{i}_present"), 0.0, 1.0);
            }
        }
        layout
    }

    /// Writes one row per agent into `out` (`agents.len() * layout.dim()` long).
    pub fn observe(&self, world: &World, agents: &[Agent], layout: &ObservationLayout, out: &mut [f32]) {
        let dim = layout.dim();
        let robots = world.resource::<RobotIndex>();
        let obstacles = world.resource::<ObstacleIndex>();
        let mut near: Vec<(f64, u32, DVec2)> = Vec::new();
        for (agent, row) in agents.iter().zip(out.chunks_exact_mut(dim)) {
            let entity = world.entity(agent.entity);
            let pose = *entity.get::<Pose>().expect("robots have a pose");
            let mut col = 0;
            let mut put = |value: f64| {
                row[col] = value as f32;
                col += 1;
            };
            if self.velocity {
                let twist = entity.get::<Twist>().copied().unwrap_or_default();
                put(twist.v);
                put(twist.omega);
            }
            if self.goal {
                match goal_of(world, agent.entity) {
                    Some(goal) => {
                        let local = rotate(goal - pose.position, -pose.heading);
                        let distance = local.length();
                        let (sin, cos) = if distance > 0.0 {
                            (local.y / distance, local.x / distance)
                        } else {
                            (0.0, 1.0)
                        };
                        put(distance);
                        put(sin);
                        put(cos);
                    }
                    None => (0..3).for_each(|_| put(0.0)),
                }
            }
            if self.sonar {
                let ranges = entity.get::<SonarReadings>().map_or(&[][..], |r| &r.ranges[..]);
                for i in 0..layout.sonars {
                    put(ranges.get(i).copied().unwrap_or(layout.sonar_max_range));
                }
            }
            if self.k_robots > 0 {
                near.clear();
                robots.for_each_within(pose.position, self.radius, |other, d2| {
                    if other.id != agent.id {
                        near.push((d2, other.id.0, other.pose.position));
                    }
                });
                put_nearest(&mut near, self.k_robots, &pose, &mut put);
            }
            if self.k_obstacles > 0 {
                near.clear();
                obstacles.for_each_within(pose.position, self.radius, |id, shape| {
                    let point = shape.nearest_point(pose.position).unwrap_or(pose.position);
                    let d2 = (point - pose.position).length_squared();
                    if d2 <= self.radius * self.radius {
                        near.push((d2, id.0, point));
                    }
                });
                put_nearest(&mut near, self.k_obstacles, &pose, &mut put);
            }
        }
    }
}

/// Puts the `k` nearest of `near` (by distance, then id) as body-frame
/// (x, y, 1), padding with (0, 0, 0).
fn put_nearest(near: &mut [(f64, u32, DVec2)], k: usize, pose: &Pose, put: &mut impl FnMut(f64)) {
    near.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for i in 0..k {
        match near.get(i) {
            Some(&(_, _, point)) => {
                let local = rotate(point - pose.position, -pose.heading);
                put(local.x);
                put(local.y);
                put(1.0);
            }
            None => (0..3).for_each(|_| put(0.0)),
        }
    }
}

/// The goal position of the robot `entity`, if it has one.
pub fn goal_of(world: &World, entity: Entity) -> Option<DVec2> {
    let goal = world.get::<GoalRef>(entity)?;
    world.get::<Goal>(goal.0).map(|g| g.position)
}
