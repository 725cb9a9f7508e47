//! Our assignment solver against an independent implementation (`lsap`, the
//! SciPy algorithm) on random instances, and its warm-started re-solve
//! against solving from scratch. Brute force for n <= 8 is in the module's
//! own unit tests.

use proptest::prelude::*;
use swarmsim_assignment::{CostMatrix, is_optimal, resolve, solve};

fn lsap_total(rows: usize, cols: usize, data: &[f64]) -> f64 {
    let (r, c) = lsap::solve(rows, cols, &data.to_vec(), false).unwrap();
    r.iter().zip(&c).map(|(i, j)| data[i * cols + j]).sum()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    #[test]
    fn totals_match_lsap_on_random_rectangular_instances(
        rows in 1usize..120,
        extra in 0usize..40,
        seed in any::<u64>(),
        integer in any::<bool>(),
    ) {
        let cols = rows + extra;
        let mut state = seed | 1;
        let mut next = || { state ^= state << 13; state ^= state >> 7; state ^= state << 17; state };
        let data: Vec<f64> = (0..rows * cols)
            .map(|_| if integer { (next() % 10) as f64 } else { (next() % 1_000_000) as f64 / 1e6 })
            .collect();
        let ours = solve(&CostMatrix::new(rows, cols, data.clone()).unwrap());
        let theirs = lsap_total(rows, cols, &data);
        prop_assert!((ours.total_cost - theirs).abs() < 1e-9, "ours {} vs lsap {}", ours.total_cost, theirs);
        // Tall matrices too (rows > cols): transpose the instance.
        let tall: Vec<f64> = (0..cols * rows).map(|k| data[(k % rows) * cols + k / rows]).collect();
        let ours_tall = solve(&CostMatrix::new(cols, rows, tall).unwrap());
        prop_assert!((ours_tall.total_cost - theirs).abs() < 1e-9);
    }

    #[test]
    fn a_warm_started_resolve_stays_optimal(n in 2usize..150, row in any::<prop::sample::Index>(), seed in any::<u64>()) {
        let mut state = seed | 1;
        let mut next = || { state ^= state << 13; state ^= state >> 7; state ^= state << 17; (state % 1_000_000) as f64 / 1e6 };
        let mut cost = CostMatrix::from_fn(n, n, |_, _| next()).unwrap();
        let base = solve(&cost);
        let r = row.index(n);
        let blocked_col = base.row_to_col[r].unwrap();
        cost.set(r, blocked_col, 1000.0).unwrap();
        let warm = resolve(&cost, &base, &[r], &[]);
        let cold = solve(&cost);
        prop_assert!(is_optimal(&cost, &warm, 1e-9));
        prop_assert!((warm.total_cost - cold.total_cost).abs() < 1e-9);
        prop_assert_ne!(warm.row_to_col[r], Some(blocked_col));
    }
}
