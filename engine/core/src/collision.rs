//! Contacts between robots, obstacles and the arena edge, found after every
//! move, reported as events and answered by the scenario's collision response.

use bevy_ecs::prelude::*;

use crate::components::{Body, Footprint, Halted, Pose, PreviousPose, RobotId, Twist};
use crate::events::{ContactWith, EventKind, SimEvent, StepEvents};
use crate::geometry::{Aabb, PlacedBody};
use crate::index::{Arena, MovedBack, ObstacleIndex, RobotIndex, RobotsMovedBack, Separations};
use crate::measures::{Proximity, RobotMeasures};
use crate::parallel::{IN_TABLES, fold_row_chunks, for_each_row};
use crate::schedule::SimClock;
use rayon::prelude::*;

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

/// Finds every robot's contacts and its distances to its surroundings within the horizon.
pub fn detect_contacts(
    arena: Res<Arena>,
    horizon: Res<ProximityHorizon>,
    obstacles: Res<ObstacleIndex>,
    robots_index: Res<RobotIndex>,
    mut separations: Local<Separations>,
    mut robots: Query<(&RobotId, &Pose, &Body, &mut Contacts, &mut Proximity)>,
) {
    robots_index.separations(horizon.0, &mut separations);
    let surroundings = Surroundings {
        arena: &arena,
        horizon: horizon.0,
        obstacles: &obstacles,
        robots: &robots_index,
        separations: &separations,
    };
    // Each robot measures its own surroundings, so robots run in parallel.
    for (ids, poses, bodies, mut contacts, mut proximities) in robots.contiguous_iter_mut().expect(IN_TABLES) {
        let rows = (ids, poses, bodies, &mut *contacts, &mut *proximities);
        for_each_row(rows.into_par_iter(), |(id, pose, body, contacts, proximity)| {
            *proximity = surroundings.measure(*id, pose, &body.0, contacts);
        });
    }
}

/// What a robot's contacts and distances are measured against.
struct Surroundings<'a> {
    arena: &'a Arena,
    horizon: f64,
    obstacles: &'a ObstacleIndex,
    robots: &'a RobotIndex,
    separations: &'a Separations,
}

impl Surroundings<'_> {
    /// Robot `id`'s contacts after this step's move (the last step's kept as
    /// `previous`) and its distances to its surroundings within the horizon.
    fn measure(&self, id: RobotId, pose: &Pose, body: &Footprint, contacts: &mut Contacts) -> Proximity {
        let horizon = self.horizon;
        std::mem::swap(&mut contacts.previous, &mut contacts.current);
        contacts.current.clear();
        let placed = PlacedBody::new(*body, pose.position, pose.heading);
        let clearance = self.obstacles.clearance(&placed, horizon, |obstacle| {
            contacts.current.push(ContactWith::Obstacle(obstacle));
        });
        // The index describes the poses this system sees, so every robot has a slot.
        let separation = self.robots.slot_of(id).map_or(f64::INFINITY, |slot| {
            self.separations.of(self.robots, slot, |other| {
                contacts.current.push(ContactWith::Robot(other));
            })
        });
        if self.arena.walls && outside_arena(self.arena, &placed) {
            contacts.current.push(ContactWith::Arena);
        }
        if contacts.current.len() > 1 {
            contacts.current.sort_unstable();
        }
        // Both distances read infinite beyond the horizon.
        Proximity { clearance, separation }
    }
}

/// The contacts in `current` that are not in `previous` (both sorted).
fn newly_touched<'a>(
    current: &'a [ContactWith],
    previous: &'a [ContactWith],
) -> impl Iterator<Item = ContactWith> + 'a {
    // A robot held against the same things as last step is the common case.
    let current = if current == previous { &[][..] } else { current };
    let mut rest = previous.iter().peekable();
    current.iter().copied().filter(move |with| {
        while rest.next_if(|p| *p < with).is_some() {}
        rest.peek() != Some(&with)
    })
}

/// Counts new contacts as collisions, reports them, and applies the response.
/// Robots are visited in storage order, a table's rows at a time: in a jam
/// most robots touch something, and one pass over all of them beats looking
/// each one up. Each robot's response is its own, so robots respond in
/// parallel, in chunks of rows; what each chunk reports (events, moves back
/// and halts) is then listed chunk after chunk, in storage order, as on one thread.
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
    let (policy, step) = (policy.0, clock.step);
    for (entities, ids, contacts, previous, mut poses, mut twists, mut measures) in
        robots.contiguous_iter_mut().expect(IN_TABLES)
    {
        let rows = (
            entities,
            ids,
            contacts,
            previous,
            &mut *poses,
            &mut *twists,
            &mut *measures,
        );
        let chunks = fold_row_chunks(
            rows.into_par_iter(),
            Responses::default,
            |out, (entity, id, contacts, previous, pose, twist, measures)| {
                if contacts.current.is_empty() {
                    return;
                }
                let before = out.events.len();
                out.events.extend(
                    newly_touched(&contacts.current, &contacts.previous).map(|with| SimEvent {
                        step,
                        robot: *id,
                        kind: EventKind::Collision { with },
                    }),
                );
                let new = out.events.len() - before;
                measures.collisions += new as u32;
                let undo = match policy {
                    CollisionResponse::Ignore => false,
                    CollisionResponse::Block => true,
                    CollisionResponse::Stop => new > 0,
                };
                if undo {
                    *pose = previous.0;
                    *twist = Twist::default();
                    let halted = policy == CollisionResponse::Stop;
                    out.moved.push((
                        *entity,
                        MovedBack {
                            id: *id,
                            pose: *pose,
                            halted,
                        },
                    ));
                }
            },
        );
        for chunk in chunks {
            events.0.extend(chunk.events);
            for (entity, moved) in chunk.moved {
                if moved.halted {
                    commands.entity(entity).insert(Halted);
                }
                moved_back.0.push(moved);
            }
        }
    }
}

/// What one chunk of robots' collision response reports, in storage order.
#[derive(Default)]
struct Responses {
    /// The chunk's collisions, robot after robot.
    events: Vec<SimEvent>,
    /// The robots moved back, with their entities.
    moved: Vec<(Entity, MovedBack)>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::components::ObstacleId;

    #[test]
    fn new_contacts_are_those_not_touched_last_step() {
        let o = |i| ContactWith::Obstacle(ObstacleId(i));
        let r = |i| ContactWith::Robot(RobotId(i));
        let new =
            |current: &[ContactWith], previous: &[ContactWith]| newly_touched(current, previous).collect::<Vec<_>>();
        assert_eq!(new(&[o(1), r(2)], &[o(1), r(2)]), vec![]);
        assert_eq!(new(&[o(1), o(3), r(2)], &[o(2), o(3)]), vec![o(1), r(2)]);
        assert_eq!(new(&[o(5)], &[]), vec![o(5)]);
        assert_eq!(new(&[], &[o(5)]), vec![]);
        let mut current = vec![ContactWith::Arena, r(7), o(2), r(1)];
        current.sort_unstable();
        let mut want = vec![ContactWith::Arena, r(1)];
        want.sort_unstable();
        assert_eq!(new(&current, &[o(2), r(7)]), want);
    }
}
