//! Data parallelism inside systems. Work items are per entity and write only
//! their own item, so the result is the same on any number of threads; the
//! pool is the rayon pool the simulation was started with.

use rayon::prelude::*;

/// Below this many items a step runs sequentially: spawning tasks costs more.
const MIN_PARALLEL: usize = 2048;

thread_local! {
    static SEQUENTIAL: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f` with every [`for_each_item`] inside it on the calling thread.
pub fn sequentially<R>(f: impl FnOnce() -> R) -> R {
    let before = SEQUENTIAL.with(|s| s.replace(true));
    let result = f();
    SEQUENTIAL.with(|s| s.set(before));
    result
}

/// Runs `f` on every item, in parallel when the current pool has several threads.
pub fn for_each_item<T: Send>(items: &mut [T], f: impl Fn(&mut T) + Sync + Send) {
    if items.len() < MIN_PARALLEL || SEQUENTIAL.with(|s| s.get()) || rayon::current_num_threads() == 1 {
        items.iter_mut().for_each(f);
    } else {
        items.par_iter_mut().with_min_len(256).for_each(f);
    }
}
