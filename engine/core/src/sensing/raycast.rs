//! Ray casts against the engine's shapes: the distance along a unit ray to
//! the first surface, 0 when the ray starts inside a solid.

use glam::DVec2;

use crate::geometry::{Aabb, Footprint, ObstacleShape, PlacedBody, point_in_polygon, rotate};

/// Point obstacles have no size; sonar sees them as discs of this radius, m.
pub const POINT_ECHO_RADIUS: f64 = 0.05;

fn cross(a: DVec2, b: DVec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Distance along `dir` (unit) from `origin` to the circle, if the ray meets it.
pub fn ray_disc(origin: DVec2, dir: DVec2, centre: DVec2, radius: f64) -> Option<f64> {
    let oc = origin - centre;
    let c = oc.length_squared() - radius * radius;
    if c <= 0.0 {
        return Some(0.0);
    }
    let b = oc.dot(dir);
    if b >= 0.0 {
        return None; // outside and heading away
    }
    let disc = b * b - c;
    (disc >= 0.0).then(|| -b - disc.sqrt())
}

/// Distance along `dir` from `origin` to segment `a..b`, if the ray crosses it.
pub fn ray_segment(origin: DVec2, dir: DVec2, a: DVec2, b: DVec2) -> Option<f64> {
    let e = b - a;
    let denom = cross(dir, e);
    if denom == 0.0 {
        return None; // parallel (a grazing ray along the wall sees its end faces elsewhere)
    }
    let ao = a - origin;
    let t = cross(ao, e) / denom;
    let s = cross(ao, dir) / denom;
    (t >= 0.0 && (0.0..=1.0).contains(&s)).then_some(t)
}

/// Nearest crossing of a closed ring of edges, 0 from inside it.
fn ray_ring(origin: DVec2, dir: DVec2, ring: &[DVec2]) -> Option<f64> {
    if point_in_polygon(origin, ring) {
        return Some(0.0);
    }
    ray_edges(origin, dir, ring)
}

/// Nearest crossing of a closed ring's edges (no inside test).
fn ray_edges(origin: DVec2, dir: DVec2, ring: &[DVec2]) -> Option<f64> {
    let mut best: Option<f64> = None;
    for i in 0..ring.len() {
        if let Some(t) = ray_segment(origin, dir, ring[i], ring[(i + 1) % ring.len()]) {
            best = Some(best.map_or(t, |b| b.min(t)));
        }
    }
    best
}

/// Distance along the ray to a robot's body, 0 from inside it. A box is
/// tested in its own frame, slab by slab: a quarter of the work of crossing
/// its four edges in the world.
pub fn ray_body(origin: DVec2, dir: DVec2, body: &PlacedBody) -> Option<f64> {
    let (front, back, half_width) = match body.body {
        Footprint::Disc { radius } => return ray_disc(origin, dir, body.position, radius),
        Footprint::Rect {
            front,
            back,
            half_width,
        } => (front, back, half_width),
    };
    let (o, d) = (body.to_body_frame(origin - body.position), body.to_body_frame(dir));
    let (mut near, mut far) = (f64::NEG_INFINITY, f64::INFINITY);
    for (o, d, lo, hi) in [(o.x, d.x, -back, front), (o.y, d.y, -half_width, half_width)] {
        if d == 0.0 {
            if o < lo || o > hi {
                return None; // parallel to this slab and outside it
            }
        } else {
            let (a, b) = ((lo - o) / d, (hi - o) / d);
            near = near.max(a.min(b));
            far = far.min(a.max(b));
        }
    }
    (near <= far && far >= 0.0).then_some(near.max(0.0))
}

/// Distance to an obstacle's surface along the ray.
pub fn ray_obstacle(origin: DVec2, dir: DVec2, shape: &ObstacleShape) -> Option<f64> {
    match shape {
        ObstacleShape::Point(p) => ray_disc(origin, dir, *p, POINT_ECHO_RADIUS),
        ObstacleShape::Disc { centre, radius } => ray_disc(origin, dir, *centre, *radius),
        ObstacleShape::Polygon(ring) => ray_ring(origin, dir, ring),
        ObstacleShape::Segment(a, b) => ray_segment(origin, dir, *a, *b),
    }
}

/// Distance from `origin` (inside the box) to its boundary along the ray.
pub fn ray_box_exit(origin: DVec2, dir: DVec2, bounds: &Aabb) -> f64 {
    let exit = |o: f64, d: f64, lo: f64, hi: f64| {
        if d > 0.0 {
            (hi - o) / d
        } else if d < 0.0 {
            (lo - o) / d
        } else {
            f64::INFINITY
        }
    };
    exit(origin.x, dir.x, bounds.min.x, bounds.max.x)
        .min(exit(origin.y, dir.y, bounds.min.y, bounds.max.y))
        .max(0.0)
}

/// A mount's world origin and central direction on a robot at `position`, `heading`.
pub fn mount_ray(position: DVec2, heading: f64, offset: DVec2, mount_heading: f64) -> (DVec2, f64) {
    (position + rotate(offset, heading), heading + mount_heading)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_hits_at_the_near_surface_and_misses_behind() {
        let t = ray_disc(DVec2::ZERO, DVec2::X, DVec2::new(3.0, 0.0), 0.5).unwrap();
        assert!((t - 2.5).abs() < 1e-12);
        assert_eq!(ray_disc(DVec2::ZERO, -DVec2::X, DVec2::new(3.0, 0.0), 0.5), None);
        assert_eq!(ray_disc(DVec2::ZERO, DVec2::Y, DVec2::new(3.0, 0.0), 0.5), None);
        assert_eq!(
            ray_disc(DVec2::new(3.1, 0.0), DVec2::X, DVec2::new(3.0, 0.0), 0.5),
            Some(0.0)
        );
    }

    #[test]
    fn segment_and_polygon() {
        let t = ray_segment(DVec2::ZERO, DVec2::X, DVec2::new(2.0, -1.0), DVec2::new(2.0, 1.0)).unwrap();
        assert!((t - 2.0).abs() < 1e-12);
        assert_eq!(
            ray_segment(DVec2::ZERO, DVec2::X, DVec2::new(2.0, 0.5), DVec2::new(2.0, 1.0)),
            None
        );
        let square = ObstacleShape::Polygon(vec![
            DVec2::new(1.0, -1.0),
            DVec2::new(3.0, -1.0),
            DVec2::new(3.0, 1.0),
            DVec2::new(1.0, 1.0),
        ]);
        assert!((ray_obstacle(DVec2::ZERO, DVec2::X, &square).unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(ray_obstacle(DVec2::new(2.0, 0.0), DVec2::X, &square), Some(0.0));
    }

    #[test]
    fn a_box_body_is_hit_where_its_edges_are_crossed() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let rect = Footprint::Rect {
            front: 0.2,
            back: 0.25,
            half_width: 0.19,
        };
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..20_000 {
            let body = PlacedBody::new(rect, DVec2::new(1.0, -0.5), rng.random_range(-3.2..3.2));
            let origin = DVec2::new(rng.random_range(-1.0..3.0), rng.random_range(-2.5..1.5));
            let dir = crate::geometry::unit(rng.random_range(-3.2..3.2));
            let want = if body.distance_to_point(origin) <= 0.0 {
                Some(0.0)
            } else {
                ray_edges(origin, dir, &body.corners().unwrap())
            };
            match (ray_body(origin, dir, &body), want) {
                (Some(got), Some(want)) => {
                    assert!((got - want).abs() < 1e-9, "{got} vs {want}");
                    hits += 1;
                }
                (None, None) => misses += 1,
                other => panic!("{other:?} from {origin} along {dir}"),
            }
        }
        assert!(hits > 1000 && misses > 1000, "{hits} hits, {misses} misses");
        // Axis-aligned rays take the parallel-slab path.
        let square = PlacedBody::new(rect, DVec2::ZERO, 0.0);
        assert_eq!(ray_body(DVec2::new(-1.0, 0.0), DVec2::X, &square), Some(0.75));
        assert_eq!(ray_body(DVec2::new(-1.0, 0.3), DVec2::X, &square), None);
        let disc = PlacedBody::new(Footprint::Disc { radius: 0.5 }, DVec2::new(3.0, 0.0), 1.0);
        assert_eq!(ray_body(DVec2::ZERO, DVec2::X, &disc), Some(2.5));
    }

    #[test]
    fn box_exit_is_the_distance_to_the_wall_ahead() {
        let arena = Aabb {
            min: DVec2::ZERO,
            max: DVec2::new(10.0, 4.0),
        };
        assert!((ray_box_exit(DVec2::new(1.0, 1.0), DVec2::X, &arena) - 9.0).abs() < 1e-12);
        let diag = DVec2::new(1.0, 1.0).normalize();
        assert!((ray_box_exit(DVec2::new(1.0, 1.0), diag, &arena) - 3.0 * 2f64.sqrt()).abs() < 1e-12);
    }
}
