//! Unicycle integration with velocity and acceleration limits.

use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::components::{Facing, Halted, KinematicLimits, Pose, PreviousPose, Twist, VelocityCommand};
use crate::geometry::{unit, wrap_angle};
use crate::parallel::{IN_TABLES, for_each_row};
use crate::schedule::SimClock;
use rayon::prelude::*;

/// Moves `current` towards `target` by at most `max_change`.
fn approach(current: f64, target: f64, max_change: f64) -> f64 {
    current + (target - current).clamp(-max_change, max_change)
}

/// The twist a robot actually gets for `command` this step.
#[inline]
pub fn limited_twist(limits: &KinematicLimits, current: Twist, command: VelocityCommand, dt: f64) -> Twist {
    // A behaviour that produced NaN or infinity asks for nothing rather than poisoning the pose.
    let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
    let v_min = if limits.reverse { -limits.v_max } else { 0.0 };
    let v_target = finite(command.v).clamp(v_min, limits.v_max);
    let omega_target = finite(command.omega).clamp(-limits.omega_max, limits.omega_max);
    Twist {
        v: approach(current.v, v_target, limits.accel_max * dt),
        omega: approach(current.omega, omega_target, limits.alpha_max * dt),
    }
}

/// Applies one Euler step of the unicycle model: x += v cos(th) dt,
/// y += v sin(th) dt, th += omega dt.
pub fn integrate_pose(pose: Pose, twist: Twist, dt: f64) -> Pose {
    step_pose(pose, unit(pose.heading), twist, dt)
}

/// [`integrate_pose`] for a caller that has the heading's unit vector, `facing`, already.
fn step_pose(pose: Pose, facing: DVec2, twist: Twist, dt: f64) -> Pose {
    Pose {
        position: pose.position + facing * (twist.v * dt),
        heading: wrap_angle(pose.heading + twist.omega * dt),
    }
}

/// Integrates every robot's command into its pose.
pub fn integrate_unicycles(
    clock: Res<SimClock>,
    mut robots: Query<(
        &KinematicLimits,
        &VelocityCommand,
        &mut Twist,
        &mut Pose,
        &mut PreviousPose,
        &mut Facing,
        Has<Halted>,
    )>,
) {
    let dt = clock.dt;
    for (limits, commands, mut twists, mut poses, mut previous, mut facings, halted) in
        robots.contiguous_iter_mut().expect(IN_TABLES)
    {
        let rows = (
            limits,
            commands,
            &mut *twists,
            &mut *poses,
            &mut *previous,
            &mut *facings,
        );
        for_each_row(
            rows.into_par_iter(),
            |(limits, command, twist, pose, previous, facing)| {
                previous.0 = *pose;
                if halted {
                    *twist = Twist::default();
                    return;
                }
                let next = limited_twist(limits, *twist, *command, dt);
                *twist = next;
                *pose = step_pose(*pose, facing.unit(pose.heading), next, dt);
                // The next step's steering and move face this way.
                facing.follow(pose.heading);
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    fn limits() -> KinematicLimits {
        KinematicLimits {
            v_max: 1.0,
            omega_max: 2.0,
            accel_max: 0.5,
            alpha_max: f64::INFINITY,
            reverse: false,
        }
    }

    #[test]
    fn limits_clamp_speed_turn_rate_and_acceleration() {
        let t = limited_twist(
            &limits(),
            Twist::default(),
            VelocityCommand { v: 5.0, omega: -9.0 },
            0.1,
        );
        assert!((t.v - 0.05).abs() < 1e-15, "acceleration limit: 0.5 m/s^2 x 0.1 s");
        assert_eq!(t.omega, -2.0);
        let t = limited_twist(
            &limits(),
            Twist { v: 1.0, omega: 0.0 },
            VelocityCommand {
                v: -1.0,
                omega: f64::NAN,
            },
            0.1,
        );
        assert!((t.v - 0.95).abs() < 1e-15);
        assert_eq!(t.omega, 0.0);
    }

    #[test]
    fn euler_step_matches_the_unicycle_equations() {
        let p = integrate_pose(
            Pose {
                position: DVec2::new(1.0, 2.0),
                heading: std::f64::consts::FRAC_PI_2,
            },
            Twist { v: 2.0, omega: 1.0 },
            0.5,
        );
        assert!((p.position - DVec2::new(1.0, 3.0)).length() < 1e-12);
        assert!((p.heading - (std::f64::consts::FRAC_PI_2 + 0.5)).abs() < 1e-12);
    }

    #[test]
    fn a_kept_facing_is_used_only_for_its_own_heading() {
        let kept = Facing::new(0.3);
        assert_eq!(kept.unit(0.3), unit(0.3));
        assert_eq!(kept.unit(-1.2), unit(-1.2), "a pose turned elsewhere is faced anew");
        let mut followed = kept;
        followed.follow(-1.2);
        assert_eq!(followed, Facing::new(-1.2));
    }
}
