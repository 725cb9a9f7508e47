//! Contacts between robots, obstacles and the arena edge, found after every
//! move, reported as events and answered by the scenario's collision response.

use bevy_ecs::prelude::*;

use crate::components::{Body, Halted, Pose, PreviousPose, RobotId, Twist};
use crate::events::{ContactWith, EventKind, SimEvent, StepEvents};
use crate::geometry::{Aabb, PlacedBody};
use crate::index::{Arena, MovedBack, ObstacleIndex, RobotIndex, RobotsMovedBack};
use crate::measures::{Proximity, RobotMeasures};
use crate::parallel::{filter_map_items, for_each_item, map_stripes, stripe_count};
use crate::schedule::SimClock;
use crate::spatial::counting_sort;

/// What each robot is touching now, sorted; a collision is a contact that was not there last step.
#[derive(Component, Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Contacts {
    /// What the robot touches after this step's move, sorted.
    pub current: Vec<ContactWith>,
    /// What it touched the step before, sorted.
    pub previous: Vec<ContactWith>,
}

/// What a collision does to the robot.
#[derive(serde::Deserialize, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum CollisionResponse {
    /// The robot is put back where it was before the step and halts for good.
    #[default]
    Stop,
    /// The step's move is undone, and the robot may try again next step.
    Block,
    /// Collisions are counted and reported, and the robot moves on through.
    Ignore,
}

/// The scenario's choice of what a collision does.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct CollisionPolicy(pub CollisionResponse);

fn outside_arena(arena: &Arena, body: &PlacedBody) -> bool {
    let inner = &arena.bounds;
    match body.corners() {
        Some(corners) => corners.iter().any(|c| !inner.contains(*c)),
        None => {
            let r = glam::DVec2::splat(body.body.circumradius());
            !Aabb {
                min: inner.min + r,
                max: inner.max - r,
            }
            .contains(body.position)
        }
    }
}

/// How far proximity is measured: clearances and separations beyond this
/// read as infinite ("nothing within the horizon"). A sensing range, not a
/// tolerance: within it every distance is exact.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct ProximityHorizon(pub f64);

/// Robot-to-robot distances of one step, from a single sweep over close pairs.
#[derive(Default)]
pub struct PairScratch {
    /// Separations and touching pairs of the whole sweep, kept from step to step.
    pairs: StripePairs,
    /// `touching[starts[s]..starts[s + 1]]`: the robots slot `s` touches.
    starts: Vec<u32>,
    touching: Vec<RobotId>,
}

impl PairScratch {
    /// Every pair of robots whose bodies may lie within `horizon` is measured
    /// once: sweeping the index cell by cell costs a fraction of one query per robot.
    fn measure(&mut self, index: &RobotIndex, horizon: f64) {
        let robots = index.by_slot();
        let reach = horizon + 2.0 * index.max_radius();
        let rows = index.grid_rows();
        let sweep = |part: &mut StripePairs, rows: std::ops::Range<usize>| {
            part.reset(robots.len());
            index.for_each_pair_within_rows(
                reach,
                rows,
                #[inline(always)]
                |a, b, d2| part.test(robots, horizon, a, b, d2),
            );
        };
        if stripe_count(rows, robots.len()) == 1 {
            sweep(&mut self.pairs, 0..rows);
        } else {
            // Stripes of grid rows, each with separations of its own, merged by
            // minimum: a pair skipped against a stripe's (larger) separations
            // could lower neither robot's, so the result is the serial one.
            let stripes = map_stripes(rows, robots.len(), |rows| {
                let mut part = StripePairs::default();
                sweep(&mut part, rows);
                part
            });
            self.pairs = StripePairs::merge(stripes);
        }
        self.sort_touching(robots.len());
    }

    /// Groups the touching pairs by slot.
    fn sort_touching(&mut self, slots: usize) {
        self.touching.clear();
        self.touching.resize(self.pairs.pair_others.len(), RobotId(0));
        let (touching, others) = (&mut self.touching, &self.pairs.pair_others);
        counting_sort(&self.pairs.pair_slots, slots, &mut self.starts, |i, at| {
            touching[at] = others[i];
        });
    }

    fn touching(&self, slot: usize) -> &[RobotId] {
        &self.touching[self.starts[slot] as usize..self.starts[slot + 1] as usize]
    }
}

/// A sweep's (or one stripe's) share of the robot pairs: the nearest other
/// robot of each robot as far as it has seen, and the touching pairs it found.
#[derive(Default)]
struct StripePairs {
    /// Smallest distance to another robot, by index slot (infinite when none is close).
    separation: Vec<f64>,
    /// Touching pairs as found, both ways round: a slot, and the robot it touches.
    pair_slots: Vec<u32>,
    pair_others: Vec<RobotId>,
}

impl StripePairs {
    /// Empty, for `slots` robots, keeping the buffers.
    fn reset(&mut self, slots: usize) {
        self.separation.clear();
        self.separation.resize(slots, f64::INFINITY);
        self.pair_slots.clear();
        self.pair_others.clear();
    }

    /// Stripes in row order as one sweep: separations by minimum, pairs in order.
    fn merge(stripes: Vec<StripePairs>) -> StripePairs {
        let mut stripes = stripes.into_iter();
        let mut whole = stripes.next().unwrap_or_default();
        for part in stripes {
            for (s, p) in whole.separation.iter_mut().zip(&part.separation) {
                *s = s.min(*p);
            }
            whole.pair_slots.extend(&part.pair_slots);
            whole.pair_others.extend(&part.pair_others);
        }
        whole
    }

    #[inline(always)]
    fn test(&mut self, robots: &[crate::index::RobotEntry], horizon: f64, a: usize, b: usize, d2: f64) {
        let (ra, rb) = (&robots[a], &robots[b]);
        // A pair clearly no nearer than either robot's nearest so far
        // cannot matter: that test needs no square root. (The margin
        // keeps it to pairs the exact test below would skip too.)
        let nearest = self.separation[a].max(self.separation[b]) + ra.radius + rb.radius;
        if d2 > nearest * nearest * (1.0 + 1e-9) {
            return;
        }
        // Centre distance less both radii never exceeds the body distance:
        // skip the exact test when it cannot matter.
        let bound = d2.sqrt() - ra.radius - rb.radius;
        if bound > horizon || (bound > 0.0 && bound >= self.separation[a] && bound >= self.separation[b]) {
            return;
        }
        let d = rb.distance_within_bound(&ra.placed(), bound);
        self.separation[a] = self.separation[a].min(d);
        self.separation[b] = self.separation[b].min(d);
        if d <= 0.0 {
            self.pair_slots.extend([a as u32, b as u32]);
            self.pair_others.extend([rb.id, ra.id]);
        }
    }
}

/// Finds every robot's contacts and its distances to its surroundings within the horizon.
#[allow(clippy::too_many_arguments)]
pub fn detect_contacts(
    arena: Res<Arena>,
    horizon: Res<ProximityHorizon>,
    obstacles: Res<ObstacleIndex>,
    robots_index: Res<RobotIndex>,
    mut pairs: Local<PairScratch>,
    mut robots: Query<(&RobotId, &Pose, &Body, &mut Contacts, &mut Proximity)>,
) {
    let horizon = horizon.0;
    pairs.measure(&robots_index, horizon);
    let pairs = &*pairs;
    for_each_item(robots.iter_mut(), |(id, pose, body, mut contacts, mut proximity)| {
        let body = &body.0;
        let radius = body.circumradius();
        let contacts = &mut *contacts;
        std::mem::swap(&mut contacts.previous, &mut contacts.current);
        contacts.current.clear();
        let mut clearance = f64::INFINITY;
        let placed = PlacedBody::new(*body, pose.position, pose.heading);
        obstacles.for_each_within(pose.position, radius + horizon, |obstacle, shape| {
            let d = shape.distance_to_placed(&placed);
            if d <= 0.0 {
                contacts.current.push(ContactWith::Obstacle(obstacle));
            }
            clearance = clearance.min(d);
        });
        // The index describes the poses this system sees, so every robot has a slot.
        let slot = robots_index.slot_of(*id);
        let separation = slot.map_or(f64::INFINITY, |s| pairs.pairs.separation[s]);
        if let Some(slot) = slot {
            contacts
                .current
                .extend(pairs.touching(slot).iter().map(|&other| ContactWith::Robot(other)));
        }
        if arena.walls && outside_arena(&arena, &placed) {
            contacts.current.push(ContactWith::Arena);
        }
        contacts.current.sort_unstable();
        let within = |d: f64| if d <= horizon { d } else { f64::INFINITY };
        *proximity = Proximity {
            clearance: within(clearance),
            separation: within(separation),
        };
    });
}

/// The contacts in `current` that are not in `previous` (both sorted).
fn newly_touched(current: &[ContactWith], previous: &[ContactWith]) -> Vec<ContactWith> {
    // A robot held against the same things as last step is the common case.
    if current == previous {
        return Vec::new();
    }
    let mut new = Vec::new();
    let mut rest = previous.iter().peekable();
    for with in current {
        while rest.next_if(|p| *p < with).is_some() {}
        if rest.peek() != Some(&with) {
            new.push(*with);
        }
    }
    new
}

/// Counts new contacts as collisions, reports them, and applies the response.
/// Robots are visited in storage order: in a jam most robots touch something,
/// and one pass over all of them beats looking each one up. Each robot's
/// response is its own, so robots respond in parallel; what they report
/// (events, moves back, halts) is then applied in storage order, as on one thread.
pub fn respond_to_collisions(
    mut commands: Commands,
    clock: Res<SimClock>,
    policy: Res<CollisionPolicy>,
    mut events: ResMut<StepEvents>,
    mut moved_back: ResMut<RobotsMovedBack>,
    mut robots: Query<(
        Entity,
        &RobotId,
        &Contacts,
        &PreviousPose,
        &mut Pose,
        &mut Twist,
        &mut RobotMeasures,
    )>,
) {
    moved_back.0.clear();
    let policy = policy.0;
    let responses = filter_map_items(
        robots.iter_mut(),
        |(entity, id, contacts, previous, mut pose, mut twist, mut measures)| {
            if contacts.current.is_empty() {
                return None;
            }
            let new = newly_touched(&contacts.current, &contacts.previous);
            measures.collisions += new.len() as u32;
            let undo = match policy {
                CollisionResponse::Ignore => false,
                CollisionResponse::Block => true,
                CollisionResponse::Stop => !new.is_empty(),
            };
            let moved = undo.then(|| {
                *pose = previous.0;
                *twist = Twist::default();
                MovedBack {
                    id: *id,
                    pose: *pose,
                    halted: policy == CollisionResponse::Stop,
                }
            });
            (!new.is_empty() || moved.is_some()).then_some((entity, *id, new, moved))
        },
    );
    for (entity, id, new, moved) in responses {
        for with in new {
            events.push(SimEvent {
                step: clock.step,
                robot: id,
                kind: EventKind::Collision { with },
            });
        }
        if let Some(moved) = moved {
            if moved.halted {
                commands.entity(entity).insert(Halted);
            }
            moved_back.0.push(moved);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::components::ObstacleId;

    #[test]
    fn new_contacts_are_those_not_touched_last_step() {
        let o = |i| ContactWith::Obstacle(ObstacleId(i));
        let r = |i| ContactWith::Robot(RobotId(i));
        assert_eq!(newly_touched(&[o(1), r(2)], &[o(1), r(2)]), vec![]);
        assert_eq!(newly_touched(&[o(1), o(3), r(2)], &[o(2), o(3)]), vec![o(1), r(2)]);
        assert_eq!(newly_touched(&[o(5)], &[]), vec![o(5)]);
        assert_eq!(newly_touched(&[], &[o(5)]), vec![]);
        let mut current = vec![ContactWith::Arena, r(7), o(2), r(1)];
        current.sort_unstable();
        let mut want = vec![ContactWith::Arena, r(1)];
        want.sort_unstable();
        assert_eq!(newly_touched(&current, &[o(2), r(7)]), want);
    }
}
