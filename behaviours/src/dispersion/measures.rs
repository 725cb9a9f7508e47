//! Swarm measures of dispersion: covered fraction and nearest-neighbour spread.

use swarmsim_core::geometry::Aabb;
use swarmsim_core::prelude::*;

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
    /// Bit per cell: free, and covered this step. Bitsets keep even a big
    /// arena's grid in cache while robots all over it mark their discs.
    free: Vec<u64>,
    free_count: usize,
    covered: Vec<u64>,
    /// Sensing radius a robot covers around its centre, m.
    pub radius: f64,
}

impl CoverageGrid {
    /// Cells of a quarter of `radius` (coarser for huge arenas).
    pub fn new(arena: &Aabb, obstacles: &ObstacleIndex, radius: f64) -> Self {
        let size = arena.size();
        let cell = (radius / 4.0).max((size.x * size.y / MAX_CELLS).sqrt());
        let nx = ((size.x / cell).ceil() as usize).max(1);
        let ny = ((size.y / cell).ceil() as usize).max(1);
        let words = (nx * ny).div_ceil(64);
        let mut free = vec![0u64; words];
        let mut free_count = 0;
        for c in 0..nx * ny {
            let centre = arena.min + DVec2::new((c % nx) as f64 + 0.5, (c / nx) as f64 + 0.5) * cell;
            let mut inside = !arena.contains(centre);
            obstacles.for_each_within(centre, 0.0, |_, shape| {
                inside |= shape.distance_to_point(centre) <= 0.0;
            });
            if !inside {
                free[c / 64] |= 1 << (c % 64);
                free_count += 1;
            }
        }
        Self {
            origin: arena.min,
            cell,
            nx,
            ny,
            free,
            free_count,
            covered: vec![0; words],
            radius,
        }
    }

    /// Free area, m^2.
    pub fn free_area(&self) -> f64 {
        self.free_count as f64 * self.cell * self.cell
    }

    /// The covered share of the free cells with robots at `positions`.
    pub fn covered_fraction(&mut self, positions: impl Iterator<Item = DVec2>) -> f64 {
        self.covered.fill(0);
        // All in cell units, so a row costs one square root and no division.
        let inv_cell = 1.0 / self.cell;
        let reach = self.radius * inv_cell;
        let reach2 = reach * reach;
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        for p in positions {
            // Cell centres within the radius, row by row: each row's span is
            // solved for directly, so no cell outside the disc is visited.
            let local = (p - self.origin) * inv_cell - DVec2::splat(0.5);
            let y_lo = ceil_i64(local.y - reach).max(0);
            let y_hi = floor_i64(local.y + reach).min(ny - 1);
            for y in y_lo..=y_hi {
                let dy = y as f64 - local.y;
                let half = (reach2 - dy * dy).max(0.0).sqrt();
                let x_lo = ceil_i64(local.x - half).max(0);
                let x_hi = floor_i64(local.x + half).min(nx - 1);
                if x_lo <= x_hi {
                    let row = (y * nx) as usize;
                    set_bits(&mut self.covered, row + x_lo as usize, row + x_hi as usize);
                }
            }
        }
        let covered: u32 = self
            .covered
            .iter()
            .zip(&self.free)
            .map(|(c, f)| (c & f).count_ones())
            .sum();
        covered as f64 / self.free_count.max(1) as f64
    }

    /// Centres of the free cells left uncovered by the last [`Self::covered_fraction`].
    pub fn uncovered_cells(&self) -> impl Iterator<Item = DVec2> + '_ {
        (0..self.nx * self.ny)
            .filter(|&c| self.free[c / 64] >> (c % 64) & 1 == 1 && self.covered[c / 64] >> (c % 64) & 1 == 0)
            .map(|c| self.origin + DVec2::new((c % self.nx) as f64 + 0.5, (c / self.nx) as f64 + 0.5) * self.cell)
    }

    /// Number of cells in the grid, free or not.
    pub fn cells(&self) -> usize {
        self.nx * self.ny
    }

    /// Side of one square cell, m.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// The most `robots` discs of the sensing radius could cover: min(1, N pi r^2 / free area).
    pub fn best_fraction(&self, robots: usize) -> f64 {
        (robots as f64 * std::f64::consts::PI * self.radius * self.radius / self.free_area().max(1e-12)).min(1.0)
    }
}

/// `ceil(x)` by integer casts (libm's ceil and floor are calls without
/// SSE4.1, and signed casts are one instruction each way).
fn ceil_i64(x: f64) -> i64 {
    let t = x as i64;
    t + i64::from((t as f64) < x)
}

/// `floor(x)` by integer casts.
fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    t - i64::from((t as f64) > x)
}

/// Sets bits `first..=last` (`first <= last`).
fn set_bits(words: &mut [u64], first: usize, last: usize) {
    let (w0, w1) = (first / 64, last / 64);
    let low = u64::MAX << (first % 64);
    let high = u64::MAX >> (63 - last % 64);
    if w0 == w1 {
        words[w0] |= low & high;
    } else {
        words[w0] |= low;
        words[w0 + 1..w1].fill(u64::MAX);
        words[w1] |= high;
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
