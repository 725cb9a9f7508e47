//! Assignment timings: our solver against `lsap` (SciPy's
//! algorithm in Rust) on 100, 500 and 1,000 square instances, uniform and
//! Euclidean, and our warm-started re-solve after one robot is blocked or
//! one target moves. `cargo bench -p swarmsim-assignment --bench assignment`.

// criterion_group! defines an undocumented public function.
#![allow(missing_docs)]

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use swarmsim_assignment::{CostMatrix, resolve, solve};

fn uniform(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    (0..n * n).map(|_| rng.random::<f64>()).collect()
}

/// Robots and targets uniform in the unit square; cost = distance.
fn euclidean(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut point = || (rng.random::<f64>(), rng.random::<f64>());
    let robots: Vec<_> = (0..n).map(|_| point()).collect();
    let targets: Vec<_> = (0..n).map(|_| point()).collect();
    robots
        .iter()
        .flat_map(|r| {
            targets
                .iter()
                .map(move |t| ((r.0 - t.0).powi(2) + (r.1 - t.1).powi(2)).sqrt())
        })
        .collect()
}

fn solvers(c: &mut Criterion) {
    for (kind, make) in [
        ("uniform", uniform as fn(usize, u64) -> Vec<f64>),
        ("euclidean", euclidean),
    ] {
        let mut group = c.benchmark_group(format!("solve_{kind}"));
        group.sample_size(10);
        for n in [100, 500, 1000] {
            let data = make(n, n as u64);
            let matrix = CostMatrix::new(n, n, data.clone()).unwrap();
            group.bench_with_input(BenchmarkId::new("swarmsim", n), &matrix, |b, m| b.iter(|| solve(m)));
            group.bench_with_input(BenchmarkId::new("lsap", n), &data, |b, d| {
                b.iter(|| lsap::solve(n, n, d, false).unwrap())
            });
        }
        group.finish();
    }
}

fn warm_start(c: &mut Criterion) {
    let n = 1000;
    let data = euclidean(n, 7);
    let matrix = CostMatrix::new(n, n, data).unwrap();
    let base = solve(&matrix);
    let mut group = c.benchmark_group("resolve_1000");
    group.sample_size(20);
    // One robot blocked: its row re-costed with a penalty on its own target.
    let mut blocked = matrix.clone();
    let row = 17;
    let col = base.row_to_col[row].unwrap();
    blocked.set(row, col, matrix.get(row, col).unwrap() + 1000.0).unwrap();
    group.bench_function("one_robot_blocked", |b| {
        b.iter(|| resolve(&blocked, &base, &[row], &[]))
    });
    // One target moved: its column re-costed.
    let mut moved = matrix.clone();
    let column: Vec<f64> = (0..n).map(|r| matrix.get(r, 3).unwrap() * 0.5 + 0.3).collect();
    moved.set_col(3, &column).unwrap();
    group.bench_function("one_target_moved", |b| b.iter(|| resolve(&moved, &base, &[], &[3])));
    group.bench_function("from_scratch", |b| b.iter(|| solve(&blocked)));
    group.finish();
}

criterion_group!(benches, solvers, warm_start);
criterion_main!(benches);
