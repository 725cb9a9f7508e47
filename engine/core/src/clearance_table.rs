//! The disc obstacles a disc robot's clearance can depend on, listed once
//! for each cell of a fine grid, so a query reads a few candidates from one
//! contiguous run.
//!
//! For a cell's square S, an obstacle can be the nearest to some point of S
//! only if its least distance to S is at most T, the least over all
//! obstacles of their greatest distance to S (the nearest one is within T of
//! every point of S). A list keeps those, and those that could touch a robot
//! in S; beyond the horizon nothing counts. Distances here are from the
//! obstacle's surface (centre distance less its radius).

use glam::DVec2;

use crate::geometry::Aabb;
use crate::spatial::{UniformGrid, cell_layout};

/// Kept above every bound, so rounding (in the bounds, or in placing a
/// point in its cell) cannot leave an obstacle out that the answer needs.
const MARGIN: f64 = 1e-6;

/// The cells' side, as a share of the discs' mean spacing: lists of two or
/// three discs, in cells of about a metre at the bench's density.
const CELL_SHARE: f64 = 0.4;

/// Cells per disc at most (past that the cells grow): memory follows the
/// obstacles, however large the arena around them.
const CELLS_PER_DISC: usize = 16;

/// Cells in a table at most: about a megabyte of lists, which stays in cache.
/// A larger one misses cache on more queries than its shorter lists save
/// (100,000 robots among 10,000 obstacles ran 3% slower with one), so
/// there is none and the reach grid answers.
const MAX_CELLS: usize = 16_384;

/// Each cell's candidate obstacles, cells row by row.
#[derive(Clone, Debug)]
pub(crate) struct ClearanceTable {
    origin: DVec2,
    inv_cell: f64,
    nx: u32,
    ny: u32,
    /// `starts[c]..starts[c + 1]` indexes `ids` and `discs` for cell `c`.
    starts: Vec<u32>,
    ids: Vec<u32>,
    /// Each listing's (centre, radius).
    discs: Vec<(DVec2, f64)>,
    /// The lists hold for bodies up to this radius...
    max_radius: f64,
    /// ...whose radius plus horizon is at most this, m.
    reach: f64,
}

impl ClearanceTable {
    /// Lists, for cells over `bounds`, the discs (of `discs`, id = place) a
    /// body of radius at most `max_radius` can touch, or have as its nearest
    /// obstacle within `reach` of its centre. `grid` is a grid of the discs'
    /// boxes, used to find each cell's neighbours. `None` when the table
    /// would be too large to stay in cache ([`MAX_CELLS`]).
    pub(crate) fn build(
        bounds: Aabb,
        discs: &[(DVec2, f64)],
        grid: &UniformGrid,
        reach: f64,
        max_radius: f64,
    ) -> Option<Self> {
        let size = bounds.size().max(DVec2::splat(1e-9));
        let spacing = (size.x * size.y / discs.len().max(1) as f64).sqrt();
        let most = (CELLS_PER_DISC * discs.len()).max(4096);
        let (cell, nx, ny) = cell_layout(bounds, (CELL_SHARE * spacing).max(1e-3), most, 1.25);
        if nx * ny > MAX_CELLS {
            return None;
        }
        let mut table = Self {
            origin: bounds.min,
            inv_cell: 1.0 / cell,
            nx: nx as u32,
            ny: ny as u32,
            starts: Vec::with_capacity(nx * ny + 1),
            ids: Vec::new(),
            discs: Vec::new(),
            max_radius,
            reach,
        };
        table.starts.push(0);
        let mut near: Vec<(u32, f64, f64)> = Vec::new();
        for cy in 0..ny {
            for cx in 0..nx {
                let min = bounds.min + DVec2::new(cx as f64, cy as f64) * cell;
                let square = Aabb {
                    min,
                    max: min + DVec2::splat(cell),
                };
                // Every disc whose box lies within reach of the square, with its
                // least and greatest surface distance to the square.
                near.clear();
                grid.for_each_in(square.expanded(reach), |i| {
                    let (centre, radius) = discs[i as usize];
                    let least = (square.min - centre).max(centre - square.max).max(DVec2::ZERO).length() - radius;
                    let greatest = (centre - square.min).abs().max((centre - square.max).abs()).length() - radius;
                    near.push((i, least, greatest));
                });
                let nearest_bound = near.iter().fold(f64::INFINITY, |t, n| t.min(n.2));
                let bound = nearest_bound.max(max_radius).min(reach) + MARGIN;
                near.sort_unstable_by_key(|n| n.0);
                for &(i, _, _) in near.iter().filter(|n| n.1 <= bound) {
                    table.ids.push(i);
                    table.discs.push(discs[i as usize]);
                }
                table.starts.push(table.ids.len() as u32);
            }
        }
        Some(table)
    }

    /// The candidates (ids, and each one's centre and radius) for a body of
    /// `radius` at `p` whose radius plus horizon is `reach`, or `None` when the
    /// table does not cover that query (`p` outside it, or a body or reach
    /// larger than it was built for).
    #[inline]
    pub(crate) fn candidates(&self, p: DVec2, radius: f64, reach: f64) -> Option<(&[u32], &[(DVec2, f64)])> {
        if radius > self.max_radius || reach > self.reach {
            return None;
        }
        let local = (p - self.origin) * self.inv_cell;
        // Written so that NaN fails too.
        if !(local.x >= 0.0 && local.y >= 0.0) {
            return None;
        }
        // Truncation is the floor here; a point past the far edges (or at
        // infinity) saturates to a cell past them. Rounding can put a point on
        // a cell's edge one cell over: the margin covers it.
        let (cx, cy) = (local.x as u32, local.y as u32);
        if cx >= self.nx || cy >= self.ny {
            return None;
        }
        let c = cy as usize * self.nx as usize + cx as usize;
        let run = self.starts[c] as usize..self.starts[c + 1] as usize;
        Some((&self.ids[run.clone()], &self.discs[run]))
    }

    /// Mean candidates per cell.
    #[cfg(test)]
    fn mean_listed(&self) -> f64 {
        self.ids.len() as f64 / self.starts.len().saturating_sub(1).max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn candidates_give_every_discs_least_distance_and_every_touch() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let arena = Aabb::around(DVec2::splat(20.0), 20.0); // [0, 40]^2
        let discs: Vec<(DVec2, f64)> = (0..250)
            .map(|_| {
                let centre = DVec2::new(rng.random_range(0.0..40.0), rng.random_range(0.0..40.0));
                (centre, rng.random_range(0.05..0.8))
            })
            .collect();
        let mut grid = UniformGrid::new(arena.expanded(1.0), 2.0);
        grid.rebuild(discs.iter().map(|(c, r)| Aabb::around(*c, *r)));
        let (reach, max_radius) = (1.5, 0.4);
        let table = ClearanceTable::build(arena, &discs, &grid, reach, max_radius).expect("a small table");
        // Pruned well below the discs within reach of a cell (about eight here).
        assert!(table.mean_listed() < 4.0, "{} listed per cell", table.mean_listed());
        let mut queried = 0;
        for _ in 0..20_000 {
            let p = DVec2::new(rng.random_range(-2.0..42.0), rng.random_range(-2.0..42.0));
            let radius = rng.random_range(0.05..0.5);
            let horizon = rng.random_range(0.0..1.2);
            let Some((ids, listed)) = table.candidates(p, radius, radius + horizon) else {
                assert!(
                    radius > max_radius || radius + horizon > reach || !arena.contains(p) || p.x == 40.0 || p.y == 40.0
                );
                continue;
            };
            queried += 1;
            let gap = |(c, r): (DVec2, f64)| (((c - p).length() - radius) - r).max(0.0);
            let within = |d: f64| if d <= horizon { d } else { f64::INFINITY };
            let want = within(discs.iter().map(|d| gap(*d)).fold(f64::INFINITY, f64::min));
            let got = within(listed.iter().map(|d| gap(*d)).fold(f64::INFINITY, f64::min));
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "at {p}, radius {radius}, horizon {horizon}"
            );
            let touching: Vec<u32> = (0..discs.len() as u32)
                .filter(|&i| gap(discs[i as usize]) <= 0.0)
                .collect();
            let mut found: Vec<u32> = ids.iter().copied().filter(|&i| gap(discs[i as usize]) <= 0.0).collect();
            found.sort_unstable();
            assert_eq!(found, touching, "at {p}, radius {radius}");
        }
        assert!(queried > 10_000, "{queried} queries in the table");
    }
}
