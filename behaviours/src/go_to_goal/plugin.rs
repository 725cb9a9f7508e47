use rayon::prelude::*;
use swarmsim_core::parallel::{IN_TABLES, for_each_row};
use swarmsim_core::prelude::*;

use super::GoToGoal;

/// Registers `go_to_goal` and its steering system.
pub struct GoToGoalPlugin;

impl SimPlugin for GoToGoalPlugin {
    fn build(&self, sim: &mut SimBuilder<'_>) {
        sim.behaviour::<GoToGoal>().add_systems(Phase::Act, steer_to_goal);
    }
}

/// The command that drives a robot at `pose` towards `goal`.
pub fn command_towards(params: &GoToGoal, limits: &KinematicLimits, pose: &Pose, goal: &Goal) -> VelocityCommand {
    command_facing(params, limits, pose, unit(pose.heading), goal)
}

/// [`command_towards`] for a caller that has the heading's unit vector, `facing`, already.
fn command_facing(
    params: &GoToGoal,
    limits: &KinematicLimits,
    pose: &Pose,
    facing: DVec2,
    goal: &Goal,
) -> VelocityCommand {
    let to_goal = goal.position - pose.position;
    let distance = to_goal.length();
    if distance <= goal.tolerance {
        return VelocityCommand::default();
    }
    // The goal's bearing from the heading, from the goal's coordinates in the
    // robot's frame: no wrapping, and the cosine is the along-track share.
    // (Small bearings are the common case, which libm's atan2 branches on well.)
    let (along, across) = (facing.dot(to_goal), facing.perp_dot(to_goal));
    let error = math::atan2(across, along);
    VelocityCommand {
        v: (params.k_v * distance).min(limits.v_max) * (along / distance).max(0.0),
        omega: params.k_omega * error,
    }
}

/// Sets every go-to-goal robot's command.
pub fn steer_to_goal(
    goals: Query<&Goal>,
    mut robots: Query<(
        &GoToGoal,
        &KinematicLimits,
        &Pose,
        &Facing,
        Option<&GoalRef>,
        &mut VelocityCommand,
    )>,
) {
    for (params, limits, poses, facings, goal_refs, mut commands) in robots.contiguous_iter_mut().expect(IN_TABLES) {
        let Some(goal_refs) = goal_refs else {
            commands.fill(VelocityCommand::default());
            continue;
        };
        let rows = (params, limits, poses, facings, goal_refs, &mut *commands);
        for_each_row(rows.into_par_iter(), |(params, limits, pose, facing, goal, command)| {
            *command = match goals.get(goal.0) {
                Ok(goal) => command_facing(params, limits, pose, facing.unit(pose.heading), goal),
                Err(_) => VelocityCommand::default(),
            };
        });
    }
}
