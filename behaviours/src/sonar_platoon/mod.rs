//! `sonar_platoon`: the master-slave P3-DX platoon of report 001 (III.E).
//! Five robots: a master at the centre and slaves at pos1..pos4 (front-left,
//! rear-left, rear-right, front-right of the master). The master ignores its
//! own sonar and reads the slaves' outward-facing ones by the report's
//! mapping (1-based: slave 1 sonars 1-4, slave 2 sonar 16, slave 3 sonars
//! 8-9, slave 4 sonars 5-8), switches between go-to-goal and avoid by the
//! threshold rule, and broadcasts its (v, omega).
//!
//! `mode = "copy"` is the report's: every slave applies the master's
//! (v, omega), which keeps the formation only on straights, since in a turn
//! the outer robots need more speed. `mode = "rigid"` has slaves track their
//! slots in the master's frame instead. The slot error is measured either way.

mod plugin;

use serde::Deserialize;
use swarmsim_core::prelude::*;

pub use plugin::{MasterCommand, SonarPlatoonPlugin, slot_offset, watched_sonars};

use crate::threshold::{AvoidGains, Avoider};

/// A sonar-platoon member's part.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Reads the slaves' sonars, decides the platoon's command and broadcasts it.
    Master,
    /// Follows the master's broadcast from its slot.
    Slave,
}

/// How slaves follow the master.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Apply the master's (v, omega) as is (the report's way).
    Copy,
    /// Track the slot in the master's frame, with the master's velocity fed forward.
    Rigid,
}

/// Sonar-platoon parameters, settable per robot.
#[derive(Component, Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SonarPlatoon {
    /// Whether this robot is the master or a slave.
    pub role: Role,
    /// A slave's position, 1..=4 (pos1 front-left, pos2 rear-left, pos3 rear-right, pos4 front-right).
    pub slot: Option<u8>,
    /// Slaves: copy the master's command, or hold their slot rigidly.
    pub mode: Mode,
    /// Half the square's side: slots sit at (+-spacing, +-spacing) in the master's frame, m.
    pub spacing: f64,
    /// Master: the threshold rule on the watched sonars, m.
    pub threshold: f64,
    /// Master: stop avoiding when the smallest watched reading reaches this, m (default: the threshold).
    pub release: Option<f64>,
    /// Master: the platoon's top speed towards the goal (slaves need headroom in turns), m/s.
    pub cruise: f64,
    /// Master: speed per metre of distance to the goal, 1/s (capped by `cruise`).
    pub k_v: f64,
    /// Master: turn rate per radian of heading error, 1/s.
    pub k_omega: f64,
    /// Master: forward speed while avoiding, at the threshold (less nearer), m/s.
    pub avoid_speed: f64,
    /// Master: turn rate while avoiding, rad/s.
    pub avoid_turn: f64,
    /// Rigid slaves: correction per metre of slot error, 1/s.
    pub gain: f64,
    /// Rigid slaves: how far ahead of the robot's centre the steered point sits, m.
    pub lookahead: f64,
}

impl Default for SonarPlatoon {
    fn default() -> Self {
        Self {
            role: Role::Slave,
            slot: None,
            mode: Mode::Copy,
            spacing: 0.8,
            threshold: 0.6,
            release: None,
            cruise: 0.35,
            k_v: 0.5,
            k_omega: 1.0,
            avoid_speed: 0.2,
            avoid_turn: 0.35,
            gain: 2.0,
            lookahead: 0.1,
        }
    }
}

impl SonarPlatoon {
    /// The master's avoider settings from these parameters.
    pub fn gains(&self) -> AvoidGains {
        AvoidGains {
            threshold: self.threshold,
            speed: self.avoid_speed,
            turn: self.avoid_turn,
        }
    }

    /// The master's avoider: always `turn_away`.
    pub fn avoider(&self) -> Avoider {
        Avoider::TurnAway
    }
}

impl Behaviour for SonarPlatoon {
    const NAME: &'static str = "sonar_platoon";
    const SUMMARY: &'static str =
        "master-slave P3-DX platoon sharing slave sonars; slaves copy the master or hold slots";

    fn validate(&self) -> Result<(), ParamError> {
        ParamError::require_positive(&[
            ("spacing", self.spacing),
            ("cruise", self.cruise),
            ("threshold", self.threshold),
            ("k_v", self.k_v),
            ("k_omega", self.k_omega),
            ("avoid_speed", self.avoid_speed),
            ("avoid_turn", self.avoid_turn),
            ("gain", self.gain),
            ("lookahead", self.lookahead),
        ])?;
        let bad = |field: &str, message: &str| ParamError {
            field: Some(field.into()),
            message: message.into(),
        };
        match (self.role, self.slot) {
            (Role::Slave, Some(1..=4)) | (Role::Master, None) => {}
            (Role::Slave, _) => return Err(bad("slot", "a slave needs slot = 1, 2, 3 or 4")),
            (Role::Master, Some(_)) => return Err(bad("slot", "the master has no slot")),
        }
        if self.release.is_some_and(|r| !(r >= self.threshold && r.is_finite())) {
            return Err(bad("release", "must be finite and at least the threshold"));
        }
        Ok(())
    }

    fn spawn(&self, robot: &mut EntityWorldMut<'_>) {
        robot.insert((*self, crate::threshold::AvoidMode::default()));
    }
}
