//! Sonar: the nearest echo in a cone, from every obstacle shape, other robots'
//! bodies and the arena walls (never the robot's own body), with seeded
//! Gaussian noise and dropout, refreshed every `period` steps.

use crate::math;
use bevy_ecs::prelude::*;
use glam::DVec2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::raycast::{POINT_ECHO_RADIUS, mount_ray, ray_body, ray_box_exit, ray_disc, ray_obstacle};
use crate::components::{Pose, RobotId};
use crate::geometry::{Aabb, Footprint, ObstacleShape, PlacedBody, rotate_by, unit};
use crate::index::{Arena, ObstacleIndex, RobotIndex};
use crate::layers::{LayersWanted, VisualLayers};
use crate::schedule::SimClock;
use crate::spatial::UniformGrid;

/// A sonar mount on a preset's ring, in the robot frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SonarPose {
    /// Mount position in the robot frame, m.
    pub offset: DVec2,
    /// Mount heading in the robot frame, rad, counter-clockwise from forward.
    pub heading: f64,
}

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
    /// The sonar mounts in ring order, robot frame.
    pub mounts: Vec<SonarPose>,
    /// The farthest mount from the robot's origin, m.
    pub reach: f64,
    /// `rays` unit directions per mount, mount after mount, robot frame.
    ray_dirs: Vec<DVec2>,
    /// Each mount's centre direction, robot frame.
    mount_dirs: Vec<DVec2>,
    rays: usize,
}

impl SonarRing {
    /// The ring of `mounts`, with each mount's `model.rays` ray directions spread across its cone.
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
        let mount_dirs = mounts.iter().map(|m| unit(m.heading)).collect();
        Self {
            mounts,
            reach,
            ray_dirs,
            mount_dirs,
            rays,
        }
    }
}

/// The latest reading of every sonar on the ring (index order), m, and the step it was taken.
#[derive(Component, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SonarReadings {
    /// One range per sonar, in ring order, m.
    pub ranges: Vec<f64>,
    /// The step the readings were taken on.
    pub step: u64,
}

/// The robot's sonar noise stream.
#[derive(Component, Clone, Debug, Serialize, Deserialize)]
pub struct SonarRng(pub ChaCha8Rng);

/// Something a ray can hit, with what a cone needs to skip it cheaply.
#[derive(Clone, Copy)]
struct Candidate {
    /// Unit vector from the robot's centre towards it.
    dir: DVec2,
    /// A cone whose centre direction `w` has `dir . w` below this cannot see
    /// it: the cosine of its angular radius plus the half cone (-2 when close).
    cull_cos: f64,
    /// A lower bound on the distance from any mount to its surface.
    lower: f64,
    /// `lower`'s distance band, worked out once (a float-to-int cast is not free).
    band: u32,
    /// A circle round it: rays that miss the circle skip the exact test.
    centre: DVec2,
    radius: f64,
    target: Target,
}

#[derive(Clone, Copy)]
enum Target {
    /// Obstacle by id.
    Obstacle(u32),
    /// A disc body: the candidate's own circle.
    Disc,
    /// A box body, by its place in the scratch's `boxes`.
    Box(u32),
}

/// Obstacles' bounding circles, worked out once per run (obstacles never
/// move): small ones in a grid of their centres, large ones (long walls) in a
/// list every sonar checks.
#[derive(Default)]
pub struct ObstacleCircles {
    circles: Vec<(DVec2, f64)>,
    centres: Option<UniformGrid>,
    /// The obstacle id in each slot of the centre grid.
    slot_ids: Vec<u32>,
    /// Largest radius in the grid.
    max_small: f64,
    large: Vec<u32>,
}

/// Circles wider than this stay out of the centre grid, m.
const LARGE_CIRCLE: f64 = 2.0;

impl ObstacleCircles {
    fn build(obstacles: &ObstacleIndex) -> Self {
        let circles: Vec<(DVec2, f64)> = obstacles.shapes.iter().map(bounding_circle).collect();
        let (small, large): (Vec<u32>, Vec<u32>) =
            (0..circles.len() as u32).partition(|&i| circles[i as usize].1 <= LARGE_CIRCLE);
        let max_small = small.iter().map(|&i| circles[i as usize].1).fold(0.0, f64::max);
        let centres = (!small.is_empty()).then(|| {
            let points: Vec<DVec2> = small.iter().map(|&i| circles[i as usize].0).collect();
            let bounds = Aabb::of_points(&points).expanded(1.0);
            let area = bounds.size().x * bounds.size().y;
            let mut grid = UniformGrid::new(bounds, (4.0 * area / points.len() as f64).sqrt().clamp(0.5, 4.0));
            grid.rebuild_points(&points);
            (grid, small)
        });
        let slot_ids = centres.as_ref().map_or_else(Vec::new, |(grid, small)| {
            grid.entries().iter().map(|&k| small[k as usize]).collect()
        });
        Self {
            circles,
            centres: centres.map(|(grid, _)| grid),
            slot_ids,
            max_small,
            large,
        }
    }

    /// Calls `f(id, centre, radius)` for every obstacle whose circle may come within `reach` of `p`.
    fn for_each_near(&self, p: DVec2, reach: f64, mut f: impl FnMut(u32, DVec2, f64)) {
        if let Some(grid) = &self.centres {
            grid.for_each_slot_within(p, reach + self.max_small, |slot, _| {
                let id = self.slot_ids[slot];
                let (c, r) = self.circles[id as usize];
                f(id, c, r);
            });
        }
        for &id in &self.large {
            let (c, r) = self.circles[id as usize];
            f(id, c, r);
        }
    }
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
    mut circles: Local<ObstacleCircles>,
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
    if circles.circles.len() != obstacles.shapes.len() {
        *circles = ObstacleCircles::build(&obstacles);
    }
    let circles = &*circles;
    let walls = arena.walls.then_some(arena.bounds);
    crate::parallel::for_each_item(robots.iter_mut(), |(id, pose, model, ring, mut readings, mut rng)| {
        if !(step - 1).is_multiple_of(u64::from(model.period.max(1))) {
            return;
        }
        readings.ranges.resize(ring.mounts.len(), model.max_range);
        readings.step = step;
        SCRATCH.with_borrow_mut(|scratch| {
            gather(scratch, *id, pose, model, ring, circles, &index);
            cast_ring(scratch, &obstacles.shapes, pose, ring, model, walls.as_ref());
            for (reading, best) in readings.ranges.iter_mut().zip(scratch.mounts.best()) {
                *reading = perturb(best.clamp(model.min_range, model.max_range), model, &mut rng.0);
            }
        });
    });
}

/// Width of a distance band in the candidates' sort, m.
const BAND: f64 = 0.25;
const BANDS: usize = 32;

/// The band of a lower bound (the last band holds everything beyond).
fn band(lower: f64) -> usize {
    ((lower.max(0.0) / BAND) as usize).min(BANDS - 1)
}

thread_local! {
    /// Per-thread candidate buffers (gathered, then sorted), reused robot after robot.
    static SCRATCH: std::cell::RefCell<Scratch> = const {
        std::cell::RefCell::new(Scratch::new())
    };
}

/// What one robot's reading needs, kept between robots.
struct Scratch {
    cands: Vec<Candidate>,
    sorted: Vec<Candidate>,
    /// Every ray's direction in the world this step, mount after mount.
    ray_dirs: Vec<DVec2>,
    mounts: MountScratch,
    /// The box bodies among the candidates.
    boxes: Vec<PlacedBody>,
}

impl Scratch {
    const fn new() -> Self {
        Self {
            cands: Vec::new(),
            sorted: Vec::new(),
            ray_dirs: Vec::new(),
            boxes: Vec::new(),
            mounts: MountScratch {
                origins: Vec::new(),
                words: Vec::new(),
            },
        }
    }
}

/// The ring's mounts in the world this step, eight to a word, one column per
/// quantity, so a candidate is culled against eight mounts in a few packed compares.
struct MountScratch {
    origins: Vec<DVec2>,
    words: Vec<MountWord>,
}

const LANES: usize = 8;

struct MountWord {
    /// Each mount's centre direction.
    centre_x: [f64; LANES],
    centre_y: [f64; LANES],
    /// Each mount's nearest echo so far (unclamped).
    best: [f64; LANES],
    /// The farthest of `best`: a candidate in a band beyond it is nothing to this word.
    worst: f64,
}

impl MountScratch {
    /// Each mount's nearest echo, in ring order (unclamped).
    fn best(&self) -> impl Iterator<Item = f64> + '_ {
        self.words.iter().flat_map(|w| w.best).take(self.origins.len())
    }
}

/// Everything within reach of the ring (obstacles with their bounding
/// circles, and other robots), nearest band first, into `sorted`.
fn gather(
    scratch: &mut Scratch,
    me: RobotId,
    pose: &Pose,
    model: &SonarModel,
    ring: &SonarRing,
    circles: &ObstacleCircles,
    index: &RobotIndex,
) {
    let Scratch {
        cands, sorted, boxes, ..
    } = scratch;
    cands.clear();
    sorted.clear();
    boxes.clear();
    let p = pose.position;
    let reach = model.max_range + ring.reach;
    let half_cone = (model.cone / 2.0).max(0.0);
    let (sin_hc, cos_hc) = math::sin_cos(half_cone);
    let mut push = |centre: DVec2, radius: f64, target: Target| {
        let to = centre - p;
        let d = to.length();
        let lower = d - radius - ring.reach;
        if lower >= model.max_range {
            return;
        }
        // Seen from the centre, the circle grown by the mounts' reach spans
        // asin(x) either side; a cone sees it only within that plus its half
        // width: cos(asin(x) + half cone), less a hair for rounding.
        let x = (radius + ring.reach) / d;
        let cull_cos = if x < 1.0 && half_cone < std::f64::consts::FRAC_PI_2 {
            (1.0 - x * x).sqrt() * cos_hc - x * sin_hc - 1e-9
        } else {
            -2.0
        };
        cands.push(Candidate {
            dir: if d > 0.0 { to / d } else { DVec2::X },
            cull_cos,
            lower,
            band: band(lower) as u32,
            centre,
            radius,
            target,
        });
    };
    circles.for_each_near(p, reach, |id, c, r| {
        push(c, r, Target::Obstacle(id));
    });
    index.for_each_within(p, reach + index.max_radius(), |other, _| {
        if other.id != me {
            let target = match other.body {
                Footprint::Disc { .. } => Target::Disc,
                Footprint::Rect { .. } => {
                    boxes.push(other.placed());
                    Target::Box(boxes.len() as u32 - 1)
                }
            };
            push(other.pose.position, other.radius, target);
        }
    });
    // Nearest first, by a counting sort into distance bands (stable, so equal
    // bands keep the gathering's deterministic order): O(n), where a comparison
    // sort was a tenth of a sonar step.
    let Some(&filler) = cands.first() else { return };
    let mut counts = [0usize; BANDS + 1];
    for c in cands.iter() {
        counts[c.band as usize + 1] += 1;
    }
    for b in 1..=BANDS {
        counts[b] += counts[b - 1];
    }
    sorted.resize(cands.len(), filler);
    for c in cands.iter() {
        let slot = &mut counts[c.band as usize];
        sorted[*slot] = *c;
        *slot += 1;
    }
}

/// Every mount's nearest echo over its rays, unclamped, into `scratch.mounts`.
///
/// Candidates run outside and mounts inside: each candidate is culled against
/// every mount in one branch-free pass, where a loop per mount re-read every
/// candidate and branched on each. Each mount still meets the candidates in
/// the same order (nearest band first) with the same pruning, so its reading
/// is the one a loop per mount gives.
fn cast_ring(
    scratch: &mut Scratch,
    shapes: &[ObstacleShape],
    pose: &Pose,
    ring: &SonarRing,
    model: &SonarModel,
    walls: Option<&Aabb>,
) {
    let Scratch {
        sorted: cands,
        ray_dirs: world_dirs,
        mounts,
        boxes,
        ..
    } = scratch;
    let turn = math::sin_cos(pose.heading);
    world_dirs.clear();
    world_dirs.extend(ring.ray_dirs.iter().map(|v| rotate_by(*v, turn)));
    let rays_of = |k: usize| &world_dirs[k * ring.rays..(k + 1) * ring.rays];
    mounts.origins.clear();
    mounts.words.clear();
    for (k, mount) in ring.mounts.iter().enumerate() {
        let origin = pose.position + rotate_by(mount.offset, turn);
        let centre = rotate_by(ring.mount_dirs[k], turn);
        let mut best = model.max_range;
        if let Some(bounds) = walls {
            for dir in rays_of(k) {
                best = best.min(ray_box_exit(origin, *dir, bounds));
            }
        }
        if k % LANES == 0 {
            // Padding lanes see nothing: no echo is nearer than -inf.
            mounts.words.push(MountWord {
                centre_x: [0.0; LANES],
                centre_y: [0.0; LANES],
                best: [f64::NEG_INFINITY; LANES],
                worst: f64::NEG_INFINITY,
            });
        }
        let word = mounts.words.last_mut().expect("pushed above");
        (word.centre_x[k % LANES], word.centre_y[k % LANES]) = (centre.x, centre.y);
        word.best[k % LANES] = best;
        mounts.origins.push(origin);
    }
    let farthest = |best: &[f64]| best.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    for word in &mut mounts.words {
        word.worst = farthest(&word.best);
    }
    let mut worst = mounts.words.iter().map(|w| w.worst).fold(f64::NEG_INFINITY, f64::max);
    for c in cands.iter() {
        let floor = band_floor(c.band);
        if floor >= worst {
            break; // nearest band first: nothing further can be nearer for any mount
        }
        let mut changed = false;
        for (w, word) in mounts.words.iter_mut().enumerate() {
            if floor >= word.worst {
                continue; // every mount of the word has an echo nearer than this band
            }
            // One byte per lane, 1 where the cone may see the candidate: a
            // fixed-length loop the compiler unrolls into packed compares.
            let seen: [u8; LANES] = std::array::from_fn(|j| {
                u8::from(c.lower < word.best[j])
                    & u8::from(c.dir.x * word.centre_x[j] + c.dir.y * word.centre_y[j] >= c.cull_cos)
            });
            let mut bits = u64::from_le_bytes(seen);
            if bits == 0 {
                continue;
            }
            while bits != 0 {
                let j = bits.trailing_zeros() as usize / 8;
                bits &= bits - 1;
                let k = w * LANES + j;
                word.best[j] = nearest_echo(c, mounts.origins[k], rays_of(k), shapes, boxes, word.best[j]);
            }
            word.worst = farthest(&word.best);
            changed = true;
        }
        if changed {
            worst = mounts.words.iter().map(|w| w.worst).fold(f64::NEG_INFINITY, f64::max);
        }
    }
}

/// The nearer of `best` and the candidate's echo along any of `rays` from `origin`.
fn nearest_echo(
    c: &Candidate,
    origin: DVec2,
    rays: &[DVec2],
    shapes: &[ObstacleShape],
    boxes: &[PlacedBody],
    mut best: f64,
) -> f64 {
    let to = c.centre - origin;
    // |to| - radius >= best, without the square root.
    let beyond = best + c.radius;
    if to.length_squared() >= beyond * beyond {
        return best;
    }
    for dir in rays {
        // Cheap reject: the ray passes the bounding circle by, or it lies behind.
        if (dir.x * to.y - dir.y * to.x).abs() > c.radius || dir.dot(to) < -c.radius {
            continue;
        }
        let hit = match c.target {
            Target::Obstacle(id) => ray_obstacle(origin, *dir, &shapes[id as usize]),
            Target::Disc => ray_disc(origin, *dir, c.centre, c.radius),
            Target::Box(k) => ray_body(origin, *dir, &boxes[k as usize]),
        };
        if let Some(t) = hit {
            best = best.min(t);
        }
    }
    best
}

/// The nearest distance any candidate in the band can have.
fn band_floor(band: u32) -> f64 {
    f64::from(band) * BAND
}

/// Dropout and Gaussian noise (Box-Muller), drawn from the robot's stream.
fn perturb(range: f64, model: &SonarModel, rng: &mut ChaCha8Rng) -> f64 {
    if model.dropout > 0.0 && rng.random::<f64>() < model.dropout {
        return model.max_range;
    }
    if model.noise > 0.0 && range < model.max_range {
        let (u1, u2): (f64, f64) = (rng.random::<f64>().max(f64::MIN_POSITIVE), rng.random());
        let gauss = (-2.0 * math::ln(u1)).sqrt() * math::cos(std::f64::consts::TAU * u2);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::index::RobotEntry;
    use rand::SeedableRng;

    /// Every ray of every cone against every body, with no index, bands or culling.
    fn brute_force(
        me: &RobotEntry,
        robots: &[RobotEntry],
        shapes: &[ObstacleShape],
        ring: &SonarRing,
        model: &SonarModel,
        walls: &Aabb,
    ) -> Vec<f64> {
        let heading = math::sin_cos(me.pose.heading);
        (0..ring.mounts.len())
            .map(|k| {
                let origin = me.pose.position + rotate_by(ring.mounts[k].offset, heading);
                let mut best = model.max_range;
                for local in &ring.ray_dirs[k * ring.rays..(k + 1) * ring.rays] {
                    let dir = rotate_by(*local, heading);
                    best = best.min(ray_box_exit(origin, dir, walls));
                    for shape in shapes {
                        best = best.min(ray_obstacle(origin, dir, shape).unwrap_or(f64::INFINITY));
                    }
                    for other in robots.iter().filter(|o| o.id != me.id) {
                        best = best.min(ray_body(origin, dir, &other.placed()).unwrap_or(f64::INFINITY));
                    }
                }
                best.clamp(model.min_range, model.max_range)
            })
            .collect()
    }

    #[test]
    fn culled_cones_read_exactly_what_every_ray_against_everything_reads() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let arena = Aabb {
            min: DVec2::ZERO,
            max: DVec2::splat(24.0),
        };
        let at = |rng: &mut ChaCha8Rng| DVec2::new(rng.random_range(0.0..24.0), rng.random_range(0.0..24.0));
        let mut shapes = Vec::new();
        for i in 0..160 {
            let c = at(&mut rng);
            shapes.push(match i % 4 {
                0 => ObstacleShape::Point(c),
                1 => ObstacleShape::Disc {
                    centre: c,
                    radius: rng.random_range(0.05..0.8),
                },
                2 => ObstacleShape::Segment(c, c + unit(rng.random_range(-3.0..3.0)) * 1.5),
                _ => ObstacleShape::Polygon(vec![c, c + DVec2::new(0.6, 0.1), c + DVec2::new(0.2, 0.7)]),
            });
        }
        // Long walls: their circles are too big for the centre grid.
        shapes.push(ObstacleShape::Polygon(vec![
            DVec2::new(2.0, 11.0),
            DVec2::new(20.0, 11.0),
            DVec2::new(20.0, 11.3),
            DVec2::new(2.0, 11.3),
        ]));
        shapes.push(ObstacleShape::Segment(DVec2::new(5.0, 3.0), DVec2::new(9.0, 21.0)));
        let robots: Vec<RobotEntry> = (0..80u32)
            .map(|i| {
                let body = if i % 2 == 0 {
                    Footprint::Disc { radius: 0.2 }
                } else {
                    Footprint::Rect {
                        front: 0.2,
                        back: 0.25,
                        half_width: 0.19,
                    }
                };
                let pose = Pose {
                    position: at(&mut rng),
                    heading: rng.random_range(-3.1..3.1),
                };
                RobotEntry::new(
                    Entity::from_raw_u32(i + 1).expect("a valid index"),
                    RobotId(i),
                    pose,
                    body,
                    false,
                )
            })
            .collect();
        let mut index = RobotIndex::new(&arena, robots.len(), 0.32);
        index.rebuild(robots.iter().copied());
        let obstacles = ObstacleIndex::new(&arena, shapes.clone());
        let circles = ObstacleCircles::build(&obstacles);
        assert!(!circles.large.is_empty(), "the test covers large circles");
        let model = SonarModel {
            cone: 25f64.to_radians(),
            rays: 7,
            ..SonarModel::default()
        };
        let mounts: Vec<SonarPose> = (0..12)
            .map(|k| {
                let a = std::f64::consts::TAU * f64::from(k) / 12.0;
                SonarPose {
                    offset: unit(a) * 0.18,
                    heading: a,
                }
            })
            .collect();
        let ring = SonarRing::new(mounts, &model);
        let mut scratch = Scratch::new();
        let mut compared = 0;
        for me in &robots {
            gather(&mut scratch, me.id, &me.pose, &model, &ring, &circles, &index);
            cast_ring(&mut scratch, &shapes, &me.pose, &ring, &model, Some(&arena));
            let got: Vec<f64> = scratch
                .mounts
                .best()
                .map(|b| b.clamp(model.min_range, model.max_range))
                .collect();
            let want = brute_force(me, &robots, &shapes, &ring, &model, &arena);
            assert_eq!(got, want, "robot {}", me.id.0);
            compared += got.iter().filter(|r| **r < model.max_range).count();
        }
        assert!(compared > 300, "most cones should see something ({compared})");
    }
}
