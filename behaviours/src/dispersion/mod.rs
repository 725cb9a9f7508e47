//! `coverage` and `convergence`: the gas-dispersion law of report 001
//! (III.B, III.C), p_i <- p_i + c sum_{j != i} w phi(|p_j - p_i|) (p_j - p_i),
//! with w = -1 spreading the swarm like a gas filling its container and w = +1
//! gathering it. phi is `centroid` (phi = 1: away from or towards the
//! centroid, the report's intent), `linear` (phi = d, as the report writes it)
//! or `inverse_square` (phi = 1 / d^2 within the sensing radius: local and
//! gas-like). Steps are capped at v_max dt, a robot never steps towards a
//! neighbour, obstacle or wall closer than its separation, and the arena
//! walls and obstacles push like mirror-image robots under the local law.

mod law;
mod measures;
mod plugin;
#[cfg(test)]
mod tests;

use serde::Deserialize;
use swarmsim_core::prelude::*;

pub use law::{Law, Neighbourhood, step};
pub use measures::{CoverageGrid, nearest_neighbour_spread};
pub use plugin::{DispersionPlugin, NearestNeighbour};

/// The kernel phi(d) of the dispersion law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phi {
    /// phi = 1: the sum is (N - 1) times the offset to the others' centroid.
    Centroid,
    /// phi = d, as report 001 writes it (all robots, O(N) per robot).
    Linear,
    /// phi = 1 / d^2 for neighbours within the sensing radius.
    InverseSquare,
}

/// Spread out to cover the arena (w = -1).
#[derive(Component, Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Coverage {
    /// The kernel phi(d) of the law.
    pub phi: Phi,
    /// c in the law.
    pub gain: f64,
    /// Neighbours (and walls) within this distance count for the local phi;
    /// also the radius a robot covers in the covered-fraction measure, m.
    pub sensing_radius: f64,
    /// Smallest gap to keep to other bodies, obstacles and walls, m.
    pub separation: f64,
    /// How far ahead of the robot's centre the steered point sits, m.
    pub lookahead: f64,
}

impl Default for Coverage {
    fn default() -> Self {
        Self {
            phi: Phi::InverseSquare,
            gain: 0.05,
            sensing_radius: 2.0,
            separation: 0.05,
            lookahead: crate::point_control::DEFAULT_LOOKAHEAD,
        }
    }
}

/// Gather (w = +1) at the swarm's centroid, or at a rendezvous point.
#[derive(Component, Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Convergence {
    /// The kernel phi(d) of the law.
    pub phi: Phi,
    /// c in the law.
    pub gain: f64,
    /// Go here instead of the centroid.
    pub rendezvous: Option<[f64; 2]>,
    /// Neighbours within this distance count for the local phi, m.
    pub sensing_radius: f64,
    /// Smallest gap to keep between bodies, m.
    pub separation: f64,
    /// How far ahead of the robot's centre the steered point sits, m.
    pub lookahead: f64,
}

impl Default for Convergence {
    fn default() -> Self {
        Self {
            phi: Phi::Centroid,
            gain: 0.02,
            rendezvous: None,
            sensing_radius: 2.0,
            separation: 0.05,
            lookahead: crate::point_control::DEFAULT_LOOKAHEAD,
        }
    }
}

fn check(gain: f64, sensing_radius: f64, separation: f64, lookahead: f64) -> Result<(), ParamError> {
    ParamError::require_positive(&[
        ("gain", gain),
        ("sensing_radius", sensing_radius),
        ("lookahead", lookahead),
    ])?;
    if !(separation.is_finite() && separation >= 0.0) {
        return Err(ParamError {
            field: Some("separation".into()),
            message: format!("must be a finite distance >= 0, not {separation}"),
        });
    }
    Ok(())
}

impl Behaviour for Coverage {
    const NAME: &'static str = "coverage";
    const SUMMARY: &'static str = "gas-dispersion coverage (w = -1): spread over the arena, no overlap";

    fn validate(&self) -> Result<(), ParamError> {
        check(self.gain, self.sensing_radius, self.separation, self.lookahead)
    }

    fn spawn(&self, robot: &mut EntityWorldMut<'_>) {
        robot.insert((*self, NearestNeighbour::default()));
    }
}

impl Behaviour for Convergence {
    const NAME: &'static str = "convergence";
    const SUMMARY: &'static str = "gas-dispersion convergence (w = +1) to the centroid or a rendezvous point";

    fn validate(&self) -> Result<(), ParamError> {
        check(self.gain, self.sensing_radius, self.separation, self.lookahead)?;
        if let Some(p) = self.rendezvous
            && !(p[0].is_finite() && p[1].is_finite())
        {
            return Err(ParamError {
                field: Some("rendezvous".into()),
                message: "must be a finite point".into(),
            });
        }
        Ok(())
    }

    fn spawn(&self, robot: &mut EntityWorldMut<'_>) {
        robot.insert((*self, NearestNeighbour::default()));
    }
}

impl Coverage {
    /// The law's settings for coverage: w = -1, walls pushing.
    pub fn law(&self) -> Law {
        Law {
            w: -1.0,
            phi: self.phi,
            gain: self.gain,
            sensing_radius: self.sensing_radius,
            separation: self.separation,
            rendezvous: None,
            walls_push: true,
        }
    }
}

impl Convergence {
    /// The law's settings for convergence: w = +1, towards the rendezvous point if set.
    pub fn law(&self) -> Law {
        Law {
            w: 1.0,
            phi: self.phi,
            gain: self.gain,
            sensing_radius: self.sensing_radius,
            separation: self.separation,
            rendezvous: self.rendezvous.map(|p| DVec2::new(p[0], p[1])),
            walls_push: false,
        }
    }
}
