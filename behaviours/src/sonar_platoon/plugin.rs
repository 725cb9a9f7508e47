use swarmsim_core::prelude::*;
use swarmsim_core::sensing::{SonarModel, SonarReadings, SonarRing};

use super::{Mode, Role, SonarPlatoon};
use crate::go_to_goal::{GoToGoal, command_towards};
use crate::platoon::{SlotErrorSums, slot_position, track_slot};
use crate::threshold::{AvoidMode, SideReadings, avoid_command};

/// Registers `sonar_platoon`: the master decides, the slaves follow, and the slot error is measured.
pub struct SonarPlatoonPlugin;

impl SimPlugin for SonarPlatoonPlugin {
    fn build(&self, sim: &mut SimBuilder<'_>) {
        sim.world.init_resource::<MasterCommand>();
        sim.world.insert_resource(SonarPlatoonErrors(SlotErrorSums::default()));
        sim.behaviour::<SonarPlatoon>()
            .persist::<AvoidMode>("avoid_mode")
            .persist_resource::<SonarPlatoonErrors>("sonar_platoon_slot_error_sums")
            .add_systems(Phase::Decide, master_decides)
            .add_systems(Phase::Act, slaves_follow)
            .add_systems(Phase::Measure, measure_formation.after(CoreSystems::Measure));
    }
}

/// What the master broadcast this step.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct MasterCommand {
    /// The master that broadcast (`None` when there is none).
    pub master: Option<RobotId>,
    /// The master's (v, omega) this step.
    pub command: VelocityCommand,
}

#[derive(Resource, Clone, Default, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SonarPlatoonErrors(pub SlotErrorSums);

/// The report's mapping: which of slave `slot`'s sonars (0-based) the master reads.
pub fn watched_sonars(slot: u8) -> &'static [usize] {
    match slot {
        1 => &[0, 1, 2, 3],
        2 => &[15],
        3 => &[7, 8],
        4 => &[4, 5, 6, 7],
        _ => &[],
    }
}

/// Slot `slot`'s offset in the master's frame.
pub fn slot_offset(slot: u8, spacing: f64) -> DVec2 {
    match slot {
        1 => DVec2::new(spacing, spacing),
        2 => DVec2::new(-spacing, spacing),
        3 => DVec2::new(-spacing, -spacing),
        _ => DVec2::new(spacing, -spacing),
    }
}

/// The master gathers the watched slave sonars, switches, and sets the platoon's command.
pub fn master_decides(
    clock: Res<SimClock>,
    goals: Query<&Goal>,
    mut events: ResMut<StepEvents>,
    mut broadcast: ResMut<MasterCommand>,
    slaves: Query<(&SonarPlatoon, &Pose, &SonarModel, &SonarRing, &SonarReadings)>,
    mut masters: Query<(
        &RobotId,
        &SonarPlatoon,
        &Pose,
        &KinematicLimits,
        Option<&GoalRef>,
        &mut AvoidMode,
        &mut VelocityCommand,
    )>,
) {
    let Some((id, params, pose, limits, goal, mut mode, mut command)) = masters
        .iter_mut()
        .filter(|m| m.1.role == Role::Master)
        .min_by_key(|m| *m.0)
    else {
        return;
    };
    // The watched readings, with the direction each looks in the master's frame.
    let mut watched = SideReadings::default();
    for (slave, _, model, ring, readings) in &slaves {
        let Some(slot) = slave.slot.filter(|_| slave.role == Role::Slave) else {
            continue;
        };
        watched.max_range = watched.max_range.max(model.max_range);
        for &k in watched_sonars(slot) {
            if let (Some(range), Some(mount)) = (readings.ranges.get(k), ring.mounts.get(k)) {
                watched.readings.push((*range, wrap_angle(mount.heading)));
            }
        }
    }
    // Sorted so the sum order (and so the result) never depends on query order.
    watched
        .readings
        .sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.total_cmp(&b.0)));
    let smallest = watched.smallest();
    let release = params.release.unwrap_or(params.threshold);
    if mode.update(smallest, params.threshold, release) {
        events.push(mode.switch_event(clock.step, *id));
    }
    *command = match (mode.avoiding, goal.and_then(|g| goals.get(g.0).ok())) {
        (true, _) if !watched.readings.is_empty() => avoid_command(params.avoider(), &watched, &params.gains(), limits),
        (_, Some(goal)) => {
            let mut c = command_towards(
                &GoToGoal {
                    k_v: params.k_v,
                    k_omega: params.k_omega,
                },
                limits,
                pose,
                goal,
            );
            c.v = c.v.min(params.cruise);
            c
        }
        _ => VelocityCommand::default(),
    };
    *broadcast = MasterCommand {
        master: Some(*id),
        command: *command,
    };
}

/// Slaves copy the broadcast (copy) or hold their slot in the master's frame (rigid).
pub fn slaves_follow(
    broadcast: Res<MasterCommand>,
    index: Res<RobotIndex>,
    mut slaves: Query<(&SonarPlatoon, &Pose, &KinematicLimits, &mut VelocityCommand)>,
) {
    let Some(master) = broadcast.master.and_then(|id| index.get(id)) else {
        return;
    };
    let fed_forward = Twist {
        v: broadcast.command.v,
        omega: broadcast.command.omega,
    };
    for (params, pose, limits, mut command) in &mut slaves {
        let Some(slot) = params.slot.filter(|_| params.role == Role::Slave) else {
            continue;
        };
        *command = match params.mode {
            Mode::Copy => broadcast.command,
            Mode::Rigid => track_slot(
                pose,
                limits,
                &master.pose,
                &fed_forward,
                slot_offset(slot, params.spacing),
                params.gain,
                params.lookahead,
            ),
        };
    }
}

/// Each slave's distance from its slot: this step's RMS and largest, and the run's RMS.
pub fn measure_formation(
    broadcast: Res<MasterCommand>,
    index: Res<RobotIndex>,
    mut sums: ResMut<SonarPlatoonErrors>,
    mut metrics: ResMut<SwarmMetrics>,
    slaves: Query<(&RobotId, &SonarPlatoon, &Pose)>,
) {
    let Some(master) = broadcast.master.and_then(|id| index.get(id)) else {
        return;
    };
    let mut rows: Vec<(RobotId, f64)> = slaves
        .iter()
        .filter_map(|(id, p, pose)| {
            let slot = p.slot.filter(|_| p.role == Role::Slave)?;
            let target = slot_position(&master.pose, slot_offset(slot, p.spacing));
            Some((*id, (pose.position - target).length()))
        })
        .collect();
    rows.sort_unstable_by_key(|r| r.0);
    sums.0.record("sonar_platoon", &rows, &mut metrics);
}
