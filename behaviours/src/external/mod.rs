//! `external`: robots driven from outside the simulation (a Python policy, a
//! learner, a real controller). The controller writes an [`ExternalCommand`]
//! between steps; every step turns it into the robot's velocity command, so a
//! command holds until it is changed.

use serde::{Deserialize, Serialize};
use swarmsim_core::prelude::*;

use crate::point_control::{DEFAULT_LOOKAHEAD, command_for_point_velocity};

/// How an external robot's commands are read.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExternalMode {
    /// Commands are (v, omega).
    #[default]
    Unicycle,
    /// Commands are the world-frame velocity of the look-ahead point.
    Point,
}

/// Parameters of an externally driven robot.
#[derive(Component, Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct External {
    /// Which form of command the robot expects by default.
    pub mode: ExternalMode,
    /// Look-ahead distance for point-velocity commands, m.
    pub lookahead: f64,
}

impl Default for External {
    fn default() -> Self {
        Self {
            mode: ExternalMode::Unicycle,
            lookahead: DEFAULT_LOOKAHEAD,
        }
    }
}

/// The command last given from outside. It is state (kept in keyframes), so a
/// resumed run goes on with the command the original run held.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum ExternalCommand {
    /// Stand still (the start, until a command arrives).
    #[default]
    Idle,
    /// Forward speed (m/s) and turn rate (rad/s).
    Unicycle {
        /// Forward speed, m/s.
        v: f64,
        /// Turn rate, rad/s.
        omega: f64,
    },
    /// World-frame velocity of the look-ahead point, m/s.
    Point {
        /// x component, m/s.
        ux: f64,
        /// y component, m/s.
        uy: f64,
    },
}

impl Behaviour for External {
    const NAME: &'static str = "external";
    const SUMMARY: &'static str = "commands from outside (Python, a learner): (v, omega) or a point velocity";
    // Observations for external controllers read neighbours from the index.
    const USES_ROBOT_INDEX: bool = true;

    fn validate(&self) -> Result<(), ParamError> {
        ParamError::require_positive(&[("lookahead", self.lookahead)])
    }

    fn spawn(&self, robot: &mut EntityWorldMut<'_>) {
        robot.insert((*self, ExternalCommand::Idle));
    }
}

/// Registers `external` and the system that applies its commands.
pub struct ExternalPlugin;

impl SimPlugin for ExternalPlugin {
    fn build(&self, sim: &mut SimBuilder<'_>) {
        sim.behaviour::<External>()
            .persist::<ExternalCommand>("external_command")
            .add_systems(Phase::Act, apply_external_commands);
    }
}

/// The velocity command an external command asks of a robot at `pose`.
pub fn command_from(
    external: &External,
    command: &ExternalCommand,
    pose: &Pose,
    limits: &KinematicLimits,
) -> VelocityCommand {
    match *command {
        ExternalCommand::Idle => VelocityCommand::default(),
        ExternalCommand::Unicycle { v, omega } => VelocityCommand { v, omega },
        ExternalCommand::Point { ux, uy } => {
            command_for_point_velocity(pose, DVec2::new(ux, uy), external.lookahead, limits)
        }
    }
}

/// Turns every external robot's held command into its velocity command.
pub fn apply_external_commands(
    mut robots: Query<(
        &External,
        &ExternalCommand,
        &Pose,
        &KinematicLimits,
        &mut VelocityCommand,
    )>,
) {
    for_each_item(robots.iter_mut(), |(external, command, pose, limits, mut velocity)| {
        *velocity = command_from(external, command, pose, limits);
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> KinematicLimits {
        KinematicLimits {
            v_max: 1.0,
            omega_max: 2.0,
            accel_max: f64::INFINITY,
            alpha_max: f64::INFINITY,
            reverse: false,
        }
    }

    #[test]
    fn idle_stands_still_and_unicycle_passes_through() {
        let pose = Pose::default();
        let e = External::default();
        assert_eq!(
            command_from(&e, &ExternalCommand::Idle, &pose, &limits()),
            VelocityCommand::default()
        );
        let c = command_from(&e, &ExternalCommand::Unicycle { v: 0.3, omega: -0.2 }, &pose, &limits());
        assert_eq!((c.v, c.omega), (0.3, -0.2));
    }

    #[test]
    fn a_point_velocity_ahead_drives_forward_and_one_to_the_left_turns_left() {
        let pose = Pose::default();
        let e = External::default();
        let ahead = command_from(&e, &ExternalCommand::Point { ux: 0.5, uy: 0.0 }, &pose, &limits());
        assert!((ahead.v - 0.5).abs() < 1e-12 && ahead.omega.abs() < 1e-12);
        let left = command_from(&e, &ExternalCommand::Point { ux: 0.0, uy: 0.05 }, &pose, &limits());
        assert!(left.v.abs() < 1e-12 && (left.omega - 1.0).abs() < 1e-12);
    }
}
