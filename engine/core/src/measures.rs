//! Per-robot measures, updated every step after collisions are resolved.

use bevy_ecs::prelude::*;

use crate::components::{Goal, GoalRef, Pose, PreviousPose, RobotId};
use crate::events::{EventKind, SimEvent, StepEvents};
use crate::goals::GoalRedraw;
use crate::index::ObstacleIndex;
use crate::parallel::{IN_TABLES, filter_map_rows, for_each_row};
use crate::rng::SimSeed;
use crate::schedule::SimClock;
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
    // Robots are measured in parallel; the goals reached are reported in storage order.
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
        filter_map_rows(
            &mut arrived,
            rows.into_par_iter(),
            |(entity, id, pose, previous, proximity, goal_ref, m)| {
                measure_move(m, pose, previous, proximity);
                let goal = goal_positions.get(goal_ref.0).ok()?;
                m.distance_to_goal = (goal.position - pose.position).length();
                if m.distance_to_goal > goal.tolerance {
                    return None;
                }
                let (_, redraw) = goals_seen.get(goal_ref.0).ok()?;
                if m.reached && redraw.is_none() {
                    return None;
                }
                if !m.reached {
                    m.reached = true;
                    m.steps_to_goal = Some(step);
                }
                Some((*id, *entity, goal_ref.0, redraw.is_some()))
            },
        );
    }
    for (robot, entity, goal, redraws) in arrived {
        events.push(SimEvent {
            step,
            robot,
            kind: EventKind::GoalReached,
        });
        if redraws {
            // Arrivals are few in a step: goals move on here, one by one.
            let (Ok((mut goal, Some(mut redraw))), Ok((.., pose, _, _, _, mut m))) =
                (goals.get_mut(goal), robots.get_mut(entity))
            else {
                continue;
            };
            if let Some(next) = redraw.next(seed.0, robot.0, &obstacles) {
                goal.position = next;
                m.distance_to_goal = (next - pose.position).length();
                m.straight_line += m.distance_to_goal;
            }
        }
    }
}
