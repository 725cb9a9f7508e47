use swarmsim_core::geometry::Aabb;
use swarmsim_core::prelude::*;

use super::law::{Law, Neighbourhood, step};
use super::measures::CoverageGrid;
use super::{Convergence, Coverage, Phi};

fn pair(law: &Law, gap: f64) -> DVec2 {
    let all = [DVec2::ZERO, DVec2::new(gap, 0.0)];
    let near = [(DVec2::new(gap, 0.0), 0.1)];
    step(
        law,
        &Neighbourhood {
            position: DVec2::ZERO,
            radius: 0.1,
            all: &all,
            all_sum: all.iter().copied().sum(),
            near: &near,
            obstacle_points: &[],
            walls: None,
        },
        0.05,
    )
}

#[test]
fn coverage_pushes_apart_and_convergence_pulls_together() {
    for phi in [Phi::Centroid, Phi::Linear, Phi::InverseSquare] {
        let spread = Coverage {
            phi,
            ..Default::default()
        }
        .law();
        let gather = Convergence {
            phi,
            ..Default::default()
        }
        .law();
        assert!(pair(&spread, 1.0).x < 0.0, "{phi:?}");
        assert!(pair(&gather, 1.0).x > 0.0, "{phi:?}");
    }
}

#[test]
fn steps_are_capped_and_never_close_on_a_neighbour_inside_the_separation() {
    let gather = Convergence {
        gain: 100.0,
        separation: 0.1,
        ..Default::default()
    }
    .law();
    assert!((pair(&gather, 1.0).length() - 0.05).abs() < 1e-12);
    // Bodies 0.05 apart (< separation 0.1): the step must not approach, it backs off.
    assert!(pair(&gather, 0.25).x < 0.0);
}

#[test]
fn local_law_ignores_robots_beyond_the_sensing_radius() {
    let spread = Coverage {
        sensing_radius: 0.5,
        ..Default::default()
    }
    .law();
    assert_eq!(pair(&spread, 1.0), DVec2::ZERO);
}

#[test]
fn one_robot_covers_a_disc_of_the_sensing_radius() {
    let arena = Aabb {
        min: DVec2::ZERO,
        max: DVec2::splat(20.0),
    };
    let obstacles = ObstacleIndex::new(&arena, Vec::new());
    let mut grid = CoverageGrid::new(&arena, &obstacles, 2.0);
    let fraction = grid.covered_fraction([DVec2::splat(10.0)].into_iter());
    let disc = std::f64::consts::PI * 4.0 / 400.0;
    assert!((fraction - disc).abs() < 0.05 * disc, "{fraction} vs {disc}");
    assert!((grid.best_fraction(1) - disc).abs() < 1e-9);
    // The same robot twice covers nothing more.
    assert_eq!(grid.covered_fraction([DVec2::splat(10.0); 2].into_iter()), fraction);
}

#[test]
fn covered_cells_are_exactly_the_cell_centres_within_the_radius() {
    use rand::{Rng, SeedableRng};
    let arena = Aabb {
        min: DVec2::new(-3.0, 1.0),
        max: DVec2::new(14.0, 9.5),
    };
    let obstacles = ObstacleIndex::new(&arena, Vec::new());
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    for radius in [0.3, 1.0, 2.7] {
        let mut grid = CoverageGrid::new(&arena, &obstacles, radius);
        // Robots inside, on and beyond the edges.
        let robots: Vec<DVec2> = (0..40)
            .map(|_| DVec2::new(rng.random_range(-6.0..17.0), rng.random_range(-2.0..12.5)))
            .collect();
        let fraction = grid.covered_fraction(robots.iter().copied());
        let uncovered: Vec<DVec2> = grid.uncovered_cells().collect();
        let cell = grid.cell();
        let (nx, ny) = ((17.0 / cell).ceil() as usize, (8.5 / cell).ceil() as usize);
        let (mut covered, mut free) = (0, 0);
        for c in 0..nx * ny {
            let centre = arena.min + DVec2::new((c % nx) as f64 + 0.5, (c / nx) as f64 + 0.5) * cell;
            if !arena.contains(centre) {
                continue;
            }
            free += 1;
            let near = robots.iter().any(|p| (*p - centre).length() <= radius);
            let listed = uncovered.iter().any(|u| (*u - centre).length() < 1e-9);
            assert_eq!(near, !listed, "radius {radius}, cell centre {centre}");
            covered += usize::from(near);
        }
        assert!(
            (fraction - covered as f64 / free as f64).abs() < 1e-12,
            "radius {radius}"
        );
    }
}
