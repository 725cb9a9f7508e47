//! Driving a unicycle as if it were a point: behaviours that think in point
//! velocities (coverage, convergence, formation, platoon) hand the velocity
//! wanted for a point `lookahead` ahead of the robot's centre, and get the
//! unicycle command that moves that point so (SPEC "Kinematics"):
//! v = cos(th) ux + sin(th) uy, omega = (-sin(th) ux + cos(th) uy) / l.

use swarmsim_core::prelude::*;

/// Robotarium's look-ahead distance, m.
pub const DEFAULT_LOOKAHEAD: f64 = 0.05;

/// The point `lookahead` ahead of the robot's centre.
pub fn control_point(pose: &Pose, lookahead: f64) -> DVec2 {
    pose.position + unit(pose.heading) * lookahead
}

/// The command that gives the look-ahead point velocity `u`, within the robot's limits.
pub fn command_for_point_velocity(pose: &Pose, u: DVec2, lookahead: f64, limits: &KinematicLimits) -> VelocityCommand {
    let (s, c) = math::sin_cos(pose.heading);
    let v = c * u.x + s * u.y;
    let omega = (-s * u.x + c * u.y) / lookahead.max(1e-3);
    let v_min = if limits.reverse { -limits.v_max } else { 0.0 };
    VelocityCommand {
        v: v.clamp(v_min, limits.v_max),
        omega: omega.clamp(-limits.omega_max, limits.omega_max),
    }
}

/// Zeroes the forward speed when it would carry the centre towards any of
/// `close` (unit vectors pointing away from nearby bodies): a unicycle moves
/// along its heading, not along the point velocity asked of it, so turning
/// in place is the safe move next to a neighbour.
pub fn hold_off(command: &mut VelocityCommand, pose: &Pose, close: &[DVec2]) {
    if close.is_empty() || command.v == 0.0 {
        return;
    }
    let motion = unit(pose.heading) * command.v;
    if close.iter().any(|away| motion.dot(*away) < 0.0) {
        command.v = 0.0;
    }
}

/// `v` shortened to at most `max` long.
pub fn cap_length(v: DVec2, max: f64) -> DVec2 {
    let len = v.length();
    if len > max && len > 0.0 { v * (max / len) } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> KinematicLimits {
        KinematicLimits {
            v_max: 1.0,
            omega_max: 10.0,
            accel_max: f64::INFINITY,
            alpha_max: f64::INFINITY,
            reverse: true,
        }
    }

    #[test]
    fn a_velocity_along_the_heading_drives_straight_and_sideways_turns() {
        let pose = Pose {
            position: DVec2::ZERO,
            heading: std::f64::consts::FRAC_PI_2,
        };
        let ahead = command_for_point_velocity(&pose, DVec2::new(0.0, 0.5), 0.05, &limits());
        assert!((ahead.v - 0.5).abs() < 1e-12 && ahead.omega.abs() < 1e-12);
        let left = command_for_point_velocity(&pose, DVec2::new(-0.1, 0.0), 0.05, &limits());
        assert!(left.v.abs() < 1e-12 && (left.omega - 2.0).abs() < 1e-12, "{left:?}");
    }

    #[test]
    fn cap_keeps_direction() {
        let v = cap_length(DVec2::new(3.0, 4.0), 1.0);
        assert!((v.length() - 1.0).abs() < 1e-12 && (v.x / v.y - 0.75).abs() < 1e-12);
        assert_eq!(cap_length(DVec2::new(0.1, 0.0), 1.0), DVec2::new(0.1, 0.0));
    }
}
