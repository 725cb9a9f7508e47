use rand::Rng;
use swarmsim_core::prelude::*;

use super::{EscapeState, Mode, PotentialField};

/// Registers `potential_field`: watches for local minima and steers by the field.
pub struct PotentialFieldPlugin;

impl SimPlugin for PotentialFieldPlugin {
    fn build(&self, sim: &mut SimBuilder<'_>) {
        sim.behaviour::<PotentialField>()
            .persist::<EscapeState>("potential_field_escape")
            .add_systems(Phase::Decide, watch_for_local_minima)
            .add_systems(Phase::Act, steer_by_potential_field);
    }
}

/// The field's force at `position`: constant attraction plus k_r / r^2 repulsion
/// from every obstacle point within the influence radius.
pub fn field_force(params: &PotentialField, position: DVec2, goal: DVec2, obstacle_points: &[DVec2]) -> DVec2 {
    let attraction = (goal - position).normalize_or_zero() * params.k_a;
    let repulsion: DVec2 = obstacle_points
        .iter()
        .filter_map(|o| {
            let d = position - *o;
            let r = d.length();
            (r > 1e-9 && r < params.influence).then(|| d * (params.k_r / (r * r * r)))
        })
        .sum();
    attraction + repulsion
}

/// Switches between descending and escaping, and reports each switch.
pub fn watch_for_local_minima(
    clock: Res<SimClock>,
    seed: Res<SimSeed>,
    mut events: ResMut<StepEvents>,
    goals: Query<&Goal>,
    mut robots: Query<(&RobotId, &PotentialField, &Pose, Option<&GoalRef>, &mut EscapeState)>,
) {
    for (id, params, pose, goal, mut state) in &mut robots {
        let Some(goal) = goal.and_then(|g| goals.get(g.0).ok()) else {
            continue;
        };
        let distance = (goal.position - pose.position).length();
        if clock.step == 1 {
            state.window_start_distance = distance;
        }
        state.steps += 1;
        let switch_to = match state.mode {
            Mode::Descend if state.steps >= params.stall_window => {
                let stalled =
                    state.window_start_distance - distance < params.stall_progress && distance > 2.0 * goal.tolerance;
                state.steps = 0;
                state.window_start_distance = distance;
                (stalled && params.escape).then_some(Mode::Escape)
            }
            Mode::Escape if state.steps >= params.escape_steps => Some(Mode::Descend),
            _ => None,
        };
        if let Some(next) = switch_to {
            if next == Mode::Escape {
                // Back out sideways: 100 to 160 degrees off the goal direction, to a random side.
                let rng = state
                    .rng
                    .get_or_insert_with(|| seed.stream(u64::from(id.0), "potential_field_escape"));
                let off = rng.random_range(100f64.to_radians()..160f64.to_radians());
                let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                let to_goal = goal.position - pose.position;
                state.escape_heading = wrap_angle(math::atan2(to_goal.y, to_goal.x) + side * off);
            }
            events.push(SimEvent {
                step: clock.step,
                robot: *id,
                kind: EventKind::ModeSwitch {
                    from: state.mode.name().into(),
                    to: next.name().into(),
                },
            });
            state.mode = next;
            state.steps = 0;
            state.window_start_distance = distance;
        }
    }
}

/// Follows the field (or the escape heading) with a heading controller.
pub fn steer_by_potential_field(
    obstacles: Res<ObstacleIndex>,
    others: Res<RobotIndex>,
    goals: Query<&Goal>,
    mut robots: Query<(
        &RobotId,
        &PotentialField,
        &Pose,
        &KinematicLimits,
        &EscapeState,
        Option<&GoalRef>,
        &mut VelocityCommand,
    )>,
) {
    for_each_item(
        robots.iter_mut(),
        |(id, params, pose, limits, state, goal, mut command)| {
            let Some(goal) = goal.and_then(|g| goals.get(g.0).ok()) else {
                *command = VelocityCommand::default();
                return;
            };
            let distance = (goal.position - pose.position).length();
            if distance <= goal.tolerance {
                *command = VelocityCommand::default();
                return;
            }
            let mut points = Vec::new();
            let near = swarmsim_core::geometry::Aabb::around(pose.position, params.influence);
            obstacles.for_each_near(near, |_, shape| {
                points.push(shape.nearest_point(pose.position).unwrap_or(pose.position))
            });
            others.for_each_near(pose.position, params.influence, |other| {
                if other.id != *id {
                    points.push(other.pose.position);
                }
            });
            let force = field_force(params, pose.position, goal.position, &points);
            let (direction, speed_scale) = match state.mode {
                Mode::Descend => (force, (distance / params.slow_radius).min(1.0)),
                // Escape: the random heading, still pushed off obstacles.
                Mode::Escape => (
                    unit(state.escape_heading) * params.k_a
                        + (force - (goal.position - pose.position).normalize_or_zero() * params.k_a),
                    0.6,
                ),
            };
            let error = wrap_angle(math::atan2(direction.y, direction.x) - pose.heading);
            *command = VelocityCommand {
                v: limits.v_max * math::cos(error).max(0.0) * speed_scale,
                omega: params.k_omega * error,
            };
        },
    );
}
