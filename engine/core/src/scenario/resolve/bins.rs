//! A hash grid of points, for the overlap checks of generated layouts and obstacles.

use glam::DVec2;

/// Points binned into square cells, grown one point at a time (for placing
/// random layouts; the simulation's own index is rebuilt whole each step).
pub(super) struct Bins {
    cell: f64,
    cells: std::collections::HashMap<(i64, i64), Vec<usize>>,
}

impl Bins {
    /// `cell` must be at least the largest distance a query cares about.
    pub(super) fn new(cell: f64) -> Self {
        Self {
            cell: cell.max(1e-6),
            cells: std::collections::HashMap::new(),
        }
    }

    pub(super) fn key(&self, p: DVec2) -> (i64, i64) {
        ((p.x / self.cell).floor() as i64, (p.y / self.cell).floor() as i64)
    }

    pub(super) fn insert(&mut self, p: DVec2, item: usize) {
        let key = self.key(p);
        self.cells.entry(key).or_default().push(item);
    }

    /// Items in the 3 x 3 cells around `p` (their order does not matter to callers).
    pub(super) fn near(&self, p: DVec2) -> impl Iterator<Item = usize> + '_ {
        let (cx, cy) = self.key(p);
        (-1..=1)
            .flat_map(move |dy| (-1..=1).map(move |dx| (cx + dx, cy + dy)))
            .filter_map(|k| self.cells.get(&k))
            .flatten()
            .copied()
    }
}
