//! `potential_field`: the classic artificial potential field (report 001, section I).
//!
//! Attraction from V = k_a r (constant magnitude k_a towards the goal) and
//! repulsion from V = k_r / r, F = k_r (p - o) / |p - o|^3, from every
//! obstacle point and robot within the influence radius. Such fields have
//! local minima (a U-shaped trap stalls a robot for good), so progress is
//! watched: when the distance to the goal shrinks by less than `stall_progress`
//! over `stall_window` steps, the robot backs out for `escape_steps` on a seeded
//! random heading 100 to 160 degrees off the goal direction (to a random side),
//! then descends the field again. Each switch is an event.

mod plugin;
#[cfg(test)]
mod tests;

use serde::{Deserialize, Serialize};
use swarmsim_core::prelude::*;
use swarmsim_core::rng::ChaCha8Rng;

pub use plugin::{PotentialFieldPlugin, field_force};

/// Potential-field gains and local-minimum escape settings, settable per robot.
#[derive(Component, Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PotentialField {
    /// Attraction magnitude.
    pub k_a: f64,
    /// Repulsion gain (force k_r / r^2 at distance r).
    pub k_r: f64,
    /// Obstacles farther than this from the robot's centre do not repel, m.
    pub influence: f64,
    /// Turn rate per radian of heading error, 1/s.
    pub k_omega: f64,
    /// Within this distance of the goal the robot slows down linearly, m.
    pub slow_radius: f64,
    /// Whether to escape local minima with a random walk.
    pub escape: bool,
    /// Steps over which progress towards the goal is measured.
    pub stall_window: u32,
    /// Less progress than this over a window (and not at the goal) is a stall, m.
    pub stall_progress: f64,
    /// Steps an escape lasts before descending the field again.
    pub escape_steps: u32,
}

impl Default for PotentialField {
    fn default() -> Self {
        Self {
            k_a: 1.0,
            k_r: 0.3,
            influence: 1.2,
            k_omega: 4.0,
            slow_radius: 0.5,
            escape: true,
            stall_window: 60,
            stall_progress: 0.1,
            escape_steps: 150,
        }
    }
}

impl Behaviour for PotentialField {
    const NAME: &'static str = "potential_field";
    const SUMMARY: &'static str =
        "classic attractive/repulsive potential field, with seeded random escape from local minima";

    fn validate(&self) -> Result<(), ParamError> {
        let positive = [
            ("k_a", self.k_a),
            ("k_r", self.k_r),
            ("influence", self.influence),
            ("k_omega", self.k_omega),
            ("slow_radius", self.slow_radius),
            ("stall_progress", self.stall_progress),
        ];
        ParamError::require_positive(&positive)?;
        if self.stall_window == 0 || self.escape_steps == 0 {
            return Err(ParamError::field(
                "stall_window",
                "stall_window and escape_steps must be at least 1",
            ));
        }
        Ok(())
    }

    fn spawn(&self, robot: &mut EntityWorldMut<'_>) {
        robot.insert((*self, EscapeState::default()));
    }
}

/// Whether the robot descends the field or escapes a local minimum.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// Follows the field's force towards the goal.
    #[default]
    Descend,
    /// Backs out of a local minimum on a random heading.
    Escape,
}

impl Mode {
    /// The mode's name in events: `descend` or `escape`.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Descend => "descend",
            Mode::Escape => "escape",
        }
    }
}

/// Per-robot escape bookkeeping (saved in keyframes, so `resume` continues exactly).
#[derive(Component, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EscapeState {
    /// Whether the robot descends the field or escapes.
    pub mode: Mode,
    /// Steps counted in the current window or escape.
    pub steps: u32,
    /// Distance to the goal when the window started.
    pub window_start_distance: f64,
    /// Heading of the current escape, radians.
    pub escape_heading: f64,
    /// Seeded from (seed, robot id, "potential_field_escape") on first use.
    pub rng: Option<ChaCha8Rng>,
}
