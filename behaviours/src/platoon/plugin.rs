use swarmsim_core::prelude::*;

use super::route::pursuit_target;
use super::{Platoon, PlatoonState, Role};
use crate::go_to_goal::{GoToGoal, command_towards};
use crate::point_control::{command_for_point_velocity, control_point};
use swarmsim_assignment::{CostMatrix, solve};

/// Registers `platoon`: assigns slots, drives leaders and followers, and measures the slot error.
pub struct PlatoonPlugin;

impl SimPlugin for PlatoonPlugin {
    fn build(&self, sim: &mut SimBuilder<'_>) {
        sim.world.init_resource::<SlotErrorSums>();
        sim.behaviour::<Platoon>()
            .persist::<PlatoonState>("platoon_state")
            .persist_resource::<SlotErrorSums>("platoon_slot_error_sums")
            .add_systems(Phase::Decide, assign_slots)
            .add_systems(Phase::Act, (drive_leaders, drive_followers).chain())
            .add_systems(Phase::Measure, measure_slot_error.after(CoreSystems::Measure));
    }
}

/// `count` slot offsets in the leader's frame: the square's corners
/// (+-s, +-s) first, then further squares behind for larger platoons.
pub fn slot_offsets(count: usize, spacing: f64) -> Vec<DVec2> {
    (0..count)
        .map(|k| {
            let ring = (k / 4) as f64;
            let corner = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)][k % 4];
            DVec2::new(corner.0 * spacing - ring * 2.0 * spacing, corner.1 * spacing)
        })
        .collect()
}

/// The unicycle command that holds slot `offset` of a leader at `leader`
/// moving with `leader_twist`: the slot's look-ahead point is tracked with
/// its velocity fed forward, v_L h_L + omega_L x (R o + l h_L).
pub fn track_slot(
    pose: &Pose,
    limits: &KinematicLimits,
    leader: &Pose,
    leader_twist: &Twist,
    offset: DVec2,
    gain: f64,
    lookahead: f64,
) -> VelocityCommand {
    let heading = unit(leader.heading);
    let arm = rotate(offset, leader.heading) + heading * lookahead;
    let wanted = leader.position + arm;
    let wanted_velocity = heading * leader_twist.v + arm.perp() * leader_twist.omega;
    let u = wanted_velocity + (wanted - control_point(pose, lookahead)) * gain;
    command_for_point_velocity(pose, u, lookahead, limits)
}

/// The slot's world position (the robot centre's target).
pub fn slot_position(leader: &Pose, offset: DVec2) -> DVec2 {
    leader.position + rotate(offset, leader.heading)
}

/// Gives followers without a slot their leader and an optimally assigned slot.
pub fn assign_slots(
    index: Res<RobotIndex>,
    leaders: Query<(&RobotId, &RobotName, &Platoon)>,
    mut followers: Query<(&RobotId, &Platoon, &Pose, &mut PlatoonState)>,
) {
    if followers
        .iter()
        .all(|(_, p, _, s)| p.role == Role::Leader || s.offset.is_some())
    {
        return;
    }
    let mut leader_ids: Vec<(RobotId, String)> = leaders
        .iter()
        .filter(|(_, _, p)| p.role == Role::Leader)
        .map(|(id, name, _)| (*id, name.0.clone()))
        .collect();
    leader_ids.sort_unstable_by_key(|l| l.0);
    for (leader_id, leader_name) in &leader_ids {
        let Some(leader) = index.get(*leader_id) else { continue };
        let mut group: Vec<_> = followers
            .iter_mut()
            .filter(|(_, p, _, s)| {
                p.role == Role::Follower
                    && s.offset.is_none()
                    && p.leader.as_deref().map_or(leader_ids.len() == 1, |n| n == leader_name)
            })
            .collect();
        if group.is_empty() {
            continue;
        }
        group.sort_unstable_by_key(|g| *g.0);
        let spacing = group[0].1.spacing;
        let slots = slot_offsets(group.len().max(4), spacing);
        let Ok(cost) = CostMatrix::from_fn(group.len(), slots.len(), |i, j| {
            (group[i].2.position - slot_position(&leader.pose, slots[j])).length()
        }) else {
            continue;
        };
        let assignment = solve(&cost);
        for (row, (_, _, _, state)) in group.iter_mut().enumerate() {
            if let Some(col) = assignment.row_to_col[row] {
                state.leader = Some(*leader_id);
                state.offset = Some(slots[col]);
            }
        }
    }
}

/// Leaders follow their route by pure pursuit, or drive to their goal.
pub fn drive_leaders(
    goals: Query<&Goal>,
    mut robots: Query<(
        &Platoon,
        &Pose,
        &KinematicLimits,
        Option<&GoalRef>,
        &mut PlatoonState,
        &mut VelocityCommand,
    )>,
) {
    for (params, pose, limits, goal, mut state, mut command) in &mut robots {
        if params.role != Role::Leader {
            continue;
        }
        *command = match params.waypoints() {
            Some(route) => {
                let (target, segment) =
                    pursuit_target(&route, params.closed, state.segment, pose.position, params.pursuit);
                state.segment = segment;
                let to = target - pose.position;
                let alpha = wrap_angle(math::atan2(to.y, to.x) - pose.heading);
                let v = params.cruise.min(limits.v_max);
                VelocityCommand {
                    v: v * math::cos(alpha).max(0.0),
                    omega: (2.0 * v * math::sin(alpha) / params.pursuit).clamp(-limits.omega_max, limits.omega_max),
                }
            }
            None => match goal.and_then(|g| goals.get(g.0).ok()) {
                Some(goal) => {
                    let to_goal = GoToGoal {
                        k_v: params.cruise,
                        ..GoToGoal::default()
                    };
                    let mut c = command_towards(&to_goal, limits, pose, goal);
                    c.v = c.v.min(params.cruise);
                    c
                }
                None => VelocityCommand::default(),
            },
        };
    }
}

/// Followers track their slots in the leader's frame.
pub fn drive_followers(
    index: Res<RobotIndex>,
    twists: Query<&Twist>,
    mut robots: Query<(&Platoon, &PlatoonState, &Pose, &KinematicLimits, &mut VelocityCommand)>,
) {
    for (params, state, pose, limits, mut command) in &mut robots {
        if params.role != Role::Follower {
            continue;
        }
        let (Some(leader_id), Some(offset)) = (state.leader, state.offset) else {
            *command = VelocityCommand::default();
            continue;
        };
        let Some(leader) = index.get(leader_id) else {
            *command = VelocityCommand::default();
            continue;
        };
        let twist = twists.get(leader.entity).copied().unwrap_or_default();
        *command = track_slot(
            pose,
            limits,
            &leader.pose,
            &twist,
            offset,
            params.gain,
            params.lookahead,
        );
    }
}

/// Running sums for the whole-run RMS slot error (kept in keyframes: a
/// resumed run's `_rms_run` goes on from the same sums).
#[derive(Resource, Clone, Default, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SlotErrorSums {
    /// Sum of squared slot errors over every robot and step so far, m^2.
    pub squares: f64,
    /// Number of slot errors summed into `squares`.
    pub samples: u64,
}

impl SlotErrorSums {
    /// Adds this step's slot errors (sorted by robot id) and publishes
    /// `<prefix>_slot_error_rms`, `_max` and `_rms_run`.
    pub fn record(&mut self, prefix: &str, errors: &[(RobotId, f64)], metrics: &mut SwarmMetrics) {
        if errors.is_empty() {
            return;
        }
        let squares: f64 = errors.iter().map(|r| r.1 * r.1).sum();
        self.squares += squares;
        self.samples += errors.len() as u64;
        metrics.set(
            &format!("{prefix}_slot_error_rms"),
            (squares / errors.len() as f64).sqrt(),
        );
        metrics.set(
            &format!("{prefix}_slot_error_max"),
            errors.iter().map(|r| r.1).fold(0.0, f64::max),
        );
        metrics.set(
            &format!("{prefix}_slot_error_rms_run"),
            (self.squares / self.samples as f64).sqrt(),
        );
    }
}

/// This step's RMS and largest slot error, the run's RMS, and the leaders' turn rate.
pub fn measure_slot_error(
    index: Res<RobotIndex>,
    twists: Query<&Twist>,
    mut sums: ResMut<SlotErrorSums>,
    mut metrics: ResMut<SwarmMetrics>,
    robots: Query<(&RobotId, &PlatoonState, &Pose)>,
) {
    let mut rows: Vec<(RobotId, f64)> = Vec::new();
    let mut turn = 0.0_f64;
    for (id, state, pose) in &robots {
        let (Some(leader_id), Some(offset)) = (state.leader, state.offset) else {
            continue;
        };
        let Some(leader) = index.get(leader_id) else { continue };
        rows.push((*id, (pose.position - slot_position(&leader.pose, offset)).length()));
        turn = turn.max(twists.get(leader.entity).map_or(0.0, |t| t.omega.abs()));
    }
    if rows.is_empty() {
        return;
    }
    rows.sort_unstable_by_key(|r| r.0);
    sums.record("platoon", &rows, &mut metrics);
    metrics.set("platoon_leader_turn_rate", turn);
}
