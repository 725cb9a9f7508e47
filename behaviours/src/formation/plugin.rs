use swarmsim_core::prelude::*;
use swarmsim_core::schedule::SimClock;

use super::plan::{BLOCKED_PENALTY, FormationPlan, shapes_of};
use super::{Formation, FormationTarget};
use crate::point_control::{cap_length, command_for_point_velocity, control_point, hold_off};
use swarmsim_assignment::{Assignment, CostMatrix, resolve, solve};

/// Registers `formation` and adds its assignment, planning and steering systems.
pub struct FormationPlugin;

impl SimPlugin for FormationPlugin {
    fn build(&self, sim: &mut SimBuilder<'_>) {
        sim.world.init_resource::<FormationPlan>();
        sim.behaviour::<Formation>()
            .persist::<FormationTarget>("formation_target")
            .persist_resource::<FormationPlan>("formation_plan")
            .add_systems(Phase::Decide, assign_formation)
            .add_systems(Phase::Act, (drive_formation, draw_formation).chain());
    }
}

/// Progress a robot must make to count as not blocked, m.
const PROGRESS: f64 = 0.01;

type Member<'a> = (RobotId, DVec2, Mut<'a, FormationTarget>);

/// Assigns targets when the shape or the set of robots changes, reassigns
/// blocked robots, and reports the shape's progress.
pub fn assign_formation(
    mut plan: ResMut<FormationPlan>,
    clock: Res<SimClock>,
    mut events: ResMut<StepEvents>,
    mut metrics: ResMut<SwarmMetrics>,
    mut robots: Query<(&RobotId, &Formation, &Pose, Has<Halted>, &mut FormationTarget)>,
) {
    let Some(params) = robots.iter().min_by_key(|r| *r.0).map(|r| r.1.clone()) else {
        return;
    };
    if plan.shapes.is_empty() {
        plan.shapes = shapes_of(&params, robots.iter().count());
        plan.shape_time = params.shape_time;
    }
    let mut members: Vec<Member> = robots
        .iter_mut()
        .filter(|r| !r.3)
        .map(|(id, _, pose, _, target)| (*id, pose.position, target))
        .collect();
    members.sort_unstable_by_key(|m| m.0);
    let ids: Vec<RobotId> = members.iter().map(|m| m.0).collect();
    let step = clock.step;
    let shape = plan.shape_at(step.saturating_sub(1) as f64 * clock.dt);
    let Some(first) = ids.first().copied() else {
        return;
    };
    let note = |events: &mut StepEvents, text: String| {
        events.push(SimEvent {
            step,
            robot: first,
            kind: EventKind::Note(text),
        })
    };

    if plan.current != Some(shape) || plan.members != ids {
        let restored = plan.current.is_none() && members.iter().all(|m| m.2.shape == Some(shape as u32));
        let targets = plan.shapes[shape].1.clone();
        let cost = CostMatrix::from_fn(ids.len(), targets.len(), |i, j| (members[i].1 - targets[j]).length());
        let Ok(cost) = cost else { return };
        if restored {
            // Resumed from a keyframe: keep the recorded targets; duals are rebuilt on the next re-solve.
            plan.assignment = None;
        } else {
            let assignment = solve(&cost);
            let name = plan.shapes[shape].0.clone();
            note(
                &mut events,
                format!(
                    "formation: shape '{name}' ({} of {}): {} robots to {} targets, total {:.2} m",
                    shape + 1,
                    plan.shapes.len(),
                    ids.len(),
                    targets.len(),
                    assignment.total_cost
                ),
            );
            apply(&mut members, &assignment, &targets, shape, step);
            plan.assignment = Some(assignment);
        }
        plan.cost = Some(cost);
        plan.current = Some(shape);
        plan.members = ids;
        plan.assigned_step = step;
        plan.formed = false;
        plan.blocked.clear();
    } else {
        reassign_blocked(&mut plan, &mut members, &params, step, clock.dt, &mut events);
    }

    let errors: Vec<f64> = members
        .iter()
        .filter_map(|m| m.2.point.map(|t| (m.1 - t).length()))
        .collect();
    let worst = errors.iter().copied().fold(0.0, f64::max);
    if !plan.formed && !errors.is_empty() && worst <= params.tolerance {
        plan.formed = true;
        let seconds = (step - plan.assigned_step) as f64 * clock.dt;
        let name = plan.shapes[shape].0.clone();
        note(
            &mut events,
            format!("formation: shape '{name}' formed in {seconds:.2} s"),
        );
        metrics.set("formation_formed_after", seconds);
    }
    metrics.set("formation_shape", shape as f64);
    metrics.set("formation_max_error", worst);
    metrics.set(
        "formation_mean_error",
        errors.iter().sum::<f64>() / errors.len().max(1) as f64,
    );
    metrics.set(
        "formation_total_cost",
        plan.assignment.as_ref().map_or(f64::NAN, |a| a.total_cost),
    );
    metrics.set("formation_reassignments", f64::from(plan.reassignments));
}

/// Gives each member its assigned target and restarts its progress watch.
fn apply(members: &mut [Member], assignment: &Assignment, targets: &[DVec2], shape: usize, step: u64) {
    for (row, member) in members.iter_mut().enumerate() {
        let slot = assignment.row_to_col.get(row).copied().flatten();
        let point = slot.map(|c| targets[c]);
        let target = &mut member.2;
        target.shape = Some(shape as u32);
        target.slot = slot.map(|c| c as u32);
        target.point = point;
        target.best_distance = point.map_or(0.0, |t| (member.1 - t).length());
        target.since_step = step;
    }
}

/// Robots that made no progress for `block_after` seconds get their row
/// re-costed from where they are, with a penalty on the target they could not
/// reach, and the assignment is re-solved from the previous duals.
fn reassign_blocked(
    plan: &mut FormationPlan,
    members: &mut [Member],
    params: &Formation,
    step: u64,
    dt: f64,
    events: &mut StepEvents,
) {
    let mut blocked = Vec::new();
    for (row, member) in members.iter_mut().enumerate() {
        let Some(point) = member.2.point else { continue };
        let distance = (member.1 - point).length();
        if distance <= params.tolerance || distance < member.2.best_distance - PROGRESS {
            member.2.best_distance = distance;
            member.2.since_step = step;
        } else if (step - member.2.since_step) as f64 * dt > params.block_after {
            blocked.push(row);
        }
    }
    if blocked.is_empty() {
        return;
    }
    let Some(shape) = plan.current else { return };
    let targets = plan.shapes[shape].1.clone();
    for &row in &blocked {
        if let Some(slot) = members[row].2.slot {
            plan.blocked.push((row, slot as usize));
        }
    }
    let Some(cost) = plan.cost.as_mut() else { return };
    for &row in &blocked {
        let costs: Vec<f64> = targets
            .iter()
            .enumerate()
            .map(|(j, t)| {
                let penalties = plan.blocked.iter().filter(|b| **b == (row, j)).count();
                (members[row].1 - *t).length() + BLOCKED_PENALTY * penalties as f64
            })
            .collect();
        if cost.set_row(row, &costs).is_err() {
            return;
        }
    }
    let assignment = match &plan.assignment {
        Some(previous) => resolve(cost, previous, &blocked, &[]),
        None => solve(cost),
    };
    for &row in &blocked {
        events.push(SimEvent {
            step,
            robot: members[row].0,
            kind: EventKind::ModeSwitch {
                from: format!("target {}", members[row].2.slot.map_or(-1, i64::from)),
                to: format!(
                    "target {} (blocked, reassigned)",
                    assignment.row_to_col[row].map_or(-1, |c| c as i64)
                ),
            },
        });
    }
    apply(members, &assignment, &targets, shape, step);
    plan.assignment = Some(assignment);
    plan.reassignments += 1;
}

/// Neighbours closer than this many body radii push a robot aside.
const PERSONAL_SPACE: f64 = 4.0;

/// Drives each robot's look-ahead point to its target. Robots still far from
/// their targets have right of way: nearer robots (and robots already in
/// place) are pushed aside by them and slide round them, so a robot can pass
/// through a stroke of robots that arrived first.
pub fn drive_formation(
    index: Res<RobotIndex>,
    mut robots: Query<(
        &RobotId,
        &Formation,
        &FormationTarget,
        &Pose,
        &Body,
        &KinematicLimits,
        &mut VelocityCommand,
    )>,
) {
    let remaining: Vec<(RobotId, f64)> = {
        let mut rows: Vec<_> = robots
            .iter()
            .map(|(id, _, target, pose, ..)| (*id, target.point.map_or(0.0, |t| (t - pose.position).length())))
            .collect();
        rows.sort_unstable_by_key(|r| r.0);
        rows
    };
    let remaining_of = |id: RobotId| {
        remaining
            .binary_search_by_key(&id, |r| r.0)
            .map_or(0.0, |k| remaining[k].1)
    };
    for_each_item(
        robots.iter_mut(),
        |(id, params, target, pose, body, limits, mut command)| {
            let Some(t) = target.point else {
                *command = VelocityCommand::default();
                return;
            };
            let mine = (t - pose.position).length();
            let mut u = if mine > params.tolerance {
                let q = control_point(pose, params.lookahead);
                (t - q) * params.gain
            } else {
                DVec2::ZERO
            };
            let radius = body.0.circumradius();
            let space = PERSONAL_SPACE * radius;
            let mut close = Vec::new();
            index.for_each_near(pose.position, space + index.max_radius(), |other| {
                if other.id == *id {
                    return;
                }
                let away = pose.position - other.pose.position;
                let d = away.length();
                if d - radius - other.radius < radius {
                    close.push(away / d.max(1e-9));
                }
                let reach = space.max(other.radius * PERSONAL_SPACE);
                if d <= 0.0 || d >= reach {
                    return;
                }
                // Give way to robots with further to go; barely mind the others.
                let weight = if remaining_of(other.id) > mine { 2.0 } else { 0.25 };
                let push = away / d * ((reach - d) / reach) * limits.v_max * weight;
                // A sideways share slides the two past each other instead of deadlocking.
                u += push + push.perp() * 0.5;
            });
            // Never drive into a body that is already close: pushing only jams both.
            for away in &close {
                let inward = -u.dot(*away);
                if inward > 0.0 {
                    u += *away * inward;
                }
            }
            let u = cap_length(u, limits.v_max);
            let mut next = if u.length() < 1e-3 {
                VelocityCommand::default()
            } else {
                command_for_point_velocity(pose, u, params.lookahead, limits)
            };
            hold_off(&mut next, pose, &close);
            *command = next;
        },
    );
}

/// Targets and assignment lines.
pub fn draw_formation(
    wanted: Res<LayersWanted>,
    plan: Res<FormationPlan>,
    mut layers: ResMut<VisualLayers>,
    robots: Query<(&RobotId, &FormationTarget, &Pose)>,
) {
    if !wanted.0 {
        return;
    }
    for t in plan.targets() {
        layers.point("formation/targets", *t, 0.06, [150, 150, 150, 255]);
    }
    let mut rows: Vec<_> = robots.iter().collect();
    rows.sort_unstable_by_key(|r| *r.0);
    for (_, target, pose) in rows {
        if let Some(t) = target.point {
            layers.strip(
                "formation/assignment",
                vec![pose.position, t],
                false,
                [240, 170, 40, 200],
            );
        }
    }
}
