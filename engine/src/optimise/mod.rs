//! Optimisers over any objective function: PSO (Clerc constriction by default)
//! and MOPSO after Coello, Pulido and Lechuga (2004), both seeded and with
//! their evaluations spread over a rayon pool, so a seed gives the same result
//! on any thread count.
//!
//! Nothing here knows about robots: a [`Problem`] is a box of decision
//! variables and a function returning objective values to minimise. Crates
//! checked first (see README): `argmin` and `pso-rs` offer single-objective
//! PSO only (`pso-rs` draws from an unseeded thread RNG, so runs do not repeat);
//! `heuropt` and `turboswarm-core` have MOPSO modules we did not evaluate in depth.

mod mopso;
mod pareto;
mod pso;
pub mod test_problems;

use rayon::prelude::*;

pub use mopso::{Mopso, MopsoConfig, MopsoResult, MutationRule, VelocityRule};
pub use pareto::{Solution, dominates, hypervolume_2d, non_dominated};
pub use pso::{Pso, PsoConfig, PsoResult, Topology};

/// The box the decision variables live in.
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
}

impl Bounds {
    /// `lower[i] <= upper[i]` for every variable; panics are the caller's to avoid, so this checks.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, String> {
        if lower.len() != upper.len() || lower.is_empty() {
            return Err(format!(
                "bounds need the same, non-zero number of lower ({}) and upper ({}) values",
                lower.len(),
                upper.len()
            ));
        }
        for (i, (lo, hi)) in lower.iter().zip(&upper).enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(format!("variable {i}: bounds [{lo}, {hi}] are not a finite interval"));
            }
        }
        Ok(Self { lower, upper })
    }

    /// The same interval for `n` variables.
    pub fn uniform(n: usize, lower: f64, upper: f64) -> Result<Self, String> {
        Self::new(vec![lower; n], vec![upper; n])
    }

    pub fn dimensions(&self) -> usize {
        self.lower.len()
    }

    pub fn range(&self, i: usize) -> f64 {
        self.upper[i] - self.lower[i]
    }
}

/// A minimisation problem: decision bounds and the objective vector at a point.
pub trait Problem: Sync {
    fn bounds(&self) -> &Bounds;
    /// How many objectives [`Problem::evaluate`] returns.
    fn objectives(&self) -> usize;
    /// The objective values at `x` (inside the bounds). NaN counts as worst.
    fn evaluate(&self, x: &[f64]) -> Vec<f64>;
}

/// What an optimiser reports after each iteration (iteration 0 is the initial swarm).
pub struct IterationView<'a> {
    pub iteration: usize,
    pub evaluations: usize,
    pub positions: &'a [Vec<f64>],
    pub objectives: &'a [Vec<f64>],
    /// PSO: the best point so far (one); MOPSO: the repository.
    pub best: &'a [Solution],
}

/// Evaluates every point, in parallel on `pool` when given; the order of the
/// results is the order of `points` whatever the thread count.
pub(crate) fn evaluate_all<P: Problem + ?Sized>(
    problem: &P,
    points: &[Vec<f64>],
    pool: Option<&rayon::ThreadPool>,
) -> Vec<Vec<f64>> {
    let sanitise = |f: Vec<f64>| {
        f.into_iter()
            .map(|v| if v.is_nan() { f64::INFINITY } else { v })
            .collect()
    };
    match pool {
        Some(pool) => pool.install(|| points.par_iter().map(|x| sanitise(problem.evaluate(x))).collect()),
        None => points.iter().map(|x| sanitise(problem.evaluate(x))).collect(),
    }
}

/// A pool of `threads` workers, or none for 1 (evaluate on the calling thread).
pub fn worker_pool(threads: usize) -> Result<Option<rayon::ThreadPool>, String> {
    if threads <= 1 {
        return Ok(None);
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map(Some)
        .map_err(|e| format!("cannot start {threads} worker threads: {e}"))
}

/// The starting swarm: the given points first (clamped into the bounds), the rest uniform.
pub(crate) fn initial_swarm(
    initial: &[Vec<f64>],
    bounds: &Bounds,
    n: usize,
    rng: &mut impl rand::Rng,
) -> Vec<Vec<f64>> {
    (0..n)
        .map(|i| match initial.get(i) {
            Some(p) => p
                .iter()
                .enumerate()
                .map(|(d, v)| v.clamp(bounds.lower[d], bounds.upper[d]))
                .collect(),
            None => random_point(bounds, rng),
        })
        .collect()
}

/// Pairs each point with its objectives.
pub(crate) fn solutions(x: &[Vec<f64>], f: &[Vec<f64>]) -> Vec<Solution> {
    x.iter()
        .zip(f)
        .map(|(x, f)| Solution {
            x: x.clone(),
            f: f.clone(),
        })
        .collect()
}

/// A uniform point in the bounds.
pub(crate) fn random_point(bounds: &Bounds, rng: &mut impl rand::Rng) -> Vec<f64> {
    (0..bounds.dimensions())
        .map(|i| bounds.lower[i] + rng.random::<f64>() * bounds.range(i))
        .collect()
}
