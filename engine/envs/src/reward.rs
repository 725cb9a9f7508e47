//! The built-in navigation reward: progress towards the goal, a penalty per
//! collision begun, a bonus on arrival, and a cost per step.

use swarmsim_core::prelude::*;

use crate::error::EnvError;

/// The weight of each reward term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardWeights {
    /// Per metre of goal distance gained this step.
    pub progress: f64,
    /// Per collision begun this step (negative: a penalty).
    pub collision: f64,
    /// Once, on the step the goal is first reached.
    pub arrival: f64,
    /// Every step (negative: a cost of time).
    pub time: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            progress: 1.0,
            collision: -1.0,
            arrival: 10.0,
            time: 0.0,
        }
    }
}

impl RewardWeights {
    /// Checks that every weight is a finite number.
    pub fn validate(&self) -> Result<(), EnvError> {
        for (name, w) in [
            ("progress", self.progress),
            ("collision", self.collision),
            ("arrival", self.arrival),
            ("time", self.time),
        ] {
            if !w.is_finite() {
                return Err(EnvError::BadInput(format!(
                    "reward weight `{name}` must be finite, got {w}"
                )));
            }
        }
        Ok(())
    }
}

/// What the reward compares a step against: the agent's measures before it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Track {
    distance: f64,
    collisions: u32,
    reached: bool,
}

impl Track {
    /// The track of an agent whose measures are `m`.
    pub fn new(m: &RobotMeasures) -> Self {
        Self {
            distance: m.distance_to_goal,
            collisions: m.collisions,
            reached: m.reached,
        }
    }

    /// The step's reward, given the agent's measures after it; moves the track on.
    pub fn reward(&mut self, weights: &RewardWeights, m: &RobotMeasures, has_goal: bool) -> f64 {
        let progress = if has_goal {
            self.distance - m.distance_to_goal
        } else {
            0.0
        };
        let collisions = f64::from(m.collisions.saturating_sub(self.collisions));
        let arrived = if m.reached && !self.reached { 1.0 } else { 0.0 };
        *self = Self::new(m);
        weights.progress * progress + weights.collision * collisions + weights.arrival * arrived + weights.time
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_collisions_and_arrival_are_weighed_once_each() {
        let w = RewardWeights::default();
        let mut m = RobotMeasures::new(2.0);
        let mut track = Track::new(&m);
        m.distance_to_goal = 1.5;
        assert!((track.reward(&w, &m, true) - 0.5).abs() < 1e-12);
        m.collisions = 2;
        assert!((track.reward(&w, &m, true) + 2.0).abs() < 1e-12);
        m.reached = true;
        assert!((track.reward(&w, &m, true) - 10.0).abs() < 1e-12);
        assert_eq!(track.reward(&w, &m, true), 0.0, "arrival pays once");
    }
}
