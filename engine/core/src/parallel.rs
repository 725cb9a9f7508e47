//! Data parallelism inside systems. Work items are per entity and write only
//! their own item, so the result is the same on any number of threads; the
//! pool is the rayon pool the simulation was started with.
//!
//! Two ways in. [`for_each_item`] takes a query's items, gathered into a
//! list on one thread for the pool. The `*_rows` functions take the rows of
//! one table as rayon's zip of its component slices (a query's
//! `contiguous_iter_mut`), or any indexed parallel iterator, which the pool
//! splits where they lie: nothing is gathered, so no part of the pass runs
//! on one thread.

use rayon::prelude::*;

/// Below this many items a step runs sequentially: spawning tasks costs more.
const MIN_PARALLEL: usize = 2048;

thread_local! {
    static SEQUENTIAL: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f` with every parallel pass inside it (items and rows) on the calling thread.
pub fn sequentially<R>(f: impl FnOnce() -> R) -> R {
    let before = SEQUENTIAL.with(|s| s.replace(true));
    let result = f();
    SEQUENTIAL.with(|s| s.set(before));
    result
}

fn in_parallel() -> bool {
    !SEQUENTIAL.with(|s| s.get()) && rayon::current_num_threads() > 1
}

/// Runs `f` on every item (a query's `iter_mut()`, say), in parallel when the
/// current pool has several threads. On one thread the items are visited as
/// they come, without being gathered first.
pub fn for_each_item<T: Send>(items: impl IntoIterator<Item = T>, f: impl Fn(T) + Sync + Send) {
    let items = items.into_iter();
    if !in_parallel() {
        items.for_each(f);
        return;
    }
    // Room for every item up front: a filtered query's lower bound is 0, and
    // growing the list would copy it several times over. Items are read with
    // `for_each`: a query's own fold walks its tables densely, where `next`
    // (what `extend` and `collect` use) steps a cursor row by row.
    let mut gathered = Vec::with_capacity(items.size_hint().1.unwrap_or(0));
    items.for_each(|item| gathered.push(item));
    let per_task = rows_per_task(gathered.len());
    gathered.into_par_iter().with_min_len(per_task).for_each(f);
}

/// Why a query's `contiguous_iter_mut` cannot fail: every component the
/// engine queries this way lives in table storage (bevy's default).
pub const IN_TABLES: &str = "the engine's components are stored in tables";

/// The least rows a task of the pool takes: every row on the calling thread
/// (no split) unless the pool has several threads and there are enough rows.
fn rows_per_task(rows: usize) -> usize {
    if in_parallel() && rows >= MIN_PARALLEL {
        256
    } else {
        usize::MAX
    }
}

/// Runs `f` on every row (one table's component slices, zipped), in parallel
/// when the pool has several threads and there are enough rows.
pub fn for_each_row<I: IndexedParallelIterator>(rows: I, f: impl Fn(I::Item) + Sync + Send) {
    let per_task = rows_per_task(rows.len());
    rows.with_min_len(per_task).for_each(f);
}

/// Appends `f` of every row to `out`, in row order, as [`for_each_row`] runs them.
pub fn map_rows<I: IndexedParallelIterator, R: Send>(
    out: &mut Vec<R>,
    rows: I,
    f: impl Fn(I::Item) -> R + Sync + Send,
) {
    let per_task = rows_per_task(rows.len());
    out.par_extend(rows.with_min_len(per_task).map(f));
}

/// Folds the rows (one table's component slices, zipped) in consecutive
/// chunks, each into its own `init()` through `fold(&mut acc, row)`, in
/// parallel when the pool has several threads and there are enough rows,
/// and returns the chunks' results in row order: a caller that concatenates
/// them gets what one fold over every row gives, on any number of threads.
pub fn fold_row_chunks<I: IndexedParallelIterator, A: Send>(
    rows: I,
    init: impl Fn() -> A + Sync + Send,
    fold: impl Fn(&mut A, I::Item) + Sync + Send,
) -> Vec<A> {
    let len = rows.len();
    // A few chunks a thread, so a thread done early takes another.
    let chunk = match rows_per_task(len) {
        usize::MAX => len.max(1),
        least => least.max(len.div_ceil(4 * rayon::current_num_threads())),
    };
    // Boxed: rayon passes a fold's accumulator by value at every row, and a
    // box moves in a register where a list or two would be copied.
    let chunks: Vec<Box<A>> = rows
        .fold_chunks(
            chunk,
            || Box::new(init()),
            |mut acc, row| {
                fold(&mut acc, row);
                acc
            },
        )
        .collect();
    chunks.into_iter().map(|acc| *acc).collect()
}

/// The wrapping sum of `f` over the rows, as [`for_each_row`] runs them.
pub fn wrapping_sum_rows<I: IndexedParallelIterator>(rows: I, f: impl Fn(I::Item) -> u64 + Sync + Send) -> u64 {
    let per_task = rows_per_task(rows.len());
    rows.with_min_len(per_task).map(f).reduce(|| 0, u64::wrapping_add)
}

/// Cuts `0..len` into contiguous stripes, one per pool thread when there are
/// `work` items at least [`MIN_PARALLEL`] and several threads (else one
/// stripe), runs `f` on each, in parallel, and returns the results in stripe
/// order. A caller whose merge of them does not depend on where the cuts fall
/// (a minimum, a concatenation in order) gets the same result on any thread count.
pub fn map_stripes<R: Send>(len: usize, work: usize, f: impl Fn(std::ops::Range<usize>) -> R + Sync + Send) -> Vec<R> {
    let stripes = stripe_count(len, work);
    if stripes == 1 {
        return vec![f(0..len)];
    }
    (0..stripes)
        .into_par_iter()
        .map(|k| f(k * len / stripes..(k + 1) * len / stripes))
        .collect()
}

/// How many stripes [`map_stripes`] cuts `0..len` into for `work` items (1: it runs `f` once, here).
pub fn stripe_count(len: usize, work: usize) -> usize {
    if !in_parallel() || work < MIN_PARALLEL || len < 2 {
        1
    } else {
        rayon::current_num_threads().min(len)
    }
}
