//! The F2 field's shape and force profile, as pure functions.

use glam::DVec2;

/// A robot's field at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Field {
    pub position: DVec2,
    pub heading: f64,
    /// k Tp Rr: the field's scale before the speed term.
    pub scale: f64,
    /// Er = |v| / (c v_max), kept below 1.
    pub er: f64,
    pub rho0: f64,
    pub rest_field: f64,
    pub p: f64,
    pub fmax: f64,
}

impl Field {
    /// Dmax for a point at `bearing` radians from the direction of motion.
    pub fn dmax(&self, bearing: f64) -> f64 {
        (self.scale * self.er / (1.0 - self.er * bearing.cos())).max(self.rest_field)
    }

    /// The largest Dmax in any direction (straight ahead).
    pub fn reach(&self) -> f64 {
        self.dmax(0.0)
    }

    /// Bearing of a world point from the robot's heading.
    pub fn bearing_of(&self, point: DVec2) -> f64 {
        let d = point - self.position;
        swarmsim_engine::geometry::wrap_angle(d.y.atan2(d.x) - self.heading)
    }

    /// Repulsion magnitude on an object at body distance `d` and `bearing`.
    pub fn push(&self, d: f64, bearing: f64) -> f64 {
        let dmax = self.dmax(bearing);
        repulsion(d, dmax, self.rho0 * dmax, self.p, self.fmax)
    }
}

/// F2's force profile: 0 at and beyond Dmax, P (Dmax - D) / (Dmax - Dmin) between
/// Dmin and Dmax, and inside Dmin a straight rise from P to Fmax at contact
/// (steep, with slope (Fmax - P) / Dmin, since Fmax >> P).
pub fn repulsion(d: f64, dmax: f64, dmin: f64, p: f64, fmax: f64) -> f64 {
    if d >= dmax {
        0.0
    } else if d >= dmin {
        p * (dmax - d) / (dmax - dmin)
    } else {
        let depth = ((dmin - d.max(0.0)) / dmin).clamp(0.0, 1.0);
        p + (fmax - p) * depth
    }
}
