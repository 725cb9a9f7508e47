//! Each robot's path, kept as a few points that thin as it grows, and what
//! of it goes to the viewer: the kept points when they change, and every
//! time a tip from the last kept point to the robot.

use glam::Vec2;

/// Trails are brought up to the robots every this many steps.
pub(super) const TRAIL_EVERY: u64 = 20;
/// Longest trail kept per robot (older points are thinned out, never dropped at the start).
const TRAIL_POINTS: usize = 128;
/// Trail points kept across the whole swarm: big swarms get shorter
/// (coarser) trails, so trails cost about as much as the bodies.
const TRAIL_BUDGET: usize = 32_000;
/// Shortest trail a robot gets, however big the swarm.
const MIN_TRAIL_POINTS: usize = 16;

/// The swarm's trails, by robot id.
pub(super) struct Trails {
    points: Vec<Vec<Vec2>>,
    /// Steps between a robot's kept points: doubled at each thinning.
    stride: Vec<u64>,
    /// Points per trail before it is thinned.
    most: usize,
    /// Whether a trail has gained or lost a point since the kept points were last taken.
    changed: bool,
}

impl Trails {
    /// Empty trails for robots `0..n`.
    pub(super) fn new(n: usize) -> Self {
        Self {
            points: vec![Vec::new(); n],
            stride: vec![1; n],
            most: (TRAIL_BUDGET / n.max(1)).clamp(MIN_TRAIL_POINTS, TRAIL_POINTS),
            changed: true,
        }
    }

    /// Adds each robot's position at `step` to its trail, where its stride falls.
    pub(super) fn add(&mut self, step: u64, ids: &[u32], positions: &[Vec2]) {
        for (&id, &p) in ids.iter().zip(positions) {
            let i = id as usize;
            if step.is_multiple_of(self.stride[i]) {
                self.points[i].push(p);
                self.changed = true;
                if self.points[i].len() >= self.most {
                    // Thin to every other point and halve the sampling rate from now on.
                    let thinned: Vec<Vec2> = self.points[i].iter().step_by(2).copied().collect();
                    self.points[i] = thinned;
                    self.stride[i] *= 2;
                }
            }
        }
    }

    /// Whether the kept points changed since this was last asked.
    pub(super) fn take_change(&mut self) -> bool {
        std::mem::replace(&mut self.changed, false)
    }

    /// Robot `id`'s kept points, oldest first.
    pub(super) fn kept(&self, id: u32) -> &[Vec2] {
        &self.points[id as usize]
    }

    /// Robot `id`'s tip: from its last kept point (if any) to `now`.
    pub(super) fn tip(&self, id: u32, now: Vec2) -> impl Iterator<Item = Vec2> + '_ {
        self.points[id as usize].last().copied().into_iter().chain([now])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kept_points_as_last_sent_and_the_tip_draw_the_whole_trail_to_the_robot() {
        // Enough steps for several thinnings; big enough a swarm for short trails.
        let n = 3000usize;
        let mut trails = Trails::new(n);
        let ids: Vec<u32> = (0..n as u32).rev().collect();
        let mut sent: Vec<Vec<Vec2>> = vec![Vec::new(); n];
        let mut sends = 0;
        for step in 1..=4000u64 {
            let positions: Vec<Vec2> = ids
                .iter()
                .map(|&id| Vec2::new(step as f32 * 0.01, id as f32 + (step % 7) as f32))
                .collect();
            trails.add(step, &ids, &positions);
            if !step.is_multiple_of(TRAIL_EVERY) {
                continue;
            }
            if trails.take_change() {
                sends += 1;
                for &id in &ids {
                    sent[id as usize] = trails.kept(id).to_vec();
                }
            }
            for (&id, &now) in ids.iter().zip(&positions) {
                let mut drawn = sent[id as usize].clone();
                let tip: Vec<Vec2> = trails.tip(id, now).collect();
                assert_eq!(
                    tip.first(),
                    drawn.last().or(Some(&now)),
                    "the tip starts where the trail ends"
                );
                drawn.extend(tip.iter().skip(usize::from(!drawn.is_empty())));
                let mut whole = trails.kept(id).to_vec();
                whole.push(now);
                assert_eq!(drawn, whole, "robot {id} at step {step}");
            }
        }
        // The kept points went on fewer than half of the 200 updates.
        assert!(sends < 100, "{sends} sends");
    }
}
