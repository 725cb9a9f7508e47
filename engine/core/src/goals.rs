//! Goals that move on: a robot arriving at a goal with a [`GoalRedraw`] takes
//! the next one, drawn uniformly in the goal's box and clear of obstacles, so
//! a swarm keeps moving for as long as the run lasts.
//!
//! Draw `k` of robot `id` comes from its own ChaCha stream `k` of
//! (seed, id, "goal_redraw"): it depends on nothing but those three numbers,
//! so neither thread count nor the order robots arrive in can change a goal,
//! and a keyframe only needs the goal and the number of draws.

use bevy_ecs::prelude::Component;
use glam::DVec2;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::geometry::Aabb;
use crate::index::ObstacleIndex;
use crate::rng::derive_stream;

/// Where a goal's next positions come from: a component of the goal entities
/// that move on arrival, apart from [`crate::components::Goal`], which every
/// robot's steering reads each step and so stays small.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct GoalRedraw {
    /// New goals are drawn uniformly in this box.
    pub area: Aabb,
    /// A goal keeps at least this far from every obstacle, m.
    pub clearance: f64,
    /// Goals drawn since the start (0: the robot still heads for its first).
    pub draws: u32,
}

/// A moved goal as a keyframe saves it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MovedGoal {
    /// Where the goal is now, m.
    pub position: DVec2,
    /// Goals drawn since the start.
    pub draws: u32,
}

/// Tries before a draw gives up: a box with no room is refused when the
/// scenario is read, so at run time this is never reached in practice.
const TRIES: usize = 1000;

/// A point uniformly in `area` at least `clearance` from every obstacle, or
/// `None` after [`TRIES`] draws that all land too close.
pub fn draw_clear_point(rng: &mut impl Rng, area: Aabb, clearance: f64, obstacles: &ObstacleIndex) -> Option<DVec2> {
    (0..TRIES).find_map(|_| {
        let p = DVec2::new(
            rng.random_range(area.min.x..area.max.x),
            rng.random_range(area.min.y..area.max.y),
        );
        let mut clear = true;
        obstacles.for_each_near(Aabb::around(p, clearance), |_, shape| {
            clear &= shape.distance_to_point(p) > clearance;
        });
        clear.then_some(p)
    })
}

impl GoalRedraw {
    /// Robot `robot`'s next goal (draw number `self.draws + 1`), counting the
    /// draw; `None` leaves the goal where it is.
    pub fn next(&mut self, seed: u64, robot: u32, obstacles: &ObstacleIndex) -> Option<DVec2> {
        let mut rng = derive_stream(seed, u64::from(robot), "goal_redraw");
        rng.set_stream(u64::from(self.draws));
        let p = draw_clear_point(&mut rng, self.area, self.clearance, obstacles)?;
        self.draws += 1;
        Some(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ObstacleShape;

    fn arena() -> Aabb {
        Aabb {
            min: DVec2::ZERO,
            max: DVec2::splat(10.0),
        }
    }

    /// The arena with one disc of `radius` at its centre.
    fn disc_in_the_middle(radius: f64) -> ObstacleIndex {
        let centre = DVec2::splat(5.0);
        ObstacleIndex::new(&arena(), vec![ObstacleShape::Disc { centre, radius }])
    }

    /// Redraws over the whole arena, 0.5 m clear, after `draws` draws.
    fn redraw_after(draws: u32) -> GoalRedraw {
        GoalRedraw {
            area: arena(),
            clearance: 0.5,
            draws,
        }
    }

    #[test]
    fn draws_are_reproducible_clear_and_differ_by_robot_and_count() {
        let obstacles = disc_in_the_middle(3.0);
        let redraw = redraw_after(0);
        let (mut a, mut b, mut c) = (redraw, redraw, redraw);
        let firsts: Vec<DVec2> = (0..50).map(|_| a.next(7, 3, &obstacles).unwrap()).collect();
        let again: Vec<DVec2> = (0..50).map(|_| b.next(7, 3, &obstacles).unwrap()).collect();
        assert_eq!(firsts, again);
        assert_eq!(a.draws, 50);
        assert!(firsts.windows(2).all(|w| w[0] != w[1]));
        assert_ne!(c.next(7, 4, &obstacles), Some(firsts[0]));
        for p in &firsts {
            assert!(arena().contains(*p));
            assert!((*p - DVec2::splat(5.0)).length() > 3.5, "{p} is within the clearance");
        }
        // Draw k depends only on k: resuming from a count gives the same goal.
        let mut resumed = redraw_after(20);
        assert_eq!(resumed.next(7, 3, &obstacles), Some(firsts[20]));
    }

    #[test]
    fn a_box_with_no_room_leaves_the_goal_and_the_count() {
        let obstacles = disc_in_the_middle(20.0);
        let mut redraw = redraw_after(2);
        assert_eq!(redraw.next(1, 0, &obstacles), None);
        assert_eq!(redraw.draws, 2);
    }
}
