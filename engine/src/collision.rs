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
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct Contacts {
    pub current: Vec<ContactWith>,
    pub previous: Vec<ContactWith>,
}

/// Distances from a robot's body to its surroundings after the last move.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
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

/// Finds every robot's contacts and distances to its surroundings.
pub fn detect_contacts(
    arena: Res<Arena>,
    obstacles: Res<ObstacleIndex>,
    robots_index: Res<RobotIndex>,
    mut robots: Query<(&RobotId, &Pose, &Body, &mut Contacts, &mut Proximity)>,
) {
    let max_radius = robots_index.max_radius();
    let mut items: Vec<_> = robots.iter_mut().collect();
    for_each_item(&mut items, |(id, pose, body, contacts, proximity)| {
        let body = &body.0;
        let radius = body.circumradius();
        let contacts = &mut **contacts;
        std::mem::swap(&mut contacts.previous, &mut contacts.current);
        contacts.current.clear();
        obstacles.for_each_near(Aabb::around(pose.position, radius), |obstacle, shape| {
            if shape.distance_to_body(body, pose.position, pose.heading) <= 0.0 {
                contacts.current.push(ContactWith::Obstacle(obstacle));
            }
        });
        robots_index.for_each_near(pose.position, radius + max_radius, |other| {
            if other.id != **id
                && (other.pose.position - pose.position).length() <= radius + other.radius
                && body.distance_to_body(
                    pose.position,
                    pose.heading,
                    &other.body,
                    other.pose.position,
                    other.pose.heading,
                ) <= 0.0
            {
                contacts.current.push(ContactWith::Robot(other.id));
            }
        });
        if arena.walls && outside_arena(&arena, body, pose) {
            contacts.current.push(ContactWith::Arena);
        }
        contacts.current.sort_unstable();

        let clearance = obstacles
            .nearest_to_body(body, pose.position, pose.heading, f64::INFINITY)
            .map_or(f64::INFINITY, |(_, d)| d);
        let me = robots_index.get(**id).copied();
        let separation = me
            .and_then(|me| robots_index.nearest_other(&me, f64::INFINITY))
            .map_or(f64::INFINITY, |(_, d)| d);
        **proximity = Proximity { clearance, separation };
    });
}

/// Counts new contacts as collisions, reports them, and applies the response.
pub fn respond_to_collisions(
    mut commands: Commands,
    clock: Res<SimClock>,
    policy: Res<CollisionPolicy>,
    mut events: ResMut<StepEvents>,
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
    for (entity, id, contacts, previous, mut pose, mut twist, mut measures) in &mut robots {
        if contacts.current.is_empty() {
            continue;
        }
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
        match policy.0 {
            CollisionResponse::Ignore => {}
            CollisionResponse::Block => {
                *pose = previous.0;
                *twist = Twist::default();
            }
            CollisionResponse::Stop => {
                if new_contact {
                    *pose = previous.0;
                    *twist = Twist::default();
                    commands.entity(entity).insert(Halted);
                }
            }
        }
    }
}
