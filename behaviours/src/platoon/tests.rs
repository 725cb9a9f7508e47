use swarmsim_core::prelude::*;

use super::route::{figure_eight, pursuit_target};
use super::slot_offsets;

#[test]
fn figure_eight_loops_are_circles_joined_through_the_centre() {
    let route = figure_eight(DVec2::new(10.0, 7.0), 4.0, 2.0, 48);
    assert_eq!(route.len(), 98);
    for p in &route[..49] {
        assert!(((*p - DVec2::new(14.0, 7.0)).length() - 2.0).abs() < 1e-9);
    }
    // The straight from the right loop's end to the left loop's start passes through the centre.
    let (a, b) = (route[48], route[49]);
    let mid = (a + b) / 2.0;
    assert!((mid - DVec2::new(10.0, 7.0)).length() < 1e-9, "{mid}");
}

#[test]
fn pursuit_aims_ahead_along_the_route() {
    let route = [DVec2::new(0.0, 0.0), DVec2::new(10.0, 0.0), DVec2::new(10.0, 10.0)];
    let (target, segment) = pursuit_target(&route, false, 0, DVec2::new(2.0, 0.5), 1.0);
    assert_eq!(segment, 0);
    assert!((target - DVec2::new(3.0, 0.0)).length() < 1e-12);
    let (target, segment) = pursuit_target(&route, false, 0, DVec2::new(9.8, 0.1), 1.0);
    assert_eq!(segment, 0);
    assert!((target - DVec2::new(10.0, 0.8)).length() < 1e-12, "{target}");
}

#[test]
fn four_slots_are_the_square_corners() {
    let slots = slot_offsets(4, 0.5);
    for s in &slots {
        assert_eq!(s.abs(), DVec2::splat(0.5));
    }
    assert_eq!(slot_offsets(6, 0.5)[4], DVec2::new(-0.5, 0.5));
}
