//! Spatial indexes that systems share: the static obstacles (built once) and a
//! snapshot of every robot (rebuilt after each move). Entries are stored by
//! stable id, so neighbour visits come in an order that spawn order cannot change.

use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::clearance_table::ClearanceTable;
use crate::components::{Body, Footprint, Halted, ObstacleId, ObstacleShape, Pose, RobotId};
use crate::geometry::{Aabb, PlacedBody};
use crate::lanes::least_distance2;
use crate::parallel::{IN_TABLES, map_rows, map_stripes};
use crate::spatial::UniformGrid;
use rayon::prelude::*;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU32, Ordering};
use wide::f64x4;

mod separations;
pub use separations::Separations;

/// The arena: its bounds, and whether its edges are walls.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct Arena {
    /// The arena's extent in the world frame, m.
    pub bounds: Aabb,
    /// Whether robots collide with the arena's edges.
    pub walls: bool,
}

/// Every obstacle, by id, with a grid over their bounding boxes.
#[derive(Resource, Clone, Debug)]
pub struct ObstacleIndex {
    /// `shapes[i]` is obstacle id `i`'s shape.
    pub shapes: Vec<ObstacleShape>,
    grid: UniformGrid,
    /// Every obstacle listed in each cell within `reach` of its box, so a
    /// query within `reach` reads one cell and needs no de-duplication.
    reach_grid: Option<ReachGrid>,
}

/// The obstacles listed in each cell within `reach` of their boxes.
#[derive(Clone, Debug)]
struct ReachGrid {
    grid: UniformGrid,
    reach: f64,
    /// When every obstacle is a disc: where a disc robot's clearance reads its candidates.
    discs: Option<DiscCandidates>,
}

/// A disc robot's clearance candidates among disc obstacles, as one contiguous run.
#[derive(Clone, Debug)]
enum DiscCandidates {
    /// The few each cell's clearance can depend on.
    Table(ClearanceTable),
    /// When that table would be too large: each reach-grid listing's
    /// (centre, radius), in the grid's slot order.
    Runs(Vec<(DVec2, f64)>),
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

    /// Prepares one-cell queries for everything within `reach` of a point,
    /// and clearance queries of disc bodies up to `max_radius` whose radius
    /// plus horizon is at most `reach`.
    pub fn with_reach(mut self, reach: f64, max_radius: f64) -> Self {
        let bounds = self.grid.bounds().expanded(reach);
        let mut grid = UniformGrid::new(bounds, (2.0 * reach).max(0.5));
        grid.rebuild(self.shapes.iter().map(|s| s.aabb().expanded(reach)));
        let disc = |s: &ObstacleShape| match *s {
            ObstacleShape::Disc { centre, radius } => Some((centre, radius)),
            _ => None,
        };
        let discs = self.shapes.iter().map(disc).collect::<Option<Vec<_>>>().map(|discs| {
            match ClearanceTable::build(self.grid.bounds(), &discs, &self.grid, reach, max_radius) {
                Some(table) => DiscCandidates::Table(table),
                None => DiscCandidates::Runs(grid.entries().iter().map(|&i| discs[i as usize]).collect()),
            }
        });
        self.reach_grid = Some(ReachGrid { grid, reach, discs });
        self
    }

    /// Calls `f(id, shape)` for each obstacle whose box may lie within `reach` of `p`.
    pub fn for_each_within(&self, p: DVec2, reach: f64, mut f: impl FnMut(ObstacleId, &ObstacleShape)) {
        // An open arena is common (swarm scenes): skip the cell walk entirely.
        if self.shapes.is_empty() {
            return;
        }
        match &self.reach_grid {
            Some(prepared) if reach <= prepared.reach => {
                prepared
                    .grid
                    .for_each_at(p, |i| f(ObstacleId(i), &self.shapes[i as usize]));
            }
            _ => self.for_each_near(Aabb::around(p, reach), f),
        }
    }

    /// The distance from `body` to the nearest obstacle, when that is at most
    /// `horizon` (else infinity), calling `touching(id)` for each obstacle it
    /// touches: the least of [`ObstacleShape::distance_to_placed`]. A disc
    /// body among disc obstacles reads its cell's candidates as one
    /// contiguous run (the clearance table's few, or the reach grid's), with
    /// the same answer bit for bit.
    pub fn clearance(&self, body: &PlacedBody, horizon: f64, mut touching: impl FnMut(ObstacleId)) -> f64 {
        let radius = body.body.circumradius();
        let reach = radius + horizon;
        let mut clearance = f64::INFINITY;
        let candidates = match (body.body, &self.reach_grid) {
            (
                Footprint::Disc { .. },
                Some(ReachGrid {
                    grid,
                    reach: prepared,
                    discs: Some(discs),
                }),
            ) => match discs {
                DiscCandidates::Table(table) => table.candidates(body.position, radius, reach),
                DiscCandidates::Runs(runs) if reach <= *prepared => {
                    let slots = grid.slots_at(body.position);
                    Some((&grid.entries()[slots.clone()], &runs[slots]))
                }
                DiscCandidates::Runs(_) => None,
            },
            _ => None,
        };
        if let Some((ids, discs)) = candidates {
            let p = body.position;
            for (id, (centre, r)) in ids.iter().zip(discs) {
                // The body's distance to the centre, less the obstacle's radius, as
                // `distance_to_placed` has it; the selects are `max(0.0)` and `min`
                // (d is never -0.0, and NaN reads as 0 as there).
                let gap = ((*centre - p).length() - radius) - r;
                let d = if gap > 0.0 { gap } else { 0.0 };
                if d <= 0.0 {
                    touching(ObstacleId(*id));
                }
                clearance = if d < clearance { d } else { clearance };
            }
        } else {
            self.for_each_within(body.position, reach, |obstacle, shape| {
                let d = shape.distance_to_placed(body);
                if d <= 0.0 {
                    touching(obstacle);
                }
                clearance = clearance.min(d);
            });
        }
        if clearance <= horizon { clearance } else { f64::INFINITY }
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
    /// The robot's entity.
    pub entity: Entity,
    /// The robot's stable id.
    pub id: RobotId,
    /// Its pose when the index was built.
    pub pose: Pose,
    /// Its body in its own frame.
    pub body: Footprint,
    /// The body's circumradius, m.
    pub radius: f64,
    /// Whether a collision has stopped the robot for good.
    pub halted: bool,
    /// The body's turn at `pose`, worked out once per rebuild ([`PlacedBody::turn`]).
    turn: (f64, f64),
}

impl RobotEntry {
    /// An entry for robot `id` at `pose`, with its body's circumradius and turn worked out.
    pub fn new(entity: Entity, id: RobotId, pose: Pose, body: Footprint, halted: bool) -> Self {
        Self {
            entity,
            id,
            pose,
            body,
            radius: body.circumradius(),
            halted,
            turn: PlacedBody::new(body, pose.position, pose.heading).turn,
        }
    }

    /// The body where the index saw it.
    pub fn placed(&self) -> PlacedBody {
        PlacedBody {
            body: self.body,
            position: self.pose.position,
            turn: self.turn,
        }
    }

    fn set_pose(&mut self, pose: Pose) {
        *self = Self::new(self.entity, self.id, pose, self.body, self.halted);
    }

    /// The exact distance between this robot's body and `other` (0 on contact).
    pub fn distance_to(&self, other: &PlacedBody) -> f64 {
        self.placed().distance_to_body(other)
    }

    /// [`Self::distance_to`] for a caller that already has `bound`, the
    /// centre distance less both circumradii: between two discs that bound is
    /// the distance, and the exact test (a second square root) is skipped.
    pub fn distance_within_bound(&self, other: &PlacedBody, bound: f64) -> f64 {
        match (self.body, other.body) {
            (Footprint::Disc { .. }, Footprint::Disc { .. }) => bound.max(0.0),
            _ => self.distance_to(other),
        }
    }
}

/// All robots, by id, with a grid over their positions.
#[derive(Resource, Debug, Default)]
pub struct RobotIndex {
    /// `slots[id]` is the robot's rank, its place in ascending id order
    /// (`NO_ROBOT` for ids not, or no longer, in the world).
    slots: Vec<u32>,
    /// Every robot's entry, in the order the rebuild received them.
    stored: Vec<RobotEntry>,
    /// The robots' ids in the order `slots` and `by_rank` were made for.
    ids: Vec<RobotId>,
    /// `by_rank[r]` is the robot of rank `r`'s place in `stored`; grid item `r` is that robot.
    by_rank: Vec<u32>,
    /// `ids_by_rank[r]` is the robot of rank `r`'s id: a small table, so
    /// naming a touched robot reads no entry.
    ids_by_rank: Vec<RobotId>,
    /// The entries again in the grid's slot order (cell by cell), so a
    /// neighbour query reads the robots it finds from a few contiguous runs.
    /// Built with the grid when `eager_slot_entries` or the bodies differ (the
    /// contact check then reads them), else on first read: equal discs'
    /// contacts need only the grid's positions.
    by_slot: OnceLock<Vec<RobotEntry>>,
    /// Whether something reads [`Self::by_slot`] every step ([`RobotIndexReaders`]).
    eager_slot_entries: bool,
    /// `slot_of_rank[r]` is the robot of rank `r`'s place in `by_slot`.
    slot_of_rank: Vec<AtomicU32>,
    /// Scratch: positions by rank, for the grid rebuild.
    positions: Vec<DVec2>,
    grid: UniformGrid,
    max_radius: f64,
    /// The radius every robot has, when every robot is a disc of that one radius.
    equal_discs: Option<f64>,
    /// Robots were moved back since the last rebuild and the index was left
    /// as it was (no reader wanted it): its positions may not be the robots'.
    stale: bool,
}

const NO_ROBOT: u32 = u32::MAX;

/// Whether anything reads robot positions from the [`RobotIndex`] outside
/// the engine's contact check: a behaviour some robot runs
/// ([`crate::plugin::Behaviour::USES_ROBOT_INDEX`]) or a robot's sonar.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct RobotIndexReaders(pub bool);

impl RobotIndex {
    /// An empty index over `arena`: cells hold about one of `expected_robots` robots each, and are at least
    /// `2 * max_radius` wide (the largest body circumradius, m).
    pub fn new(arena: &Aabb, expected_robots: usize, max_radius: f64) -> Self {
        let area = arena.size().x * arena.size().y;
        let cell = (2.0 * max_radius).max((area / expected_robots.max(1) as f64).sqrt());
        Self {
            grid: UniformGrid::new(arena.expanded(1.0), cell),
            ..Default::default()
        }
    }

    /// Refuses a read of positions from an index left stale ([`RobotIndexReaders`]):
    /// a behaviour that reads the index must not declare that it does not.
    #[inline]
    fn check_fresh(&self) {
        assert!(
            !self.stale,
            "the robot index was read after robots were moved back without it being updated: \
             a behaviour that reads the robot index must leave Behaviour::USES_ROBOT_INDEX true"
        );
    }

    /// Marks the index as not following the collision response's moves (see [`RobotIndexReaders`]).
    fn mark_stale(&mut self) {
        self.stale = true;
    }

    /// The robot with id `id`, if it is in the index.
    pub fn get(&self, id: RobotId) -> Option<&RobotEntry> {
        self.check_fresh();
        match self.slots.get(id.0 as usize) {
            Some(&r) if r != NO_ROBOT => Some(self.ranked(r)),
            _ => None,
        }
    }

    fn ranked(&self, rank: u32) -> &RobotEntry {
        &self.stored[self.by_rank[rank as usize] as usize]
    }

    /// `rows` (at most one per robot, in any order) in ascending robot id
    /// (see [`Self::id_order`]).
    pub fn order_by_id<T>(&self, rows: Vec<(RobotId, T)>) -> Vec<T> {
        let ids: Vec<RobotId> = rows.iter().map(|r| r.0).collect();
        let order = self.id_order(&ids);
        let mut rows: Vec<Option<T>> = rows.into_iter().map(|r| Some(r.1)).collect();
        order.iter().filter_map(|&i| rows[i as usize].take()).collect()
    }

    /// The permutation that puts `ids` in ascending order (`ids[order[0]]` is
    /// the smallest), in O(robots) rather than a sort: the index knows every
    /// robot's rank. Ids the index cannot place (one it has not seen, or one
    /// twice) fall back to a stable sort.
    pub fn id_order(&self, ids: &[RobotId]) -> Vec<u32> {
        // Behaviours that no robot runs still ask every step: no robot-sized scratch for them.
        if ids.is_empty() {
            return Vec::new();
        }
        ascending_order(ids, self.len(), |id| match self.slots.get(id.0 as usize) {
            Some(&r) if r != NO_ROBOT => Some(r as usize),
            _ => None,
        })
    }

    /// Robots in ascending id order.
    pub fn iter(&self) -> impl Iterator<Item = &RobotEntry> + '_ {
        self.check_fresh();
        self.by_rank.iter().map(|&k| &self.stored[k as usize])
    }

    /// Number of robots in the index.
    pub fn len(&self) -> usize {
        self.by_rank.len()
    }

    /// Whether the index holds no robots.
    pub fn is_empty(&self) -> bool {
        self.by_rank.is_empty()
    }

    /// The largest body circumradius among the robots.
    pub fn max_radius(&self) -> f64 {
        self.max_radius
    }

    /// Calls `f` for each robot whose centre lies within `reach` of `p` in
    /// both axes, or a little further (a box query; callers check their own distance).
    pub fn for_each_near(&self, p: DVec2, reach: f64, mut f: impl FnMut(&RobotEntry)) {
        self.check_fresh();
        self.grid.for_each_in(Aabb::around(p, reach), |r| f(self.ranked(r)));
    }

    /// Calls `f(robot, squared centre distance)` for each robot whose centre
    /// lies within `reach` of `p`: the test runs on positions stored in cell
    /// order, so robots out of reach cost no visit to their entry.
    pub fn for_each_within(&self, p: DVec2, reach: f64, mut f: impl FnMut(&RobotEntry, f64)) {
        let by_slot = self.by_slot();
        self.grid
            .for_each_slot_within(p, reach, |slot, d2| f(&by_slot[slot], d2));
    }

    /// Replaces the contents with `robots` (the engine does this after every move).
    pub fn rebuild(&mut self, robots: impl Iterator<Item = RobotEntry>) {
        self.rebuild_from(robots.collect());
    }

    /// [`Self::rebuild`] from entries already gathered, which the index keeps.
    pub fn rebuild_from(&mut self, robots: Vec<RobotEntry>) {
        // Queries come in storage order, which need not be id order (robots
        // are spawned in spatial order), so robots are ranked by id.
        self.stale = false;
        self.stored = robots;
        let first_body = self.stored.first().map(|e| e.body);
        let shapes = map_stripes(self.stored.len(), self.stored.len(), |range| {
            // A stripe past the end of the last ranking reads no ids, so it is not in the same order.
            let ids = self.ids.get(range.clone()).unwrap_or(&[]);
            let (mut same_order, mut max_radius, mut one_body) = (true, 0.0_f64, true);
            for (k, e) in self.stored[range].iter().enumerate() {
                same_order &= ids.get(k) == Some(&e.id);
                max_radius = max_radius.max(e.radius);
                one_body &= Some(e.body) == first_body;
            }
            (same_order, max_radius, one_body)
        });
        self.max_radius = shapes.iter().fold(0.0, |m, s| m.max(s.1));
        let equal_discs = matches!(first_body, Some(Footprint::Disc { .. })) && shapes.iter().all(|s| s.2);
        self.equal_discs = equal_discs.then_some(self.max_radius);
        // Robots keep their places in storage from step to step unless one
        // is spawned, despawned or moves table: the ranks are then as they were.
        let same_order = self.ids.len() == self.stored.len() && shapes.iter().all(|s| s.0);
        if !same_order {
            self.rank_by_id();
        }
        self.regrid();
    }

    /// Ranks the stored robots in ascending id order, by one pass over the
    /// ids (unique and dense), not a sort; the entries stay where they arrived.
    fn rank_by_id(&mut self) {
        self.slots.iter_mut().for_each(|s| *s = NO_ROBOT);
        self.ids.clear();
        for (k, entry) in self.stored.iter().enumerate() {
            let i = entry.id.0 as usize;
            if i >= self.slots.len() {
                self.slots.resize(i + 1, NO_ROBOT);
            }
            self.slots[i] = k as u32;
            self.ids.push(entry.id);
        }
        self.by_rank.clear();
        self.ids_by_rank.clear();
        for (id, slot) in self.slots.iter_mut().enumerate().filter(|(_, s)| **s != NO_ROBOT) {
            self.by_rank.push(*slot);
            self.ids_by_rank.push(RobotId(id as u32));
            *slot = self.by_rank.len() as u32 - 1;
        }
    }

    fn regrid(&mut self) {
        // The copies read entries all over storage: on the pool when there is one.
        let (stored, by_rank) = (&self.stored, &self.by_rank);
        self.positions.clear();
        map_rows(&mut self.positions, by_rank.par_iter(), |&k| {
            stored[k as usize].pose.position
        });
        self.grid.rebuild_points(&self.positions);
        // The last build's list is refilled when it was built.
        let mut by_slot = self.by_slot.take().unwrap_or_default();
        if self.eager_slot_entries || self.equal_discs.is_none() {
            by_slot.clear();
            map_rows(&mut by_slot, self.grid.entries().par_iter(), |&r| *self.ranked(r));
            self.by_slot = OnceLock::from(by_slot);
        }
        self.grid.slots_of_items(&mut self.slot_of_rank);
    }

    /// Whether [`Self::by_slot`] is built with every rebuild (on the pool)
    /// rather than on first read (on the reading thread); results are the same.
    pub fn set_eager_slot_entries(&mut self, eager: bool) {
        self.eager_slot_entries = eager;
    }

    /// The robots in slot order (grid cell by cell): what [`Self::for_each_pair_within_reaches_rows`] indexes.
    pub fn by_slot(&self) -> &[RobotEntry] {
        self.check_fresh();
        // Built here on one thread, never on the pool: a pool thread waiting
        // on its own join could otherwise run a task that reads it again.
        self.by_slot
            .get_or_init(|| self.grid.entries().iter().map(|&r| *self.ranked(r)).collect())
    }

    /// A robot's place in [`Self::by_slot`].
    pub fn slot_of(&self, id: RobotId) -> Option<usize> {
        self.check_fresh();
        match self.slots.get(id.0 as usize) {
            Some(&r) if r != NO_ROBOT => Some(self.slot_of_rank[r as usize].load(Ordering::Relaxed) as usize),
            _ => None,
        }
    }

    /// Rows of cells in the index's grid (see [`Self::for_each_pair_within_reaches_rows`]).
    pub fn grid_rows(&self) -> usize {
        self.grid.rows()
    }

    /// The slots (of [`Self::by_slot`]) of the robots in the grid rows `rows`.
    pub fn slots_of_rows(&self, rows: std::ops::Range<usize>) -> std::ops::Range<usize> {
        self.check_fresh();
        self.grid.slots_of_rows(rows)
    }

    /// The slots that the pairs [`Self::for_each_pair_within_reaches_rows`]
    /// finds for `reach` and `rows` can name: those rows' robots and those of
    /// the rows the pairs reach above them.
    pub fn slots_paired_with_rows(&self, reach: f64, rows: std::ops::Range<usize>) -> std::ops::Range<usize> {
        self.check_fresh();
        self.grid.slots_paired_with_rows(reach, rows)
    }

    /// Calls `f(slot_a, slot_b, squared centre distance)` once for every pair
    /// of robots whose first lies in a grid row of `rows`, whose centres are at
    /// most `reach` apart and whose squared distance is at most the larger of
    /// their two `reaches2` (by slot of [`Self::by_slot`]). Consecutive row
    /// ranges give every such pair once, in the order of the whole.
    pub fn for_each_pair_within_reaches_rows(
        &self,
        reach: f64,
        reaches2: &[f64],
        rows: std::ops::Range<usize>,
        f: impl FnMut(usize, usize, f64),
    ) {
        self.check_fresh();
        self.grid.for_each_pair_within_reaches_rows(reach, reaches2, rows, f);
    }

    /// The body distance from the robot in `slot` (of [`Self::by_slot`]) to
    /// the nearest other robot, if that lies within `horizon` (else
    /// infinity), and `touching(id)` for every robot it touches, in no
    /// particular order. The answers are those of measuring every pair of
    /// robots once, each pair the same way round whichever robot asks, so
    /// robots can ask in parallel and agree.
    pub fn nearest_and_touching(&self, slot: usize, horizon: f64, mut touching: impl FnMut(RobotId)) -> f64 {
        self.check_fresh();
        // The position from the grid's own compact copy: a robot's entry is
        // read only when the bodies need it (entries are large, and robots ask in storage order).
        let p = self.grid.point_in_slot(slot);
        let reach = horizon + 2.0 * self.max_radius;
        if let Some(r) = self.equal_discs {
            return self.nearest_and_touching_discs(slot, p, r, horizon, reach, touching);
        }
        let by_slot = self.by_slot();
        let me = &by_slot[slot];
        let mut nearest = f64::INFINITY;
        self.grid.for_each_slot_within(p, reach, |s, d2| {
            if s == slot {
                return;
            }
            // The lower slot first, as a sweep over pairs would have it.
            let (a, b) = if slot < s { (me, &by_slot[s]) } else { (&by_slot[s], me) };
            // Centre distance less both radii never exceeds the body distance:
            // skip the exact test when it cannot matter.
            let bound = d2.sqrt() - a.radius - b.radius;
            if bound > horizon || (bound > 0.0 && bound >= nearest) {
                return;
            }
            let d = b.distance_within_bound(&a.placed(), bound);
            nearest = nearest.min(d);
            if d <= 0.0 {
                touching(by_slot[s].id);
            }
        });
        if nearest <= horizon { nearest } else { f64::INFINITY }
    }

    /// [`Self::nearest_and_touching`] when every robot is a disc of radius `r`.
    /// The body distance then rises with the centre distance, so the nearest
    /// centre gives the separation: a minimum of squared distances, with an
    /// exact test only for the robots that may touch. The cells within one
    /// cell width are read first: they hold every robot it touches and, at
    /// about one robot per cell, nearly always its nearest; the rest of the
    /// reach is read only when they do not.
    fn nearest_and_touching_discs(
        &self,
        slot: usize,
        p: DVec2,
        r: f64,
        horizon: f64,
        reach: f64,
        mut touching: impl FnMut(RobotId),
    ) -> f64 {
        let touch2 = separations::touch_distance2(r);
        // A margin over the touching distance, so rounding cannot put a touching robot outside.
        let near = self.grid.cell_size().max(2.0 * r * (1.0 + 1e-6)).min(reach);
        let mut nearest2 = f64x4::splat(f64::INFINITY);
        self.grid.for_each_lane_run_near(p, near, |from, len, points| {
            // The robot itself is at `own` in the one run that holds it (past the end in the others).
            let own = slot.wrapping_sub(from);
            least_distance2(p, points, len, own, &mut nearest2, touch2, |k, d2| {
                if separations::touches(d2, r) {
                    touching(self.ids_by_rank[self.grid.entries()[from + k] as usize]);
                }
            });
        });
        let found = NearestFound {
            nearest2: nearest2.reduce_min(),
            near,
            whole_box: true,
        };
        self.disc_separation(slot, p, r, horizon, found)
    }

    /// The separation of the disc robot (radius `r`) in `slot` at `p`, from
    /// what was found near it: the whole reach is read only when no robot
    /// lies within `found.near`.
    fn disc_separation(&self, slot: usize, p: DVec2, r: f64, horizon: f64, found: NearestFound) -> f64 {
        let reach = horizon + 2.0 * r;
        let NearestFound {
            mut nearest2,
            near,
            whole_box,
        } = found;
        // A robot outside what was read lies more than `near` away; the
        // margin covers rounding, so the minimum is the whole reach's. The
        // box of the reach is read when the box of `near` was not it.
        let read_all = !whole_box || near < reach;
        if read_all && nearest2 > near * near * (1.0 - 1e-9) {
            let mut farther = f64x4::splat(nearest2);
            self.grid.for_each_lane_run_near(p, reach, |from, len, points| {
                least_distance2(p, points, len, slot.wrapping_sub(from), &mut farther, -1.0, |_, _| {});
            });
            nearest2 = farther.reduce_min();
        }
        let bound = nearest2.sqrt() - r - r;
        if bound <= horizon {
            bound.max(0.0)
        } else {
            f64::INFINITY
        }
    }

    /// Puts robots back where the collision response left them, then re-grids.
    fn move_back(&mut self, moved: &[MovedBack]) {
        for m in moved {
            if let Some(&k) = self.slots.get(m.id.0 as usize)
                && k != NO_ROBOT
            {
                let entry = &mut self.stored[self.by_rank[k as usize] as usize];
                entry.set_pose(m.pose);
                entry.halted |= m.halted;
            }
        }
        self.regrid();
    }
}

/// The least squared centre distance from a disc robot to another that a
/// first look found, and what that look covered.
#[derive(Clone, Copy, Debug)]
struct NearestFound {
    nearest2: f64,
    /// Every robot within `near` was measured.
    near: f64,
    /// The whole box of half-side `near` was read, not only the robots within `near`.
    whole_box: bool,
}

/// The permutation that puts `ids` in ascending order (`ids[order[0]]` is
/// the smallest), in O(robots + places) when `place(id)` gives each id its
/// rank among `places` places (ranks ascend with ids); ids it cannot place
/// (`None`, or two in one place) fall back to a stable sort.
pub(crate) fn ascending_order(ids: &[RobotId], places: usize, place: impl Fn(RobotId) -> Option<usize>) -> Vec<u32> {
    let mut at = vec![NO_ROBOT; places];
    let placed = ids.iter().zip(0..).all(|(&id, k)| match place(id) {
        Some(r) if at[r] == NO_ROBOT => {
            at[r] = k;
            true
        }
        _ => false,
    });
    if placed {
        at.retain(|&k| k != NO_ROBOT);
        return at;
    }
    let mut order: Vec<u32> = (0..ids.len() as u32).collect();
    order.sort_by_key(|&k| ids[k as usize]);
    order
}

/// A robot the collision response put back this step: where it now is, and whether it was halted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MovedBack {
    /// The robot moved back.
    pub id: RobotId,
    /// Its pose after the move back.
    pub pose: Pose,
    /// Whether the collision response halted it.
    pub halted: bool,
}

/// The robots the collision response put back this step (the robot index is then stale for them).
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct RobotsMovedBack(pub Vec<MovedBack>);

/// Rebuilds the robot index from the current poses.
pub fn index_robots(
    mut index: ResMut<RobotIndex>,
    readers: Option<Res<RobotIndexReaders>>,
    robots: Query<(Entity, &RobotId, &Pose, &Body, Has<Halted>)>,
) {
    index.set_eager_slot_entries(readers.is_some_and(|r| r.0));
    // The last step's list is refilled: no allocation after the first step.
    let mut entries = std::mem::take(&mut index.stored);
    entries.clear();
    for (entities, ids, poses, bodies, halted) in robots.contiguous_iter().expect(IN_TABLES) {
        map_rows(
            &mut entries,
            (entities, ids, poses, bodies).into_par_iter(),
            |(entity, id, pose, body)| RobotEntry::new(*entity, *id, *pose, body.0, halted),
        );
    }
    index.rebuild_from(entries);
}

/// Updates the robot index when the collision response moved robots back,
/// so the next step's behaviours see where robots really are. When nothing
/// reads the index before the next step rebuilds it, that re-grid is skipped
/// (in a jam most robots are moved back every step) and the index marked stale.
pub fn reindex_after_collisions(
    moved_back: Res<RobotsMovedBack>,
    readers: Res<RobotIndexReaders>,
    mut index: ResMut<RobotIndex>,
) {
    if moved_back.0.is_empty() {
        return;
    }
    if readers.0 {
        index.move_back(&moved_back.0);
    } else {
        index.mark_stale();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::seq::SliceRandom;
    use rand::{Rng, SeedableRng};

    #[test]
    #[should_panic(expected = "USES_ROBOT_INDEX")]
    fn a_stale_index_refuses_to_be_read() {
        let arena = Aabb::around(DVec2::splat(5.0), 5.0);
        let mut index = RobotIndex::new(&arena, 1, 0.2);
        let pose = Pose::default();
        let entry = RobotEntry::new(
            Entity::from_raw_u32(1).unwrap(),
            RobotId(0),
            pose,
            Footprint::Disc { radius: 0.2 },
            false,
        );
        index.rebuild(std::iter::once(entry));
        index.mark_stale();
        // Ranks do not depend on positions: still answered.
        assert_eq!(index.id_order(&[RobotId(0)]), vec![0]);
        index.for_each_near(DVec2::ZERO, 1.0, |_| {});
    }

    #[test]
    fn rows_come_back_in_id_order_whatever_order_they_arrive_in() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let arena = Aabb::around(DVec2::splat(10.0), 10.0); // [0, 20]^2
        // Ids with gaps, handed to the index in a shuffled order.
        let mut ids: Vec<u32> = (0..60).filter(|i| i % 7 != 3).collect();
        ids.shuffle(&mut rng);
        let mut index = RobotIndex::new(&arena, ids.len(), 0.2);
        let sorted = |rows: &[(RobotId, u32)]| {
            let mut rows = rows.to_vec();
            rows.sort_by_key(|r| r.0);
            rows.into_iter().map(|r| r.1).collect::<Vec<_>>()
        };
        // Rebuilt in a second order, then in that order again (the ranks are then kept).
        for round in 0..3 {
            if round == 1 {
                ids.shuffle(&mut rng);
            }
            index.rebuild(ids.iter().map(|&i| {
                let pose = Pose {
                    position: DVec2::new(rng.random_range(0.0..20.0), rng.random_range(0.0..20.0)),
                    heading: 0.0,
                };
                RobotEntry::new(
                    Entity::from_raw_u32(i + 1).unwrap(),
                    RobotId(i),
                    pose,
                    Footprint::Disc { radius: 0.2 },
                    false,
                )
            }));
            for &i in &ids {
                assert_eq!(index.get(RobotId(i)).map(|e| e.id), Some(RobotId(i)), "round {round}");
                let slot = index.slot_of(RobotId(i)).unwrap();
                assert_eq!(index.by_slot()[slot].id, RobotId(i), "round {round}");
            }
            // All robots, a subset, and rows the index cannot place (an unknown id, a repeat).
            let mut all: Vec<(RobotId, u32)> = ids.iter().map(|&i| (RobotId(i), i * 10)).collect();
            all.shuffle(&mut rng);
            let subset: Vec<(RobotId, u32)> = all.iter().copied().filter(|r| r.0.0 % 3 == 0).collect();
            let mut odd = subset.clone();
            odd.push((RobotId(3), 1)); // not in the index
            odd.push((RobotId(500), 2));
            odd.push(subset[0]); // twice
            for rows in [all, subset, odd] {
                assert_eq!(index.order_by_id(rows.clone()), sorted(&rows), "round {round}");
            }
        }
    }

    fn brute_force(robots: &[RobotEntry], horizon: f64) -> Vec<(f64, Vec<u32>)> {
        robots
            .iter()
            .map(|me| {
                let mut nearest = f64::INFINITY;
                let mut touching = Vec::new();
                for other in robots.iter().filter(|o| o.id != me.id) {
                    let d = me.distance_to(&other.placed());
                    nearest = nearest.min(d);
                    if d <= 0.0 {
                        touching.push(other.id.0);
                    }
                }
                (if nearest <= horizon { nearest } else { f64::INFINITY }, touching)
            })
            .collect()
    }

    #[test]
    fn nearest_and_touching_robots_match_measuring_every_pair() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let arena = Aabb::around(DVec2::splat(6.0), 6.0); // [0, 12]^2
        let equal = |_: &mut rand_chacha::ChaCha8Rng| Footprint::Disc { radius: 0.2 };
        let unequal = |rng: &mut rand_chacha::ChaCha8Rng| Footprint::Disc {
            radius: rng.random_range(0.1..0.4),
        };
        let mixed = |rng: &mut rand_chacha::ChaCha8Rng| {
            if rng.random_bool(0.5) {
                Footprint::Rect {
                    front: rng.random_range(0.1..0.4),
                    back: rng.random_range(0.1..0.3),
                    half_width: rng.random_range(0.1..0.3),
                }
            } else {
                Footprint::Disc { radius: 0.25 }
            }
        };
        // Crowded enough that many robots touch, some outside the arena (edge
        // cells); the last case is sparse, so a robot's nearest often lies beyond the cells next to its own.
        let bodies: [(&dyn Fn(&mut rand_chacha::ChaCha8Rng) -> Footprint, u32); 4] =
            [(&equal, 400), (&unequal, 400), (&mixed, 400), (&equal, 40)];
        for (case, (body, count)) in bodies.iter().enumerate() {
            let robots: Vec<RobotEntry> = (0..*count)
                .map(|i| {
                    let pose = Pose {
                        position: DVec2::new(rng.random_range(-0.5..12.5), rng.random_range(-0.5..12.5)),
                        heading: rng.random_range(-3.0..3.0),
                    };
                    RobotEntry::new(
                        Entity::from_raw_u32(i + 1).unwrap(),
                        RobotId(i),
                        pose,
                        body(&mut rng),
                        false,
                    )
                })
                .collect();
            // Cells sized for the crowd, as a scenario sizes them for its robots.
            let mut index = RobotIndex::new(&arena, 400, 0.4);
            // Stored out of id order, so ranks, slots and ids all differ.
            let mut arrival = robots.clone();
            arrival.shuffle(&mut rng);
            index.rebuild(arrival.into_iter());
            assert_eq!(index.equal_discs.is_some(), case == 0 || case == 3);
            for horizon in [0.05, 0.5, 2.0] {
                let want = brute_force(&robots, horizon);
                let mut touches = 0;
                for (robot, (nearest, touching)) in robots.iter().zip(&want) {
                    let slot = index.slot_of(robot.id).unwrap();
                    let mut found = Vec::new();
                    let got = index.nearest_and_touching(slot, horizon, |id| found.push(id.0));
                    found.sort();
                    // The same up to rounding: the index subtracts the radii in slot order.
                    let close = got == *nearest || (got - nearest).abs() <= 1e-12;
                    assert!(
                        close,
                        "case {case}, horizon {horizon}, robot {}: {got} != {nearest}",
                        robot.id.0
                    );
                    assert_eq!(found, *touching, "case {case}, robot {}", robot.id.0);
                    touches += found.len();
                }
                if *count == 400 {
                    assert!(touches > 20, "case {case}: the crowd touches ({touches})");
                }
            }
        }
    }

    #[test]
    fn one_cell_reach_queries_find_everything_within_reach() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let arena = Aabb::around(DVec2::splat(15.0), 15.0); // [0, 30]^2
        let shapes: Vec<ObstacleShape> = (0..300)
            .map(|_| ObstacleShape::Disc {
                centre: DVec2::new(rng.random_range(0.0..30.0), rng.random_range(0.0..30.0)),
                radius: rng.random_range(0.05..1.5),
            })
            .collect();
        let index = ObstacleIndex::new(&arena, shapes.clone()).with_reach(1.2, 0.2);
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

    #[test]
    fn a_disc_robots_clearance_is_the_obstacles_own_distances() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let arena = Aabb::around(DVec2::splat(15.0), 15.0); // [0, 30]^2
        let mut shapes: Vec<ObstacleShape> = (0..300)
            .map(|_| ObstacleShape::Disc {
                centre: DVec2::new(rng.random_range(0.0..30.0), rng.random_range(0.0..30.0)),
                radius: rng.random_range(0.05..1.5),
            })
            .collect();
        let discs_only = ObstacleIndex::new(&arena, shapes.clone()).with_reach(1.4, 0.4);
        // So many discs that a clearance table would not stay in cache: the reach grid's runs answer.
        let many: Vec<ObstacleShape> = (0..3000)
            .map(|_| ObstacleShape::Disc {
                centre: DVec2::new(rng.random_range(0.0..30.0), rng.random_range(0.0..30.0)),
                radius: rng.random_range(0.01..0.2),
            })
            .collect();
        let dense = ObstacleIndex::new(&arena, many).with_reach(1.4, 0.4);
        let prepared = |index: &ObstacleIndex| match &index.reach_grid.as_ref().unwrap().discs {
            Some(DiscCandidates::Table(_)) => (true, false),
            Some(DiscCandidates::Runs(_)) => (false, true),
            None => (false, false),
        };
        assert_eq!(prepared(&discs_only), (true, false));
        assert_eq!(prepared(&dense), (false, true));
        shapes.push(ObstacleShape::Segment(DVec2::new(3.0, 3.0), DVec2::new(9.0, 4.0)));
        let mixed = ObstacleIndex::new(&arena, shapes).with_reach(1.4, 0.4);
        assert_eq!(prepared(&mixed), (false, false));
        for index in [&discs_only, &dense, &mixed] {
            for _ in 0..2000 {
                // Some points lie outside the clearance table, which covers [-1, 31]^2.
                let p = DVec2::new(rng.random_range(-3.0..33.0), rng.random_range(-3.0..33.0));
                let radius = rng.random_range(0.1..0.4);
                let horizon = rng.random_range(0.0..1.0);
                let reach = radius + horizon;
                let (mut want_touching, mut got_touching) = (Vec::new(), Vec::new());
                let placed = PlacedBody::new(Footprint::Disc { radius }, p, rng.random_range(-3.0..3.0));
                let mut want = f64::INFINITY;
                index.for_each_within(p, reach, |id, shape| {
                    let d = shape.distance_to_placed(&placed);
                    if d <= 0.0 {
                        want_touching.push(id);
                    }
                    want = want.min(d);
                });
                let want = if want <= horizon { want } else { f64::INFINITY };
                let got = index.clearance(&placed, horizon, |id| got_touching.push(id));
                assert_eq!(got.to_bits(), want.to_bits(), "at {p}, radius {radius}");
                want_touching.sort();
                got_touching.sort();
                assert_eq!(got_touching, want_touching, "at {p}, radius {radius}");
            }
        }
    }
}
