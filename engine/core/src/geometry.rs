//! Planar geometry in f64: shapes, signed distances and the small helpers every
//! behaviour needs. Kept exact and branch-light so results are identical on
//! every thread count; no crate dependency because the shapes here are four
//! primitives whose distance functions are a few lines each (see docs/architecture.md).

use crate::math;
use glam::DVec2;
use serde::{Deserialize, Serialize};

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    // Headings are wrapped every step, so angles are nearly always in range
    // or one turn out: those skip fmod (a call) and give the same bits, since
    // a - TAU is exact for a in [TAU / 2, 2 TAU] (Sterbenz), as fmod is.
    if a > -PI && a <= PI {
        return a;
    }
    if a > PI && a < 2.0 * TAU && a - TAU <= PI {
        return a - TAU;
    }
    if a > -TAU && a <= -PI {
        return a + TAU;
    }
    let mut r = a % TAU;
    if r <= -PI {
        r += TAU;
    } else if r > PI {
        r -= TAU;
    }
    r
}

/// Unit vector at `heading` radians.
pub fn unit(heading: f64) -> DVec2 {
    let (s, c) = math::sin_cos(heading);
    DVec2::new(c, s)
}

/// Rotates `v` by `heading` radians.
pub fn rotate(v: DVec2, heading: f64) -> DVec2 {
    rotate_by(v, math::sin_cos(heading))
}

/// Rotates `v` by the angle whose (sine, cosine) is given: for turning many
/// vectors by one heading with one `sin_cos`.
pub fn rotate_by(v: DVec2, (sin, cos): (f64, f64)) -> DVec2 {
    DVec2::new(cos * v.x - sin * v.y, sin * v.x + cos * v.y)
}

/// Distance from point `p` to segment `a..b`.
pub fn point_segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    (p - closest_point_on_segment(p, a, b)).length()
}

/// The point of segment `a..b` nearest to `p`.
pub fn closest_point_on_segment(p: DVec2, a: DVec2, b: DVec2) -> DVec2 {
    let ab = b - a;
    let len2 = ab.length_squared();
    if len2 == 0.0 {
        return a;
    }
    let t = ((p - a).dot(ab) / len2).clamp(0.0, 1.0);
    a + ab * t
}

fn cross(a: DVec2, b: DVec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Whether segments `a..b` and `c..d` intersect (touching counts).
pub fn segments_intersect(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let d1 = cross(b - a, c - a);
    let d2 = cross(b - a, d - a);
    let d3 = cross(d - c, a - c);
    let d4 = cross(d - c, b - c);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    let on = |p: DVec2, q: DVec2, r: DVec2, o: f64| {
        o == 0.0 && r.x >= p.x.min(q.x) && r.x <= p.x.max(q.x) && r.y >= p.y.min(q.y) && r.y <= p.y.max(q.y)
    };
    on(a, b, c, d1) || on(a, b, d, d2) || on(c, d, a, d3) || on(c, d, b, d4)
}

/// Distance between segments `a..b` and `c..d` (0 when they cross).
pub fn segment_segment_distance(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> f64 {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    point_segment_distance(a, c, d)
        .min(point_segment_distance(b, c, d))
        .min(point_segment_distance(c, a, b))
        .min(point_segment_distance(d, a, b))
}

/// Even-odd point-in-polygon test (polygon given as a closed ring of vertices).
pub fn point_in_polygon(p: DVec2, ring: &[DVec2]) -> bool {
    let mut inside = false;
    let n = ring.len();
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (ring[i], ring[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Corner with the smallest x and y, m.
    pub min: DVec2,
    /// Corner with the largest x and y, m.
    pub max: DVec2,
}

impl Aabb {
    /// The square reaching `radius` from `centre` on every side.
    pub fn around(centre: DVec2, radius: f64) -> Self {
        Self {
            min: centre - DVec2::splat(radius),
            max: centre + DVec2::splat(radius),
        }
    }

    /// The smallest box holding every point (an inverted, empty box for none).
    pub fn of_points(points: &[DVec2]) -> Self {
        let mut b = Self {
            min: DVec2::splat(f64::INFINITY),
            max: DVec2::splat(f64::NEG_INFINITY),
        };
        for p in points {
            b.min = b.min.min(*p);
            b.max = b.max.max(*p);
        }
        b
    }

    /// The box grown by `by` on every side.
    pub fn expanded(self, by: f64) -> Self {
        Self {
            min: self.min - DVec2::splat(by),
            max: self.max + DVec2::splat(by),
        }
    }

    /// Whether `p` lies inside the box or on its edge.
    pub fn contains(&self, p: DVec2) -> bool {
        p.x >= self.min.x && p.y >= self.min.y && p.x <= self.max.x && p.y <= self.max.y
    }

    /// Width and height.
    pub fn size(&self) -> DVec2 {
        self.max - self.min
    }
}

/// A robot's body in its own frame: x forward, y to the left, origin at the
/// point the unicycle model moves (the wheel axle centre for a P3-DX).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Footprint {
    /// A disc centred on the origin.
    Disc {
        /// Radius, m.
        radius: f64,
    },
    /// A rectangle reaching `front` ahead of the origin, `back` behind it and
    /// `half_width` to each side.
    Rect {
        /// Reach ahead of the origin, m.
        front: f64,
        /// Reach behind the origin, m.
        back: f64,
        /// Reach to each side of the origin, m.
        half_width: f64,
    },
}

impl Footprint {
    /// Radius of the smallest origin-centred disc containing the body.
    pub fn circumradius(&self) -> f64 {
        match *self {
            Footprint::Disc { radius } => radius,
            Footprint::Rect {
                front,
                back,
                half_width,
            } => math::hypot(front.max(back), half_width),
        }
    }

    /// Corners in the world for a body at `position` facing `heading`
    /// (counter-clockwise from front-left); `None` for a disc.
    pub fn corners(&self, position: DVec2, heading: f64) -> Option<[DVec2; 4]> {
        PlacedBody::new(*self, position, heading).corners()
    }

    /// Signed distance from world point `p` to the body's perimeter (negative inside).
    pub fn distance_to_point(&self, position: DVec2, heading: f64, p: DVec2) -> f64 {
        PlacedBody::new(*self, position, heading).distance_to_point(p)
    }

    /// Distance between two bodies (0 when they touch or overlap).
    pub fn distance_to_body(
        &self,
        position: DVec2,
        heading: f64,
        other: &Footprint,
        other_position: DVec2,
        other_heading: f64,
    ) -> f64 {
        PlacedBody::new(*self, position, heading).distance_to_body(&PlacedBody::new(
            *other,
            other_position,
            other_heading,
        ))
    }
}

/// A body placed in the world, with its heading's sine and cosine worked out
/// once: a box body's distance tests turn points and corners many times over,
/// and one `sin_cos` per placement (not per turn) was a tenth of a sonar step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacedBody {
    /// The body's shape in its own frame.
    pub body: Footprint,
    /// Where the body's origin is in the world, m.
    pub position: DVec2,
    /// (sin, cos) of the heading. A disc looks the same whichever way it
    /// faces, so it is left unturned, (0, 1), and costs no `sin_cos`.
    pub turn: (f64, f64),
}

impl PlacedBody {
    /// `body` with its origin at `position`, facing `heading` radians.
    pub fn new(body: Footprint, position: DVec2, heading: f64) -> Self {
        let turn = match body {
            Footprint::Disc { .. } => (0.0, 1.0),
            Footprint::Rect { .. } => math::sin_cos(heading),
        };
        Self { body, position, turn }
    }

    /// World vector `v` in the body's own frame (x forward, y to the left).
    pub fn to_body_frame(&self, v: DVec2) -> DVec2 {
        let (sin, cos) = self.turn;
        rotate_by(v, (-sin, cos))
    }

    /// Corners in the world, counter-clockwise from front-left; `None` for a disc.
    pub fn corners(&self) -> Option<[DVec2; 4]> {
        match self.body {
            Footprint::Disc { .. } => None,
            Footprint::Rect {
                front,
                back,
                half_width,
            } => {
                let local = [
                    DVec2::new(front, half_width),
                    DVec2::new(-back, half_width),
                    DVec2::new(-back, -half_width),
                    DVec2::new(front, -half_width),
                ];
                Some(local.map(|c| self.position + rotate_by(c, self.turn)))
            }
        }
    }

    /// Signed distance from world point `p` to the perimeter (negative inside).
    #[inline]
    pub fn distance_to_point(&self, p: DVec2) -> f64 {
        match self.body {
            Footprint::Disc { radius } => (p - self.position).length() - radius,
            Footprint::Rect {
                front,
                back,
                half_width,
            } => {
                let local = self.to_body_frame(p - self.position);
                // Box centred at ((front - back) / 2, 0) with half extents.
                let hx = 0.5 * (front + back);
                let cx = 0.5 * (front - back);
                let q = DVec2::new((local.x - cx).abs() - hx, local.y.abs() - half_width);
                let outside = q.max(DVec2::ZERO).length();
                let inside = q.x.max(q.y).min(0.0);
                outside + inside
            }
        }
    }

    /// Distance from segment `a..b` to the body (0 when they touch or overlap).
    pub fn distance_to_segment(&self, a: DVec2, b: DVec2) -> f64 {
        match (self.body, self.corners()) {
            (Footprint::Disc { radius }, _) => (point_segment_distance(self.position, a, b) - radius).max(0.0),
            (_, Some(c)) => {
                if self.distance_to_point(a) <= 0.0 {
                    return 0.0;
                }
                let mut d = f64::INFINITY;
                for i in 0..4 {
                    d = d.min(segment_segment_distance(a, b, c[i], c[(i + 1) % 4]));
                }
                d
            }
            (Footprint::Rect { .. }, None) => unreachable!("a box always has corners"),
        }
    }

    /// Distance between two bodies (0 when they touch or overlap).
    pub fn distance_to_body(&self, other: &PlacedBody) -> f64 {
        match (self.corners(), other.body) {
            (_, Footprint::Disc { radius }) => (self.distance_to_point(other.position) - radius).max(0.0),
            (None, _) => other.distance_to_body(self),
            (Some(c), _) => {
                // A body wholly inside the other touches none of its edges: check corners both ways.
                let inside = other
                    .corners()
                    .is_some_and(|oc| oc.iter().any(|p| self.distance_to_point(*p) <= 0.0));
                if inside {
                    return 0.0;
                }
                let mut d = f64::INFINITY;
                for i in 0..4 {
                    d = d.min(other.distance_to_segment(c[i], c[(i + 1) % 4]));
                }
                d
            }
        }
    }
}

/// A static obstacle's shape in the world frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ObstacleShape {
    /// A point on an obstacle's periphery, as the seed cases give them.
    Point(DVec2),
    /// A solid disc.
    Disc {
        /// Centre in the world frame, m.
        centre: DVec2,
        /// Radius, m.
        radius: f64,
    },
    /// A closed polygon (any simple polygon; the ring is not repeated at the end).
    Polygon(Vec<DVec2>),
    /// A wall segment of zero thickness.
    Segment(DVec2, DVec2),
}

impl ObstacleShape {
    /// The obstacle's bounding box.
    pub fn aabb(&self) -> Aabb {
        match self {
            ObstacleShape::Point(p) => Aabb::around(*p, 0.0),
            ObstacleShape::Disc { centre, radius } => Aabb::around(*centre, *radius),
            ObstacleShape::Polygon(ring) => Aabb::of_points(ring),
            ObstacleShape::Segment(a, b) => Aabb::of_points(&[*a, *b]),
        }
    }

    /// The obstacle as a disc (centre, radius) when it is one: a point or a disc.
    #[inline]
    pub fn as_disc(&self) -> Option<(DVec2, f64)> {
        match self {
            ObstacleShape::Point(p) => Some((*p, 0.0)),
            ObstacleShape::Disc { centre, radius } => Some((*centre, *radius)),
            _ => None,
        }
    }

    /// Distance from a world point to the obstacle (0 inside it).
    pub fn distance_to_point(&self, p: DVec2) -> f64 {
        self.nearest_point(p).map_or(0.0, |q| (p - q).length())
    }

    /// The obstacle point nearest to `p`, or `None` when `p` is inside it.
    pub fn nearest_point(&self, p: DVec2) -> Option<DVec2> {
        match self {
            ObstacleShape::Point(q) => Some(*q),
            ObstacleShape::Disc { centre, radius } => {
                let d = p - *centre;
                let len = d.length();
                if len <= *radius {
                    None
                } else {
                    Some(*centre + d * (*radius / len))
                }
            }
            ObstacleShape::Polygon(ring) => {
                if point_in_polygon(p, ring) {
                    return None;
                }
                let mut best = ring[0];
                let mut best_d = f64::INFINITY;
                for i in 0..ring.len() {
                    let q = closest_point_on_segment(p, ring[i], ring[(i + 1) % ring.len()]);
                    let d = (p - q).length_squared();
                    if d < best_d {
                        best_d = d;
                        best = q;
                    }
                }
                Some(best)
            }
            ObstacleShape::Segment(a, b) => Some(closest_point_on_segment(p, *a, *b)),
        }
    }

    /// Distance from the obstacle to a robot body (0 when they touch or overlap).
    pub fn distance_to_body(&self, body: &Footprint, position: DVec2, heading: f64) -> f64 {
        self.distance_to_placed(&PlacedBody::new(*body, position, heading))
    }

    /// Distance from the obstacle to a placed body (0 when they touch or overlap).
    #[inline]
    pub fn distance_to_placed(&self, body: &PlacedBody) -> f64 {
        // Discs, the common obstacle, inline into the caller's loop.
        match self {
            ObstacleShape::Disc { centre, radius } => (body.distance_to_point(*centre) - radius).max(0.0),
            _ => self.distance_to_placed_other(body),
        }
    }

    fn distance_to_placed_other(&self, body: &PlacedBody) -> f64 {
        match self {
            ObstacleShape::Point(q) => body.distance_to_point(*q).max(0.0),
            ObstacleShape::Disc { .. } => unreachable!("discs are measured inline"),
            ObstacleShape::Segment(a, b) => body.distance_to_segment(*a, *b),
            ObstacleShape::Polygon(ring) => {
                if point_in_polygon(body.position, ring) {
                    return 0.0;
                }
                let mut d = f64::INFINITY;
                for i in 0..ring.len() {
                    d = d.min(body.distance_to_segment(ring[i], ring[(i + 1) % ring.len()]));
                }
                d
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fmod-free paths must give exactly what the general one gives.
    fn wrap_by_fmod(a: f64) -> f64 {
        let two_pi = std::f64::consts::TAU;
        let mut r = a % two_pi;
        if r <= -std::f64::consts::PI {
            r += two_pi;
        } else if r > std::f64::consts::PI {
            r -= two_pi;
        }
        r
    }

    #[test]
    fn wrap_angle_shortcuts_match_fmod_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let tau = std::f64::consts::TAU;
        let mut cases: Vec<f64> = (0..20_000).map(|_| rng.random_range(-15.0..15.0)).collect();
        for k in -4..=4 {
            let edge = f64::from(k) * std::f64::consts::PI;
            cases.extend([edge, edge.next_up(), edge.next_down(), f64::from(k) * tau]);
        }
        for a in cases {
            assert_eq!(wrap_angle(a).to_bits(), wrap_by_fmod(a).to_bits(), "{a}");
        }
    }

    #[test]
    fn wrap_angle_stays_in_range() {
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-15);
        assert!((wrap_angle(7.0) - (7.0 - std::f64::consts::TAU)).abs() < 1e-12);
    }

    #[test]
    fn rect_point_distance_matches_hand_values() {
        let body = Footprint::Rect {
            front: 0.2,
            back: 0.3,
            half_width: 0.2,
        };
        // Straight ahead, 1 m from the origin: 0.8 m from the front face.
        assert!((body.distance_to_point(DVec2::ZERO, 0.0, DVec2::new(1.0, 0.0)) - 0.8).abs() < 1e-12);
        // Rotated by 90 degrees the front faces +y.
        let d = body.distance_to_point(DVec2::ZERO, std::f64::consts::FRAC_PI_2, DVec2::new(0.0, 1.0));
        assert!((d - 0.8).abs() < 1e-12);
        // Inside is negative.
        assert!(body.distance_to_point(DVec2::ZERO, 0.0, DVec2::new(0.0, 0.1)) < 0.0);
        // Diagonal from the front-left corner.
        let d = body.distance_to_point(DVec2::ZERO, 0.0, DVec2::new(0.5, 0.6));
        assert!((d - math::hypot(0.3f64, 0.4)).abs() < 1e-12);
    }

    #[test]
    fn body_distances_are_symmetric_and_zero_on_overlap() {
        let a = Footprint::Rect {
            front: 0.2,
            back: 0.2,
            half_width: 0.1,
        };
        let b = Footprint::Disc { radius: 0.1 };
        let d1 = a.distance_to_body(DVec2::ZERO, 0.3, &b, DVec2::new(1.0, 0.2), 0.0);
        let d2 = b.distance_to_body(DVec2::new(1.0, 0.2), 0.0, &a, DVec2::ZERO, 0.3);
        assert!((d1 - d2).abs() < 1e-12);
        let r1 = a.distance_to_body(DVec2::ZERO, 0.0, &a, DVec2::new(0.5, 0.0), 0.0);
        assert!((r1 - 0.1).abs() < 1e-12);
        assert_eq!(
            a.distance_to_body(DVec2::ZERO, 0.0, &a, DVec2::new(0.3, 0.05), 1.0),
            0.0
        );
    }

    #[test]
    fn obstacle_distances() {
        let square = ObstacleShape::Polygon(vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ]);
        assert_eq!(square.distance_to_point(DVec2::new(0.5, 0.5)), 0.0);
        assert!((square.distance_to_point(DVec2::new(2.0, 0.5)) - 1.0).abs() < 1e-12);
        let disc = Footprint::Disc { radius: 0.25 };
        assert!((square.distance_to_body(&disc, DVec2::new(2.0, 0.5), 0.0) - 0.75).abs() < 1e-12);
        let wall = ObstacleShape::Segment(DVec2::new(0.0, -1.0), DVec2::new(0.0, 1.0));
        let rect = Footprint::Rect {
            front: 0.2,
            back: 0.3,
            half_width: 0.2,
        };
        // Facing the wall from 1 m away: 0.8 m clearance from the front face.
        assert!((wall.distance_to_body(&rect, DVec2::new(-1.0, 0.0), 0.0) - 0.8).abs() < 1e-12);
    }
}
