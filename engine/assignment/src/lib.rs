//! Linear sum assignment: a minimum total cost matching on a dense cost matrix.
//!
//! The solver is the shortest augmenting path method of Jonker and Volgenant in
//! the form given by Crouse (2016), the algorithm behind SciPy's
//! `linear_sum_assignment`. It keeps dual prices `u` (rows) and `v` (columns)
//! with `u[i] + v[j] <= c[i][j]` everywhere and equality on matched pairs, and
//! for each unassigned row runs a Dijkstra search over the reduced costs to the
//! nearest unassigned column, then flips the matching along that path.
//! Worst case O(n² m) for n <= m; each search step is one sequential,
//! branch-free (vectorized) pass over a cost row. Ties go to a column that
//! ends the search (SciPy's rule), then to the lowest column index, so results
//! are deterministic.
//!
//! Rectangular matrices are allowed: every element of the smaller side is
//! assigned exactly once. Internally rows are the smaller side; [`solve`]
//! transposes a matrix with more rows than columns first, as SciPy does.
//!
//! [`resolve`] repairs a previous solution after a few rows (robots) or columns
//! (targets) changed, which costs one or two searches instead of n.

use std::fmt;

/// Largest cost magnitude accepted. With it every sum of costs and duals the
/// search forms stays far from `f64` overflow, so reduced costs stay finite.
pub const MAX_ABS_COST: f64 = 1e200;

/// "No partner" in the solver's internal matching arrays.
const NONE: usize = usize::MAX;

/// Why a cost matrix (or a change to one) was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AssignmentError {
    /// `rows * cols` does not fit in `usize`.
    SizeOverflow {
        /// Rows asked for.
        rows: usize,
        /// Columns asked for.
        cols: usize,
    },
    /// `actual` values were given where `expected` were needed.
    LengthMismatch {
        /// Number of values the shape needs.
        expected: usize,
        /// Number of values given.
        actual: usize,
    },
    /// The entry at (`row`, `col`) is NaN or infinite.
    NonFinite {
        /// Row of the bad entry.
        row: usize,
        /// Column of the bad entry.
        col: usize,
    },
    /// The entry at (`row`, `col`) has magnitude above [`MAX_ABS_COST`].
    TooLarge {
        /// Row of the bad entry.
        row: usize,
        /// Column of the bad entry.
        col: usize,
    },
    /// Row index `row` is not below `rows`.
    RowOutOfBounds {
        /// The row index given.
        row: usize,
        /// Number of rows in the matrix.
        rows: usize,
    },
    /// Column index `col` is not below `cols`.
    ColOutOfBounds {
        /// The column index given.
        col: usize,
        /// Number of columns in the matrix.
        cols: usize,
    },
}

impl fmt::Display for AssignmentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::SizeOverflow { rows, cols } => write!(f, "a {rows}x{cols} cost matrix is too large"),
            Self::LengthMismatch { expected, actual } => {
                write!(f, "expected {expected} cost values, got {actual}")
            }
            Self::NonFinite { row, col } => write!(f, "cost at row {row}, column {col} is not finite"),
            Self::TooLarge { row, col } => {
                write!(
                    f,
                    "cost at row {row}, column {col} exceeds {MAX_ABS_COST:e} in magnitude"
                )
            }
            Self::RowOutOfBounds { row, rows } => write!(f, "row {row} is out of bounds ({rows} rows)"),
            Self::ColOutOfBounds { col, cols } => write!(f, "column {col} is out of bounds ({cols} columns)"),
        }
    }
}

impl std::error::Error for AssignmentError {}

fn check_cost(x: f64, row: usize, col: usize) -> Result<(), AssignmentError> {
    if !x.is_finite() {
        Err(AssignmentError::NonFinite { row, col })
    } else if x.abs() > MAX_ABS_COST {
        Err(AssignmentError::TooLarge { row, col })
    } else {
        Ok(())
    }
}

/// A dense cost matrix, row-major, every entry finite and at most
/// [`MAX_ABS_COST`] in magnitude.
///
/// For a forbidden pair use a large finite penalty a few orders above the real
/// costs (e.g. 1e6 for distances in metres), not `f64::MAX`: the duals absorb
/// the penalty, and a huge one would swamp the real costs' precision.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CostMatrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

impl CostMatrix {
    /// Wraps `data`, row-major (`data[r * cols + c]` is the cost of row `r`, column `c`).
    ///
    /// # Errors
    ///
    /// If `data.len() != rows * cols`, or an entry is not finite or exceeds [`MAX_ABS_COST`].
    pub fn new(rows: usize, cols: usize, data: Vec<f64>) -> Result<Self, AssignmentError> {
        let expected = rows
            .checked_mul(cols)
            .ok_or(AssignmentError::SizeOverflow { rows, cols })?;
        if data.len() != expected {
            return Err(AssignmentError::LengthMismatch {
                expected,
                actual: data.len(),
            });
        }
        for (k, &x) in data.iter().enumerate() {
            // cols > 0 here: data is non-empty.
            check_cost(x, k / cols, k % cols)?;
        }
        Ok(Self { rows, cols, data })
    }

    /// Builds the matrix from `f(row, col)`, called in row-major order.
    ///
    /// # Errors
    ///
    /// If `rows * cols` overflows, or a value is not finite or exceeds [`MAX_ABS_COST`].
    pub fn from_fn(rows: usize, cols: usize, mut f: impl FnMut(usize, usize) -> f64) -> Result<Self, AssignmentError> {
        let len = rows
            .checked_mul(cols)
            .ok_or(AssignmentError::SizeOverflow { rows, cols })?;
        let mut data = Vec::with_capacity(len);
        for r in 0..rows {
            for c in 0..cols {
                let x = f(r, c);
                check_cost(x, r, c)?;
                data.push(x);
            }
        }
        Ok(Self { rows, cols, data })
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The entries, row-major.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// The cost at (`row`, `col`), or `None` outside the matrix.
    pub fn get(&self, row: usize, col: usize) -> Option<f64> {
        if row < self.rows && col < self.cols {
            self.data.get(row * self.cols + col).copied()
        } else {
            None
        }
    }

    /// Row `row`'s costs, or `None` outside the matrix.
    pub fn row(&self, row: usize) -> Option<&[f64]> {
        if row < self.rows {
            self.data.get(row * self.cols..(row + 1) * self.cols)
        } else {
            None
        }
    }

    fn check_index(&self, row: usize, col: usize) -> Result<(), AssignmentError> {
        if row >= self.rows {
            Err(AssignmentError::RowOutOfBounds { row, rows: self.rows })
        } else if col >= self.cols {
            Err(AssignmentError::ColOutOfBounds { col, cols: self.cols })
        } else {
            Ok(())
        }
    }

    /// Sets one entry.
    ///
    /// # Errors
    ///
    /// If the index is out of bounds or `x` is not a valid cost; the matrix is then unchanged.
    pub fn set(&mut self, row: usize, col: usize, x: f64) -> Result<(), AssignmentError> {
        self.check_index(row, col)?;
        check_cost(x, row, col)?;
        self.data[row * self.cols + col] = x;
        Ok(())
    }

    /// Replaces row `row` (e.g. a robot that moved or got blocked).
    ///
    /// # Errors
    ///
    /// If `row` is out of bounds, `costs.len() != cols` or a value is not a
    /// valid cost; the matrix is then unchanged.
    pub fn set_row(&mut self, row: usize, costs: &[f64]) -> Result<(), AssignmentError> {
        if row >= self.rows {
            return Err(AssignmentError::RowOutOfBounds { row, rows: self.rows });
        }
        if costs.len() != self.cols {
            return Err(AssignmentError::LengthMismatch {
                expected: self.cols,
                actual: costs.len(),
            });
        }
        for (c, &x) in costs.iter().enumerate() {
            check_cost(x, row, c)?;
        }
        self.data[row * self.cols..(row + 1) * self.cols].copy_from_slice(costs);
        Ok(())
    }

    /// Replaces column `col` (e.g. a target that moved).
    ///
    /// # Errors
    ///
    /// If `col` is out of bounds, `costs.len() != rows` or a value is not a
    /// valid cost; the matrix is then unchanged.
    pub fn set_col(&mut self, col: usize, costs: &[f64]) -> Result<(), AssignmentError> {
        if col >= self.cols {
            return Err(AssignmentError::ColOutOfBounds { col, cols: self.cols });
        }
        if costs.len() != self.rows {
            return Err(AssignmentError::LengthMismatch {
                expected: self.rows,
                actual: costs.len(),
            });
        }
        for (r, &x) in costs.iter().enumerate() {
            check_cost(x, r, col)?;
        }
        for (dst, &x) in self.data.iter_mut().skip(col).step_by(self.cols).zip(costs) {
            *dst = x;
        }
        Ok(())
    }

    /// The data transposed (cols x rows), in cache-sized tiles.
    fn transposed_data(&self) -> Vec<f64> {
        const TILE: usize = 32;
        let (rows, cols) = (self.rows, self.cols);
        let mut out = vec![0.0; self.data.len()];
        for r0 in (0..rows).step_by(TILE) {
            for c0 in (0..cols).step_by(TILE) {
                for r in r0..(r0 + TILE).min(rows) {
                    let src = &self.data[r * cols..(r + 1) * cols];
                    for c in c0..(c0 + TILE).min(cols) {
                        out[c * rows + r] = src[c];
                    }
                }
            }
        }
        out
    }
}

/// An optimal assignment with the dual prices that certify it.
///
/// Duals satisfy `row_duals[r] + col_duals[c] <= cost(r, c)` everywhere, with
/// equality on assigned pairs. In a rectangular problem the larger side's duals
/// are `<= 0` and exactly `0` on its unassigned elements.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Assignment {
    /// The column assigned to each row (`None` only when rows > cols).
    pub row_to_col: Vec<Option<usize>>,
    /// The row assigned to each column (`None` only when cols > rows).
    pub col_to_row: Vec<Option<usize>>,
    /// Dual price `u` of each row.
    pub row_duals: Vec<f64>,
    /// Dual price `v` of each column.
    pub col_duals: Vec<f64>,
    /// Sum of the assigned pairs' costs, added in row order.
    pub total_cost: f64,
}

impl Assignment {
    /// The assigned (row, column) pairs, in row order.
    pub fn pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.row_to_col
            .iter()
            .enumerate()
            .filter_map(|(r, c)| c.map(|c| (r, c)))
    }
}

/// Solves the assignment from scratch.
#[must_use]
pub fn solve(cost: &CostMatrix) -> Assignment {
    let (rows, cols) = (cost.rows, cost.cols);
    // The search needs rows on the smaller side; it scans many rows, so a
    // tall matrix is worth transposing once.
    let transposed = rows > cols;
    let owned = if transposed { cost.transposed_data() } else { Vec::new() };
    let (nr, nc, layout) = if transposed {
        (cols, rows, Layout::Rows(&owned))
    } else {
        (rows, cols, Layout::Rows(&cost.data))
    };
    let mut solver = Solver::new(
        nr,
        nc,
        layout,
        vec![0.0; nr],
        vec![0.0; nc],
        vec![NONE; nr],
        vec![NONE; nc],
    );
    // Cannot fail: costs are bounded and the duals start at 0.
    let _complete = solver.augment_free_rows();
    solver.into_assignment(cost, transposed)
}

/// Re-solves after the costs of `changed_rows` and `changed_cols` changed,
/// warm-started from `previous`, the optimal solution for the old costs.
///
/// Rows in `changed_rows`, and rows matched to columns in `changed_cols`, are
/// unassigned; a changed column gets the largest dual still feasible for the
/// assigned rows; then only the unassigned rows are augmented. With one changed
/// robot or target that is one or two searches, about 1 ms at 1000x1000.
/// Rectangular problems are warm-started too, exactly: the larger side's
/// unassigned elements act as matched to implicit zero-cost dummy rows. A tall
/// matrix (rows > cols) is read sideways rather than transposed, so a warm
/// start never costs O(rows * cols), but its searches run about 2x slower per
/// step than on a wide matrix: orient robots-vs-targets so rows <= cols if
/// re-solves are frequent.
///
/// Contract: every entry that differs from the costs `previous` was computed
/// for lies in a listed row or column; otherwise the result may be suboptimal
/// (check with [`is_optimal`] if unsure). Indices out of range and repeats are
/// ignored. If `previous` does not fit `cost` (other shape, incomplete or
/// inconsistent matching, non-finite duals) this falls back to [`solve`].
#[must_use]
pub fn resolve(cost: &CostMatrix, previous: &Assignment, changed_rows: &[usize], changed_cols: &[usize]) -> Assignment {
    let (rows, cols) = (cost.rows, cost.cols);
    if !fits(cost, previous) || previous.pairs().count() != rows.min(cols) {
        return solve(cost);
    }
    let internal = |m: &[Option<usize>]| m.iter().map(|x| x.unwrap_or(NONE)).collect::<Vec<_>>();
    let mut solver = if rows > cols {
        let mut s = Solver::new(
            cols,
            rows,
            Layout::Sideways(&cost.data),
            previous.col_duals.clone(),
            previous.row_duals.clone(),
            internal(&previous.col_to_row),
            internal(&previous.row_to_col),
        );
        s.warm_start(changed_cols, changed_rows);
        s
    } else {
        let mut s = Solver::new(
            rows,
            cols,
            Layout::Rows(&cost.data),
            previous.row_duals.clone(),
            previous.col_duals.clone(),
            internal(&previous.row_to_col),
            internal(&previous.col_to_row),
        );
        s.warm_start(changed_rows, changed_cols);
        s
    };
    if !solver.augment_free_rows() {
        // Only reachable with absurd duals in `previous` (overflowing sums).
        return solve(cost);
    }
    solver.into_assignment(cost, rows > cols)
}

/// Whether `a` is an optimal assignment for `cost`, by its dual certificate:
/// a complete consistent matching of the smaller side, `u[r] + v[c] <=
/// cost(r, c) + tol` everywhere, `|u[r] + v[c] - cost(r, c)| <= tol` on
/// assigned pairs, in a rectangular problem the larger side's unassigned
/// elements carrying its largest dual (within `tol`), and `total_cost` matching
/// the assigned costs. Passing certifies the total is within about
/// `2 * min(rows, cols) * tol` of the optimum. O(rows * cols).
#[must_use]
pub fn is_optimal(cost: &CostMatrix, a: &Assignment, tol: f64) -> bool {
    let (rows, cols) = (cost.rows, cost.cols);
    if !fits(cost, a) || a.pairs().count() != rows.min(cols) {
        return false;
    }
    for (r, row) in cost.data.chunks_exact(cols.max(1)).take(rows).enumerate() {
        let ur = a.row_duals[r];
        if row.iter().zip(&a.col_duals).any(|(&c, &vc)| ur + vc > c + tol) {
            return false;
        }
        if let Some(c) = a.row_to_col[r]
            && (ur + a.col_duals[c] - row[c]).abs() > tol
        {
            return false;
        }
    }
    if rows != cols {
        let (duals, partner) = if rows < cols {
            (&a.col_duals, &a.col_to_row)
        } else {
            (&a.row_duals, &a.row_to_col)
        };
        let free = || duals.iter().zip(partner).filter(|(_, p)| p.is_none()).map(|(&d, _)| d);
        let top = free().fold(f64::NEG_INFINITY, f64::max);
        if duals.iter().any(|&d| d > top + tol) || free().any(|d| d < top - tol) {
            return false;
        }
    }
    let sum = matched_cost(cost, &a.row_to_col);
    (sum - a.total_cost).abs() <= tol * (1.0 + rows.min(cols) as f64)
}

/// Whether `a`'s shapes fit `cost` and its matching is consistent and its duals finite.
fn fits(cost: &CostMatrix, a: &Assignment) -> bool {
    let (rows, cols) = (cost.rows, cost.cols);
    a.row_to_col.len() == rows
        && a.col_to_row.len() == cols
        && a.row_duals.len() == rows
        && a.col_duals.len() == cols
        && a.row_duals.iter().chain(&a.col_duals).all(|d| d.is_finite())
        && a.row_to_col
            .iter()
            .enumerate()
            .all(|(r, c)| c.is_none_or(|c| a.col_to_row.get(c) == Some(&Some(r))))
        && a.col_to_row
            .iter()
            .enumerate()
            .all(|(c, r)| r.is_none_or(|r| a.row_to_col.get(r) == Some(&Some(c))))
}

fn matched_cost(cost: &CostMatrix, row_to_col: &[Option<usize>]) -> f64 {
    row_to_col
        .iter()
        .enumerate()
        .filter_map(|(r, c)| c.and_then(|c| cost.get(r, c)))
        .sum()
}

/// In `row4col`: a column matched to one of the implicit dummy rows. In `pred`:
/// a column reached through them. Below NONE, above every real row index.
const DUMMY: usize = usize::MAX - 1;

/// How the solver reads its cost c[i][j], in its own orientation (nr <= nc).
#[derive(Clone, Copy)]
enum Layout<'a> {
    /// Row-major nr x nc.
    Rows(&'a [f64]),
    /// The caller's nc x nr row-major matrix, read as its transpose.
    Sideways(&'a [f64]),
}

/// Solver state in its own orientation: rows are the smaller side, nr <= nc.
///
/// With nr < nc, the nc - nr columns left unassigned are, in LP terms,
/// matched to nc - nr dummy rows of cost 0 that share one dual `w`, which
/// makes the problem square. Crouse's cold start leaves them unlabelled
/// (`NONE`, every one a valid end of a search, all with v = 0); a warm start
/// labels them `DUMMY`, so columns freed by the changes (`NONE`) can end
/// searches while keeping their own (lower) duals.
///
/// Invariants between augmentations: every assigned row `i` has
/// `u[i] + v[j] <= c[i][j]` for all `j`, with equality at `col4row[i]`; if
/// nr < nc, `w + v[j] <= 0` for all `j`, with equality on `DUMMY` columns.
/// Unassigned rows' `u` is free: their search overwrites it.
struct Solver<'a> {
    nr: usize,
    nc: usize,
    layout: Layout<'a>,
    u: Vec<f64>,
    v: Vec<f64>,
    /// Dual of the dummy rows.
    w: f64,
    col4row: Vec<usize>,
    /// A row, `NONE` or `DUMMY`.
    row4col: Vec<usize>,
    /// The `DUMMY` columns.
    dummies: Vec<usize>,
    /// Dummy rows left unmatched by a warm start.
    free_dummies: usize,
    // Search buffers, by column, reused across augmentations.
    /// Shortest path cost found so far to each column not yet reached.
    dist: Vec<f64>,
    /// `v`, with -inf for reached columns so the scan skips them without a branch.
    v_scan: Vec<f64>,
    /// Row preceding each column on its shortest path (or `DUMMY`).
    pred: Vec<usize>,
    /// Columns reached by the search, with their final path cost.
    reached: Vec<(usize, f64)>,
    /// One row gathered from a `Sideways` layout.
    row_buf: Vec<f64>,
}

impl<'a> Solver<'a> {
    fn new(
        nr: usize,
        nc: usize,
        layout: Layout<'a>,
        u: Vec<f64>,
        v: Vec<f64>,
        col4row: Vec<usize>,
        row4col: Vec<usize>,
    ) -> Self {
        let sideways = matches!(layout, Layout::Sideways(_));
        Self {
            nr,
            nc,
            layout,
            u,
            v,
            w: 0.0,
            col4row,
            row4col,
            dummies: Vec::new(),
            free_dummies: 0,
            dist: vec![0.0; nc],
            v_scan: vec![0.0; nc],
            pred: vec![0; nc],
            reached: Vec::with_capacity(nc),
            row_buf: if sideways { vec![0.0; nc] } else { Vec::new() },
        }
    }

    fn cost(&self, i: usize, j: usize) -> f64 {
        match self.layout {
            Layout::Rows(d) => d[i * self.nc + j],
            Layout::Sideways(d) => d[j * self.nr + i],
        }
    }

    fn unassign_row(&mut self, i: usize) {
        let j = std::mem::replace(&mut self.col4row[i], NONE);
        if j != NONE {
            self.row4col[j] = NONE;
        }
    }

    /// Restores the invariants after rows `changed_rows` and columns
    /// `changed_cols` changed, from a complete optimal previous state.
    fn warm_start(&mut self, changed_rows: &[usize], changed_cols: &[usize]) {
        let (nr, nc) = (self.nr, self.nc);
        let rectangular = nr < nc;
        if rectangular {
            // The previous solution's unassigned columns hold the dummy rows.
            for c in self.row4col.iter_mut().filter(|c| **c == NONE) {
                *c = DUMMY;
            }
        }
        // A changed row's constraints are unknown: free it, its search sets u anew.
        for &i in changed_rows.iter().filter(|&&i| i < nr) {
            self.unassign_row(i);
        }
        // A changed column's matched pair may no longer be tight: free it too.
        let mut changed = vec![false; nc];
        for &j in changed_cols.iter().filter(|&&j| j < nc) {
            changed[j] = true;
            let i = self.row4col[j];
            if i < DUMMY {
                self.unassign_row(i);
            }
        }
        if !rectangular {
            // Square: any feasible v works; the largest keeps the searches short.
            for j in (0..nc).filter(|&j| changed[j]) {
                if let Some(slack) = self.min_slack(j) {
                    self.v[j] = slack;
                }
            }
            return;
        }
        // Rectangular, with w = 0: every v <= 0, and DUMMY columns v = 0. A
        // positive v on an assigned column (only from a foreign `previous`)
        // is repaired by freeing the column.
        for (j, changed) in changed.iter_mut().enumerate() {
            let i = self.row4col[j];
            if i < DUMMY && self.v[j] > 0.0 {
                self.unassign_row(i);
                *changed = true;
            }
        }
        for (j, &changed) in changed.iter().enumerate() {
            let label = self.row4col[j];
            let repair = match label {
                NONE => changed || self.v[j] > 0.0,
                DUMMY => changed || self.v[j] != 0.0,
                _ => false,
            };
            if repair {
                // The largest v feasible for the assigned rows and the dummy rows.
                self.v[j] = self.min_slack(j).map_or(0.0, |s| s.min(0.0));
                if label == DUMMY && self.v[j] < 0.0 {
                    // Some row now prefers j to its match: unmatch j's dummy row,
                    // which gets one search, rather than freeing every such row.
                    self.row4col[j] = NONE;
                    self.free_dummies += 1;
                }
            }
        }
        self.w = 0.0;
        self.dummies = (0..nc).filter(|&j| self.row4col[j] == DUMMY).collect();
    }

    /// min over assigned rows of c[i][j] - u[i]: the largest feasible v[j].
    fn min_slack(&self, j: usize) -> Option<f64> {
        (0..self.nr)
            .filter(|&i| self.col4row[i] != NONE)
            .map(|i| self.cost(i, j) - self.u[i])
            .reduce(f64::min)
    }

    /// Augments every free dummy row and real row; false if a search failed.
    fn augment_free_rows(&mut self) -> bool {
        let mut complete = true;
        for _ in 0..std::mem::take(&mut self.free_dummies) {
            complete &= self.augment(DUMMY);
        }
        for i in 0..self.nr {
            if self.col4row[i] == NONE {
                complete &= self.augment(i);
            }
        }
        complete
    }

    /// Assigns free row `start` (or, for `DUMMY`, a free dummy row) along a
    /// shortest augmenting path and updates the duals.
    ///
    /// Ties between equally short paths go to a column that ends the search
    /// (SciPy's rule: fewer steps), then to the lowest column index.
    fn augment(&mut self, start: usize) -> bool {
        let (nr, nc) = (self.nr, self.nc);
        self.dist.fill(f64::INFINITY);
        self.v_scan.copy_from_slice(&self.v);
        self.reached.clear();
        // Row to scan next: a real row, DUMMY for the dummy rows, NONE for none.
        let mut scan = start;
        let mut min_val = 0.0;
        // All dummy rows are alike (cost 0, dual w), so the search scans at most
        // one, at path cost `dummy_cost`; from a real row it enters through the
        // DUMMY column `entry`.
        let mut dummy_cost = (start == DUMMY).then_some(0.0);
        let mut entry = NONE;
        let sink = loop {
            if scan == DUMMY {
                relax_dummy(&self.v_scan, &mut self.dist, &mut self.pred, min_val - self.w);
            } else if scan != NONE {
                let row = match self.layout {
                    Layout::Rows(d) => &d[scan * nc..(scan + 1) * nc],
                    Layout::Sideways(d) => {
                        for (b, &x) in self.row_buf.iter_mut().zip(d.iter().skip(scan).step_by(nr)) {
                            *b = x;
                        }
                        &self.row_buf
                    }
                };
                relax_row(
                    row,
                    &self.v_scan,
                    &mut self.dist,
                    &mut self.pred,
                    min_val - self.u[scan],
                    scan,
                );
            }
            let lowest = min_of(&self.dist);
            let index = if lowest < f64::INFINITY {
                locate(&self.dist, lowest, &self.row4col)
            } else {
                NONE
            };
            if index == NONE {
                // Unreachable with finite costs and duals: every unreached column
                // then has a finite path cost. Leave the row unassigned.
                return false;
            }
            min_val = lowest;
            mark_reached(&mut self.reached, &mut self.v_scan, &mut self.dist, index, lowest);
            match self.row4col[index] {
                NONE => break index,
                DUMMY => {
                    // The other DUMMY columns are ties at this cost whose dummy
                    // rows would add nothing: count them reached at once.
                    for &k in self.dummies.iter().filter(|&&k| k != index) {
                        mark_reached(&mut self.reached, &mut self.v_scan, &mut self.dist, k, lowest);
                    }
                    scan = if dummy_cost.is_none() {
                        dummy_cost = Some(lowest);
                        entry = index;
                        DUMMY
                    } else {
                        NONE
                    };
                }
                owner => scan = owner,
            }
        };
        // Dual update over the reached columns and the rows matched to them.
        if start != DUMMY {
            self.u[start] += min_val;
        }
        for &(j, dj) in &self.reached {
            let delta = min_val - dj;
            self.v[j] -= delta;
            let owner = self.row4col[j];
            if owner < DUMMY {
                self.u[owner] += delta;
            }
        }
        if let Some(d) = dummy_cost {
            self.w += min_val - d;
        }
        // Flip the path; bounded, so even corrupt input cannot loop forever.
        let mut j = sink;
        for _ in 0..=nr + 1 {
            let i = self.pred[j];
            if i == DUMMY {
                self.row4col[j] = DUMMY;
                if entry == NONE {
                    // The search started at the free dummy row: j takes it.
                    self.dummies.push(j);
                    break;
                }
                // j takes over the dummy row that the path left at `entry`.
                if let Some(slot) = self.dummies.iter_mut().find(|k| **k == entry) {
                    *slot = j;
                }
                j = entry;
                continue;
            }
            self.row4col[j] = i;
            let previous = std::mem::replace(&mut self.col4row[i], j);
            if i == start || previous == NONE {
                break;
            }
            j = previous;
        }
        true
    }

    fn into_assignment(mut self, cost: &CostMatrix, transposed: bool) -> Assignment {
        if self.nr < self.nc {
            // Shift the duals so the dummy rows' is 0: then v <= 0 everywhere and
            // v = 0 on unassigned columns, the rectangular LP's certificate.
            let w = self.w;
            for u in &mut self.u {
                *u -= w;
            }
            for (v, c) in self.v.iter_mut().zip(&mut self.row4col) {
                // min: rounding must not leave a v above 0 for the next warm start.
                *v = if *c >= DUMMY { 0.0 } else { (*v + w).min(0.0) };
                if *c == DUMMY {
                    *c = NONE;
                }
            }
        }
        let to_option = |m: Vec<usize>| m.into_iter().map(|x| (x < DUMMY).then_some(x)).collect::<Vec<_>>();
        let (row_to_col, col_to_row, row_duals, col_duals) = if transposed {
            (to_option(self.row4col), to_option(self.col4row), self.v, self.u)
        } else {
            (to_option(self.col4row), to_option(self.row4col), self.u, self.v)
        };
        let total_cost = matched_cost(cost, &row_to_col);
        Assignment {
            row_to_col,
            col_to_row,
            row_duals,
            col_duals,
            total_cost,
        }
    }
}

/// Counts column `j` reached at path cost `d`, out of later scans.
fn mark_reached(reached: &mut Vec<(usize, f64)>, v_scan: &mut [f64], dist: &mut [f64], j: usize, d: f64) {
    reached.push((j, d));
    v_scan[j] = f64::NEG_INFINITY;
    dist[j] = f64::INFINITY;
}

/// Relaxes every column through a dummy row (cost 0); `h` is the path cost to
/// it minus its dual `w`.
fn relax_dummy(v_scan: &[f64], dist: &mut [f64], pred: &mut [usize], h: f64) {
    for (&vj, (d, p)) in v_scan.iter().zip(dist.iter_mut().zip(pred.iter_mut())) {
        let r = h - vj;
        let better = r < *d;
        *d = d.min(r);
        *p = if better { DUMMY } else { *p };
    }
}

/// Relaxes every column's path cost through row `i`, whose costs are `row`;
/// `h` is the path cost to `i` minus `u[i]`. Branch-free, so it vectorizes.
/// Reached columns have `v_scan = -inf`, so they get `+inf` and stay untouched.
fn relax_row(row: &[f64], v_scan: &[f64], dist: &mut [f64], pred: &mut [usize], h: f64, i: usize) {
    for ((&c, &vj), (d, p)) in row.iter().zip(v_scan).zip(dist.iter_mut().zip(pred.iter_mut())) {
        let r = h + c - vj;
        let better = r < *d;
        // `min` rather than a select: LLVM turns the select into a branch.
        *d = d.min(r);
        *p = if better { i } else { *p };
    }
}

/// Lanes for the reductions below: independent accumulators that vectorize.
const LANES: usize = 8;

/// The smallest entry of `dist` (+inf if empty).
fn min_of(dist: &[f64]) -> f64 {
    let mut lanes = [f64::INFINITY; LANES];
    let mut chunks = dist.chunks_exact(LANES);
    for chunk in &mut chunks {
        for (m, &x) in lanes.iter_mut().zip(chunk) {
            *m = if x < *m { x } else { *m };
        }
    }
    lanes
        .iter()
        .chain(chunks.remainder())
        .fold(f64::INFINITY, |a, &x| if x < a { x } else { a })
}

/// The column whose `dist` equals `lowest`: the first unassigned one if any
/// (it ends the search), else the first one; `NONE` if there is none.
fn locate(dist: &[f64], lowest: f64, row4col: &[usize]) -> usize {
    let mut first = NONE;
    for (base, chunk) in (0..).step_by(LANES).zip(dist.chunks(LANES)) {
        // Non-short-circuit test of the whole chunk, so it vectorizes.
        if !chunk.iter().fold(false, |hit, &x| hit | (x == lowest)) {
            continue;
        }
        for (j, _) in (base..).zip(chunk).filter(|&(_, &x)| x == lowest) {
            if row4col.get(j) == Some(&NONE) {
                return j;
            }
            if first == NONE {
                first = j;
            }
        }
    }
    first
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmsim_math as math;

    /// SplitMix64: tiny, deterministic, good enough for test data.
    struct Rng(u64);

    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }

        fn unit(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
        }

        fn below(&mut self, n: usize) -> usize {
            (self.next_u64() % n as u64) as usize
        }
    }

    fn uniform(rng: &mut Rng, rows: usize, cols: usize) -> CostMatrix {
        CostMatrix::from_fn(rows, cols, |_, _| rng.unit()).unwrap()
    }

    fn points(rng: &mut Rng, n: usize) -> Vec<(f64, f64)> {
        (0..n).map(|_| (rng.unit(), rng.unit())).collect()
    }

    fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
        math::hypot(a.0 - b.0, a.1 - b.1)
    }

    fn euclidean(robots: &[(f64, f64)], targets: &[(f64, f64)]) -> CostMatrix {
        CostMatrix::from_fn(robots.len(), targets.len(), |r, t| dist(robots[r], targets[t])).unwrap()
    }

    /// Minimum over all injections of the smaller side into the larger one.
    fn brute_force(cost: &CostMatrix) -> f64 {
        fn go(cost: &CostMatrix, k: usize, used: &mut Vec<bool>, acc: f64, best: &mut f64, transposed: bool) {
            let (small, large) = if transposed {
                (cost.cols(), cost.rows())
            } else {
                (cost.rows(), cost.cols())
            };
            if k == small {
                *best = best.min(acc);
                return;
            }
            for l in 0..large {
                if !used[l] {
                    used[l] = true;
                    let c = if transposed { cost.get(l, k) } else { cost.get(k, l) }.unwrap();
                    go(cost, k + 1, used, acc + c, best, transposed);
                    used[l] = false;
                }
            }
        }
        let transposed = cost.rows() > cost.cols();
        let mut best = f64::INFINITY;
        let mut used = vec![false; cost.rows().max(cost.cols())];
        go(cost, 0, &mut used, 0.0, &mut best, transposed);
        if cost.rows().min(cost.cols()) == 0 { 0.0 } else { best }
    }

    /// Textbook O(n² m) Hungarian method with potentials (e-maxx), rows <= cols, 1-based.
    fn hungarian(cost: &CostMatrix) -> f64 {
        let t;
        let a = if cost.rows() > cost.cols() {
            t = CostMatrix::new(cost.cols(), cost.rows(), cost.transposed_data()).unwrap();
            &t
        } else {
            cost
        };
        let (n, m) = (a.rows(), a.cols());
        let at = |i: usize, j: usize| a.get(i - 1, j - 1).unwrap();
        let mut u = vec![0.0; n + 1];
        let mut v = vec![0.0; m + 1];
        let mut p = vec![0usize; m + 1];
        let mut way = vec![0usize; m + 1];
        for i in 1..=n {
            p[0] = i;
            let mut j0 = 0;
            let mut minv = vec![f64::INFINITY; m + 1];
            let mut used = vec![false; m + 1];
            loop {
                used[j0] = true;
                let i0 = p[j0];
                let mut delta = f64::INFINITY;
                let mut j1 = 0;
                for j in 1..=m {
                    if !used[j] {
                        let cur = at(i0, j) - u[i0] - v[j];
                        if cur < minv[j] {
                            minv[j] = cur;
                            way[j] = j0;
                        }
                        if minv[j] < delta {
                            delta = minv[j];
                            j1 = j;
                        }
                    }
                }
                for j in 0..=m {
                    if used[j] {
                        u[p[j]] += delta;
                        v[j] -= delta;
                    } else {
                        minv[j] -= delta;
                    }
                }
                j0 = j1;
                if p[j0] == 0 {
                    break;
                }
            }
            loop {
                let j1 = way[j0];
                p[j0] = p[j1];
                j0 = j1;
                if j0 == 0 {
                    break;
                }
            }
        }
        (1..=m).filter(|&j| p[j] != 0).map(|j| at(p[j], j)).sum()
    }

    fn assert_close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol * (1.0 + a.abs().max(b.abs())), "{a} vs {b}");
    }

    fn check(cost: &CostMatrix, a: &Assignment) {
        assert!(
            is_optimal(cost, a, 1e-9),
            "certificate fails for {}x{}",
            cost.rows(),
            cost.cols()
        );
    }

    #[test]
    fn matches_brute_force_on_small_instances() {
        let mut rng = Rng(1);
        for _ in 0..300 {
            let rows = rng.below(8) + 1;
            let cols = rng.below(8) + 1;
            // Mix continuous costs with small integers, which make many ties.
            let cost = if rng.below(2) == 0 {
                uniform(&mut rng, rows, cols)
            } else {
                CostMatrix::from_fn(rows, cols, |_, _| rng.below(4) as f64 - 1.0).unwrap()
            };
            let a = solve(&cost);
            check(&cost, &a);
            assert_close(a.total_cost, brute_force(&cost), 1e-9);
        }
    }

    #[test]
    fn matches_hungarian_on_larger_instances() {
        let mut rng = Rng(2);
        for &(rows, cols) in &[
            (50, 50),
            (120, 120),
            (200, 200),
            (80, 130),
            (130, 80),
            (1, 200),
            (200, 1),
        ] {
            let cost = uniform(&mut rng, rows, cols);
            let a = solve(&cost);
            check(&cost, &a);
            assert_close(a.total_cost, hungarian(&cost), 1e-9);
            let (r, t) = (points(&mut rng, rows), points(&mut rng, cols));
            let cost = euclidean(&r, &t);
            let a = solve(&cost);
            check(&cost, &a);
            assert_close(a.total_cost, hungarian(&cost), 1e-9);
        }
    }

    #[test]
    fn hand_checked_rectangles() {
        // Row 0 takes column 3 (cost 1), row 1 column 1 (cost 2), row 2 column 4 (cost 0).
        let data = vec![
            5.0, 9.0, 8.0, 1.0, 7.0, //
            6.0, 2.0, 3.0, 4.0, 9.0, //
            3.0, 8.0, 8.0, 2.0, 0.0,
        ];
        let cost = CostMatrix::new(3, 5, data.clone()).unwrap();
        let a = solve(&cost);
        assert_eq!(a.row_to_col, vec![Some(3), Some(1), Some(4)]);
        assert_eq!(a.col_to_row, vec![None, Some(1), None, Some(0), Some(2)]);
        assert_eq!(a.total_cost, 3.0);
        check(&cost, &a);
        let t = CostMatrix::new(5, 3, cost.transposed_data()).unwrap();
        let b = solve(&t);
        assert_eq!(b.col_to_row, a.row_to_col);
        assert_eq!(b.row_to_col, a.col_to_row);
        assert_eq!(b.total_cost, 3.0);
        check(&t, &b);
        // Unassigned larger-side elements carry dual 0.
        assert_eq!(a.col_duals[0], 0.0);
        assert_eq!(b.row_duals[2], 0.0);
    }

    #[test]
    fn degenerate_shapes() {
        for (rows, cols) in [(0, 0), (0, 4), (4, 0)] {
            let cost = CostMatrix::new(rows, cols, vec![]).unwrap();
            let a = solve(&cost);
            assert_eq!(a.row_to_col, vec![None; rows]);
            assert_eq!(a.col_to_row, vec![None; cols]);
            assert_eq!(a.total_cost, 0.0);
            check(&cost, &a);
            assert_eq!(resolve(&cost, &a, &[0], &[0]), a);
        }
        let cost = CostMatrix::new(1, 1, vec![-2.5]).unwrap();
        let a = solve(&cost);
        assert_eq!(a.row_to_col, vec![Some(0)]);
        assert_eq!(a.total_cost, -2.5);
        check(&cost, &a);
    }

    #[test]
    fn ties_are_valid_and_deterministic() {
        for (rows, cols) in [(6, 6), (4, 9), (9, 4), (300, 300)] {
            let cost = CostMatrix::new(rows, cols, vec![0.0; rows * cols]).unwrap();
            let a = solve(&cost);
            check(&cost, &a);
            assert_eq!(a, solve(&cost));
            assert_eq!(a.pairs().count(), rows.min(cols));
        }
    }

    #[test]
    fn rejects_bad_input() {
        assert_eq!(
            CostMatrix::new(2, 2, vec![0.0; 3]),
            Err(AssignmentError::LengthMismatch { expected: 4, actual: 3 })
        );
        assert_eq!(
            CostMatrix::new(2, 2, vec![0.0, 0.0, f64::NAN, 0.0]),
            Err(AssignmentError::NonFinite { row: 1, col: 0 })
        );
        assert_eq!(
            CostMatrix::from_fn(2, 3, |r, c| if (r, c) == (1, 2) { f64::INFINITY } else { 0.0 }),
            Err(AssignmentError::NonFinite { row: 1, col: 2 })
        );
        assert_eq!(
            CostMatrix::new(1, 2, vec![0.0, -1e300]),
            Err(AssignmentError::TooLarge { row: 0, col: 1 })
        );
        assert!(matches!(
            CostMatrix::new(usize::MAX, 2, vec![]),
            Err(AssignmentError::SizeOverflow { .. })
        ));
        let mut m = CostMatrix::new(2, 3, vec![0.0; 6]).unwrap();
        assert_eq!(
            m.set(2, 0, 1.0),
            Err(AssignmentError::RowOutOfBounds { row: 2, rows: 2 })
        );
        assert_eq!(
            m.set(0, 3, 1.0),
            Err(AssignmentError::ColOutOfBounds { col: 3, cols: 3 })
        );
        assert_eq!(
            m.set_col(1, &[1.0]),
            Err(AssignmentError::LengthMismatch { expected: 2, actual: 1 })
        );
        m.set_col(1, &[1.0, 2.0]).unwrap();
        m.set_row(1, &[3.0, 4.0, 5.0]).unwrap();
        assert_eq!(m.as_slice(), &[0.0, 1.0, 0.0, 3.0, 4.0, 5.0]);
        assert_eq!(m.get(1, 1), Some(4.0));
        assert_eq!(m.get(1, 3), None);
        assert_eq!(m.row(1), Some(&[3.0, 4.0, 5.0][..]));
    }

    /// A blocked robot: every target costs a large penalty except a few.
    fn block_row(rng: &mut Rng, cost: &mut CostMatrix, r: usize) {
        let cols = cost.cols();
        let mut row: Vec<f64> = (0..cols).map(|_| 1e3 + rng.unit()).collect();
        for _ in 0..3 {
            row[rng.below(cols)] = rng.unit();
        }
        cost.set_row(r, &row).unwrap();
    }

    fn warm_case(rng: &mut Rng, rows: usize, cols: usize, euclid: bool, rounds: usize) {
        let robots = points(rng, rows);
        let mut targets = points(rng, cols);
        let mut cost = if euclid {
            euclidean(&robots, &targets)
        } else {
            uniform(rng, rows, cols)
        };
        let mut a = solve(&cost);
        for round in 0..rounds {
            let (changed_rows, changed_cols) = match round % 4 {
                0 => {
                    let r = rng.below(rows);
                    block_row(rng, &mut cost, r);
                    (vec![r], vec![])
                }
                1 => {
                    // The target moves: its column is recomputed (or redrawn).
                    let t = rng.below(cols);
                    targets[t] = (rng.unit(), rng.unit());
                    let col: Vec<f64> = (0..rows)
                        .map(|r| {
                            if euclid {
                                dist(robots[r], targets[t])
                            } else {
                                rng.unit()
                            }
                        })
                        .collect();
                    cost.set_col(t, &col).unwrap();
                    (vec![], vec![t])
                }
                2 => {
                    // A robot is unblocked: its row becomes cheap again.
                    let r = rng.below(rows);
                    let row: Vec<f64> = (0..cols).map(|_| rng.unit() * 0.1).collect();
                    cost.set_row(r, &row).unwrap();
                    (vec![r, r], vec![])
                }
                _ => {
                    let (r, c) = (rng.below(rows), rng.below(cols));
                    block_row(rng, &mut cost, r);
                    cost.set(rng.below(rows), c, 5.0).unwrap();
                    (vec![r, rows + 7], vec![c])
                }
            };
            a = resolve(&cost, &a, &changed_rows, &changed_cols);
            check(&cost, &a);
            assert_close(a.total_cost, solve(&cost).total_cost, 1e-9);
        }
    }

    #[test]
    fn warm_start_matches_cold_solve() {
        let mut rng = Rng(3);
        for euclid in [false, true] {
            warm_case(&mut rng, 200, 200, euclid, 24);
            warm_case(&mut rng, 150, 200, euclid, 24);
            warm_case(&mut rng, 200, 150, euclid, 24);
            warm_case(&mut rng, 300, 301, euclid, 24);
            warm_case(&mut rng, 301, 300, euclid, 24);
            warm_case(&mut rng, 60, 300, euclid, 24);
            warm_case(&mut rng, 300, 60, euclid, 24);
            warm_case(&mut rng, 1000, 1000, euclid, 4);
        }
    }

    #[test]
    fn warm_start_on_small_instances_matches_brute_force() {
        let mut rng = Rng(4);
        for _ in 0..300 {
            let rows = rng.below(7) + 1;
            let cols = rng.below(7) + 1;
            let integer = rng.below(2) == 0;
            let draw = |rng: &mut Rng| if integer { rng.below(4) as f64 } else { rng.unit() };
            let mut cost = CostMatrix::from_fn(rows, cols, |_, _| draw(&mut rng)).unwrap();
            let mut a = solve(&cost);
            // Chained: each round starts from the previous round's warm result.
            for _ in 0..3 {
                let changed_rows: Vec<usize> = (0..rng.below(3)).map(|_| rng.below(rows)).collect();
                let changed_cols: Vec<usize> = (0..rng.below(3)).map(|_| rng.below(cols)).collect();
                for &r in &changed_rows {
                    for c in 0..cols {
                        cost.set(r, c, draw(&mut rng)).unwrap();
                    }
                }
                for &c in &changed_cols {
                    for r in 0..rows {
                        cost.set(r, c, draw(&mut rng)).unwrap();
                    }
                }
                a = resolve(&cost, &a, &changed_rows, &changed_cols);
                check(&cost, &a);
                assert_close(a.total_cost, brute_force(&cost), 1e-9);
            }
        }
    }

    #[test]
    fn warm_start_accepts_shifted_duals() {
        // (u + t, v - t) certifies the same matching in a square problem, and
        // needs repairing in a rectangular one (free duals no longer 0).
        let mut rng = Rng(7);
        for (rows, cols) in [(40, 40), (30, 45), (45, 30)] {
            for t in [0.37, -0.37] {
                let mut cost = uniform(&mut rng, rows, cols);
                let mut a = solve(&cost);
                a.row_duals.iter_mut().for_each(|u| *u += t);
                a.col_duals.iter_mut().for_each(|v| *v -= t);
                let r = rng.below(rows);
                block_row(&mut rng, &mut cost, r);
                let b = resolve(&cost, &a, &[r], &[]);
                check(&cost, &b);
                assert_close(b.total_cost, hungarian(&cost), 1e-9);
            }
        }
    }

    #[test]
    fn resolve_without_changes_keeps_the_solution() {
        let mut rng = Rng(5);
        let cost = uniform(&mut rng, 60, 90);
        let a = solve(&cost);
        assert_eq!(resolve(&cost, &a, &[], &[]), a);
    }

    #[test]
    fn resolve_falls_back_on_a_foreign_previous() {
        let mut rng = Rng(6);
        let cost = uniform(&mut rng, 30, 30);
        let other = solve(&uniform(&mut rng, 30, 31));
        let a = resolve(&cost, &other, &[], &[]);
        check(&cost, &a);
        let mut broken = solve(&cost);
        broken.row_to_col.swap(0, 1);
        let a = resolve(&cost, &broken, &[0], &[]);
        check(&cost, &a);
        assert!(!is_optimal(&cost, &broken, 1e-9));
    }
}
