//! Contacts between robots, obstacles and the arena edge, found after every
//! move, reported as events and answered by the scenario's collision response.

use bevy_ecs::prelude::*;

use crate::components::{Body, Halted, Pose, PreviousPose, RobotId, Twist};
use crate::events::{ContactWith, EventKind, SimEvent, StepEvents};
use crate::geometry::Aabb;
use crate::index::{Arena, ObstacleIndex, RobotIndex};
use crate::measures::RobotMeasures;
use crate::parallel::for_each_item;
use crate::scenario::CollisionResponse;
use crate::schedule::SimClock;

/// What each robot is touching now, sorted; a collision is a contact that was not there last step.
#[derive(Component, Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Contacts {
    pub current: Vec<ContactWith>,
    pub previous: Vec<ContactWith>,
}

/// Distances from a robot's body to its surroundings after the last move.
#[derive(Component, Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Proximity {
    /// Smallest distance to any obstacle (infinite when there are none).
    pub clearance: f64,
    /// Smallest distance to any other robot (infinite when alone).
    pub separation: f64,
}

impl Default for Proximity {
    fn default() -> Self {
        Self {
            clearance: f64::INFINITY,
            separation: f64::INFINITY,
        }
    }
}

/// Robots touching something after the last move, ascending by id.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct InContact(pub Vec<Entity>);

/// Whether the collision response put any robot back this step (the robot index is then stale).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RobotsMovedBack(pub bool);

/// The scenario's choice of what a collision does.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct CollisionPolicy(pub CollisionResponse);

fn outside_arena(arena: &Arena, body: &crate::components::Footprint, pose: &Pose) -> bool {
    let inner = &arena.bounds;
    match body.corners(pose.position, pose.heading) {
        Some(corners) => corners.iter().any(|c| !inner.contains(*c)),
        None => !Aabb {
            min: inner.min + glam::DVec2::splat(body.circumradius()),
            max: inner.max - glam::DVec2::splat(body.circumradius()),
        }
        .contains(pose.position),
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
    mut in_contact: ResMut<InContact>,
    mut robots: Query<(Entity, &RobotId, &Pose, &Body, &mut Contacts, &mut Proximity)>,
) {
    let max_radius = robots_index.max_radius();
    let horizon = horizon.0;
    let mut items: Vec<_> = robots.iter_mut().collect();
    for_each_item(&mut items, |(_, id, pose, body, contacts, proximity)| {
        let body = &body.0;
        let radius = body.circumradius();
        let contacts = &mut **contacts;
        std::mem::swap(&mut contacts.previous, &mut contacts.current);
        contacts.current.clear();
        let mut clearance = f64::INFINITY;
        obstacles.for_each_within(pose.position, radius + horizon, |obstacle, shape| {
            let d = shape.distance_to_body(body, pose.position, pose.heading);
            if d <= 0.0 {
                contacts.current.push(ContactWith::Obstacle(obstacle));
            }
            clearance = clearance.min(d);
        });
        let mut separation = f64::INFINITY;
        robots_index.for_each_near(pose.position, radius + max_radius + horizon, |other| {
            if other.id == **id {
                return;
            }
            // Centre distance less both radii never exceeds the body distance: skip the exact test when it cannot matter.
            let bound = other.distance_bound(body, pose);
            if bound > horizon || bound >= separation {
                return;
            }
            let d = other.distance_to(body, pose);
            if d <= 0.0 {
                contacts.current.push(ContactWith::Robot(other.id));
            }
            separation = separation.min(d);
        });
        if arena.walls && outside_arena(&arena, body, pose) {
            contacts.current.push(ContactWith::Arena);
        }
        contacts.current.sort_unstable();
        let within = |d: f64| if d <= horizon { d } else { f64::INFINITY };
        **proximity = Proximity {
            clearance: within(clearance),
            separation: within(separation),
        };
    });
    let mut touching: Vec<(RobotId, Entity)> = items
        .iter()
        .filter(|item| !item.4.current.is_empty())
        .map(|item| (*item.1, item.0))
        .collect();
    touching.sort_unstable();
    in_contact.0.clear();
    in_contact.0.extend(touching.into_iter().map(|(_, e)| e));
}

/// Counts new contacts as collisions, reports them, and applies the response.
/// Only robots in contact are visited, in ascending id.
pub fn respond_to_collisions(
    mut commands: Commands,
    clock: Res<SimClock>,
    policy: Res<CollisionPolicy>,
    mut events: ResMut<StepEvents>,
    in_contact: Res<InContact>,
    mut moved_back: ResMut<RobotsMovedBack>,
    mut robots: Query<(
        &RobotId,
        &Contacts,
        &PreviousPose,
        &mut Pose,
        &mut Twist,
        &mut RobotMeasures,
    )>,
) {
    moved_back.0 = false;
    for &entity in &in_contact.0 {
        let Ok((id, contacts, previous, mut pose, mut twist, mut measures)) = robots.get_mut(entity) else {
            continue;
        };
        let mut new_contact = false;
        for with in &contacts.current {
            if contacts.previous.binary_search(with).is_err() {
                new_contact = true;
                measures.collisions += 1;
                events.push(SimEvent {
                    step: clock.step,
                    robot: *id,
                    kind: EventKind::Collision { with: *with },
                });
            }
        }
        let undo = match policy.0 {
            CollisionResponse::Ignore => false,
            CollisionResponse::Block => true,
            CollisionResponse::Stop => new_contact,
        };
        if undo {
            *pose = previous.0;
            *twist = Twist::default();
            moved_back.0 = true;
            if policy.0 == CollisionResponse::Stop {
                commands.entity(entity).insert(Halted);
            }
        }
    }
}
