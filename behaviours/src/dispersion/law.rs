//! One robot's step under the dispersion law, from what it can see.

use swarmsim_core::geometry::Aabb;
use swarmsim_core::prelude::*;

use super::Phi;
use crate::point_control::cap_length;

/// The law's settings (w = -1 coverage, w = +1 convergence).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Law {
    /// The sign w: -1 spreads the swarm (coverage), +1 gathers it (convergence).
    pub w: f64,
    /// The kernel phi(d) weighting each offset to another robot.
    pub phi: Phi,
    /// c in the law: the step is c times the weighted sum of offsets, before the v_max dt cap.
    pub gain: f64,
    /// Neighbours within this distance count for the local kernel (walls within half of it), m.
    pub sensing_radius: f64,
    /// Smallest gap to keep to other bodies, obstacles and walls, m.
    pub separation: f64,
    /// Gather here, not at the centroid (convergence only).
    pub rendezvous: Option<DVec2>,
    /// Walls and obstacles push like mirror-image robots (coverage: the gas's container).
    pub walls_push: bool,
}

/// What one robot sees this step.
pub struct Neighbourhood<'a> {
    /// This robot's centre, m.
    pub position: DVec2,
    /// This robot's body circumradius, m.
    pub radius: f64,
    /// Every robot under this law (self included), in id order: for phi = d.
    pub all: &'a [DVec2],
    /// The sum of `all`, for phi = 1.
    pub all_sum: DVec2,
    /// Other robots' (centre, radius) within reach of `position`.
    pub near: &'a [(DVec2, f64)],
    /// The nearest point of each obstacle within reach.
    pub obstacle_points: &'a [DVec2],
    /// The arena, when it has walls.
    pub walls: Option<Aabb>,
}

/// The displacement this step, at most `max_step` long.
pub fn step(law: &Law, nb: &Neighbourhood, max_step: f64) -> DVec2 {
    let p = nb.position;
    // A wall pushes within half the sensing radius (its mirror image is twice
    // as far) and is kept clear of within the separation; the margin keeps
    // every wall either test could use.
    let wall_reach = (0.5 * law.sensing_radius).max(law.separation + nb.radius) * (1.0 + 1e-9);
    let walls = NearWalls::within(nb, wall_reach);
    let n = nb.all.len() as f64;
    let pull = match (law.rendezvous, law.phi) {
        (Some(r), _) => (r - p) * (n - 1.0).max(1.0),
        (None, Phi::Centroid) => nb.all_sum - p * n,
        (None, Phi::Linear) => nb.all.iter().map(|q| (*q - p) * (*q - p).length()).sum(),
        (None, Phi::InverseSquare) => {
            let mut sum = DVec2::ZERO;
            let r2 = law.sensing_radius * law.sensing_radius;
            for (q, _) in nb.near {
                let d = *q - p;
                let d2 = d.length_squared();
                if d2 > 0.0 && d2 < r2 {
                    sum += d / d2;
                }
            }
            if law.walls_push {
                // A wall or obstacle at distance s acts as a robot mirrored behind it, at 2 s.
                for q in surface_points(nb, &walls) {
                    let d = (q - p) * 2.0;
                    let d2 = d.length_squared();
                    if d2 > 0.0 && d2 < r2 {
                        sum += d / d2;
                    }
                }
            }
            sum
        }
    };
    let mut delta = cap_length(pull * (law.gain * law.w), max_step);
    // Never step into a body, obstacle or wall closer than the separation; back off from one inside it.
    // A squared test first (with a margin, so it never skips a body the exact
    // test would keep) spares the square root for the many bodies further away.
    let mut keep_clear = |towards: DVec2, other_radius: f64| {
        let d2 = towards.length_squared();
        let reach = law.separation + nb.radius + other_radius;
        if d2 > reach * reach * (1.0 + 1e-9) {
            return;
        }
        let len = d2.sqrt();
        let gap = len - nb.radius - other_radius;
        if len == 0.0 || gap >= law.separation {
            return;
        }
        let normal = towards / len;
        let inward = delta.dot(normal);
        if inward > 0.0 {
            delta -= normal * inward;
        }
        delta -= normal * ((law.separation - gap) * 0.5).min(max_step);
    };
    for (q, r) in nb.near {
        keep_clear(*q - p, *r);
    }
    for q in surface_points(nb, &walls) {
        keep_clear(q - p, 0.0);
    }
    cap_length(delta, max_step)
}

/// Nearest obstacle points, then the nearest point of each wall within `reach`.
fn surface_points<'a>(nb: &'a Neighbourhood, walls: &'a NearWalls) -> impl Iterator<Item = DVec2> + 'a {
    nb.obstacle_points
        .iter()
        .copied()
        .chain(walls.points[..walls.count].iter().copied())
}

/// The nearest points of the walls within some distance of a robot (at most four).
struct NearWalls {
    points: [DVec2; 4],
    count: usize,
}

impl NearWalls {
    /// Walls further than `reach` neither push (their mirror image is out of
    /// sensing range) nor need keeping clear of, so they are left out before
    /// any vector work; the order of those kept is unchanged.
    fn within(nb: &Neighbourhood, reach: f64) -> Self {
        let mut walls = Self {
            points: [DVec2::ZERO; 4],
            count: 0,
        };
        if let Some(b) = nb.walls {
            let p = nb.position;
            for (q, distance) in [
                (DVec2::new(b.min.x, p.y), p.x - b.min.x),
                (DVec2::new(b.max.x, p.y), b.max.x - p.x),
                (DVec2::new(p.x, b.min.y), p.y - b.min.y),
                (DVec2::new(p.x, b.max.y), b.max.y - p.y),
            ] {
                if distance.abs() <= reach {
                    walls.points[walls.count] = q;
                    walls.count += 1;
                }
            }
        }
        walls
    }
}
