//! A batch of one thread steps its worlds on the calling thread: none of its
//! work goes to rayon's global pool. (A test binary of its own: it names the
//! global pool's threads, which a process can do only once.)

#![cfg(target_os = "linux")]

mod common;

use common::{Buffers, config};
use swarmsim_envs::Batch;

/// The CPU time so far of every thread of this process named `global-*`, in ns.
fn global_pool_cpu_ns() -> u64 {
    let mut total = 0;
    for task in std::fs::read_dir("/proc/self/task").unwrap() {
        let dir = task.unwrap().path();
        let name = std::fs::read_to_string(dir.join("comm")).unwrap_or_default();
        if !name.starts_with("global-") {
            continue;
        }
        let stat = std::fs::read_to_string(dir.join("schedstat")).unwrap_or_default();
        total += stat
            .split_whitespace()
            .next()
            .and_then(|ns| ns.parse::<u64>().ok())
            .unwrap_or(0);
    }
    total
}

/// The global pool's CPU time while a batch of one thread builds, resets and steps 8 worlds 150 times.
fn global_pool_cpu_of_a_one_thread_batch() -> u64 {
    let before = global_pool_cpu_ns();
    let mut batch = Batch::new(swarmsim_runner::engine(), config(8, 1, Some(60))).unwrap();
    let mut out = Buffers::of(&batch);
    batch.reset(Some(3), &mut out.obs).unwrap();
    let actions = vec![0.4; batch.num_envs() * batch.num_agents() * 2];
    for _ in 0..150 {
        out.step(&mut batch, &actions).unwrap();
    }
    global_pool_cpu_ns() - before
}

#[test]
fn one_thread_leaves_the_global_pool_idle() {
    rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .thread_name(|i| format!("global-{i}"))
        .build_global()
        .expect("the global pool is not built yet in this test binary");
    // The pool's threads exist and are found (they are started at once).
    rayon::broadcast(|_| ());
    assert!(
        std::fs::read_dir("/proc/self/task").unwrap().any(|t| {
            std::fs::read_to_string(t.unwrap().path().join("comm")).is_ok_and(|n| n.starts_with("global-"))
        }),
        "no thread of the global pool found"
    );
    let one = global_pool_cpu_of_a_one_thread_batch();
    assert!(
        one < 2_000_000,
        "a batch of one thread kept the global pool busy for {one} ns"
    );
    // The measure sees work that does go to the global pool: an unsplit
    // loop stays here, a split one is shared out.
    let before = global_pool_cpu_ns();
    rayon::scope(|s| {
        for _ in 0..2 {
            s.spawn(|_| {
                let started = std::time::Instant::now();
                while started.elapsed() < std::time::Duration::from_millis(30) {
                    std::hint::spin_loop();
                }
            });
        }
    });
    let shared = global_pool_cpu_ns() - before;
    assert!(
        shared > 20_000_000,
        "30 ms spins on the global pool measured {shared} ns"
    );
}
