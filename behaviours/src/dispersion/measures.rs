//! Swarm measures of dispersion: covered fraction and nearest-neighbour spread.

use swarmsim_engine::geometry::Aabb;
use swarmsim_engine::prelude::*;

/// Most cells a coverage grid may have (the cell grows past this).
const MAX_CELLS: f64 = 4.0e6;

/// The arena cut into cells; a free cell (centre outside every obstacle) is
/// covered when its centre lies within the sensing radius of a robot.
#[derive(Resource, Clone, Debug)]
pub struct CoverageGrid {
    origin: DVec2,
    cell: f64,
    nx: usize,
    ny: usize,
    free: Vec<bool>,
    free_count: usize,
    /// `stamp[c] == generation`: covered this step (no clearing between steps).
    stamp: Vec<u32>,
    generation: u32,
    pub radius: f64,
}

impl CoverageGrid {
    /// Cells of a quarter of `radius` (coarser for huge arenas).
    pub fn new(arena: &Aabb, obstacles: &ObstacleIndex, radius: f64) -> Self {
        let size = arena.size();
        let cell = (radius / 4.0).max((size.x * size.y / MAX_CELLS).sqrt());
        let nx = ((size.x / cell).ceil() as usize).max(1);
        let ny = ((size.y / cell).ceil() as usize).max(1);
        let mut free = vec![true; nx * ny];
        for (c, slot) in free.iter_mut().enumerate() {
            let centre = arena.min + DVec2::new((c % nx) as f64 + 0.5, (c / nx) as f64 + 0.5) * cell;
            let mut inside = !arena.contains(centre);
            obstacles.for_each_within(centre, 0.0, |_, shape| {
                inside |= shape.distance_to_point(centre) <= 0.0;
            });
            *slot = !inside;
        }
        let free_count = free.iter().filter(|f| **f).count();
        Self {
            origin: arena.min,
            cell,
            nx,
            ny,
            free,
            free_count,
            stamp: vec![0; nx * ny],
            generation: 0,
            radius,
        }
    }

    /// Free area, m^2.
    pub fn free_area(&self) -> f64 {
        self.free_count as f64 * self.cell * self.cell
    }

    /// The covered share of the free cells with robots at `positions`.
    pub fn covered_fraction(&mut self, positions: impl Iterator<Item = DVec2>) -> f64 {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.iter_mut().for_each(|s| *s = 0);
            self.generation = 1;
        }
        let r2 = self.radius * self.radius;
        let reach = (self.radius / self.cell).ceil() as i64 + 1;
        let mut covered = 0usize;
        for p in positions {
            let cx = ((p.x - self.origin.x) / self.cell).floor() as i64;
            let cy = ((p.y - self.origin.y) / self.cell).floor() as i64;
            for y in (cy - reach).max(0)..=(cy + reach).min(self.ny as i64 - 1) {
                for x in (cx - reach).max(0)..=(cx + reach).min(self.nx as i64 - 1) {
                    let c = y as usize * self.nx + x as usize;
                    if !self.free[c] || self.stamp[c] == self.generation {
                        continue;
                    }
                    let centre = self.origin + DVec2::new(x as f64 + 0.5, y as f64 + 0.5) * self.cell;
                    if (centre - p).length_squared() <= r2 {
                        self.stamp[c] = self.generation;
                        covered += 1;
                    }
                }
            }
        }
        covered as f64 / self.free_count.max(1) as f64
    }

    /// The most `robots` discs of the sensing radius could cover: min(1, N pi r^2 / free area).
    pub fn best_fraction(&self, robots: usize) -> f64 {
        (robots as f64 * std::f64::consts::PI * self.radius * self.radius / self.free_area().max(1e-12)).min(1.0)
    }
}

/// Mean and standard deviation of nearest-neighbour distances (in the order given).
pub fn nearest_neighbour_spread(distances: &[f64]) -> (f64, f64) {
    if distances.is_empty() {
        return (0.0, 0.0);
    }
    let n = distances.len() as f64;
    let mean = distances.iter().sum::<f64>() / n;
    let var = distances.iter().map(|d| (d - mean) * (d - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}
