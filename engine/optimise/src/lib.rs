//! Optimisers over any objective function: PSO (HCLPSO by default; CLPSO and
//! Clerc-constriction PSO as named configurations) and MOPSO (SMPSO by
//! default, with Coello, Pulido and Lechuga's 2004 MOPSO and SMPSO as
//! published as named configurations), both seeded and with their
//! evaluations spread over a rayon pool, so a seed gives the same result on
//! any thread count.
//!
//! Each runs in two ways: [`Pso::run`] / [`Mopso::run`] evaluate a
//! [`Problem`] themselves, and [`PsoState`] / [`MopsoState`] hand out points
//! (`ask`) and take their objective values back (`tell`), for an evaluator
//! outside (a cluster, a robot, a Python loop). `run` is a loop over ask and
//! tell. The states serialise with serde, random stream included, so a long
//! tune can stop and resume exactly where it was.
//!
//! Nothing here knows about robots: a [`Problem`] is a box of decision
//! variables and a function returning objective values to minimise. Crates
//! checked first (see docs/tuning.md): `argmin` and `pso-rs` offer single-objective
//! PSO only (`pso-rs` draws from an unseeded thread RNG, so runs do not repeat);
//! `heuropt` and `turboswarm-core` have MOPSO modules we did not evaluate in depth.

mod mopso;
mod pareto;
mod pso;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use mopso::{ArchiveRule, MemoryRule, Mopso, MopsoConfig, MopsoResult, MopsoState, MutationRule, VelocityRule};
pub use pareto::{Solution, dominates, hypervolume_2d, non_dominated};
pub use pso::{Pso, PsoConfig, PsoResult, PsoState, Topology};

/// What an optimiser refuses to start with.
#[derive(Debug, thiserror::Error)]
pub enum OptimiseError {
    /// The lower and upper bounds differ in length, or are empty.
    #[error("bounds need the same, non-zero number of lower ({lower}) and upper ({upper}) values")]
    BoundsLength {
        /// Lower bounds given.
        lower: usize,
        /// Upper bounds given.
        upper: usize,
    },
    /// One variable's bounds are not a finite interval.
    #[error("variable {variable}: bounds [{lower}, {upper}] are not a finite interval")]
    Interval {
        /// The variable's index.
        variable: usize,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },
    /// `tell` was called with no points outstanding: call `ask` first.
    #[error("nothing was asked: call ask before tell")]
    NothingAsked,
    /// `tell` was given a different number of points than `ask` gave out.
    #[error("told {told} points, but {asked} were asked")]
    PointCount {
        /// Points the last `ask` gave out.
        asked: usize,
        /// Points told.
        told: usize,
    },
    /// `tell` was given a different number of objective vectors than points.
    #[error("told {values} objective vectors for {points} points")]
    ValueCount {
        /// Points told.
        points: usize,
        /// Objective vectors told.
        values: usize,
    },
    /// A told point has the wrong number of decision variables.
    #[error("point {point} has {got} variables, but the bounds have {expected}")]
    PointLength {
        /// The point's index in the batch.
        point: usize,
        /// Variables the bounds have.
        expected: usize,
        /// Variables the point has.
        got: usize,
    },
    /// A told point lies outside the bounds (or is not a number).
    #[error("point {point}: variable {variable} = {value} is outside [{lower}, {upper}]")]
    OutOfBounds {
        /// The point's index in the batch.
        point: usize,
        /// The variable's index.
        variable: usize,
        /// Its value.
        value: f64,
        /// The variable's lower bound.
        lower: f64,
        /// The variable's upper bound.
        upper: f64,
    },
    /// A told objective vector has the wrong length (or none at all).
    #[error("point {point} has {got} objective values, expected {expected}")]
    ValueLength {
        /// The point's index in the batch.
        point: usize,
        /// Objective values expected (those of the first batch told; at least 1).
        expected: usize,
        /// Objective values given.
        got: usize,
    },
    /// A told objective value is NaN (tell +infinity for "as bad as it gets").
    #[error("point {point}: objective {objective} is NaN")]
    NotANumber {
        /// The point's index in the batch.
        point: usize,
        /// The objective's index.
        objective: usize,
    },
    /// The evaluation thread pool could not be started.
    #[error("cannot start {threads} worker threads: {source}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// What rayon said.
        #[source]
        source: rayon::ThreadPoolBuildError,
    },
}

/// The box the decision variables live in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// Lower bound of each decision variable.
    pub lower: Vec<f64>,
    /// Upper bound of each decision variable.
    pub upper: Vec<f64>,
}

impl Bounds {
    /// `lower[i] <= upper[i]` for every variable; panics are the caller's to avoid, so this checks.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, OptimiseError> {
        if lower.len() != upper.len() || lower.is_empty() {
            return Err(OptimiseError::BoundsLength {
                lower: lower.len(),
                upper: upper.len(),
            });
        }
        for (variable, (&lo, &hi)) in lower.iter().zip(&upper).enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(OptimiseError::Interval {
                    variable,
                    lower: lo,
                    upper: hi,
                });
            }
        }
        Ok(Self { lower, upper })
    }

    /// The same interval for `n` variables.
    pub fn uniform(n: usize, lower: f64, upper: f64) -> Result<Self, OptimiseError> {
        Self::new(vec![lower; n], vec![upper; n])
    }

    /// Number of decision variables.
    pub fn dimensions(&self) -> usize {
        self.lower.len()
    }

    /// Width of variable `i`'s interval, `upper[i] - lower[i]`.
    pub fn range(&self, i: usize) -> f64 {
        self.upper[i] - self.lower[i]
    }
}

/// A minimisation problem: decision bounds and the objective vector at a point.
pub trait Problem: Sync {
    /// The box the decision variables live in.
    fn bounds(&self) -> &Bounds;
    /// How many objectives [`Problem::evaluate`] returns.
    fn objectives(&self) -> usize;
    /// The objective values at `x` (inside the bounds). NaN counts as worst.
    fn evaluate(&self, x: &[f64]) -> Vec<f64>;
}

/// What an optimiser reports after each iteration (iteration 0 is the initial swarm).
pub struct IterationView<'a> {
    /// The iteration just finished (0 for the initial swarm).
    pub iteration: usize,
    /// Objective evaluations made so far.
    pub evaluations: usize,
    /// Every particle's position after this iteration.
    pub positions: &'a [Vec<f64>],
    /// Every particle's objective values at `positions` (NaN replaced by infinity).
    pub objectives: &'a [Vec<f64>],
    /// PSO: the best point so far (one); MOPSO: the repository.
    pub best: &'a [Solution],
}

/// An optimiser's run, asked and told: [`AskTell::ask`] gives the points to
/// evaluate, [`AskTell::tell`] takes them back with their objective values,
/// until [`AskTell::is_finished`]. The caller evaluates, so a run can be
/// spread over processes or machines, and a state that serialises can stop
/// between any two calls.
pub trait AskTell {
    /// What a finished run gives.
    type Output;
    /// The optimiser's name, for messages.
    const NAME: &'static str;
    /// The points to evaluate next; asking again before telling gives the same points.
    fn ask(&mut self) -> Vec<Vec<f64>>;
    /// The points last asked, with their objective values, one vector a point.
    fn tell(&mut self, points: &[Vec<f64>], values: &[Vec<f64>]) -> Result<(), OptimiseError>;
    /// The iteration last told, as an observer sees it.
    fn view(&self) -> IterationView<'_>;
    /// Whether the run has spent its budget.
    fn is_finished(&self) -> bool;
    /// The run's result, consuming the state.
    fn into_result(self) -> Self::Output;
}

/// Runs `state` to its end on `problem`, evaluating on `pool` when given and
/// calling `observe` after every iteration.
///
/// # Panics
/// When `problem`'s objective values do not fit what was asked.
pub(crate) fn run_to_end<S: AskTell, P: Problem + ?Sized>(
    mut state: S,
    problem: &P,
    pool: Option<&rayon::ThreadPool>,
    mut observe: impl FnMut(&IterationView),
) -> S::Output {
    loop {
        let points = state.ask();
        let values = evaluate_all(problem, &points, pool);
        if let Err(e) = state.tell(&points, &values) {
            panic!("{}: the problem's objective values do not fit: {e}", S::NAME);
        }
        observe(&state.view());
        if state.is_finished() {
            return state.into_result();
        }
    }
}

/// Checks a told batch against the asked one: as many points and objective
/// vectors as were asked, each point inside `bounds`, each objective vector
/// of one length (`objectives`, or the first vector's when none is known yet;
/// at least 1) and free of NaN. Returns the number of objectives.
pub(crate) fn check_told(
    bounds: &Bounds,
    asked: usize,
    points: &[Vec<f64>],
    values: &[Vec<f64>],
    objectives: Option<usize>,
) -> Result<usize, OptimiseError> {
    if points.len() != asked {
        return Err(OptimiseError::PointCount {
            asked,
            told: points.len(),
        });
    }
    if values.len() != points.len() {
        return Err(OptimiseError::ValueCount {
            points: points.len(),
            values: values.len(),
        });
    }
    let expected = objectives.unwrap_or_else(|| values.first().map_or(1, Vec::len).max(1));
    for (point, (x, f)) in points.iter().zip(values).enumerate() {
        if x.len() != bounds.dimensions() {
            return Err(OptimiseError::PointLength {
                point,
                expected: bounds.dimensions(),
                got: x.len(),
            });
        }
        for (variable, &value) in x.iter().enumerate() {
            let (lower, upper) = (bounds.lower[variable], bounds.upper[variable]);
            // Written so that NaN fails too.
            if !(value >= lower && value <= upper) {
                return Err(OptimiseError::OutOfBounds {
                    point,
                    variable,
                    value,
                    lower,
                    upper,
                });
            }
        }
        if f.len() != expected {
            return Err(OptimiseError::ValueLength {
                point,
                expected,
                got: f.len(),
            });
        }
        if let Some(objective) = f.iter().position(|v| v.is_nan()) {
            return Err(OptimiseError::NotANumber { point, objective });
        }
    }
    Ok(expected)
}

/// Evaluates every point, in parallel on `pool` when given; the order of the
/// results is the order of `points` whatever the thread count.
pub fn evaluate_all<P: Problem + ?Sized>(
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
pub fn worker_pool(threads: usize) -> Result<Option<rayon::ThreadPool>, OptimiseError> {
    if threads <= 1 {
        return Ok(None);
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map(Some)
        .map_err(|source| OptimiseError::Threads { threads, source })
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
