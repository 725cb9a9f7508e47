//! Spatial indexes that systems share: the static obstacles (built once) and a
//! snapshot of every robot (rebuilt after each move). Entries are stored by
//! stable id, so neighbour visits come in an order that spawn order cannot change.

use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::components::{Body, Footprint, Halted, ObstacleId, ObstacleShape, Pose, RobotId};
use crate::geometry::Aabb;
use crate::spatial::UniformGrid;

/// The arena: its bounds, and whether its edges are walls.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct Arena {
    pub bounds: Aabb,
    pub walls: bool,
}

/// Every obstacle, by id, with a grid over their bounding boxes.
#[derive(Resource, Clone, Debug)]
pub struct ObstacleIndex {
    pub shapes: Vec<ObstacleShape>,
    grid: UniformGrid,
    /// Every obstacle listed in each cell within `reach` of its box, so a
    /// query within `reach` reads one cell and needs no de-duplication.
    reach_grid: Option<(UniformGrid, f64)>,
}

impl ObstacleIndex {
    /// `shapes[i]` is obstacle id `i`.
    pub fn new(arena: &Aabb, shapes: Vec<ObstacleShape>) -> Self {
        let area = arena.size().x * arena.size().y;
        // About four obstacles per cell, in cells of 0.5 to 2 m: queries reach about a metre.
        let cell = (4.0 * area / shapes.len().max(1) as f64).sqrt().clamp(0.5, 2.0);
        let mut bounds = arena.expanded(1.0);
        for s in &shapes {
            let b = s.aabb();
            bounds.min = bounds.min.min(b.min);
            bounds.max = bounds.max.max(b.max);
        }
        let mut grid = UniformGrid::new(bounds, cell);
        grid.rebuild(shapes.iter().map(ObstacleShape::aabb));
        Self {
            shapes,
            grid,
            reach_grid: None,
        }
    }

    /// Prepares one-cell queries for everything within `reach` of a point.
    pub fn with_reach(mut self, reach: f64) -> Self {
        let bounds = self.grid.bounds().expanded(reach);
        let mut grid = UniformGrid::new(bounds, (2.0 * reach).max(0.5));
        grid.rebuild(self.shapes.iter().map(|s| s.aabb().expanded(reach)));
        self.reach_grid = Some((grid, reach));
        self
    }

    /// Calls `f(id, shape)` for each obstacle whose box may lie within `reach` of `p`.
    pub fn for_each_within(&self, p: DVec2, reach: f64, mut f: impl FnMut(ObstacleId, &ObstacleShape)) {
        match &self.reach_grid {
            Some((grid, prepared)) if reach <= *prepared => {
                grid.for_each_at(p, |i| f(ObstacleId(i), &self.shapes[i as usize]));
            }
            _ => self.for_each_near(Aabb::around(p, reach), f),
        }
    }

    /// Calls `f(id, shape)` for each obstacle whose box overlaps `query`.
    pub fn for_each_near(&self, query: Aabb, mut f: impl FnMut(ObstacleId, &ObstacleShape)) {
        self.grid
            .for_each_in(query, |i| f(ObstacleId(i), &self.shapes[i as usize]));
    }
}

/// A robot as the index saw it after the last move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotEntry {
    pub entity: Entity,
    pub id: RobotId,
    pub pose: Pose,
    pub body: Footprint,
    pub radius: f64,
    pub halted: bool,
}

impl RobotEntry {
    /// A lower bound on the distance between this robot's body and `body` at `pose`:
    /// centre distance less both circumradii (never more than the true distance).
    pub fn distance_bound(&self, body: &Footprint, pose: &Pose) -> f64 {
        (self.pose.position - pose.position).length() - self.radius - body.circumradius()
    }

    /// The exact distance between this robot's body and `body` at `pose` (0 on contact).
    pub fn distance_to(&self, body: &Footprint, pose: &Pose) -> f64 {
        body.distance_to_body(
            pose.position,
            pose.heading,
            &self.body,
            self.pose.position,
            self.pose.heading,
        )
    }
}

/// All robots, by id, with a grid over their positions.
#[derive(Resource, Debug, Default)]
pub struct RobotIndex {
    /// `slots[id]`, `None` for ids not (or no longer) in the world.
    slots: Vec<Option<RobotEntry>>,
    /// Ids present, ascending; grid item `k` is `members[k]`.
    members: Vec<u32>,
    /// `dense[k]` is the entry of `members[k]`, for cache-friendly neighbour visits.
    dense: Vec<RobotEntry>,
    grid: UniformGrid,
    max_radius: f64,
}

impl RobotIndex {
    pub fn new(arena: &Aabb, expected_robots: usize, max_radius: f64) -> Self {
        let area = arena.size().x * arena.size().y;
        let cell = (2.0 * max_radius).max((area / expected_robots.max(1) as f64).sqrt());
        Self {
            grid: UniformGrid::new(arena.expanded(1.0), cell),
            ..Default::default()
        }
    }

    pub fn get(&self, id: RobotId) -> Option<&RobotEntry> {
        self.slots.get(id.0 as usize).and_then(Option::as_ref)
    }

    /// Robots in ascending id order.
    pub fn iter(&self) -> impl Iterator<Item = &RobotEntry> + '_ {
        self.dense.iter()
    }

    pub fn len(&self) -> usize {
        self.members.len()
    }

    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// The largest body circumradius among the robots.
    pub fn max_radius(&self) -> f64 {
        self.max_radius
    }

    /// Calls `f` for each robot whose centre lies within `reach` of `p` in
    /// both axes (a box query; callers check their own distance).
    pub fn for_each_near(&self, p: DVec2, reach: f64, mut f: impl FnMut(&RobotEntry)) {
        self.grid
            .for_each_in(Aabb::around(p, reach), |k| f(&self.dense[k as usize]));
    }

    fn rebuild(&mut self, robots: impl Iterator<Item = RobotEntry>) {
        for slot in &mut self.slots {
            *slot = None;
        }
        self.max_radius = 0.0;
        for entry in robots {
            let i = entry.id.0 as usize;
            if i >= self.slots.len() {
                self.slots.resize(i + 1, None);
            }
            self.max_radius = self.max_radius.max(entry.radius);
            self.slots[i] = Some(entry);
        }
        self.members.clear();
        self.members.extend(
            self.slots
                .iter()
                .enumerate()
                .filter(|(_, s)| s.is_some())
                .map(|(i, _)| i as u32),
        );
        self.dense.clear();
        self.dense.extend(self.slots.iter().flatten().copied());
        self.grid
            .rebuild(self.dense.iter().map(|e| Aabb::around(e.pose.position, 0.0)));
    }
}

/// Rebuilds the robot index from the current poses.
pub fn index_robots(mut index: ResMut<RobotIndex>, robots: Query<(Entity, &RobotId, &Pose, &Body, Has<Halted>)>) {
    index.rebuild(robots.iter().map(|(entity, id, pose, body, halted)| RobotEntry {
        entity,
        id: *id,
        pose: *pose,
        body: body.0,
        radius: body.0.circumradius(),
        halted,
    }));
}

/// Rebuilds the robot index when the collision response moved robots back,
/// so the next step's behaviours see where robots really are.
pub fn reindex_after_collisions(
    moved_back: Res<crate::collision::RobotsMovedBack>,
    index: ResMut<RobotIndex>,
    robots: Query<(Entity, &RobotId, &Pose, &Body, Has<Halted>)>,
) {
    if moved_back.0 {
        index_robots(index, robots);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn one_cell_reach_queries_find_everything_within_reach() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let arena = Aabb {
            min: DVec2::ZERO,
            max: DVec2::splat(30.0),
        };
        let shapes: Vec<ObstacleShape> = (0..300)
            .map(|_| ObstacleShape::Disc {
                centre: DVec2::new(rng.random_range(0.0..30.0), rng.random_range(0.0..30.0)),
                radius: rng.random_range(0.05..1.5),
            })
            .collect();
        let index = ObstacleIndex::new(&arena, shapes.clone()).with_reach(1.2);
        for _ in 0..500 {
            let p = DVec2::new(rng.random_range(-1.0..31.0), rng.random_range(-1.0..31.0));
            let reach = rng.random_range(0.0..1.2);
            let mut found = Vec::new();
            index.for_each_within(p, reach, |id, _| found.push(id.0));
            for (i, s) in shapes.iter().enumerate() {
                if s.distance_to_point(p) <= reach {
                    assert!(found.contains(&(i as u32)), "missed obstacle {i} at {p}");
                }
            }
            let mut unique = found.clone();
            unique.sort();
            unique.dedup();
            assert_eq!(unique.len(), found.len());
        }
    }
}
