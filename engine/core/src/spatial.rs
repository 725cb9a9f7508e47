//! A uniform grid over the arena for neighbour and obstacle queries.
//!
//! Robots move every step, so their index is rebuilt every step; a counting
//! sort into flat arrays does that in two linear passes with no allocation
//! after the first step, which is why this is hand-written rather than an
//! R-tree: on the robot index's job rstar is 10-22x slower, mostly its bulk
//! load's sort (docs/benchmarks.md; `engine/core/benches/alternatives`). Items
//! are reported in ascending item order within a cell, so a query's visiting
//! order depends only on the inputs.

use std::sync::atomic::{AtomicU32, Ordering};

use glam::DVec2;
use rayon::prelude::*;

use crate::geometry::Aabb;
use crate::lanes::RUN_LANES;
use crate::parallel::{for_each_row, map_rows, stripe_count};

/// Most cells a grid will allocate; past that the cells grow instead.
const MAX_CELLS: usize = 1 << 22;

/// In [`UniformGrid::entry_cells`]: the cell is in its item's first column, or first row (a column fits in the bits below).
const FIRST_COLUMN: u32 = 1 << 31;
const FIRST_ROW: u32 = 1 << 30;
const COLUMN: u32 = FIRST_ROW - 1;

/// Square cells of `cell` metres (finite and positive) over `bounds`, made
/// `growth` times larger until there are at most `max_cells`: the cell side
/// and the columns and rows.
pub(crate) fn cell_layout(bounds: Aabb, mut cell: f64, max_cells: usize, growth: f64) -> (f64, usize, usize) {
    let size = bounds.size().max(DVec2::splat(1e-9));
    while (size.x / cell).ceil() * (size.y / cell).ceil() > max_cells as f64 {
        cell *= growth;
    }
    let nx = ((size.x / cell).ceil() as usize).max(1);
    let ny = ((size.y / cell).ceil() as usize).max(1);
    (cell, nx, ny)
}

/// Items (boxes or points) bucketed into square cells over a fixed area, in flat arrays.
#[derive(Clone, Debug, Default)]
pub struct UniformGrid {
    origin: DVec2,
    cell: f64,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    /// `starts[c]..starts[c + 1]` indexes `entries` for cell `c`.
    starts: Vec<u32>,
    entries: Vec<u32>,
    /// Number of items.
    items: usize,
    /// Whether every item sits in a single cell (points), so queries need no de-duplication.
    single_cell_items: bool,
    /// For grids of boxes: `entry_cells[k]` is the column of the cell that
    /// lists `entries[k]`, with [`FIRST_COLUMN`] and [`FIRST_ROW`] set where
    /// that cell is in the item's first column or row, so a query finds an
    /// item's first covered cell from the entry it reads.
    entry_cells: Vec<u32>,
    /// For grids of points: `entry_points[k]` is the position of item `entries[k]`,
    /// so a radius query reads positions in cell order, contiguously; then
    /// [`RUN_LANES`] - 1 points of padding.
    entry_points: Vec<DVec2>,
    /// Scratch for point rebuilds: each point's cell.
    scratch: Vec<u32>,
    /// Scratch for point rebuilds on several threads: each band's items, with
    /// their cells counted from the band's first.
    band_items: Vec<Vec<(u32, u32)>>,
}

impl UniformGrid {
    /// A grid covering `bounds` with cells of about `cell` metres (grown if the
    /// count would exceed [`MAX_CELLS`]).
    pub fn new(bounds: Aabb, cell: f64) -> Self {
        let size = bounds.size().max(DVec2::splat(1e-9));
        let cell = if cell.is_finite() && cell > 0.0 {
            cell
        } else {
            size.x.max(size.y)
        };
        let (cell, nx, ny) = cell_layout(bounds, cell, MAX_CELLS, 2.0);
        Self {
            origin: bounds.min,
            cell,
            inv_cell: 1.0 / cell,
            nx,
            ny,
            starts: vec![0; nx * ny + 1],
            entries: Vec::new(),
            items: 0,
            single_cell_items: true,
            entry_cells: Vec::new(),
            entry_points: Vec::new(),
            scratch: Vec::new(),
            band_items: Vec::new(),
        }
    }

    /// Side of a cell, m.
    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    /// Number of items in the grid.
    pub fn len(&self) -> usize {
        self.items
    }

    /// Whether the grid holds no items.
    pub fn is_empty(&self) -> bool {
        self.items == 0
    }

    fn cell_of(&self, p: DVec2) -> (u32, u32) {
        // The cast truncates and saturates: anything below 1 (negative, or
        // NaN) is cell 0, so it acts as floor and no position can index out of range.
        let fx = ((p.x - self.origin.x) * self.inv_cell) as u32;
        let fy = ((p.y - self.origin.y) * self.inv_cell) as u32;
        (fx.min(self.nx as u32 - 1), fy.min(self.ny as u32 - 1))
    }

    fn range_of(&self, b: &Aabb) -> [u32; 4] {
        let (x0, y0) = self.cell_of(b.min);
        let (x1, y1) = self.cell_of(b.max);
        [x0, y0, x1, y1]
    }

    /// Replaces the contents with `items` (item `i` is the i-th box), reusing buffers.
    pub fn rebuild(&mut self, items: impl IntoIterator<Item = Aabb>) {
        // Each item's cell range (x0, y0, x1, y1).
        let ranges: Vec<[u32; 4]> = items.into_iter().map(|b| self.range_of(&b)).collect();
        self.items = ranges.len();
        self.single_cell_items = ranges.iter().all(|r| r[0] == r[2] && r[1] == r[3]);
        self.starts.iter_mut().for_each(|s| *s = 0);
        for r in &ranges {
            for cy in r[1]..=r[3] {
                for cx in r[0]..=r[2] {
                    self.starts[cy as usize * self.nx + cx as usize + 1] += 1;
                }
            }
        }
        for c in 1..self.starts.len() {
            self.starts[c] += self.starts[c - 1];
        }
        let total = *self.starts.last().unwrap_or(&0) as usize;
        self.entry_points.clear();
        self.entries.clear();
        self.entries.resize(total, 0);
        self.entry_cells.clear();
        self.entry_cells.resize(total, 0);
        // Fill with a moving cursor per cell; items go in ascending order.
        let mut cursor: Vec<u32> = self.starts[..self.starts.len() - 1].to_vec();
        for (i, r) in ranges.iter().enumerate() {
            for cy in r[1]..=r[3] {
                for cx in r[0]..=r[2] {
                    let c = cy as usize * self.nx + cx as usize;
                    let at = cursor[c] as usize;
                    self.entries[at] = i as u32;
                    let first = if cx == r[0] { FIRST_COLUMN } else { 0 } | if cy == r[1] { FIRST_ROW } else { 0 };
                    self.entry_cells[at] = cx | first;
                    cursor[c] += 1;
                }
            }
        }
    }

    /// Replaces the contents with points (item `i` at `points[i]`), reusing
    /// buffers; such a grid also answers [`Self::for_each_slot_within`].
    pub fn rebuild_points(&mut self, points: &[DVec2]) {
        let n = points.len();
        self.items = n;
        self.entry_cells.clear();
        self.single_cell_items = true;
        let mut cells = std::mem::take(&mut self.scratch);
        cells.clear();
        map_rows(&mut cells, points.par_iter(), |p| {
            let (cx, cy) = self.cell_of(*p);
            cy * self.nx as u32 + cx
        });
        self.entries.resize(n, 0);
        self.entry_points.resize(n + RUN_LANES - 1, DVec2::ZERO);
        let bands = stripe_count(self.nx * self.ny, n);
        let sorted = SortedPoints {
            starts: &mut self.starts,
            entries: &mut self.entries,
            entry_points: &mut self.entry_points[..n],
            band_items: &mut self.band_items,
        };
        sorted.fill(&cells, points, self.nx * self.ny, bands);
        self.scratch = cells;
    }

    /// The slot of every item (`out[item]`): the inverse of [`Self::entries`].
    /// On the pool each task takes a range of slots and stores each at its
    /// item; every item has one slot, so every place is stored once,
    /// wherever the ranges are cut.
    pub fn slots_of_items(&self, out: &mut Vec<AtomicU32>) {
        out.resize_with(self.entries.len(), AtomicU32::default);
        let out = &*out;
        for_each_row(self.entries.par_iter().enumerate(), |(slot, &item)| {
            out[item as usize].store(slot as u32, Ordering::Relaxed);
        });
    }

    /// Calls `f(slot, squared distance)` for every point item within `reach`
    /// of `p`, where item `self.entries()[slot]` is the one found: callers that
    /// keep per-item data in slot order read it contiguously too. Only for
    /// grids built by [`Self::rebuild_points`].
    pub fn for_each_slot_within(&self, p: DVec2, reach: f64, mut f: impl FnMut(usize, f64)) {
        let reach2 = reach * reach;
        self.for_each_run_near(p, reach, |from, points| {
            for (slot, &point) in points.iter().enumerate() {
                let d2 = (point - p).length_squared();
                if d2 <= reach2 {
                    f(from + slot, d2);
                }
            }
        });
    }

    /// The position of the point item in `slot` (grids built by [`Self::rebuild_points`]).
    #[inline]
    pub fn point_in_slot(&self, slot: usize) -> DVec2 {
        self.entry_points[slot]
    }

    /// Calls `f(first_slot, points)` for each row of cells that the box of
    /// half-side `reach` around `p` covers: the point items of that row's
    /// covered cells, which are contiguous in slot order, starting at
    /// `first_slot`. Every point within `reach` of `p` is in one of them.
    /// Only for grids built by [`Self::rebuild_points`].
    #[inline]
    pub fn for_each_run_near(&self, p: DVec2, reach: f64, mut f: impl FnMut(usize, &[DVec2])) {
        self.for_each_lane_run_near(p, reach, |from, len, points| f(from, &points[..len]));
    }

    /// [`Self::for_each_run_near`] for a reader that takes whole lanes of
    /// [`RUN_LANES`] points: `f(first_slot, len, points)`, where the run is
    /// `points[..len]` and `points` goes on past it to at least `len`
    /// rounded up to whole lanes (the next cells' points, or padding).
    #[inline]
    pub fn for_each_lane_run_near(&self, p: DVec2, reach: f64, mut f: impl FnMut(usize, usize, &[DVec2])) {
        debug_assert!(self.is_point_grid(), "not a point grid");
        let q = self.range_of(&Aabb::around(p, reach));
        for cy in q[1]..=q[3] {
            let row = cy as usize * self.nx;
            let from = self.starts[row + q[0] as usize] as usize;
            let to = self.starts[row + q[2] as usize + 1] as usize;
            f(from, to - from, &self.entry_points[from..]);
        }
    }

    /// Whether the grid was last built from points (or holds no items).
    fn is_point_grid(&self) -> bool {
        self.items == 0 || self.entry_points.len() == self.entries.len() + RUN_LANES - 1
    }

    /// Calls `f(slot_a, slot_b, squared distance)` once for every pair of
    /// point items at most `reach` apart, sweeping the grid cell by cell so
    /// each pair is tested once and neighbours are read in runs. The order
    /// depends only on the items. Only for grids built by [`Self::rebuild_points`].
    pub fn for_each_pair_within(&self, reach: f64, f: impl FnMut(usize, usize, f64)) {
        self.for_each_pair_within_rows(reach, 0..self.ny, f);
    }

    /// Rows of cells in the grid.
    pub fn rows(&self) -> usize {
        self.ny
    }

    /// [`Self::for_each_pair_within`] for the pairs whose first point lies in
    /// a cell of `rows`. The pairs of consecutive row ranges, one after the
    /// other, are every pair, once each, in the order of the whole.
    pub fn for_each_pair_within_rows(
        &self,
        reach: f64,
        rows_of_cells: std::ops::Range<usize>,
        f: impl FnMut(usize, usize, f64),
    ) {
        let reach2 = reach * reach;
        self.pairs_within_rows(reach, rows_of_cells, |_, _| reach2, f);
    }

    /// [`Self::for_each_pair_within_rows`] for the pairs whose squared
    /// distance is also at most the larger of `reaches2[a]` and
    /// `reaches2[b]` (by slot): a reader whose items mostly reach less far
    /// than `reach` is handed only the pairs that can matter to it, in the
    /// same order as the pairs of the whole reach.
    pub fn for_each_pair_within_reaches_rows(
        &self,
        reach: f64,
        reaches2: &[f64],
        rows_of_cells: std::ops::Range<usize>,
        f: impl FnMut(usize, usize, f64),
    ) {
        let reach2 = reach * reach;
        let reaches2 = &reaches2[..self.entries.len()];
        self.pairs_within_rows(
            reach,
            rows_of_cells,
            |a, b| {
                let (ra, rb) = (reaches2[a], reaches2[b]);
                // Selects: no NaN handling, and no branch.
                let pair = if ra > rb { ra } else { rb };
                if pair < reach2 { pair } else { reach2 }
            },
            f,
        );
    }

    /// The pairs of the cells of `rows_of_cells` within `reach`, kept when
    /// their squared distance is at most `limit2(a, b)`.
    #[inline(always)]
    fn pairs_within_rows(
        &self,
        reach: f64,
        rows_of_cells: std::ops::Range<usize>,
        limit2: impl Fn(usize, usize) -> f64,
        mut f: impl FnMut(usize, usize, f64),
    ) {
        debug_assert!(self.is_point_grid(), "not a point grid");
        if reach.is_nan() || reach < 0.0 {
            return;
        }
        let m = self.cells_within(reach);
        let points = &self.entry_points;
        // Each cell's close pairs are gathered first and handed to `f` after:
        // whether a candidate is close is unpredictable, and recording it
        // without a branch (always written, kept by advancing the count) costs
        // less than the mispredictions. The order is the same as testing in place.
        let mut close: Vec<(u32, u32, f64)> = Vec::new();
        let mut rows = Vec::with_capacity(m + 1);
        for cy in rows_of_cells.start..rows_of_cells.end.min(self.ny) {
            for cx in 0..self.nx {
                let c = cy * self.nx + cx;
                let (a0, a1) = (self.starts[c] as usize, self.starts[c + 1] as usize);
                if a0 == a1 {
                    continue;
                }
                // The forward half of the neighbourhood: the rest of this row, then the rows above.
                rows.clear();
                for dy in 0..=m.min(self.ny - 1 - cy) {
                    let row = (cy + dy) * self.nx;
                    let x0 = if dy == 0 { cx + 1 } else { cx.saturating_sub(m) };
                    let x1 = (cx + m).min(self.nx - 1);
                    if x0 <= x1 {
                        rows.push(self.starts[row + x0] as usize..self.starts[row + x1 + 1] as usize);
                    }
                }
                let n = a1 - a0;
                let candidates = n * (n - 1) / 2 + n * rows.iter().map(|r| r.len()).sum::<usize>();
                if close.len() < candidates {
                    close.resize(candidates, (0, 0, 0.0));
                }
                let mut kept = 0;
                let mut test = |i: usize, j: usize, q: DVec2, p: DVec2| {
                    let d2 = (q - p).length_squared();
                    close[kept] = (i as u32, j as u32, d2);
                    kept += usize::from(d2 <= limit2(i, j));
                };
                // The rest of this cell.
                for i in a0..a1 {
                    let p = points[i];
                    for (j, q) in points[i + 1..a1].iter().enumerate() {
                        test(i, i + 1 + j, *q, p);
                    }
                }
                for b in &rows {
                    for i in a0..a1 {
                        let p = points[i];
                        for (j, q) in points[b.clone()].iter().enumerate() {
                            test(i, b.start + j, *q, p);
                        }
                    }
                }
                for &(i, j, d2) in &close[..kept] {
                    f(i as usize, j as usize, d2);
                }
            }
        }
    }

    /// Lowers `least[k - first]`, for each point `k` of a pair, to the pair's
    /// squared distance, for every pair whose first point lies in a cell of
    /// `rows_of_cells` and whose second lies at most as many cells away as
    /// two points within `reach` can (so every pair within `reach`, and some
    /// farther), each pair once; and appends to `close` those within `close2`
    /// as `(a, b, squared distance)`. Point by point, a point's partners are
    /// one run of slots (the rest of its cell and the cells to its right)
    /// and one run for each row above. Only for grids built by
    /// [`Self::rebuild_points`]; `least` covers [`Self::slots_paired_with_rows`] from `first`.
    pub fn least_pair_distances2(
        &self,
        reach: f64,
        rows_of_cells: std::ops::Range<usize>,
        least: &mut [f64],
        first: usize,
        close2: f64,
        close: &mut Vec<(u32, u32, f64)>,
    ) {
        debug_assert!(self.is_point_grid(), "not a point grid");
        if reach.is_nan() || reach < 0.0 {
            return;
        }
        let m = self.cells_within(reach);
        let (nx, starts, points) = (self.nx, &self.starts[..], &self.entry_points[..self.entries.len()]);
        let mut kept = close.len();
        for cy in rows_of_cells.start..rows_of_cells.end.min(self.ny) {
            let row = cy * nx;
            let rows_above = cy + 1..(cy + m + 1).min(self.ny);
            for cx in 0..nx {
                let (a0, a1) = (starts[row + cx] as usize, starts[row + cx + 1] as usize);
                if a0 == a1 {
                    continue;
                }
                let (x0, x1) = (cx.saturating_sub(m), (cx + m).min(nx - 1));
                let right_end = starts[row + x1 + 1] as usize;
                for i in a0..a1 {
                    let p = points[i];
                    let mut own = least[i - first];
                    // The rest of this cell and the cells to its right, then the rows above.
                    let mut run = i + 1..right_end;
                    let mut above = rows_above.clone();
                    loop {
                        if close.len() < kept + run.len() {
                            close.resize(kept + run.len() + 64, (0, 0, 0.0));
                        }
                        let theirs = &mut least[run.start - first..run.end - first];
                        for ((j, q), theirs) in run.clone().zip(&points[run.clone()]).zip(theirs) {
                            let d2 = (*q - p).length_squared();
                            // Selects, not f64::min: no NaN handling, and no branch.
                            own = if d2 < own { d2 } else { own };
                            *theirs = if d2 < *theirs { d2 } else { *theirs };
                            // Written always and kept by advancing the count: whether a
                            // pair is close is unpredictable.
                            close[kept] = (i as u32, j as u32, d2);
                            kept += usize::from(d2 <= close2);
                        }
                        let Some(r) = above.next() else { break };
                        run = starts[r * nx + x0] as usize..starts[r * nx + x1 + 1] as usize;
                    }
                    least[i - first] = own;
                }
            }
        }
        close.truncate(kept);
    }

    /// How many cells apart, on each axis, two points within `reach` can be.
    fn cells_within(&self, reach: f64) -> usize {
        ((reach * self.inv_cell).ceil() as usize).min(self.nx.max(self.ny))
    }

    /// The slots that pairs found by [`Self::least_pair_distances2`]
    /// for `reach` and `rows_of_cells` can name: those rows' points and
    /// those of the rows the pairs reach above them.
    pub fn slots_paired_with_rows(&self, reach: f64, rows_of_cells: std::ops::Range<usize>) -> std::ops::Range<usize> {
        let first = rows_of_cells.start.min(self.ny);
        let last = (rows_of_cells.end + self.cells_within(reach)).min(self.ny);
        self.starts[first * self.nx] as usize..self.starts[last.max(first) * self.nx] as usize
    }

    /// The slots of the points in the cells of `rows_of_cells`.
    pub fn slots_of_rows(&self, rows_of_cells: std::ops::Range<usize>) -> std::ops::Range<usize> {
        let first = rows_of_cells.start.min(self.ny);
        let last = rows_of_cells.end.clamp(first, self.ny);
        self.starts[first * self.nx] as usize..self.starts[last * self.nx] as usize
    }

    /// Items in slot order: cell by cell, ascending within a cell.
    pub fn entries(&self) -> &[u32] {
        &self.entries
    }

    fn cell_items(&self, cx: u32, cy: u32) -> &[u32] {
        &self.entries[self.cell_slots(cx, cy)]
    }

    /// The slots (indexes into [`Self::entries`]) of cell (`cx`, `cy`)'s items.
    fn cell_slots(&self, cx: u32, cy: u32) -> std::ops::Range<usize> {
        let c = cy as usize * self.nx + cx as usize;
        self.starts[c] as usize..self.starts[c + 1] as usize
    }

    /// The area the grid covers (positions outside are clamped into its edge cells).
    pub fn bounds(&self) -> Aabb {
        Aabb {
            min: self.origin,
            max: self.origin + DVec2::new(self.nx as f64, self.ny as f64) * self.cell,
        }
    }

    /// Calls `f` for every item listed in the cell containing `p`.
    pub fn for_each_at(&self, p: DVec2, f: impl FnMut(u32)) {
        self.entries[self.slots_at(p)].iter().copied().for_each(f);
    }

    /// The slots (indexes into [`Self::entries`]) of the items listed in the cell containing `p`.
    pub fn slots_at(&self, p: DVec2) -> std::ops::Range<usize> {
        let (cx, cy) = self.cell_of(p);
        self.cell_slots(cx, cy)
    }

    /// Calls `f` once for every item whose box may overlap `query`.
    pub fn for_each_in(&self, query: Aabb, mut f: impl FnMut(u32)) {
        let q = self.range_of(&query);
        for cy in q[1]..=q[3] {
            // Cells of one row are contiguous in `entries`: a sparse grid's
            // query mostly finds whole rows empty, at two reads a row.
            let row = cy as usize * self.nx;
            let from = self.starts[row + q[0] as usize] as usize;
            let to = self.starts[row + q[2] as usize + 1] as usize;
            if self.single_cell_items {
                self.entries[from..to].iter().for_each(|&item| f(item));
                continue;
            }
            let first_row = cy == q[1];
            for (&item, &cell) in self.entries[from..to].iter().zip(&self.entry_cells[from..to]) {
                // An item spanning several cells is reported only from the
                // first cell that both it and the query cover: the cell's
                // column is the item's first or the query's, and so is its row.
                let column = cell & FIRST_COLUMN != 0 || cell & COLUMN == q[0];
                if column && (first_row || cell & FIRST_ROW != 0) {
                    f(item);
                }
            }
        }
    }

    /// The item nearest to `p` by `distance`, among those within `max_distance`,
    /// searching outwards ring by ring. `distance` must never be less than the
    /// distance from `p` to the item's box.
    pub fn nearest(&self, p: DVec2, max_distance: f64, mut distance: impl FnMut(u32) -> f64) -> Option<(u32, f64)> {
        let (pcx, pcy) = self.cell_of(p);
        let mut best: Option<(u32, f64)> = None;
        let max_ring = self.nx.max(self.ny) as i64;
        for ring in 0..=max_ring {
            let x0 = pcx as i64 - ring;
            let x1 = pcx as i64 + ring;
            let y0 = pcy as i64 - ring;
            let y1 = pcy as i64 + ring;
            for cy in y0.max(0)..=y1.min(self.ny as i64 - 1) {
                let on_edge_row = cy == y0 || cy == y1;
                let mut cx = x0.max(0);
                while cx <= x1.min(self.nx as i64 - 1) {
                    for &item in self.cell_items(cx as u32, cy as u32) {
                        let d = distance(item);
                        let better = match best {
                            None => true,
                            Some((bi, bd)) => d < bd || (d == bd && item < bi),
                        };
                        if better && d <= max_distance {
                            best = Some((item, d));
                        }
                    }
                    // Inside rows only the two ends belong to this ring.
                    cx = if on_edge_row || cx == x1 { cx + 1 } else { x1 };
                }
            }
            // Every cell of the next ring is at least `ring` cells from `p`.
            let reach = ring as f64 * self.cell;
            if best.is_some_and(|(_, d)| d <= reach) || reach > max_distance {
                break;
            }
        }
        best
    }
}

/// A point grid's arrays as a counting sort fills them.
struct SortedPoints<'a> {
    starts: &'a mut Vec<u32>,
    entries: &'a mut [u32],
    entry_points: &'a mut [DVec2],
    band_items: &'a mut Vec<Vec<(u32, u32)>>,
}

impl SortedPoints<'_> {
    /// [`counting_sort`] of point items by their cell `keys` into `entries`
    /// (item numbers) and `entry_points` (their positions). With several
    /// `bands`, the cells are cut into that many ranges sorted in parallel:
    /// each band lists its items from every key and writes only its own
    /// cells' slots, so the result is the same for any cut.
    fn fill(self, keys: &[u32], points: &[DVec2], cells: usize, bands: usize) {
        let (entries, entry_points) = (self.entries, self.entry_points);
        if bands <= 1 {
            counting_sort(keys, cells, self.starts, |item, slot| {
                entries[slot] = item as u32;
                entry_points[slot] = points[item];
            });
            return;
        }
        let starts = self.starts;
        // Each band clears its own counters.
        starts.resize(cells + 1, 0);
        starts[cells] = keys.len() as u32;
        let cut = |band: usize| band * cells / bands;
        let mut counters = Vec::with_capacity(bands);
        let mut rest = &mut starts[..cells];
        for band in 0..bands {
            let (own, tail) = rest.split_at_mut(cut(band + 1) - cut(band));
            counters.push((cut(band) as u32, own));
            rest = tail;
        }
        // Each band lists its items, counts them by cell and sums the counts
        // up to each cell's end, within the band.
        self.band_items.resize_with(bands, Vec::new);
        let totals: Vec<u32> = (&mut counters[..], &mut self.band_items[..])
            .into_par_iter()
            .map(|((first, own), mine)| {
                list_band_items(keys, *first, own.len() as u32, mine);
                count_to_ends(mine.iter().map(|&(_, cell)| cell), own)
            })
            .collect();
        let (mut entries, mut entry_points) = (entries, entry_points);
        let mut bands_out = Vec::with_capacity(bands);
        let mut before = 0;
        for (((_, own), mine), total) in counters.into_iter().zip(&self.band_items[..]).zip(totals) {
            let (items, items_rest) = entries.split_at_mut(total as usize);
            let (places, places_rest) = entry_points.split_at_mut(total as usize);
            bands_out.push((own, before, items, places, mine));
            (entries, entry_points) = (items_rest, places_rest);
            before += total;
        }
        bands_out
            .into_par_iter()
            .for_each(|(own, before, items, places, mine)| {
                let listed = mine.iter().map(|&(item, cell)| (cell, item));
                place_from_ends(own, listed, before, |at, item| {
                    items[at] = item;
                    places[at] = points[item as usize];
                });
            });
    }
}

/// Counts each key into `counts` (cleared first), then turns each count
/// into its key's end among them, and returns the total.
pub(crate) fn count_to_ends(keys: impl Iterator<Item = u32>, counts: &mut [u32]) -> u32 {
    counts.fill(0);
    for k in keys {
        counts[k as usize] += 1;
    }
    let mut end = 0;
    for count in counts.iter_mut() {
        end += *count;
        *count = end;
    }
    end
}

/// Places a band's `listed` (key, value) pairs, whose keys [`count_to_ends`]
/// counted into `ends`: `put(place, value)` within the band, each key's
/// values in their listed order. It walks the list backwards from each key's
/// end, which leaves each counter at its key's start; `before` (the places
/// of the bands before) is then added to each.
pub(crate) fn place_from_ends<T>(
    ends: &mut [u32],
    listed: impl DoubleEndedIterator<Item = (u32, T)>,
    before: u32,
    mut put: impl FnMut(usize, T),
) {
    for (key, value) in listed.rev() {
        let end = &mut ends[key as usize];
        *end -= 1;
        put(*end as usize, value);
    }
    ends.iter_mut().for_each(|start| *start += before);
}

/// Lists in `mine`, ascending, the items whose `keys` fall in the `span`
/// cells from `first`, each with its cell counted from `first`. Each item is
/// written and kept only if it is the band's, with no branch: with two bands
/// that is a coin flip per key, and a mispredicted branch per key costs
/// more than the rest of the band's count.
fn list_band_items(keys: &[u32], first: u32, span: u32, mine: &mut Vec<(u32, u32)>) {
    mine.resize(keys.len(), (0, 0));
    let mut len = 0;
    for (item, &k) in keys.iter().enumerate() {
        let cell = k.wrapping_sub(first);
        mine[len] = (item as u32, cell);
        len += usize::from(cell < span);
    }
    mine.truncate(len);
}

/// Groups items by key with a counting sort: `place(item, slot)` is called
/// once per item, items ascending within a key, and afterwards
/// `starts[k]..starts[k + 1]` are key `k`'s slots. `starts` is reused.
pub fn counting_sort(keys: &[u32], buckets: usize, starts: &mut Vec<u32>, mut place: impl FnMut(usize, usize)) {
    starts.clear();
    starts.resize(buckets + 1, 0);
    for &k in keys {
        starts[k as usize + 1] += 1;
    }
    for b in 1..starts.len() {
        starts[b] += starts[b - 1];
    }
    // Each key's start is its fill cursor; once full it is the next key's start, so shift back.
    for (item, &k) in keys.iter().enumerate() {
        let at = &mut starts[k as usize];
        place(item, *at as usize);
        *at += 1;
    }
    starts.rotate_right(1);
    starts[0] = 0;
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random_boxes(n: usize, seed: u64) -> Vec<Aabb> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let c = DVec2::new(rng.random_range(-5.0..25.0), rng.random_range(-5.0..25.0));
                Aabb::around(c, rng.random_range(0.0..2.0))
            })
            .collect()
    }

    /// `n` points uniform over the square `range`^2.
    fn random_points(rng: &mut rand_chacha::ChaCha8Rng, n: usize, range: std::ops::Range<f64>) -> Vec<DVec2> {
        (0..n)
            .map(|_| DVec2::new(rng.random_range(range.clone()), rng.random_range(range.clone())))
            .collect()
    }

    /// A grid over [0, side]^2.
    fn square_grid(side: f64, cell: f64) -> UniformGrid {
        UniformGrid::new(
            Aabb {
                min: DVec2::ZERO,
                max: DVec2::splat(side),
            },
            cell,
        )
    }

    fn overlaps(a: &Aabb, b: &Aabb) -> bool {
        a.min.x <= b.max.x && b.min.x <= a.max.x && a.min.y <= b.max.y && b.min.y <= a.max.y
    }

    #[test]
    fn box_query_finds_each_overlapping_item_once() {
        let items = random_boxes(500, 1);
        let mut grid = square_grid(20.0, 1.3);
        grid.rebuild(items.iter().copied());
        for q in random_boxes(200, 2) {
            let mut found = Vec::new();
            grid.for_each_in(q, |i| found.push(i));
            let mut sorted = found.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), found.len(), "an item was reported twice");
            for (i, b) in items.iter().enumerate() {
                if overlaps(b, &q) {
                    assert!(found.contains(&(i as u32)), "missed item {i}");
                }
            }
        }
    }

    #[test]
    fn banded_counting_sort_is_the_one_pass_sort_for_any_cut() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for (cells, n) in [(1, 50), (3, 40), (7, 0), (64, 500), (500, 300)] {
            let keys: Vec<u32> = (0..n).map(|_| rng.random_range(0..cells as u32)).collect();
            let points: Vec<DVec2> = (0..n).map(|i| DVec2::new(i as f64, -(i as f64))).collect();
            let (mut want_starts, mut want_entries) = (Vec::new(), vec![0u32; n]);
            counting_sort(&keys, cells, &mut want_starts, |item, slot| {
                want_entries[slot] = item as u32
            });
            let want_points: Vec<DVec2> = want_entries.iter().map(|&i| points[i as usize]).collect();
            // Scratch left over from other sorts, as a grid reuses it.
            let mut band_items = vec![vec![(7, 7); 3]; 2];
            for bands in 1..=5 {
                let (mut starts, mut entries, mut entry_points) = (vec![9; 3], vec![0u32; n], vec![DVec2::NAN; n]);
                let sorted = SortedPoints {
                    starts: &mut starts,
                    entries: &mut entries,
                    entry_points: &mut entry_points,
                    band_items: &mut band_items,
                };
                sorted.fill(&keys, &points, cells, bands);
                assert_eq!(starts, want_starts, "{cells} cells, {bands} bands");
                assert_eq!(entries, want_entries, "{cells} cells, {bands} bands");
                assert_eq!(entry_points, want_points, "{cells} cells, {bands} bands");
            }
        }
    }

    #[test]
    fn a_point_grid_is_the_same_built_on_several_threads() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        // Enough points for the pool to cut the work; some outside the bounds.
        let points = random_points(&mut rng, 5000, -2.0..32.0);
        let build = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut grid = square_grid(30.0, 0.7);
                grid.rebuild_points(&points);
                let mut slots = Vec::new();
                grid.slots_of_items(&mut slots);
                let slots: Vec<u32> = slots.into_iter().map(AtomicU32::into_inner).collect();
                (
                    grid.starts.clone(),
                    grid.entries.clone(),
                    grid.entry_points.clone(),
                    slots,
                )
            })
        };
        let one = build(1);
        for (item, &slot) in one.3.iter().enumerate() {
            assert_eq!(one.1[slot as usize], item as u32, "slot of item {item}");
        }
        for threads in [2, 3] {
            assert!(build(threads) == one, "{threads} threads built another grid");
        }
    }

    #[test]
    fn point_radius_query_matches_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        // Some points outside the grid's bounds: they live in its edge cells.
        let points = random_points(&mut rng, 400, -3.0..23.0);
        let mut grid = square_grid(20.0, 1.1);
        grid.rebuild(random_boxes(50, 9)); // a box build first: buffers are reused
        grid.rebuild_points(&points);
        for _ in 0..300 {
            let q = DVec2::new(rng.random_range(-4.0..24.0), rng.random_range(-4.0..24.0));
            let reach = rng.random_range(0.0..3.0);
            let mut found = Vec::new();
            grid.for_each_slot_within(q, reach, |slot, d2| {
                let i = grid.entries()[slot];
                assert_eq!(d2, (points[i as usize] - q).length_squared());
                found.push(i);
            });
            found.sort();
            let want: Vec<u32> = (0..points.len() as u32)
                .filter(|&i| (points[i as usize] - q).length_squared() <= reach * reach)
                .collect();
            assert_eq!(found, want);
        }
    }

    #[test]
    fn pair_sweep_finds_each_close_pair_once() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let points = random_points(&mut rng, 300, -2.0..12.0);
        // Cells both smaller and larger than the reach.
        for (cell, reach) in [(1.0, 0.7), (0.4, 1.3), (3.0, 2.0), (1.0, 1.0)] {
            let mut grid = square_grid(10.0, cell);
            grid.rebuild_points(&points);
            let mut found = Vec::new();
            grid.for_each_pair_within(reach, |a, b, d2| {
                let (i, j) = (grid.entries()[a], grid.entries()[b]);
                assert_eq!(d2, (points[i as usize] - points[j as usize]).length_squared());
                found.push((i.min(j), i.max(j)));
            });
            let n = found.len();
            found.sort();
            found.dedup();
            assert_eq!(found.len(), n, "a pair was reported twice");
            let mut want = Vec::new();
            for i in 0..points.len() as u32 {
                for j in i + 1..points.len() as u32 {
                    if (points[i as usize] - points[j as usize]).length_squared() <= reach * reach {
                        want.push((i, j));
                    }
                }
            }
            assert_eq!(found, want, "cell {cell}, reach {reach}");
        }
    }

    #[test]
    fn nearest_matches_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let points = random_points(&mut rng, 300, 0.0..20.0);
        let mut grid = square_grid(20.0, 0.7);
        grid.rebuild(points.iter().map(|p| Aabb::around(*p, 0.0)));
        for _ in 0..200 {
            let q = DVec2::new(rng.random_range(-2.0..22.0), rng.random_range(-2.0..22.0));
            let got = grid.nearest(q, f64::INFINITY, |i| (points[i as usize] - q).length());
            let want = points.iter().map(|p| (*p - q).length()).fold(f64::INFINITY, f64::min);
            assert_eq!(got.map(|g| g.1), Some(want));
        }
        assert!(
            grid.nearest(DVec2::splat(10.0), 1e-6, |i| (points[i as usize] - DVec2::splat(10.0))
                .length())
                .is_none()
        );
    }
}
