//! Pure pursuit along a polyline route.

use swarmsim_core::geometry::closest_point_on_segment;
use swarmsim_core::prelude::*;

/// Where to aim: the route point `ahead` metres past the point of segment
/// `segment` (or a later one) nearest to `p`; returns it and the new segment.
pub fn pursuit_target(route: &[DVec2], closed: bool, segment: usize, p: DVec2, ahead: f64) -> (DVec2, usize) {
    let n = route.len();
    let segments = if closed { n } else { n - 1 };
    let seg_end = |s: usize| (route[s % n], route[(s + 1) % n]);
    // Advance while the next segment is nearer (only forward, so a crossing
    // figure-eight never jumps to the other strand).
    let mut s = segment.min(segments - 1);
    let distance = |s: usize| {
        let (a, b) = seg_end(s);
        (closest_point_on_segment(p, a, b) - p).length()
    };
    for _ in 0..segments {
        let next = if closed {
            (s + 1) % segments
        } else {
            (s + 1).min(segments - 1)
        };
        if next == s || distance(next) > distance(s) {
            break;
        }
        s = next;
    }
    let (a, b) = seg_end(s);
    let mut point = closest_point_on_segment(p, a, b);
    let mut left = ahead;
    let mut k = s;
    loop {
        let (_, b) = seg_end(k);
        let step = (b - point).length();
        if step >= left {
            return (point + (b - point) / step * left, s);
        }
        left -= step;
        point = b;
        k += 1;
        if !closed && k >= segments {
            return (route[n - 1], s);
        }
    }
}

/// A figure-eight of two circles of radius `r`, centres `2 a` apart along x
/// about `centre`, joined by two straights crossing at the centre; `per_arc`
/// points on each loop.
pub fn figure_eight(centre: DVec2, a: f64, r: f64, per_arc: usize) -> Vec<DVec2> {
    let phi = math::asin(r / a);
    // Tangent lines through the centre touch the right circle at angles
    // +-(pi/2 + phi); the loop runs clockwise round its far side between them.
    let first = std::f64::consts::FRAC_PI_2 + phi;
    let sweep = std::f64::consts::PI + 2.0 * phi;
    let right: Vec<DVec2> = (0..=per_arc)
        .map(|i| centre + DVec2::new(a, 0.0) + unit(first - sweep * i as f64 / per_arc as f64) * r)
        .collect();
    // The left loop is its mirror image, run anticlockwise; the straights join them.
    let left = right.iter().map(|p| DVec2::new(2.0 * centre.x - p.x, p.y));
    right.iter().copied().chain(left).collect()
}
