//! `platoon`: a leader and subordinates that hold slots of the leader's
//! rigid frame (report 001, III.D). Slot k's world target is
//! p_L + R(th_L) o_k; subordinates get their slots by Hungarian assignment
//! (nearest total distance) at the start and track them with the leader's
//! velocity fed forward, so the formation holds through turns. The leader
//! follows a route (pure pursuit) or drives to its goal.

mod plugin;
pub mod route;
#[cfg(test)]
mod tests;

use serde::{Deserialize, Serialize};
use swarmsim_core::prelude::*;

pub use plugin::{PlatoonPlugin, SlotErrorSums, slot_offsets, slot_position, track_slot};

/// A platoon member's part.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Follows a route or drives to its goal; the others hold slots of its frame.
    Leader,
    /// Holds a slot of its leader's frame.
    Follower,
}

/// Two loops of `radius` whose centres lie `half_distance` either side of
/// `centre` along x, joined by straights that cross at the centre.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FigureEight {
    /// Centre of the figure eight, where its straights cross, m.
    pub centre: [f64; 2],
    /// Distance from the centre to either loop's centre along x, m (more than `radius`).
    pub half_distance: f64,
    /// Radius of each loop, m.
    pub radius: f64,
}

/// Platoon parameters, settable per robot: the role, and a leader's route or a follower's slot.
#[derive(Component, Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Platoon {
    /// Whether this robot leads the platoon or follows a leader.
    pub role: Role,
    /// Leader: waypoints to follow, m (without one it drives to its goal).
    pub route: Option<Vec<[f64; 2]>>,
    /// Leader: or a generated figure-eight route.
    pub figure_eight: Option<FigureEight>,
    /// Leader: whether the route loops.
    pub closed: bool,
    /// Leader: cruising speed, m/s.
    pub cruise: f64,
    /// Leader: pure-pursuit look-ahead along the route, m.
    pub pursuit: f64,
    /// Follower: the leader's name (default: the only leader).
    pub leader: Option<String>,
    /// Follower: slot offset from the leader along each axis (square corners at (+-s, +-s)), m.
    pub spacing: f64,
    /// Follower: correction per metre of slot error, 1/s.
    pub gain: f64,
    /// How far ahead of the robot's centre the steered point sits, m.
    pub lookahead: f64,
}

impl Default for Platoon {
    fn default() -> Self {
        Self {
            role: Role::Follower,
            route: None,
            figure_eight: None,
            closed: true,
            cruise: 0.3,
            pursuit: 0.6,
            leader: None,
            spacing: 0.6,
            gain: 2.0,
            lookahead: crate::point_control::DEFAULT_LOOKAHEAD,
        }
    }
}

impl Platoon {
    /// The leader's route, if it has one.
    pub fn waypoints(&self) -> Option<Vec<DVec2>> {
        if let Some(f) = self.figure_eight {
            return Some(route::figure_eight(
                DVec2::new(f.centre[0], f.centre[1]),
                f.half_distance,
                f.radius,
                48,
            ));
        }
        self.route
            .as_ref()
            .map(|r| r.iter().map(|p| DVec2::new(p[0], p[1])).collect())
    }
}

impl Behaviour for Platoon {
    const NAME: &'static str = "platoon";
    const SUMMARY: &'static str =
        "leader-follower platoon: subordinates hold Hungarian-assigned slots of the leader's frame";

    fn validate(&self) -> Result<(), ParamError> {
        ParamError::require_positive(&[
            ("cruise", self.cruise),
            ("pursuit", self.pursuit),
            ("spacing", self.spacing),
            ("gain", self.gain),
            ("lookahead", self.lookahead),
        ])?;
        if let Some(route) = &self.route
            && (route.len() < 2 || route.iter().flatten().any(|v| !v.is_finite()))
        {
            return Err(ParamError {
                field: Some("route".into()),
                message: "needs at least two finite [x, y] waypoints".into(),
            });
        }
        if let Some(f) = &self.figure_eight
            && !(f.radius > 0.0 && f.half_distance > f.radius && f.centre.iter().all(|v| v.is_finite()))
        {
            return Err(ParamError {
                field: Some("figure_eight".into()),
                message: "needs 0 < radius < half_distance and a finite centre".into(),
            });
        }
        Ok(())
    }

    fn spawn(&self, robot: &mut EntityWorldMut<'_>) {
        robot.insert((self.clone(), PlatoonState::default()));
    }
}

/// A member's assignment and progress: a follower's leader and slot offset,
/// a leader's route segment.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlatoonState {
    /// Follower: the robot it follows (`None` until slots are assigned).
    pub leader: Option<RobotId>,
    /// Follower: its slot offset in the leader's frame, m (`None` until assigned).
    pub offset: Option<DVec2>,
    /// Leader: index of the route segment pure pursuit has reached.
    pub segment: usize,
}
