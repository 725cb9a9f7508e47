//! `formation`: pattern formation with Hungarian assignment (report 001,
//! III.A). The swarm's targets are a point list or text drawn with a built-in
//! stroke font (A-Z, 0-9), one shape after another ("GRITS" letter by
//! letter). Each shape is assigned by minimum total distance (rectangular when
//! robots and targets differ in number); it is re-solved when the shape
//! changes or a robot drops out (halted), and warm-started from the previous
//! duals when a robot is blocked (makes no progress for `block_after` s).
//!
//! The shape plan is the swarm's: it is read from the lowest-id formation
//! robot's parameters, so give every robot the same table (`[defaults]`).

mod plan;
mod plugin;
pub mod stroke_font;
#[cfg(test)]
mod tests;

use serde::{Deserialize, Serialize};
use swarmsim_core::prelude::*;

pub use plan::{FormationPlan, shapes_of};
pub use plugin::FormationPlugin;

/// Formation parameters: the shapes to form and how robots drive to their targets.
#[derive(Component, Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Formation {
    /// Text to spell, one character per shape (A-Z, 0-9).
    pub text: Option<String>,
    /// Or one shape as explicit target points, m.
    pub points: Option<Vec<[f64; 2]>>,
    /// Letter height, m.
    pub height: f64,
    /// Where shapes are centred (text) or offset by (points), m.
    pub centre: [f64; 2],
    /// Seconds each shape is held before the next.
    pub shape_time: f64,
    /// Targets per shape (default: one per robot); fewer or more than the robots is fine.
    pub targets: Option<u32>,
    /// Speed per metre of distance to the target, 1/s (capped by v_max).
    pub gain: f64,
    /// A robot within this of its target stops; a shape is formed when all are, m.
    pub tolerance: f64,
    /// A robot no nearer its target after this long is blocked and reassigned, s.
    pub block_after: f64,
    /// How far ahead of the robot's centre the steered point sits, m.
    pub lookahead: f64,
}

impl Default for Formation {
    fn default() -> Self {
        Self {
            text: None,
            points: None,
            height: 6.0,
            centre: [0.0, 0.0],
            shape_time: 30.0,
            targets: None,
            gain: 1.5,
            tolerance: 0.1,
            block_after: 5.0,
            lookahead: crate::point_control::DEFAULT_LOOKAHEAD,
        }
    }
}

impl Behaviour for Formation {
    const NAME: &'static str = "formation";
    const SUMMARY: &'static str = "pattern formation: Hungarian assignment to text or point shapes, with reassignment";

    fn validate(&self) -> Result<(), ParamError> {
        ParamError::require_positive(&[
            ("height", self.height),
            ("shape_time", self.shape_time),
            ("gain", self.gain),
            ("tolerance", self.tolerance),
            ("block_after", self.block_after),
            ("lookahead", self.lookahead),
        ])?;
        let bad = |field: &str, message: String| ParamError {
            field: Some(field.into()),
            message,
        };
        match (&self.text, &self.points) {
            (None, None) => return Err(bad("text", "give `text` or `points`".into())),
            (Some(_), Some(_)) => return Err(bad("points", "give `text` or `points`, not both".into())),
            (Some(text), None) => {
                stroke_font::text_points(text, self.height, 1).map_err(|e| bad("text", e.to_string()))?;
            }
            (None, Some(points)) => {
                if points.is_empty() || points.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(bad("points", "must be a non-empty list of finite [x, y] points".into()));
                }
            }
        }
        if self.targets == Some(0) {
            return Err(bad("targets", "must be at least 1".into()));
        }
        Ok(())
    }

    fn spawn(&self, robot: &mut EntityWorldMut<'_>) {
        robot.insert((self.clone(), FormationTarget::default()));
    }
}

/// A robot's current target: the shape index and target slot it was given.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FormationTarget {
    /// Index of the shape the target belongs to (`None` before the first assignment).
    pub shape: Option<u32>,
    /// Index of the target within that shape (`None` when the robot got no target).
    pub slot: Option<u32>,
    /// The target's position, m (`None` when the robot got no target).
    pub point: Option<DVec2>,
    /// Progress watch for blocking: the nearest it has been, and since when (step).
    pub best_distance: f64,
    /// The step `best_distance` was last improved (or the target given).
    pub since_step: u64,
}
