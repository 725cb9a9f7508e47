//! `threshold`: go to the goal while every sonar reads at least `threshold`;
//! below it, avoid (report 001, section II). The avoider is `turn_away`
//! (turn away from the side with nearer readings and slow down, as the report
//! does) or `braitenberg` (sonar activations weighted straight into wheel
//! speeds), so the two can be compared on one scenario. A `release` above
//! the threshold adds hysteresis. Every switch is a `mode_switch` event.

mod avoid;
mod plugin;

use serde::{Deserialize, Serialize};
use swarmsim_core::prelude::*;

pub use avoid::{AvoidGains, Avoider, SideReadings, avoid_command, split_sides};
pub use plugin::ThresholdPlugin;

/// Threshold-switch parameters, settable per robot.
#[derive(Component, Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Threshold {
    /// Avoid when the smallest considered reading falls below this, m.
    pub threshold: f64,
    /// Resume going to the goal when the smallest reading reaches this, m (>= threshold).
    pub release: Option<f64>,
    /// How the robot steers while avoiding.
    pub avoider: Avoider,
    /// Only sonars facing within this of straight ahead count, degrees.
    pub field_of_view: f64,
    /// Go-to-goal gains (as `go_to_goal`).
    pub k_v: f64,
    /// Turn rate per radian of heading error, 1/s (as `go_to_goal`).
    pub k_omega: f64,
    /// Forward speed while avoiding, at the threshold (less nearer), m/s.
    pub avoid_speed: f64,
    /// Turn rate while avoiding (turn_away), rad/s; Braitenberg's turn gain.
    pub avoid_turn: f64,
}

impl Default for Threshold {
    fn default() -> Self {
        Self {
            threshold: 0.6,
            release: None,
            avoider: Avoider::TurnAway,
            field_of_view: 90.0,
            k_v: 0.6,
            k_omega: 2.0,
            avoid_speed: 0.15,
            avoid_turn: 1.2,
        }
    }
}

impl Threshold {
    /// The reading at which avoiding ends, m: `release`, or the threshold when unset.
    pub fn release(&self) -> f64 {
        self.release.unwrap_or(self.threshold)
    }

    /// The avoider's settings from these parameters.
    pub fn gains(&self) -> AvoidGains {
        AvoidGains {
            threshold: self.threshold,
            speed: self.avoid_speed,
            turn: self.avoid_turn,
        }
    }
}

impl Behaviour for Threshold {
    const NAME: &'static str = "threshold";
    const SUMMARY: &'static str = "sonar threshold switch: go to goal, or avoid (turn away or Braitenberg) when near";

    fn validate(&self) -> Result<(), ParamError> {
        ParamError::require_positive(&[
            ("threshold", self.threshold),
            ("field_of_view", self.field_of_view),
            ("k_v", self.k_v),
            ("k_omega", self.k_omega),
            ("avoid_speed", self.avoid_speed),
            ("avoid_turn", self.avoid_turn),
        ])?;
        if self.release() < self.threshold || !self.release().is_finite() {
            return Err(ParamError {
                field: Some("release".into()),
                message: format!("must be finite and at least the threshold ({})", self.threshold),
            });
        }
        Ok(())
    }

    fn spawn(&self, robot: &mut EntityWorldMut<'_>) {
        robot.insert((*self, AvoidMode::default()));
    }
}

/// Whether the robot is avoiding (kept in keyframes).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct AvoidMode {
    /// Whether the robot is avoiding (rather than going to its goal).
    pub avoiding: bool,
}

impl AvoidMode {
    /// Applies the switch rule to the smallest reading; returns whether the mode changed.
    pub fn update(&mut self, smallest: f64, threshold: f64, release: f64) -> bool {
        let next = if self.avoiding {
            smallest < release
        } else {
            smallest < threshold
        };
        std::mem::replace(&mut self.avoiding, next) != next
    }

    /// The mode's name in events: `avoid` or `go_to_goal`.
    pub fn name(avoiding: bool) -> &'static str {
        if avoiding { "avoid" } else { "go_to_goal" }
    }

    /// The event for a switch just made (into the current mode).
    pub fn switch_event(&self, step: u64, robot: RobotId) -> SimEvent {
        SimEvent {
            step,
            robot,
            kind: EventKind::ModeSwitch {
                from: Self::name(!self.avoiding).into(),
                to: Self::name(self.avoiding).into(),
            },
        }
    }
}
