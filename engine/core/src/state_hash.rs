//! The per-step state hash: a fingerprint of every robot's state, written to
//! recordings so a replay can name the first step that differs.

use bevy_ecs::prelude::*;

use crate::components::{Pose, RobotId, Twist, VelocityCommand};
use crate::hashing::StableHasher;
use crate::measures::RobotMeasures;
use crate::parallel::{IN_TABLES, wrapping_sum_rows};
use crate::schedule::SimClock;
use rayon::prelude::*;

/// Hash of the world after the current step.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StateHash(pub u64);

/// One robot's contribution: its id and the exact bits of its state.
pub fn robot_state_hash(id: RobotId, pose: &Pose, twist: &Twist, command: &VelocityCommand, m: &RobotMeasures) -> u64 {
    let mut h = StableHasher::new(u64::from(id.0));
    h.write_f64(pose.position.x)
        .write_f64(pose.position.y)
        .write_f64(pose.heading)
        .write_f64(twist.v)
        .write_f64(twist.omega)
        .write_f64(command.v)
        .write_f64(command.omega)
        .write_f64(m.path_length)
        .write_f64(m.min_clearance)
        .write_u64(u64::from(m.collisions))
        .write_u64(m.steps_to_goal.unwrap_or(u64::MAX));
    h.finish()
}

/// Combines the robots' hashes. Each is keyed by its robot id and the sum is
/// order-free, so the result needs no sort and no thread agreement.
pub fn hash_state(
    clock: Res<SimClock>,
    mut hash: ResMut<StateHash>,
    robots: Query<(&RobotId, &Pose, &Twist, &VelocityCommand, &RobotMeasures)>,
) {
    let sum = robots
        .contiguous_iter()
        .expect(IN_TABLES)
        .map(|rows| {
            wrapping_sum_rows(rows.into_par_iter(), |(id, pose, twist, command, m)| {
                robot_state_hash(*id, pose, twist, command, m)
            })
        })
        .fold(0, u64::wrapping_add);
    hash.0 = StableHasher::new(clock.step)
        .write_u64(sum)
        .write_u64(robots.iter().len() as u64)
        .finish();
}
