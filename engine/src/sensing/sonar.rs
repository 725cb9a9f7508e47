//! Sonar: the nearest echo in a cone, from every obstacle shape, other robots'
//! bodies and the arena walls (never the robot's own body), with seeded
//! Gaussian noise and dropout, refreshed every `period` steps.

use bevy_ecs::prelude::*;
use glam::DVec2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::raycast::{POINT_ECHO_RADIUS, mount_ray, ray_box_exit, ray_disc, ray_edges, ray_obstacle};
use crate::components::{Pose, RobotId};
use crate::geometry::{Aabb, Footprint, ObstacleShape, unit};
use crate::index::{Arena, ObstacleIndex, RobotIndex};
use crate::layers::{LayersWanted, VisualLayers};
use crate::scenario::SonarPose;
use crate::schedule::SimClock;

/// One robot's sonar model (every sonar on its ring shares it).
#[derive(Component, Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SonarModel {
    /// Echoes nearer than this read as this, m.
    pub min_range: f64,
    /// No echo within this reads as this, m.
    pub max_range: f64,
    /// Full cone width, rad.
    pub cone: f64,
    /// Rays spread evenly across the cone (1: the centre ray only).
    pub rays: u32,
    /// Readings refresh every this many steps.
    pub period: u32,
    /// Standard deviation of the Gaussian range noise, m.
    pub noise: f64,
    /// Chance a reading is lost (reads max range).
    pub dropout: f64,
}

impl Default for SonarModel {
    /// SPEC: about 0.1 to 5 m, a 15 degree cone, sampled with 5 rays, every step, no noise.
    fn default() -> Self {
        Self {
            min_range: 0.1,
            max_range: 5.0,
            cone: 15f64.to_radians(),
            rays: 5,
            period: 1,
            noise: 0.0,
            dropout: 0.0,
        }
    }
}

/// The robot's mounts (a copy of its `SensorMount` children, in index order,
/// kept on the robot so a reading needs no child lookups), with every ray's
/// direction in the robot frame worked out once.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct SonarRing {
    pub mounts: Vec<SonarPose>,
    /// The farthest mount from the robot's origin, m.
    pub reach: f64,
    /// `rays` unit directions per mount, mount after mount, robot frame.
    ray_dirs: Vec<DVec2>,
    rays: usize,
}

impl SonarRing {
    pub fn new(mounts: Vec<SonarPose>, model: &SonarModel) -> Self {
        let reach = mounts.iter().map(|m| m.offset.length()).fold(0.0, f64::max);
        let rays = model.rays.max(1) as usize;
        let ray_dirs = mounts
            .iter()
            .flat_map(|m| {
                (0..rays).map(move |j| {
                    let share = if rays == 1 { 0.5 } else { j as f64 / (rays - 1) as f64 };
                    unit(m.heading + model.cone * (share - 0.5))
                })
            })
            .collect();
        Self {
            mounts,
            reach,
            ray_dirs,
            rays,
        }
    }
}

/// The latest reading of every sonar on the ring (index order), m, and the step it was taken.
#[derive(Component, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SonarReadings {
    pub ranges: Vec<f64>,
    pub step: u64,
}

/// The robot's sonar noise stream.
#[derive(Component, Clone, Debug, Serialize, Deserialize)]
pub struct SonarRng(pub ChaCha8Rng);

/// Something a ray can hit, with what a cone needs to skip it cheaply.
#[derive(Clone, Copy)]
struct Candidate<'a> {
    bearing: f64,
    /// Angular half-width seen from the robot (pi when it is close).
    half: f64,
    /// A lower bound on the distance from any mount to its surface.
    lower: f64,
    /// A circle round it: rays that miss the circle skip the exact test.
    centre: DVec2,
    radius: f64,
    target: Target<'a>,
}

#[derive(Clone, Copy)]
enum Target<'a> {
    Obstacle(&'a ObstacleShape),
    Disc(DVec2, f64),
    /// A box body (corners worked out only if a cone reaches it).
    Box(Footprint, DVec2, f64),
}

/// A circle around the shape (centre, radius).
fn bounding_circle(shape: &ObstacleShape) -> (DVec2, f64) {
    match shape {
        ObstacleShape::Point(p) => (*p, POINT_ECHO_RADIUS),
        ObstacleShape::Disc { centre, radius } => (*centre, *radius),
        ObstacleShape::Polygon(ring) => {
            let b = Aabb::of_points(ring);
            let c = (b.min + b.max) / 2.0;
            (c, ring.iter().map(|p| (*p - c).length()).fold(0.0, f64::max))
        }
        ObstacleShape::Segment(a, b) => ((*a + *b) / 2.0, (*b - *a).length() / 2.0),
    }
}

/// Reads every ring whose period is due this step.
pub fn read_sonars(
    mut circles: Local<Vec<(DVec2, f64)>>,
    clock: Res<SimClock>,
    arena: Res<Arena>,
    obstacles: Res<ObstacleIndex>,
    index: Res<RobotIndex>,
    mut robots: Query<(
        &RobotId,
        &Pose,
        &SonarModel,
        &SonarRing,
        &mut SonarReadings,
        &mut SonarRng,
    )>,
) {
    let step = clock.step;
    // Obstacles never move: their bounding circles are worked out once per run.
    if circles.len() != obstacles.shapes.len() {
        *circles = obstacles.shapes.iter().map(bounding_circle).collect();
    }
    let circles = &*circles;
    let walls = arena.walls.then_some(arena.bounds);
    crate::parallel::for_each_item(robots.iter_mut(), |(id, pose, model, ring, mut readings, mut rng)| {
        if !(step - 1).is_multiple_of(u64::from(model.period.max(1))) {
            return;
        }
        readings.ranges.resize(ring.mounts.len(), model.max_range);
        readings.step = step;
        let mut cands = Vec::with_capacity(64);
        gather(&mut cands, *id, pose, model, ring, (&obstacles, circles), &index);
        let heading = pose.heading.sin_cos();
        for k in 0..ring.mounts.len() {
            let range = cast_cone(&cands, pose, heading, ring, k, model, walls.as_ref());
            readings.ranges[k] = perturb(range, model, &mut rng.0);
        }
    });
}

/// Width of a distance band in the candidates' sort, m.
const BAND: f64 = 0.25;
const BANDS: usize = 32;

/// The band of a lower bound (the last band holds everything beyond).
fn band(lower: f64) -> usize {
    ((lower.max(0.0) / BAND) as usize).min(BANDS - 1)
}

/// Everything within reach of the ring (obstacles with their bounding
/// circles, and other robots), nearest band first.
fn gather<'a>(
    cands: &mut Vec<Candidate<'a>>,
    me: RobotId,
    pose: &Pose,
    model: &SonarModel,
    ring: &SonarRing,
    (obstacles, circles): (&'a ObstacleIndex, &[(DVec2, f64)]),
    index: &RobotIndex,
) {
    let p = pose.position;
    let reach = model.max_range + ring.reach;
    let mut push = |centre: DVec2, radius: f64, target: Target<'a>| {
        let to = centre - p;
        let d = to.length();
        let lower = d - radius - ring.reach;
        if lower >= model.max_range {
            return;
        }
        // asin(x) <= x + x^3 / 4 for x <= 0.7: a cheap half-width that is never too narrow.
        let x = (radius + ring.reach) / d;
        let half = if x > 0.7 {
            std::f64::consts::PI
        } else {
            x * (1.0 + 0.25 * x * x)
        };
        cands.push(Candidate {
            bearing: to.y.atan2(to.x),
            half,
            lower,
            centre,
            radius,
            target,
        });
    };
    obstacles.for_each_near(Aabb::around(p, reach), |id, _| {
        let shape = &obstacles.shapes[id.0 as usize];
        let (c, r) = circles[id.0 as usize];
        push(c, r, Target::Obstacle(shape));
    });
    index.for_each_near(p, reach + index.max_radius(), |other| {
        if other.id != me {
            let target = match other.body {
                Footprint::Disc { radius } => Target::Disc(other.pose.position, radius),
                body => Target::Box(body, other.pose.position, other.pose.heading),
            };
            push(other.pose.position, other.radius, target);
        }
    });
    // Nearest first, by a counting sort into distance bands (stable, so equal
    // bands keep the index's deterministic order): O(n), where a comparison
    // sort was a tenth of a sonar step.
    let Some(&filler) = cands.first() else { return };
    let mut counts = [0usize; BANDS + 1];
    for c in cands.iter() {
        counts[band(c.lower) + 1] += 1;
    }
    for b in 1..=BANDS {
        counts[b] += counts[b - 1];
    }
    let mut sorted = vec![filler; cands.len()];
    for c in cands.iter() {
        let slot = &mut counts[band(c.lower)];
        sorted[*slot] = *c;
        *slot += 1;
    }
    *cands = sorted;
}

/// The nearest echo over mount `k`'s rays, clamped to the sonar's range.
#[allow(clippy::too_many_arguments)]
fn cast_cone(
    cands: &[Candidate],
    pose: &Pose,
    (sin, cos): (f64, f64),
    ring: &SonarRing,
    k: usize,
    model: &SonarModel,
    walls: Option<&Aabb>,
) -> f64 {
    let turn = |v: DVec2| DVec2::new(cos * v.x - sin * v.y, sin * v.x + cos * v.y);
    let origin = pose.position + turn(ring.mounts[k].offset);
    let mut dirs = [DVec2::ZERO; 64];
    let rays = ring.rays.min(64);
    for (dir, local) in dirs.iter_mut().zip(&ring.ray_dirs[k * ring.rays..k * ring.rays + rays]) {
        *dir = turn(*local);
    }
    let dirs = &dirs[..rays];
    let mut best = model.max_range;
    if let Some(bounds) = walls {
        for dir in dirs {
            best = best.min(ray_box_exit(origin, *dir, bounds));
        }
    }
    let half_cone = model.cone / 2.0;
    let centre = crate::geometry::wrap_angle(pose.heading + ring.mounts[k].heading);
    for c in cands {
        if band_floor(c.lower) >= best {
            break; // nearest band first: nothing further can be nearer
        }
        if c.lower >= best {
            continue;
        }
        if angle_between(c.bearing, centre) > c.half + half_cone {
            continue;
        }
        let to = c.centre - origin;
        if to.length() - c.radius >= best {
            continue;
        }
        let mut corners = None;
        for dir in dirs {
            // Cheap reject: the ray passes the bounding circle by, or it lies behind.
            if (dir.x * to.y - dir.y * to.x).abs() > c.radius || dir.dot(to) < -c.radius {
                continue;
            }
            if let (Target::Box(body, position, heading), None) = (c.target, corners) {
                corners = body.corners(position, heading);
            }
            let hit = match c.target {
                Target::Obstacle(shape) => ray_obstacle(origin, *dir, shape),
                Target::Disc(centre, radius) => ray_disc(origin, *dir, centre, radius),
                Target::Box(..) => corners.as_ref().and_then(|corners| ray_edges(origin, *dir, corners)),
            };
            if let Some(t) = hit {
                best = best.min(t);
            }
        }
    }
    best.clamp(model.min_range, model.max_range)
}

/// The nearest distance any candidate in `lower`'s band can have.
fn band_floor(lower: f64) -> f64 {
    band(lower) as f64 * BAND
}

/// |a - b| wrapped into [0, pi], for angles in (-pi, pi] (no fmod).
fn angle_between(a: f64, b: f64) -> f64 {
    let d = (a - b).abs();
    if d > std::f64::consts::PI {
        std::f64::consts::TAU - d
    } else {
        d
    }
}

/// Dropout and Gaussian noise (Box-Muller), drawn from the robot's stream.
fn perturb(range: f64, model: &SonarModel, rng: &mut ChaCha8Rng) -> f64 {
    if model.dropout > 0.0 && rng.random::<f64>() < model.dropout {
        return model.max_range;
    }
    if model.noise > 0.0 && range < model.max_range {
        let (u1, u2): (f64, f64) = (rng.random::<f64>().max(f64::MIN_POSITIVE), rng.random());
        let gauss = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        return (range + model.noise * gauss).clamp(model.min_range, model.max_range);
    }
    range
}

/// Rings drawn per step: beyond this many robots the picture would outweigh
/// the recording (16 strips a robot), so only the lowest ids are drawn.
pub const MAX_DRAWN_RINGS: usize = 64;

/// Each sonar's centre ray to its reading, coloured from red (near) to green
/// (far), for the first [`MAX_DRAWN_RINGS`] robots by id.
pub fn draw_sonars(
    wanted: Res<LayersWanted>,
    mut layers: ResMut<VisualLayers>,
    robots: Query<(&RobotId, &Pose, &SonarModel, &SonarRing, &SonarReadings)>,
) {
    if !wanted.0 {
        return;
    }
    let mut rows: Vec<_> = robots.iter().collect();
    rows.sort_unstable_by_key(|r| *r.0);
    for (_, pose, model, ring, readings) in rows.into_iter().take(MAX_DRAWN_RINGS) {
        for (mount, range) in ring.mounts.iter().zip(&readings.ranges) {
            let (origin, heading) = mount_ray(pose.position, pose.heading, mount.offset, mount.heading);
            let share = ((range - model.min_range) / (model.max_range - model.min_range)).clamp(0.0, 1.0);
            let colour = [(230.0 * (1.0 - share)) as u8 + 20, (200.0 * share) as u8 + 40, 60, 200];
            layers.strip(
                "sonar/rays",
                vec![origin, origin + unit(heading) * *range],
                false,
                colour,
            );
        }
    }
}
