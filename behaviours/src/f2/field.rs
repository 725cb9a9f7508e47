//! The F2 field's shape and force profile, as pure functions.

use glam::DVec2;
use swarmsim_core::math;

/// A robot's field at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Field {
    /// The robot's centre, the field's focus, m.
    pub position: DVec2,
    /// Unit vector of the heading.
    pub direction: DVec2,
    /// k Tp Rr: the field's scale before the speed term.
    pub scale: f64,
    /// The robot's task priority Tp.
    pub priority: f64,
    /// Er = |v| / (c v_max), kept below 1.
    pub er: f64,
    /// Dmin / Dmax, in (0, 1).
    pub rho0: f64,
    /// Reach of the field at rest, m: the least Dmax in any direction.
    pub rest_field: f64,
    /// Repulsion at Dmin.
    pub p: f64,
    /// Repulsion at contact, >> P.
    pub fmax: f64,
    /// The largest Dmax (straight ahead), worked out once by [`Self::shaped`]:
    /// every neighbour's push asks for it, and it costs a division.
    pub reach: f64,
}

impl Field {
    /// The field with its reach worked out; build every field through this.
    pub fn shaped(self) -> Self {
        Self {
            reach: self.dmax_cos(1.0),
            ..self
        }
    }

    /// Dmax for a point at `bearing` radians from the direction of motion.
    pub fn dmax(&self, bearing: f64) -> f64 {
        self.dmax_cos(math::cos(bearing))
    }

    /// Dmax from the bearing's cosine (what the formula uses; no trig needed).
    pub fn dmax_cos(&self, cos_bearing: f64) -> f64 {
        (self.scale * self.er / (1.0 - self.er * cos_bearing)).max(self.rest_field)
    }

    /// The largest Dmax in any direction (straight ahead).
    pub fn reach(&self) -> f64 {
        self.reach
    }

    /// Cosine of the bearing of a world point from the robot's heading.
    pub fn cos_bearing_of(&self, point: DVec2) -> f64 {
        let d = point - self.position;
        let len = d.length();
        if len == 0.0 {
            return 1.0;
        }
        d.dot(self.direction) / len
    }

    /// Repulsion magnitude on an object at body distance `d` whose reference point is `point`.
    pub fn push_on(&self, d: f64, point: DVec2) -> f64 {
        self.push_at(d, self.cos_bearing_of(point))
    }

    /// [`Self::push_on`] for a reference point whose bearing's cosine is known.
    pub fn push_at(&self, d: f64, cos_bearing: f64) -> f64 {
        if d >= self.reach() {
            return 0.0;
        }
        let dmax = self.dmax_cos(cos_bearing);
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
