//! `f2`: the F2 force-field method (report 000, chapter 3).
//!
//! Each robot carries a repulsive field shaped like an egg stretched along its
//! motion, with the robot at the focus: Dmax(th) = k Tp Er Rr / (1 - Er cos th),
//! Er = v / (c v_max). Obstacles inside the field push the robot away, with a
//! force that grows from 0 at Dmax to P at Dmin = rho0 Dmax and steeply to Fmax
//! at contact. Other robots are obstacles too, and a robot inside another's
//! field is pushed by that field, so a robot with higher priority (Tp) clears
//! its way first. A constant attraction Q pulls towards the goal; the resultant
//! sets the heading, and the speed falls with the repulsion and near the goal.

mod field;
mod neighbours;
mod plugin;
#[cfg(test)]
mod tests;

use serde::Deserialize;
use swarmsim_core::prelude::*;

pub use field::{Field, repulsion};
pub use plugin::{F2Fields, F2Plugin};

/// F2 parameters, settable per robot. The task priority Tp is the robot's `priority`.
#[derive(Component, Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct F2 {
    /// Field size multiplier.
    pub k: f64,
    /// Repulsion at Dmin.
    pub p: f64,
    /// Attraction towards the goal (constant magnitude).
    pub q: f64,
    /// Environment factor, > 1: larger shrinks the field so the robot passes narrow gaps.
    pub c: f64,
    /// Dmin / Dmax, in (0, 1) (the report's R0).
    pub rho0: f64,
    /// Repulsion at contact, >> P.
    pub fmax: f64,
    /// Field reach of a robot at rest, m (the formula gives 0 at v = 0).
    pub rest_field: f64,
    /// Turn rate per radian of heading error, 1/s.
    pub k_omega: f64,
    /// Within this distance of the goal the robot slows down linearly, m.
    pub slow_radius: f64,
    /// Sideways share of each obstacle's repulsion, turning the robot round it
    /// towards the goal's side (left when the goal is dead behind it). Not in
    /// the report: pure F2 (`swirl = 0`) stalls where an obstacle sits exactly
    /// on the line to the goal, because repulsion and attraction cancel.
    pub swirl: f64,
}

impl Default for F2 {
    fn default() -> Self {
        Self {
            k: 2.0,
            p: 5.0,
            q: 3.0,
            c: 1.2,
            rho0: 0.2,
            fmax: 100.0,
            rest_field: 0.2,
            k_omega: 4.0,
            slow_radius: 0.5,
            swirl: 0.3,
        }
    }
}

impl Behaviour for F2 {
    const NAME: &'static str = "f2";
    const SUMMARY: &'static str = "F2 force-field navigation: speed-shaped repulsive field, priority between robots";

    fn validate(&self) -> Result<(), ParamError> {
        let positive = [
            ("k", self.k),
            ("p", self.p),
            ("q", self.q),
            ("fmax", self.fmax),
            ("k_omega", self.k_omega),
            ("slow_radius", self.slow_radius),
        ];
        ParamError::require_positive(&positive)?;
        if !(self.c.is_finite() && self.c > 1.0) {
            return Err(ParamError::field(
                "c",
                format!("the environment factor must be above 1, got {}", self.c),
            ));
        }
        if !(self.rho0 > 0.0 && self.rho0 < 1.0) {
            return Err(ParamError::field(
                "rho0",
                format!("must lie strictly between 0 and 1, got {}", self.rho0),
            ));
        }
        if !(self.swirl.is_finite() && (0.0..=2.0).contains(&self.swirl)) {
            return Err(ParamError::field(
                "swirl",
                format!("must lie between 0 and 2, got {}", self.swirl),
            ));
        }
        if !(self.rest_field.is_finite() && self.rest_field >= 0.0) {
            return Err(ParamError::field(
                "rest_field",
                format!("must be 0 or more, got {}", self.rest_field),
            ));
        }
        if self.fmax < self.p {
            return Err(ParamError::field(
                "fmax",
                format!("must be at least p ({}), got {}", self.p, self.fmax),
            ));
        }
        Ok(())
    }

    fn spawn(&self, robot: &mut EntityWorldMut<'_>) {
        robot.insert((*self, F2Forces::default()));
    }
}

/// The forces F2 computed for a robot this step (for layers and tests).
#[derive(Component, Clone, Debug, Default, PartialEq)]
pub struct F2Forces {
    /// The goal's pull on the robot (magnitude Q).
    pub attraction: DVec2,
    /// Each repulsion as (obstacle point, force on the robot).
    pub repulsions: Vec<(DVec2, DVec2)>,
    /// Attraction plus every repulsion: the force that sets the heading.
    pub resultant: DVec2,
}
