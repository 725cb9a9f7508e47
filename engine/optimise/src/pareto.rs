//! Pareto dominance, non-dominated filtering and the 2-D hypervolume.

use serde::{Deserialize, Serialize};

/// A decision point and its objective values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Solution {
    /// The decision variables.
    pub x: Vec<f64>,
    /// The objective values at `x` (all minimised).
    pub f: Vec<f64>,
}

/// Whether `a` dominates `b` (minimisation): no worse anywhere, better somewhere.
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    let mut better = false;
    for (x, y) in a.iter().zip(b) {
        if x > y {
            return false;
        }
        better |= x < y;
    }
    better
}

/// The members no other member dominates, in their original order; of equal
/// objective vectors only the first is kept.
pub fn non_dominated(solutions: &[Solution]) -> Vec<Solution> {
    let mut kept: Vec<Solution> = Vec::new();
    for s in solutions {
        if kept.iter().any(|k| dominates(&k.f, &s.f) || k.f == s.f) {
            continue;
        }
        kept.retain(|k| !dominates(&s.f, &k.f));
        kept.push(s.clone());
    }
    kept
}

/// The area dominated by `points` (two objectives, minimised) and bounded by
/// `reference`; points not strictly better than the reference in both add nothing.
pub fn hypervolume_2d(points: &[[f64; 2]], reference: [f64; 2]) -> f64 {
    let mut inside: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|p| p[0] < reference[0] && p[1] < reference[1])
        .collect();
    inside.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    // Each non-dominated point owns the slab from its f1 to the next one's.
    let front: Vec<[f64; 2]> = {
        let mut f = Vec::new();
        let mut best = f64::INFINITY;
        for p in &inside {
            if p[1] < best {
                best = p[1];
                f.push(*p);
            }
        }
        f
    };
    let mut area = 0.0;
    for (i, p) in front.iter().enumerate() {
        let right = front.get(i + 1).map_or(reference[0], |q| q[0]);
        area += (right - p[0]) * (reference[1] - p[1]);
    }
    area
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sol(f: [f64; 2]) -> Solution {
        Solution {
            x: vec![],
            f: f.to_vec(),
        }
    }

    #[test]
    fn dominance_is_strict() {
        assert!(dominates(&[1.0, 1.0], &[1.0, 2.0]));
        assert!(!dominates(&[1.0, 2.0], &[1.0, 2.0]));
        assert!(!dominates(&[0.0, 3.0], &[1.0, 2.0]));
    }

    #[test]
    fn non_dominated_filters_and_dedups() {
        let set = [
            sol([1.0, 3.0]),
            sol([2.0, 2.0]),
            sol([2.0, 4.0]),
            sol([1.0, 3.0]),
            sol([3.0, 1.0]),
        ];
        let front = non_dominated(&set);
        let fs: Vec<_> = front.iter().map(|s| s.f.clone()).collect();
        assert_eq!(fs, vec![vec![1.0, 3.0], vec![2.0, 2.0], vec![3.0, 1.0]]);
    }

    #[test]
    fn hypervolume_of_a_staircase() {
        // Three points under reference (4, 4): slabs 1x3 + 1x2 + 2x1... computed by hand.
        let hv = hypervolume_2d(&[[1.0, 3.0], [2.0, 2.0], [3.0, 1.0], [2.5, 3.5]], [4.0, 4.0]);
        assert!((hv - (1.0 * 1.0 + 1.0 * 2.0 + 1.0 * 3.0)).abs() < 1e-12, "{hv}");
        assert_eq!(hypervolume_2d(&[[5.0, 0.0]], [4.0, 4.0]), 0.0);
    }
}
