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
    for word in hashed_words(pose, twist, command, m) {
        h.write_u64(word);
    }
    h.finish()
}

/// The words of a robot's state the hash takes, in order.
fn hashed_words(pose: &Pose, twist: &Twist, command: &VelocityCommand, m: &RobotMeasures) -> [u64; 11] {
    [
        pose.position.x.to_bits(),
        pose.position.y.to_bits(),
        pose.heading.to_bits(),
        twist.v.to_bits(),
        twist.omega.to_bits(),
        command.v.to_bits(),
        command.omega.to_bits(),
        m.path_length.to_bits(),
        m.min_clearance.to_bits(),
        u64::from(m.collisions),
        m.steps_to_goal.unwrap_or(u64::MAX),
    ]
}

/// The wrapping sum of [`robot_state_hash`] over robots given column by
/// column, four at a time: one robot's hash is a single chain of dependent
/// multiplies, and four chains side by side keep the multiplier busy where
/// one would wait out each multiply's latency.
pub fn robot_state_hash_sum(
    ids: &[RobotId],
    poses: &[Pose],
    twists: &[Twist],
    commands: &[VelocityCommand],
    measures: &[RobotMeasures],
) -> u64 {
    const LANES: usize = 4;
    let n = ids
        .len()
        .min(poses.len())
        .min(twists.len())
        .min(commands.len())
        .min(measures.len());
    let whole = n - n % LANES;
    let mut sum = 0u64;
    for k in (0..whole).step_by(LANES) {
        let words: [[u64; 11]; LANES] =
            std::array::from_fn(|l| hashed_words(&poses[k + l], &twists[k + l], &commands[k + l], &measures[k + l]));
        let mut h: [StableHasher; LANES] = std::array::from_fn(|l| StableHasher::new(u64::from(ids[k + l].0)));
        // Field by field across the lanes, so the four chains interleave.
        let fields: [[u64; LANES]; 11] = std::array::from_fn(|w| std::array::from_fn(|l| words[l][w]));
        for field in &fields {
            for (h, &word) in h.iter_mut().zip(field) {
                h.write_u64(word);
            }
        }
        sum = h.iter().fold(sum, |sum, h| sum.wrapping_add(h.finish()));
    }
    (whole..n).fold(sum, |sum, k| {
        sum.wrapping_add(robot_state_hash(
            ids[k],
            &poses[k],
            &twists[k],
            &commands[k],
            &measures[k],
        ))
    })
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_four_lane_sum_is_the_sum_of_each_robots_hash() {
        for n in 0..11u32 {
            let f = |k: u32, c: f64| f64::from(k) * 0.61 + c;
            let ids: Vec<RobotId> = (0..n).map(|k| RobotId(k * 3 + 1)).collect();
            let poses: Vec<Pose> = (0..n)
                .map(|k| Pose {
                    position: glam::DVec2::new(f(k, 1.0), f(k, -2.0)),
                    heading: f(k, 0.3),
                })
                .collect();
            let twists: Vec<Twist> = (0..n)
                .map(|k| Twist {
                    v: f(k, 0.1),
                    omega: f(k, -0.2),
                })
                .collect();
            let commands: Vec<VelocityCommand> = (0..n)
                .map(|k| VelocityCommand {
                    v: f(k, 0.4),
                    omega: f(k, 0.5),
                })
                .collect();
            let measures: Vec<RobotMeasures> = (0..n)
                .map(|k| RobotMeasures {
                    path_length: f(k, 6.0),
                    min_clearance: if k % 2 == 0 { f64::INFINITY } else { f(k, 0.7) },
                    collisions: k,
                    steps_to_goal: (k % 3 == 0).then_some(u64::from(k) * 10),
                    straight_line: 0.0,
                    distance_to_goal: 1.0,
                    min_separation: 0.0,
                    reached: false,
                })
                .collect();
            // The reference: each robot's hash on its own, summed.
            let each = (ids.iter().zip(&poses).zip(&twists).zip(&commands).zip(&measures))
                .map(|((((&id, pose), twist), command), m)| robot_state_hash(id, pose, twist, command, m))
                .fold(0, u64::wrapping_add);
            assert_eq!(
                robot_state_hash_sum(&ids, &poses, &twists, &commands, &measures),
                each,
                "{n} robots"
            );
        }
    }
}
