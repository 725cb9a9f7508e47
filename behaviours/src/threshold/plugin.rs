use swarmsim_core::prelude::*;
use swarmsim_core::sensing::{SonarModel, SonarReadings, SonarRing};

use super::avoid::{avoid_command, split_sides};
use super::{AvoidMode, Threshold};
use crate::go_to_goal::{GoToGoal, command_towards};

/// Registers `threshold`: switches each robot between going to its goal and avoiding.
pub struct ThresholdPlugin;

impl SimPlugin for ThresholdPlugin {
    fn build(&self, sim: &mut SimBuilder<'_>) {
        sim.behaviour::<Threshold>()
            .persist::<AvoidMode>("avoid_mode")
            .add_systems(Phase::Decide, switch_and_steer);
    }
}

/// Switches each robot's mode on its smallest reading and sets its command.
pub fn switch_and_steer(
    clock: Res<SimClock>,
    goals: Query<&Goal>,
    mut events: ResMut<StepEvents>,
    mut robots: Query<(
        &RobotId,
        &Threshold,
        &Pose,
        &KinematicLimits,
        Option<&GoalRef>,
        Option<(&SonarModel, &SonarRing, &SonarReadings)>,
        &mut AvoidMode,
        &mut VelocityCommand,
    )>,
) {
    let mut switches = Vec::new();
    for (id, params, pose, limits, goal, sonar, mut mode, mut command) in &mut robots {
        let sides = sonar.map(|(model, ring, readings)| {
            split_sides(&readings.ranges, &ring.mounts, model.max_range, params.field_of_view)
        });
        let smallest = sides.as_ref().map_or(f64::INFINITY, |s| s.smallest());
        if mode.update(smallest, params.threshold, params.release()) {
            switches.push(mode.switch_event(clock.step, *id));
        }
        *command = match (mode.avoiding, sides, goal.and_then(|g| goals.get(g.0).ok())) {
            (true, Some(sides), _) => avoid_command(params.avoider, &sides, &params.gains(), limits),
            (_, _, Some(goal)) => {
                let gains = GoToGoal {
                    k_v: params.k_v,
                    k_omega: params.k_omega,
                };
                command_towards(&gains, limits, pose, goal)
            }
            _ => VelocityCommand::default(),
        };
    }
    for event in switches {
        events.push(event);
    }
}
