//! The per-step state hash: a fingerprint of every robot's state, written to
//! recordings so a replay can name the first step that differs.

use bevy_ecs::prelude::*;

use crate::components::{Pose, RobotId, Twist, VelocityCommand};
use crate::hashing::StableHasher;
use crate::measures::RobotMeasures;
use crate::parallel::{IN_TABLES, wrapping_sum_rows};
use crate::schedule::SimClock;
use rayon::prelude::*;
use std::sync::OnceLock;

/// Hash of the world after the last step, worked out the first time it is
/// read ([`state_hash`]): a run that records nothing never needs it.
#[derive(Resource, Clone, Debug, Default, PartialEq, Eq)]
pub struct StateHash(OnceLock<u64>);

impl StateHash {
    /// Forgets the hash: a step is about to change the state.
    pub fn forget(&mut self) {
        self.0 = OnceLock::new();
    }

    /// The hash, if it has been worked out since the last step.
    pub fn known(&self) -> Option<u64> {
        self.0.get().copied()
    }

    /// Takes `hash` as the current state's (a restored keyframe's own).
    pub fn set_known(&mut self, hash: u64) {
        self.0 = OnceLock::from(hash);
    }
}

/// The hash of `world`'s state after its last step: the one already worked
/// out since that step, else worked out now (on the current rayon pool). It
/// must be read before anything changes the world between steps, which
/// [`crate::sim::Simulation::world_mut`] sees to.
pub fn state_hash(world: &World) -> u64 {
    *world.resource::<StateHash>().0.get_or_init(|| hash_world(world))
}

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
fn hash_world(world: &World) -> u64 {
    let step = world.resource::<SimClock>().step;
    // A world that never held a robot has not registered their components.
    let (sum, robots) = match world.try_query::<(&RobotId, &Pose, &Twist, &VelocityCommand, &RobotMeasures)>() {
        None => (0, 0),
        Some(mut state) => {
            let robots = state.query(world);
            let sum = robots
                .contiguous_iter()
                .expect(IN_TABLES)
                .map(|rows| {
                    wrapping_sum_rows(rows.into_par_iter(), |(id, pose, twist, command, m)| {
                        robot_state_hash(*id, pose, twist, command, m)
                    })
                })
                .fold(0, u64::wrapping_add);
            (sum, robots.iter().len() as u64)
        }
    };
    state_hash_of(step, sum, robots)
}

/// The state hash after step `step` of `robots` robots whose
/// [`robot_state_hash`]es wrap-add to `sum` (what [`state_hash`] works out
/// from the world, for a caller holding copies of the robots).
pub fn state_hash_of(step: u64, sum: u64, robots: u64) -> u64 {
    StableHasher::new(step).write_u64(sum).write_u64(robots).finish()
}
