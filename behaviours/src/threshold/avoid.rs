//! The two avoiders, from sonar readings split into left and right.

use serde::Deserialize;
use swarmsim_core::prelude::*;
use swarmsim_core::scenario::SonarPose;

/// How a robot steers while avoiding.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Avoider {
    /// Turn away from the side with the nearer readings, slowing down.
    TurnAway,
    /// Braitenberg's vehicle: activations (1 - range / (2 threshold)) to wheel
    /// speeds, crossed so a near obstacle speeds the wheel on its own side.
    Braitenberg,
}

/// The avoiders' settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AvoidGains {
    /// The switching threshold, m: speed falls below it, and Braitenberg senses out to twice it.
    pub threshold: f64,
    /// Forward speed while avoiding, at the threshold (less nearer), m/s.
    pub speed: f64,
    /// Turn rate while avoiding (turn_away), rad/s; Braitenberg's turn gain.
    pub turn: f64,
}

/// Readings with the mount's heading, restricted to a field of view.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SideReadings {
    /// (range, mount heading) of every considered sonar.
    pub readings: Vec<(f64, f64)>,
    /// The sonars' maximum range, m: the reading when nothing echoes.
    pub max_range: f64,
}

impl SideReadings {
    /// The smallest considered reading, m (`max_range` when there is none).
    pub fn smallest(&self) -> f64 {
        self.readings.iter().map(|r| r.0).fold(self.max_range, f64::min)
    }

    /// The smallest reading on the left (heading > 0) and on the right.
    pub fn sides(&self) -> (f64, f64) {
        let side = |left: bool| {
            self.readings
                .iter()
                .filter(|r| (r.1 > 0.0) == left)
                .map(|r| r.0)
                .fold(self.max_range, f64::min)
        };
        (side(true), side(false))
    }
}

/// The ring's readings within `field_of_view` (degrees either side of ahead).
pub fn split_sides(ranges: &[f64], mounts: &[SonarPose], max_range: f64, field_of_view: f64) -> SideReadings {
    let limit = field_of_view.to_radians() + 1e-9;
    SideReadings {
        readings: ranges
            .iter()
            .zip(mounts)
            .filter(|(_, m)| wrap_angle(m.heading).abs() <= limit)
            .map(|(r, m)| (*r, wrap_angle(m.heading)))
            .collect(),
        max_range,
    }
}

/// The command while avoiding.
pub fn avoid_command(
    avoider: Avoider,
    sides: &SideReadings,
    gains: &AvoidGains,
    limits: &KinematicLimits,
) -> VelocityCommand {
    let smallest = sides.smallest();
    let slow = (smallest / gains.threshold).clamp(0.0, 1.0);
    let command = match avoider {
        Avoider::TurnAway => {
            let (left, right) = sides.sides();
            // Turn towards the clearer side (left on a tie, so it never dithers).
            let omega = if left >= right { gains.turn } else { -gains.turn };
            VelocityCommand {
                v: gains.speed * slow,
                omega,
            }
        }
        Avoider::Braitenberg => {
            let mut turn = 0.0;
            let mut ahead: f64 = 0.0;
            for &(range, heading) in &sides.readings {
                // Sensitive out to twice the threshold: farther echoes are not its business.
                let activation = (1.0 - range / (2.0 * gains.threshold)).clamp(0.0, 1.0);
                // Left obstacles (sin > 0) speed the left wheel: the robot turns right.
                turn -= activation * math::sin(heading);
                ahead = ahead.max(activation * math::cos(heading).max(0.0));
            }
            VelocityCommand {
                v: gains.speed * (1.0 - ahead).max(0.0) * slow.max(0.2),
                omega: gains.turn * 2.0 * turn,
            }
        }
    };
    VelocityCommand {
        v: command.v.clamp(0.0, limits.v_max),
        omega: command.omega.clamp(-limits.omega_max, limits.omega_max),
    }
}
