//! Putting a snapshot's robots in id order and hashing them: the frame a
//! recording stores. [`FrameAssembler`] does it step after step and patches
//! the frame before where few robots changed.

use std::mem;

use super::frame::{EventRecord, FrameSnapshot, RobotColumns, StepFrame};
use crate::components::{Pose, RobotId, Twist, VelocityCommand};
use crate::index::ascending_order;
use crate::measures::{Proximity, RobotMeasures};
use crate::state_hash::{robot_state_hash, state_hash_of};

/// A frame is patched when at most one robot in this many changed. Past
/// that, placing every robot again costs less than hashing each changed
/// robot twice (its old state out of the sum, its new one in).
const PATCH_SHARE: usize = 4;

impl FrameSnapshot {
    /// The step's frame: the robots in ascending id, with the state hash
    /// [`crate::state_hash::state_hash`] gives for the world it was taken from.
    pub fn assemble(mut self) -> StepFrame {
        let order = IdOrder::of(&self.ids);
        let (robots, sum) = self.columns_in(&order, self.known_hash.is_none());
        let hash = self.hash(sum);
        self.take_frame(robots, hash)
    }

    /// Every robot placed in id `order`, and with `hash` the sum of their
    /// state hashes (else 0).
    fn columns_in(&self, order: &IdOrder, hash: bool) -> (RobotColumns, u64) {
        let n = self.ids.len();
        let mut r = RobotColumns::zeroed(n);
        // One pass in storage order, each robot's values written to its place
        // in id order: the snapshot was written on another core, and reading
        // it in order lets the prefetcher bring it over, where reading it in
        // id order would miss the cache at nearly every robot.
        let mut sum = 0u64;
        let mut places = Places::of(&mut r);
        let stored = (self.ids.iter().zip(&self.poses).zip(&self.twists).zip(&self.commands))
            .zip(self.measures.iter().zip(&self.proximity).zip(&self.halted));
        for (k, ((((&robot, pose), twist), command), ((m, proximity), &halted))) in stored.enumerate() {
            let at = order.place(k);
            // Never taken (places are below `n`); it lets the writes go unchecked.
            if at >= n {
                continue;
            }
            places.put(at, robot, pose, twist, command, m, proximity, halted);
            if hash {
                // The sum is order-free, so storage order serves.
                sum = sum.wrapping_add(robot_state_hash(robot, pose, twist, command, m));
            }
        }
        if !self.sonar_counts.is_empty() {
            r.sonar_counts = order.gather(&self.sonar_counts, |&c| c);
            // Each robot's readings in storage order, then read out in id order.
            let mut at = 0;
            let spans: Vec<std::ops::Range<usize>> = (self.sonar_counts.iter())
                .map(|&c| {
                    at += c as usize;
                    at - c as usize..at
                })
                .collect();
            r.sonar_ranges.reserve(self.sonar_ranges.len());
            for span in order.gather(&spans, |s| s.clone()) {
                r.sonar_ranges.extend_from_slice(&self.sonar_ranges[span]);
            }
        }
        if !self.goals.is_empty() {
            r.goal_x = order.gather(&self.goals, |g| g.x);
            r.goal_y = order.gather(&self.goals, |g| g.y);
        }
        (r, sum)
    }

    /// The state hash: the world's own when it was known, else the one the
    /// robots' hash `sum` gives.
    fn hash(&self, sum: u64) -> u64 {
        self.known_hash
            .unwrap_or_else(|| state_hash_of(self.step, sum, self.ids.len() as u64))
    }

    /// The frame of `robots`, with the events, layers and metrics taken out
    /// of the snapshot.
    fn take_frame(&mut self, robots: RobotColumns, hash: u64) -> StepFrame {
        StepFrame {
            step: self.step,
            time: self.time,
            hash,
            robots,
            events: mem::take(&mut self.events).iter().map(EventRecord::from).collect(),
            layers: mem::take(&mut self.layers),
            metrics: mem::take(&mut self.metrics),
            xor_base: None,
        }
    }

    /// Robot `k`'s share of the state hash.
    fn robot_hash(&self, k: usize) -> u64 {
        robot_state_hash(
            self.ids[k],
            &self.poses[k],
            &self.twists[k],
            &self.commands[k],
            &self.measures[k],
        )
    }

    /// The storage places of the robots that differ from `other`'s robot in
    /// the same place in any bit that their frame row or state hash holds.
    fn changed_rows(&self, other: &Self, changed: &mut Vec<usize>) {
        let bits = |a: f64, b: f64| a.to_bits() ^ b.to_bits();
        type Row<'a> = (
            ((&'a Pose, &'a Twist), &'a VelocityCommand),
            ((&'a RobotMeasures, &'a Proximity), &'a bool),
        );
        fn rows(s: &FrameSnapshot) -> impl Iterator<Item = Row<'_>> {
            (s.poses.iter().zip(&s.twists).zip(&s.commands)).zip(s.measures.iter().zip(&s.proximity).zip(&s.halted))
        }
        changed.clear();
        for (k, ((((p, t), c), ((m, x), h)), (((q, u), d), ((o, y), g)))) in rows(self).zip(rows(other)).enumerate() {
            // Bits, not values: -0.0 and 0.0 hash apart, and NaN equals itself.
            let reals = bits(p.position.x, q.position.x)
                | bits(p.position.y, q.position.y)
                | bits(p.heading, q.heading)
                | bits(t.v, u.v)
                | bits(t.omega, u.omega)
                | bits(c.v, d.v)
                | bits(c.omega, d.omega)
                | bits(m.path_length, o.path_length)
                | bits(m.distance_to_goal, o.distance_to_goal)
                | bits(m.min_clearance, o.min_clearance)
                | bits(x.clearance, y.clearance);
            let differs = (reals != 0)
                | (m.collisions != o.collisions)
                | (m.reached != o.reached)
                | (m.steps_to_goal != o.steps_to_goal)
                | (h != g);
            if differs {
                changed.push(k);
            }
        }
    }
}

/// Every per-robot column of a frame as a slice of the robot count, so that
/// one check of a place covers them all.
struct Places<'a> {
    id: &'a mut [u32],
    x: &'a mut [f64],
    y: &'a mut [f64],
    heading: &'a mut [f64],
    v: &'a mut [f64],
    omega: &'a mut [f64],
    command_v: &'a mut [f64],
    command_omega: &'a mut [f64],
    path_length: &'a mut [f64],
    distance_to_goal: &'a mut [f64],
    clearance: &'a mut [f64],
    min_clearance: &'a mut [f64],
    collisions: &'a mut [u32],
    reached: &'a mut [bool],
    halted: &'a mut [bool],
}

impl<'a> Places<'a> {
    fn of(r: &'a mut RobotColumns) -> Self {
        let n = r.id.len();
        Self {
            id: &mut r.id[..n],
            x: &mut r.x[..n],
            y: &mut r.y[..n],
            heading: &mut r.heading[..n],
            v: &mut r.v[..n],
            omega: &mut r.omega[..n],
            command_v: &mut r.command_v[..n],
            command_omega: &mut r.command_omega[..n],
            path_length: &mut r.path_length[..n],
            distance_to_goal: &mut r.distance_to_goal[..n],
            clearance: &mut r.clearance[..n],
            min_clearance: &mut r.min_clearance[..n],
            collisions: &mut r.collisions[..n],
            reached: &mut r.reached[..n],
            halted: &mut r.halted[..n],
        }
    }

    /// Writes one robot's values at place `at`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn put(
        &mut self,
        at: usize,
        robot: RobotId,
        pose: &Pose,
        twist: &Twist,
        command: &VelocityCommand,
        m: &RobotMeasures,
        proximity: &Proximity,
        halted: bool,
    ) {
        self.id[at] = robot.0;
        self.x[at] = pose.position.x;
        self.y[at] = pose.position.y;
        self.heading[at] = pose.heading;
        self.v[at] = twist.v;
        self.omega[at] = twist.omega;
        self.command_v[at] = command.v;
        self.command_omega[at] = command.omega;
        self.path_length[at] = m.path_length;
        self.distance_to_goal[at] = m.distance_to_goal;
        self.clearance[at] = proximity.clearance;
        self.min_clearance[at] = m.min_clearance;
        self.collisions[at] = m.collisions;
        self.reached[at] = m.reached;
        self.halted[at] = halted;
    }
}

/// Assembles one recording's frames, step after step, the same frames as
/// [`FrameSnapshot::assemble`]'s. Where few robots changed since the
/// snapshot before (a jammed swarm, or one at rest), it patches the frame
/// before: the changed robots' rows are written again and the hash sum moves
/// by their old and new hashes, instead of every robot being placed in id
/// order and hashed. Snapshots with sonar readings or moving goals are
/// assembled whole.
#[derive(Default)]
pub struct FrameAssembler {
    base: Option<Base>,
    /// Storage places of the robots that changed, kept between steps.
    changed: Vec<usize>,
}

/// The rows of a patched frame that may differ from the frame of step
/// `since`: places in id order, ascending. Every other row is the same in
/// every bit, so a difference from that frame need look at these alone.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChangedRows {
    /// The step of the frame the rows are counted from.
    pub since: u64,
    /// The places that may differ.
    pub rows: Vec<u32>,
}

/// The last snapshot assembled, with what patching the next one needs.
struct Base {
    snapshot: FrameSnapshot,
    order: IdOrder,
    /// Its frame's columns, kept while few robots change.
    columns: Option<RobotColumns>,
    /// The sum of its robots' state hashes.
    sum: u64,
}

impl FrameAssembler {
    /// The frame of `snapshot`; for a patched frame, also the rows that may
    /// differ from the frame before.
    pub fn assemble(&mut self, mut snapshot: FrameSnapshot) -> (StepFrame, Option<ChangedRows>) {
        let n = snapshot.ids.len();
        // Sonar readings and moving goals change most steps, and their
        // columns are not patched.
        if !(snapshot.sonar_counts.is_empty() && snapshot.goals.is_empty()) {
            self.base = None;
            return (snapshot.assemble(), None);
        }
        let Some(mut base) = self.base.take().filter(|b| b.snapshot.ids == snapshot.ids) else {
            let order = IdOrder::of(&snapshot.ids);
            return (self.whole(snapshot, order, true), None);
        };
        snapshot.changed_rows(&base.snapshot, &mut self.changed);
        let few = self.changed.len() * PATCH_SHARE <= n;
        let Some(columns) = base.columns.as_mut().filter(|_| few) else {
            return (self.whole(snapshot, base.order, few), None);
        };
        let mut rows = Vec::with_capacity(self.changed.len());
        let mut places = Places::of(columns);
        for &k in &self.changed {
            let old = base.snapshot.robot_hash(k);
            base.sum = base.sum.wrapping_sub(old).wrapping_add(snapshot.robot_hash(k));
            let at = base.order.place(k);
            rows.push(at as u32);
            let s = &snapshot;
            places.put(
                at,
                s.ids[k],
                &s.poses[k],
                &s.twists[k],
                &s.commands[k],
                &s.measures[k],
                &s.proximity[k],
                s.halted[k],
            );
        }
        rows.sort_unstable();
        let changed = ChangedRows {
            since: base.snapshot.step,
            rows,
        };
        let hash = snapshot.hash(base.sum);
        let frame = snapshot.take_frame(columns.clone(), hash);
        base.snapshot = snapshot;
        self.base = Some(base);
        (frame, Some(changed))
    }

    /// `snapshot` assembled whole in `order`, its columns kept for the next
    /// step when `keep_columns`.
    fn whole(&mut self, mut snapshot: FrameSnapshot, order: IdOrder, keep_columns: bool) -> StepFrame {
        let (robots, sum) = snapshot.columns_in(&order, true);
        let columns = keep_columns.then(|| robots.clone());
        let hash = snapshot.hash(sum);
        let frame = snapshot.take_frame(robots, hash);
        self.base = Some(Base {
            snapshot,
            order,
            columns,
            sum,
        });
        frame
    }
}

/// Where each robot of a snapshot goes in id order.
enum IdOrder {
    /// Storage order is id order already.
    Stored,
    /// `ids[order[r]]` is the `r`-th smallest id, and `rank` is the inverse:
    /// `ids[k]` goes to place `rank[k]`.
    Permuted { order: Vec<u32>, rank: Vec<u32> },
}

impl IdOrder {
    /// The order that lists `ids` (unique) ascending: storage order when
    /// they already are, else each placed at its id in a table as long as the
    /// largest id, which ids dense from 0 keep short; a sort otherwise.
    /// (Robots are spawned in spatial order, so storage is rarely id order.)
    fn of(ids: &[RobotId]) -> Self {
        if ids.is_sorted() {
            return Self::Stored;
        }
        let largest = ids.iter().map(|id| id.0 as usize).max().unwrap_or(0);
        let places = if largest <= 4 * ids.len() { largest + 1 } else { 0 };
        let order = ascending_order(ids, places, |id| Some(id.0 as usize).filter(|&i| i < places));
        let mut rank = vec![0; order.len()];
        for (r, &k) in order.iter().enumerate() {
            rank[k as usize] = r as u32;
        }
        Self::Permuted { order, rank }
    }

    /// The place in id order of the robot stored `k`-th.
    fn place(&self, k: usize) -> usize {
        match self {
            Self::Stored => k,
            Self::Permuted { rank, .. } => rank[k] as usize,
        }
    }

    /// `value` of each of `stored` (one per robot, in storage order), in id order.
    fn gather<S, T>(&self, stored: &[S], value: impl Fn(&S) -> T) -> Vec<T> {
        match self {
            Self::Stored => stored.iter().map(value).collect(),
            Self::Permuted { order, .. } => order.iter().map(|&k| value(&stored[k as usize])).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_id_order_lists_any_ids_ascending() {
        let listed = |ids: &[u32]| {
            let ids: Vec<RobotId> = ids.iter().map(|&i| RobotId(i)).collect();
            IdOrder::of(&ids).gather(&ids, |id| id.0)
        };
        assert_eq!(listed(&[]), Vec::<u32>::new());
        assert_eq!(listed(&[0, 1, 5, 9]), vec![0, 1, 5, 9]);
        // Two tables, each in order (a robot that halted moved table).
        assert_eq!(listed(&[0, 2, 3, 6, 1, 4, 5]), vec![0, 1, 2, 3, 4, 5, 6]);
        // Ids too sparse for a table, and a repeat: sorted instead.
        assert_eq!(listed(&[900, 3, 70_000, 12]), vec![3, 12, 900, 70_000]);
        assert_eq!(listed(&[3, 1, 3, 0]), vec![0, 1, 3, 3]);
    }

    /// A small deterministic generator, so the cases are the same every run.
    struct Draw(u64);

    impl Draw {
        fn next(&mut self) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            self.0 >> 33
        }

        fn below(&mut self, n: u64) -> usize {
            (self.next() % n) as usize
        }

        fn real(&mut self) -> f64 {
            // Now and then the values whose bits differ while they compare
            // equal (or the other way round).
            match self.below(12) {
                0 => 0.0,
                1 => -0.0,
                2 => f64::NAN,
                3 => f64::INFINITY,
                _ => self.next() as f64 / 1e9 - 4.0,
            }
        }
    }

    fn snapshot(step: u64, ids: &[u32], draw: &mut Draw) -> FrameSnapshot {
        let n = ids.len();
        let mut s = FrameSnapshot {
            step,
            time: step as f64 * 0.05,
            ids: ids.iter().map(|&i| RobotId(i)).collect(),
            ..FrameSnapshot::default()
        };
        for _ in 0..n {
            s.poses.push(Pose {
                position: glam::DVec2::new(draw.real(), draw.real()),
                heading: draw.real(),
            });
            s.twists.push(Twist {
                v: draw.real(),
                omega: draw.real(),
            });
            s.commands.push(VelocityCommand {
                v: draw.real(),
                omega: draw.real(),
            });
            s.measures.push(RobotMeasures::new(draw.real()));
            s.proximity.push(Proximity::default());
            s.halted.push(false);
        }
        s
    }

    /// One field of robot `k` given a new value.
    fn change(s: &mut FrameSnapshot, k: usize, draw: &mut Draw) {
        let v = draw.real();
        match draw.below(16) {
            0 => s.poses[k].position.x = v,
            1 => s.poses[k].position.y = v,
            2 => s.poses[k].heading = v,
            3 => s.twists[k].v = v,
            4 => s.twists[k].omega = v,
            5 => s.commands[k].v = v,
            6 => s.commands[k].omega = v,
            7 => s.measures[k].path_length = v,
            8 => s.measures[k].distance_to_goal = v,
            9 => s.measures[k].min_clearance = v,
            10 => s.proximity[k].clearance = v,
            11 => s.measures[k].collisions += 1,
            12 => s.measures[k].reached = !s.measures[k].reached,
            13 => s.measures[k].steps_to_goal = Some(s.step),
            14 => s.halted[k] = !s.halted[k],
            // Outside the frame and the hash: the frame stays as it was.
            _ => s.proximity[k].separation = v,
        }
    }

    fn cbor(frame: &StepFrame) -> Vec<u8> {
        let mut bytes = Vec::new();
        ciborium::into_writer(frame, &mut bytes).unwrap();
        bytes
    }

    #[test]
    fn patched_frames_are_the_whole_assemblys_bit_for_bit() {
        let mut draw = Draw(7);
        // Storage order is not id order, as when robots spawn in spatial order.
        let mut ids: Vec<u32> = (0..40).map(|k| (k * 17) % 40).collect();
        let mut s = snapshot(0, &ids, &mut draw);
        let mut assembler = FrameAssembler::default();
        let mut patched = 0;
        let mut previous: Option<RobotColumns> = None;
        for step in 1..200 {
            s.step = step;
            // Mostly a few robots change; now and then most of them do.
            let changes = if draw.below(5) == 0 { 30 } else { draw.below(4) };
            for _ in 0..changes {
                let k = draw.below(40);
                change(&mut s, k, &mut draw);
            }
            if draw.below(25) == 0 {
                // Two robots trade storage places (a table move): the base no longer fits.
                let (a, b) = (draw.below(40), draw.below(40));
                ids.swap(a, b);
                let fresh = snapshot(step, &ids, &mut draw);
                s = fresh;
            }
            s.events = Vec::new();
            let whole = s.clone().assemble();
            let before = assembler.base.as_ref().and_then(|b| b.columns.as_ref()).is_some();
            let (frame, changed) = assembler.assemble(s.clone());
            patched += usize::from(before && changes < 10);
            assert_eq!(cbor(&frame), cbor(&whole), "step {step}");
            assert_eq!(frame.hash, whole.hash, "step {step}");
            if let Some(changed) = changed {
                // Every row outside the changed ones is the frame before's.
                let last = previous.as_ref().expect("a patched frame has one before it");
                assert_eq!(changed.since, step - 1);
                let differs = crate::capture::difference::Differences::default()
                    .between(&frame.robots, last)
                    .map(|d| d.id.clone());
                for id in differs.expect("the same robots") {
                    let place = frame.robots.id.iter().position(|&i| i == id).unwrap() as u32;
                    assert!(
                        changed.rows.contains(&place),
                        "step {step}: robot {id} changed unlisted"
                    );
                }
                assert!(changed.rows.is_sorted());
            }
            previous = Some(frame.robots.clone());
        }
        assert!(patched > 80, "only {patched} steps were patched");
        // A snapshot whose world already knew its hash keeps that hash.
        s.step += 1;
        s.known_hash = Some(0xabc);
        assert_eq!(assembler.assemble(s.clone()).0.hash, 0xabc);
    }
}
