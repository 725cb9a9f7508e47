use super::field::{Field, repulsion};
use super::*;

fn field(er: f64, scale: f64) -> Field {
    Field {
        position: DVec2::ZERO,
        direction: DVec2::X,
        priority: 1.0,
        scale,
        er,
        rho0: 0.2,
        rest_field: 0.05,
        p: 5.0,
        fmax: 100.0,
        reach: 0.0,
    }
    .shaped()
}

#[test]
fn field_is_longer_ahead_than_behind_when_moving() {
    let f = field(0.5, 0.6);
    // Hand values: 0.6 * 0.5 / (1 - 0.5) = 0.6 ahead, 0.3 / 1.5 = 0.2 behind, 0.3 to the side.
    assert!((f.dmax(0.0) - 0.6).abs() < 1e-12);
    assert!((f.dmax(std::f64::consts::PI) - 0.2).abs() < 1e-12);
    assert!((f.dmax(std::f64::consts::FRAC_PI_2) - 0.3).abs() < 1e-12);
    assert!(f.dmax(0.0) > f.dmax(std::f64::consts::PI));
}

#[test]
fn field_shrinks_as_c_grows_and_keeps_a_floor_at_rest() {
    let reach = |c: f64| field(0.8 / c, 0.6).reach();
    assert!(reach(1.1) > reach(1.5) && reach(1.5) > reach(3.0));
    assert_eq!(field(0.0, 0.6).reach(), 0.05);
}

#[test]
fn force_profile_matches_hand_values() {
    // Dmax 1.0, Dmin 0.2, P 5, Fmax 100.
    assert_eq!(repulsion(1.0, 1.0, 0.2, 5.0, 100.0), 0.0);
    assert_eq!(repulsion(1.5, 1.0, 0.2, 5.0, 100.0), 0.0);
    assert!((repulsion(0.6, 1.0, 0.2, 5.0, 100.0) - 2.5).abs() < 1e-12);
    assert!((repulsion(0.2, 1.0, 0.2, 5.0, 100.0) - 5.0).abs() < 1e-12);
    assert!((repulsion(0.1, 1.0, 0.2, 5.0, 100.0) - 52.5).abs() < 1e-12);
    assert!((repulsion(0.0, 1.0, 0.2, 5.0, 100.0) - 100.0).abs() < 1e-12);
    assert!(repulsion(0.05, 1.0, 0.2, 5.0, 100.0) > repulsion(0.15, 1.0, 0.2, 5.0, 100.0));
}

#[test]
fn parameters_are_checked() {
    assert!(F2::default().validate().is_ok());
    assert_eq!(
        F2 {
            c: 1.0,
            ..F2::default()
        }
        .validate()
        .unwrap_err()
        .field
        .as_deref(),
        Some("c")
    );
    assert_eq!(
        F2 {
            rho0: 1.0,
            ..F2::default()
        }
        .validate()
        .unwrap_err()
        .field
        .as_deref(),
        Some("rho0")
    );
    assert_eq!(
        F2 {
            fmax: 1.0,
            ..F2::default()
        }
        .validate()
        .unwrap_err()
        .field
        .as_deref(),
        Some("fmax")
    );
}
