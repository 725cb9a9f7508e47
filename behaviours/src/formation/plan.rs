//! The swarm's shape sequence and its current assignment.

use swarmsim_core::prelude::*;

use super::Formation;
use super::stroke_font::text_points;
use swarmsim_assignment::{Assignment, CostMatrix};

/// Added to a blocked robot's cost for the target it could not reach, m.
pub const BLOCKED_PENALTY: f64 = 1000.0;

/// Every shape's target points, for `robots` robots.
pub fn shapes_of(params: &Formation, robots: usize) -> Vec<(String, Vec<DVec2>)> {
    let centre = DVec2::new(params.centre[0], params.centre[1]);
    let n = params.targets.map_or(robots, |t| t as usize).max(1);
    if let Some(points) = &params.points {
        let shape = points.iter().map(|p| DVec2::new(p[0], p[1]) + centre).collect();
        return vec![("points".to_owned(), shape)];
    }
    let text = params.text.clone().unwrap_or_default();
    text.chars()
        .filter(|c| !c.is_whitespace())
        .map(|c| {
            let points = text_points(&c.to_string(), params.height, n)
                .unwrap_or_default()
                .into_iter()
                .map(|(x, y)| DVec2::new(x, y) + centre)
                .collect();
            (c.to_string(), points)
        })
        .collect()
}

/// The plan: shapes, which one is up, who holds which target.
#[derive(Resource, Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FormationPlan {
    /// Every shape in order: its name (the character, or "points") and its target points, m.
    pub shapes: Vec<(String, Vec<DVec2>)>,
    /// Seconds each shape is held before the next.
    pub shape_time: f64,
    /// Index of the shape currently assigned (`None` before the first).
    pub current: Option<usize>,
    /// Robots in the assignment's row order (ascending id, halted robots left out).
    pub members: Vec<RobotId>,
    /// Costs when the shape was assigned, updated for blocked robots.
    pub cost: Option<CostMatrix>,
    /// The current robot-to-target assignment, with its duals for warm-started re-solves.
    pub assignment: Option<Assignment>,
    /// The step the current shape was assigned, and whether it has formed.
    pub assigned_step: u64,
    /// Whether every robot has come within tolerance of its target for the current shape.
    pub formed: bool,
    /// How many times blocked robots have been reassigned.
    pub reassignments: u32,
    /// (row, slot) pairs found blocked for the current shape: they keep their penalty.
    pub blocked: Vec<(usize, usize)>,
}

impl FormationPlan {
    /// Index of the shape that is up at `time` seconds (the last one once all have had their turn).
    pub fn shape_at(&self, time: f64) -> usize {
        let k = (time / self.shape_time).floor().max(0.0) as usize;
        k.min(self.shapes.len().saturating_sub(1))
    }

    /// Target points of the current shape, m (empty before the first assignment).
    pub fn targets(&self) -> &[DVec2] {
        self.current.map_or(&[], |k| &self.shapes[k].1)
    }
}
