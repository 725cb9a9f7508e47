//! `go_to_goal`: the baseline unicycle point controller. It turns towards the
//! goal in proportion to the heading error and drives at a speed proportional
//! to the distance, scaled down while the goal is off to the side.

mod plugin;
#[cfg(test)]
mod tests;

use serde::Deserialize;
use swarmsim_core::prelude::*;

pub use plugin::{GoToGoalPlugin, command_towards, steer_to_goal};

/// Go-to-goal gains, settable per robot.
#[derive(Component, Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GoToGoal {
    /// Speed per metre of distance to the goal, 1/s (capped by v_max).
    pub k_v: f64,
    /// Turn rate per radian of heading error, 1/s (capped by omega_max).
    pub k_omega: f64,
}

impl Default for GoToGoal {
    fn default() -> Self {
        Self { k_v: 1.0, k_omega: 3.0 }
    }
}

impl Behaviour for GoToGoal {
    const NAME: &'static str = "go_to_goal";
    const SUMMARY: &'static str = "unicycle point controller straight to the goal (no avoidance)";
    const USES_ROBOT_INDEX: bool = false;

    fn validate(&self) -> Result<(), ParamError> {
        ParamError::require_positive(&[("k_v", self.k_v), ("k_omega", self.k_omega)])
    }
}
