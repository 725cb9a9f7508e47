//! Obstacles: single shapes, generated groups, and the regions they fill.

use glam::DVec2;
use rand::Rng;

use super::*;

impl Checker<'_> {
    pub(super) fn obstacle(&mut self, path: &FieldPath, spec: &ObstacleSpec) -> Option<ObstacleShape> {
        let shape = match spec {
            ObstacleSpec::Point { at } => self
                .finite(&path.key("at"), at)
                .then(|| ObstacleShape::Point(vec2(*at)))?,
            ObstacleSpec::Disc { centre, radius } => {
                let ok = self.finite(&path.key("centre"), centre);
                (self.positive(&path.key("radius"), *radius, "a disc's radius") && ok).then(|| ObstacleShape::Disc {
                    centre: vec2(*centre),
                    radius: *radius,
                })?
            }
            ObstacleSpec::Polygon { points } => {
                let ring: Vec<DVec2> = points.iter().map(|p| vec2(*p)).collect();
                let flat: Vec<f64> = points.iter().flatten().copied().collect();
                if !self.finite(&path.key("points"), &flat) {
                    return None;
                }
                if ring.len() < 3 || polygon_area(&ring).abs() < 1e-12 {
                    self.fail(
                        &path.key("points"),
                        "a polygon needs at least 3 corners enclosing a non-zero area",
                    );
                    return None;
                }
                ObstacleShape::Polygon(ring)
            }
            ObstacleSpec::Rect { min, max } => {
                if !(self.finite(&path.key("min"), min) && self.finite(&path.key("max"), max)) {
                    return None;
                }
                if !(min[0] < max[0] && min[1] < max[1]) {
                    self.fail(
                        &path.key("max"),
                        "a rect's max corner must lie above and right of its min corner",
                    );
                    return None;
                }
                ObstacleShape::Polygon(vec![
                    DVec2::new(min[0], min[1]),
                    DVec2::new(max[0], min[1]),
                    DVec2::new(max[0], max[1]),
                    DVec2::new(min[0], max[1]),
                ])
            }
            ObstacleSpec::Wall { from, to } => {
                if !(self.finite(&path.key("from"), from) && self.finite(&path.key("to"), to)) {
                    return None;
                }
                if from == to {
                    self.fail(&path.key("to"), "a wall needs two different end points");
                    return None;
                }
                ObstacleShape::Segment(vec2(*from), vec2(*to))
            }
        };
        Some(shape)
    }

    pub(super) fn obstacle_group(
        &mut self,
        path: &FieldPath,
        spec: &ObstacleGroupSpec,
        seed: u64,
        group: usize,
        obstacles: &mut Vec<ObstacleShape>,
    ) {
        let ObstacleGroupSpec::RandomDiscs {
            count,
            radius,
            min,
            max,
        } = spec;
        if *count == 0 {
            self.fail(&path.key("count"), "a group needs at least 1 obstacle");
            return;
        }
        let (lo, hi) = (radius[0], radius[1]);
        let ok_r = self.positive(&path.key("radius"), lo, "the smallest radius");
        if ok_r && !(hi.is_finite() && hi >= lo) {
            self.fail(
                &path.key("radius"),
                "radius = [smallest, largest] needs largest >= smallest",
            );
            return;
        }
        let Some(area) = self.region(path, *min, *max) else {
            return;
        };
        if !ok_r {
            return;
        }
        // Discs cannot cover more than about 90% of a box: fail at once instead of searching for ages.
        let least_area = f64::from(*count) * std::f64::consts::PI * lo * lo;
        if *count > MAX_GROUP_OBSTACLES || least_area > 0.9 * area.size().x * area.size().y {
            self.fail(
                &path.key("count"),
                format!("{count} discs of radius {lo} m or more cannot fit in the box"),
            );
            return;
        }
        let mut rng = derive_stream(seed, group as u64, "obstacle_group");
        let mut placed: Vec<(DVec2, f64)> = Vec::new();
        let mut bins = Bins::new(2.0 * hi);
        let attempts = 200 * (*count as usize) + 1000;
        for _ in 0..attempts {
            if placed.len() == *count as usize {
                break;
            }
            let r = if hi > lo { rng.random_range(lo..hi) } else { lo };
            let c = DVec2::new(
                rng.random_range(area.min.x..area.max.x),
                rng.random_range(area.min.y..area.max.y),
            );
            let clear = bins.near(c).all(|k| {
                let (pc, pr) = placed[k];
                (pc - c).length() > pr + r
            });
            if clear {
                bins.insert(c, placed.len());
                placed.push((c, r));
            }
        }
        if placed.len() < *count as usize {
            self.fail(
                &path.key("count"),
                format!("only {} of {count} discs fit without overlapping", placed.len()),
            );
        }
        obstacles.extend(
            placed
                .into_iter()
                .map(|(centre, radius)| ObstacleShape::Disc { centre, radius }),
        );
    }

    /// A non-empty box given as `min`/`max` under `path`.
    pub(super) fn region(&mut self, path: &FieldPath, min: [f64; 2], max: [f64; 2]) -> Option<Aabb> {
        if !(self.finite(&path.key("min"), &min) && self.finite(&path.key("max"), &max)) {
            return None;
        }
        if !(min[0] < max[0] && min[1] < max[1]) {
            self.fail(
                &path.key("max"),
                "the box's max corner must lie above and right of its min corner",
            );
            return None;
        }
        if !((max[0] - min[0]).is_finite() && (max[1] - min[1]).is_finite()) {
            self.fail(&path.key("max"), "the box is too large to sample from");
            return None;
        }
        Some(Aabb {
            min: vec2(min),
            max: vec2(max),
        })
    }
}

fn polygon_area(ring: &[DVec2]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|i| ring[i].x * ring[(i + 1) % n].y - ring[(i + 1) % n].x * ring[i].y)
        .sum::<f64>()
        / 2.0
}
