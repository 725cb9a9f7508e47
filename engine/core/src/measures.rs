//! Per-robot measures, updated every step after collisions are resolved.

use bevy_ecs::prelude::*;

use crate::components::{Goal, GoalRef, Pose, PreviousPose, RobotId};
use crate::events::{EventKind, SimEvent, StepEvents};
use crate::goals::GoalRedraw;
use crate::index::ObstacleIndex;
use crate::parallel::{IN_TABLES, fold_row_chunks, for_each_row};
use crate::rng::SimSeed;
use crate::schedule::SimClock;
use glam::DVec2;
use rayon::prelude::*;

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

/// One robot's running measures: path length, goal distance, clearances and collisions.
#[derive(Component, Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RobotMeasures {
    /// True distance travelled, m (sum of step displacements).
    pub path_length: f64,
    /// Straight-line distance from start to goal, m (0 without a goal); for
    /// goals that move on arrival, the sum over every goal of the distance
    /// from where the robot took it.
    pub straight_line: f64,
    /// Current distance from the robot's origin to its goal, m.
    pub distance_to_goal: f64,
    /// The step on which the robot first came within its goal tolerance.
    pub steps_to_goal: Option<u64>,
    /// Smallest body-to-obstacle distance so far, m.
    pub min_clearance: f64,
    /// Smallest body-to-robot distance so far, m.
    pub min_separation: f64,
    /// Contacts begun (with obstacles, robots or the arena wall).
    pub collisions: u32,
    /// Whether the robot has come within its goal tolerance (it stays set once reached).
    pub reached: bool,
}

impl RobotMeasures {
    /// Measures at the start, for a robot `straight_line` m from its goal (0 without one).
    pub fn new(straight_line: f64) -> Self {
        Self {
            path_length: 0.0,
            straight_line,
            distance_to_goal: straight_line,
            steps_to_goal: None,
            min_clearance: f64::INFINITY,
            min_separation: f64::INFINITY,
            collisions: 0,
            reached: false,
        }
    }

    /// Danger index: 1 / smallest clearance (0 when no obstacle was ever seen).
    pub fn danger_index(&self) -> f64 {
        1.0 / self.min_clearance
    }

    /// Path length over straight-line distance (1 is a straight drive).
    pub fn path_ratio(&self) -> f64 {
        if self.straight_line > 0.0 {
            self.path_length / self.straight_line
        } else {
            f64::NAN
        }
    }
}

/// Adds the step's move to a robot's path and its distances to the least seen.
fn measure_move(m: &mut RobotMeasures, pose: &Pose, previous: &PreviousPose, proximity: &Proximity) {
    m.path_length += (pose.position - previous.0.position).length();
    m.min_clearance = m.min_clearance.min(proximity.clearance);
    m.min_separation = m.min_separation.min(proximity.separation);
}

/// Updates path length, goal distance and clearances, reports goals reached,
/// and moves on the goals of robots that arrived at a [`GoalRedraw`] goal.
#[allow(clippy::type_complexity)]
pub fn update_measures(
    clock: Res<SimClock>,
    seed: Res<SimSeed>,
    obstacles: Res<ObstacleIndex>,
    mut events: ResMut<StepEvents>,
    mut goals: Query<(&mut Goal, Option<&mut GoalRedraw>)>,
    mut robots: Query<(
        Entity,
        &RobotId,
        &Pose,
        &PreviousPose,
        &Proximity,
        Option<&GoalRef>,
        &mut RobotMeasures,
    )>,
) {
    let step = clock.step;
    // Robots are measured in parallel, in chunks of rows, and each chunk lists
    // its goals reached in storage order, with the next goal already drawn.
    let mut arrived = Vec::new();
    let goals_seen = &goals.as_readonly();
    // Every robot reads its goal's position; only arrivals ask whether it
    // moves on. A lookup of `&Goal` alone costs about half that of the pair.
    let mut goals_read = goals.as_readonly();
    let mut positions = goals_read.transmute_lens::<&Goal>();
    let goal_positions = &positions.query();
    for (entities, ids, poses, previous, proximities, goal_refs, mut measures) in
        robots.contiguous_iter_mut().expect(IN_TABLES)
    {
        let Some(goal_refs) = goal_refs else {
            let rows = (poses, previous, proximities, &mut *measures);
            for_each_row(rows.into_par_iter(), |(pose, previous, proximity, m)| {
                measure_move(m, pose, previous, proximity);
            });
            continue;
        };
        let rows = (entities, ids, poses, previous, proximities, goal_refs, &mut *measures);
        arrived.extend(fold_row_chunks(
            rows.into_par_iter(),
            Vec::new,
            |out: &mut Vec<Arrival>, (entity, id, pose, previous, proximity, goal_ref, m)| {
                measure_move(m, pose, previous, proximity);
                let Ok(goal) = goal_positions.get(goal_ref.0) else {
                    return;
                };
                m.distance_to_goal = (goal.position - pose.position).length();
                if m.distance_to_goal > goal.tolerance {
                    return;
                }
                let Ok((_, redraw)) = goals_seen.get(goal_ref.0) else {
                    return;
                };
                if m.reached && redraw.is_none() {
                    return;
                }
                if !m.reached {
                    m.reached = true;
                    m.steps_to_goal = Some(step);
                }
                // The draw depends only on the seed, the robot and the draws so far.
                let redraw = redraw.map(|&before| {
                    let mut after = before;
                    let next = after.next(seed.0, id.0, &obstacles);
                    (before.draws, after, next)
                });
                out.push(Arrival {
                    robot: *id,
                    entity: *entity,
                    goal: goal_ref.0,
                    redraw,
                });
            },
        ));
    }
    for arrival in arrived.into_iter().flatten() {
        events.push(SimEvent {
            step,
            robot: arrival.robot,
            kind: EventKind::GoalReached,
        });
        let Some((draws, drawn, drawn_next)) = arrival.redraw else {
            continue;
        };
        let (Ok((mut goal, Some(mut redraw))), Ok((.., pose, _, _, _, mut m))) =
            (goals.get_mut(arrival.goal), robots.get_mut(arrival.entity))
        else {
            continue;
        };
        // A goal two robots share, both arriving this step, draws again for the second.
        let next = if redraw.draws == draws {
            *redraw = drawn;
            drawn_next
        } else {
            redraw.next(seed.0, arrival.robot.0, &obstacles)
        };
        if let Some(next) = next {
            goal.position = next;
            m.distance_to_goal = (next - pose.position).length();
            m.straight_line += m.distance_to_goal;
        }
    }
}

/// A robot that reached its goal this step, and its goal's next position
/// when the goal moves on (drawn in the parallel pass).
struct Arrival {
    robot: RobotId,
    entity: Entity,
    goal: Entity,
    /// The goal's draws before, its redraw state after the draw, and the drawn position.
    redraw: Option<(u32, GoalRedraw, Option<DVec2>)>,
}
