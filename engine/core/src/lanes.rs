//! Four-lane kernels for the indexes' queries. A run of candidates is read
//! four at a time, and a candidate is left out by a lane mask, not a
//! branch: how many a run holds, and which of them is the asking robot,
//! are unpredictable, and a mispredicted branch costs more than the lanes
//! read past a run's end. Runs therefore come from arrays padded to whole
//! lanes past their last entry. Each lane computes what the scalar
//! expression does, with the same operations in the same order, and a
//! minimum does not depend on the lanes' order, so answers are the same
//! bit for bit.

use glam::DVec2;
use wide::f64x4;

/// Entries a kernel reads at a time: arrays they read keep this many less
/// one entries of padding after their last.
pub const RUN_LANES: usize = 4;

/// Lowers `least`, lane by lane, to the squared distances from `p` to
/// `points[..len]` but `points[skip]` (those of `(q - p).length_squared()`),
/// and calls `near(k, d2)` for each of those within `near2`. `points` goes
/// on to whole lanes past `len`.
#[inline(always)]
pub(crate) fn least_distance2(
    p: DVec2,
    points: &[DVec2],
    len: usize,
    skip: usize,
    least: &mut f64x4,
    near2: f64,
    mut near: impl FnMut(usize, f64),
) {
    let (px, py) = (f64x4::splat(p.x), f64x4::splat(p.y));
    let mut first = 0;
    while first < len {
        let q = &points[first..first + RUN_LANES];
        let dx = f64x4::from_array([q[0].x, q[1].x, q[2].x, q[3].x]) - px;
        let dy = f64x4::from_array([q[0].y, q[1].y, q[2].y, q[3].y]) - py;
        // Infinity added leaves a lane out: those past the run, and the skipped one.
        let past = PAST_RUN[(len - first).min(RUN_LANES)];
        let skipped = SKIPPED[skip.wrapping_sub(first).min(RUN_LANES)];
        let d2 = (dx * dx + dy * dy) + past + skipped;
        *least = d2.fast_min(*least);
        let mut close = d2.simd_le(f64x4::splat(near2)).to_bitmask();
        if close != 0 {
            let d2 = d2.to_array();
            while close != 0 {
                let j = close.trailing_zeros() as usize;
                near(first + j, d2[j]);
                close &= close - 1;
            }
        }
        first += RUN_LANES;
    }
}

/// `PAST_RUN[n]`: nothing added to the first `n` lanes, infinity to the rest.
const PAST_RUN: [f64x4; RUN_LANES + 1] = infinity_tables(RUN_LANES);

/// `SKIPPED[j]`: infinity added to lane `j` alone (none for `j` = [`RUN_LANES`]).
const SKIPPED: [f64x4; RUN_LANES + 1] = infinity_tables(1);

/// Entry `k` has infinity in lanes `k..k + width` (those in range) and 0 elsewhere.
const fn infinity_tables(width: usize) -> [f64x4; RUN_LANES + 1] {
    let mut table = [f64x4::ZERO; RUN_LANES + 1];
    let mut k = 0;
    while k <= RUN_LANES {
        let mut lanes = [0.0; RUN_LANES];
        let mut j = k;
        while j < RUN_LANES && j < k + width {
            lanes[j] = f64::INFINITY;
            j += 1;
        }
        table[k] = f64x4::from_array(lanes);
        k += 1;
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn least_distance2_is_the_scalar_minimum_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        for case in 0..5_000 {
            let len = rng.random_range(0..13);
            // Points past the run are other cells' points: anything finite, some nearer than all.
            let points: Vec<DVec2> = (0..len + RUN_LANES - 1)
                .map(|_| DVec2::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0)))
                .collect();
            let p = DVec2::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0));
            let skip = match rng.random_range(0..3) {
                0 => usize::MAX - rng.random_range(0..5),
                _ => rng.random_range(0..len + 2),
            };
            let near2 = rng.random_range(0.0..1.0);
            let kept = (0..len)
                .filter(|&k| k != skip)
                .map(|k| (k, (points[k] - p).length_squared()));
            let want_least = kept.clone().map(|(_, d2)| d2).fold(f64::INFINITY, f64::min);
            let want_near: Vec<(usize, u64)> = kept
                .filter(|(_, d2)| *d2 <= near2)
                .map(|(k, d2)| (k, d2.to_bits()))
                .collect();
            let start = rng.random_range(0.0..4.0);
            let mut least = f64x4::splat(start);
            let mut near = Vec::new();
            least_distance2(p, &points, len, skip, &mut least, near2, |k, d2| {
                near.push((k, d2.to_bits()))
            });
            assert_eq!(
                least.reduce_min().to_bits(),
                want_least.min(start).to_bits(),
                "case {case}"
            );
            assert_eq!(near, want_near, "case {case}: len {len}, skip {skip}");
        }
    }
}
