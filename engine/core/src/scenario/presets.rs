//! Robot model presets (../shared/SPEC.md, "Robot models").

use crate::math;
use glam::DVec2;

use crate::components::{Footprint, RobotModel};
use crate::sensing::SonarPose;

/// A model's defaults before a scenario's overrides.
#[derive(Clone, Debug, PartialEq)]
pub struct Preset {
    /// The model's body.
    pub footprint: Footprint,
    /// Top forward speed, m/s.
    pub v_max: f64,
    /// Top turn rate, rad/s.
    pub omega_max: f64,
    /// The model's sonar ring in ring order, robot frame (empty for `disc`).
    pub sonar: Vec<SonarPose>,
}

/// Default radius of a `disc` robot when the scenario gives none, m.
pub const DEFAULT_DISC_RADIUS: f64 = 0.2;

/// P3-DX sonar ring: (x mm, y mm, heading deg), index 0..15.
const P3DX_SONAR: [(f64, f64, f64); 16] = [
    (69.0, 136.0, 90.0),
    (114.0, 119.0, 50.0),
    (148.0, 78.0, 30.0),
    (166.0, 27.0, 10.0),
    (166.0, -27.0, -10.0),
    (148.0, -78.0, -30.0),
    (114.0, -119.0, -50.0),
    (69.0, -136.0, -90.0),
    (-157.0, -136.0, -90.0),
    (-203.0, -119.0, -130.0),
    (-237.0, -78.0, -150.0),
    (-255.0, -27.0, -170.0),
    (-255.0, 27.0, 170.0),
    (-237.0, 78.0, 150.0),
    (-203.0, 119.0, 130.0),
    (-157.0, 136.0, 90.0),
];

/// Amigo sonar headings, deg. The report gives no mount positions, so each
/// sonar sits where its heading leaves the body outline.
const AMIGO_SONAR_HEADINGS: [f64; 8] = [90.0, 41.0, 15.0, -15.0, -41.0, -90.0, -145.0, 145.0];

const AMIGO_BODY: Footprint = Footprint::Rect {
    front: 0.165,
    back: 0.165,
    half_width: 0.14,
};

/// The body, speed limits and sonar ring of `model`.
pub fn preset(model: RobotModel) -> Preset {
    match model {
        RobotModel::Amigo => Preset {
            footprint: AMIGO_BODY,
            v_max: 1.0,
            omega_max: 300f64.to_radians(),
            sonar: AMIGO_SONAR_HEADINGS
                .iter()
                .map(|&deg| {
                    let heading = deg.to_radians();
                    SonarPose {
                        offset: rect_exit_point(0.165, 0.14, heading),
                        heading,
                    }
                })
                .collect(),
        },
        RobotModel::P3dx => Preset {
            footprint: Footprint::Rect {
                front: 0.210,
                back: 0.301,
                half_width: 0.2125,
            },
            v_max: 1.2,
            omega_max: 300f64.to_radians(),
            sonar: P3DX_SONAR
                .iter()
                .map(|&(x, y, deg)| SonarPose {
                    offset: DVec2::new(x, y) / 1000.0,
                    heading: deg.to_radians(),
                })
                .collect(),
        },
        RobotModel::Disc => Preset {
            footprint: Footprint::Disc {
                radius: DEFAULT_DISC_RADIUS,
            },
            v_max: 1.0,
            omega_max: std::f64::consts::PI,
            sonar: Vec::new(),
        },
    }
}

/// Where a ray from the centre of a centred `2 hx x 2 hy` rectangle at `heading` leaves it.
fn rect_exit_point(hx: f64, hy: f64, heading: f64) -> DVec2 {
    let d = DVec2::new(math::cos(heading), math::sin(heading));
    let tx = if d.x.abs() > 1e-12 {
        hx / d.x.abs()
    } else {
        f64::INFINITY
    };
    let ty = if d.y.abs() > 1e-12 {
        hy / d.y.abs()
    } else {
        f64::INFINITY
    };
    d * tx.min(ty)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_match_the_spec() {
        let p3dx = preset(RobotModel::P3dx);
        assert_eq!(p3dx.sonar.len(), 16);
        assert!((p3dx.sonar[3].heading - 10f64.to_radians()).abs() < 1e-12);
        assert!((p3dx.sonar[8].offset - DVec2::new(-0.157, -0.136)).length() < 1e-12);
        let amigo = preset(RobotModel::Amigo);
        assert_eq!(amigo.sonar.len(), 8);
        // Mounts sit on the outline: the side sonar at y = half width.
        assert!((amigo.sonar[0].offset - DVec2::new(0.0, 0.14)).length() < 1e-9);
        assert!((amigo.omega_max - 5.235987755982989).abs() < 1e-12);
    }
}
