use super::plugin::command_towards;
use super::*;

fn limits() -> KinematicLimits {
    KinematicLimits {
        v_max: 1.0,
        omega_max: 3.0,
        accel_max: f64::INFINITY,
        alpha_max: f64::INFINITY,
        reverse: false,
    }
}

#[test]
fn drives_straight_at_a_goal_ahead() {
    let pose = Pose {
        position: DVec2::ZERO,
        heading: 0.0,
    };
    let goal = Goal {
        position: DVec2::new(0.5, 0.0),
        tolerance: 0.1,
    };
    let c = command_towards(&GoToGoal::default(), &limits(), &pose, &goal);
    assert!((c.v - 0.5).abs() < 1e-12 && c.omega.abs() < 1e-12);
}

#[test]
fn turns_in_place_when_the_goal_is_behind_and_stops_inside_tolerance() {
    let pose = Pose {
        position: DVec2::ZERO,
        heading: 0.0,
    };
    let behind = Goal {
        position: DVec2::new(-2.0, 0.1),
        tolerance: 0.1,
    };
    let c = command_towards(&GoToGoal::default(), &limits(), &pose, &behind);
    assert_eq!(c.v, 0.0);
    assert!(c.omega > 0.0, "goal is behind and slightly left: turn left");
    let here = Goal {
        position: DVec2::new(0.05, 0.0),
        tolerance: 0.1,
    };
    assert_eq!(
        command_towards(&GoToGoal::default(), &limits(), &pose, &here),
        VelocityCommand::default()
    );
}
