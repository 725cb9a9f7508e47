//! Particle swarm optimisation of one objective:
//! v <- w v + c1 r1 (pbest - x) + c2 r2 (leader - x); x <- x + v, inside the bounds.
//! It minimises a problem's first objective; the others ride along for observers.

use rand::Rng;

use super::{IterationView, Problem, Solution, evaluate_all, initial_swarm, random_point};
use swarmsim_math::stream::derive_stream;

/// Whose best a particle follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topology {
    /// The whole swarm's best (the report's gbest).
    Global,
    /// The best of the particle and its `k` neighbours on each side of a ring:
    /// slower to converge, far less prone to stall in a local minimum.
    Ring(usize),
}

/// PSO settings. The defaults are Clerc's constriction (w = 0.7298, c1 = c2 = 1.49618).
#[derive(Clone, Debug, PartialEq)]
pub struct PsoConfig {
    /// Swarm size.
    pub particles: usize,
    /// Iterations after the initial swarm (each evaluates every particle once).
    pub iterations: usize,
    /// w, the share of the previous velocity kept.
    pub inertia: f64,
    /// c1, the pull towards the particle's own best.
    pub cognitive: f64,
    /// c2, the pull towards its leader's best (per `topology`).
    pub social: f64,
    /// Largest step per iteration as a share of each variable's range.
    pub max_velocity: f64,
    /// Whose best a particle follows.
    pub topology: Topology,
    /// Re-scatter the swarm when its best has not improved for this many
    /// iterations (the best found so far is kept): cheap insurance against a
    /// swarm that has collapsed into a local minimum.
    pub restart_after: Option<usize>,
    /// Seed of every random draw: a seed gives the same run on any thread count.
    pub seed: u64,
    /// Points placed in the initial swarm as they are (e.g. the current defaults),
    /// so the result is never worse than them.
    pub initial: Vec<Vec<f64>>,
}

impl Default for PsoConfig {
    fn default() -> Self {
        Self {
            particles: 30,
            iterations: 100,
            inertia: 0.7298,
            cognitive: 1.49618,
            social: 1.49618,
            max_velocity: 0.5,
            topology: Topology::Global,
            restart_after: None,
            seed: 0,
            initial: Vec::new(),
        }
    }
}

/// The best point found, and the best value after each iteration (index 0: the initial swarm).
#[derive(Clone, Debug, PartialEq)]
pub struct PsoResult {
    /// The best point found, with all its objective values.
    pub best: Solution,
    /// The best first-objective value after each iteration (index 0: the initial swarm).
    pub history: Vec<f64>,
    /// Objective evaluations spent.
    pub evaluations: usize,
}

/// The single-objective optimiser, with its settings.
pub struct Pso {
    /// The settings it runs with.
    pub config: PsoConfig,
}

impl Pso {
    /// An optimiser with these settings.
    pub fn new(config: PsoConfig) -> Self {
        Self { config }
    }

    /// Minimises the first objective of `problem`; `observe` sees every iteration.
    pub fn run<P: Problem + ?Sized>(
        &self,
        problem: &P,
        pool: Option<&rayon::ThreadPool>,
        mut observe: impl FnMut(&IterationView),
    ) -> PsoResult {
        let cfg = &self.config;
        let bounds = problem.bounds();
        let dims = bounds.dimensions();
        let n = cfg.particles.max(1);
        let mut rng = derive_stream(cfg.seed, 0, "pso");
        let mut x = initial_swarm(&cfg.initial, bounds, n, &mut rng);
        let vmax: Vec<f64> = (0..dims).map(|d| cfg.max_velocity * bounds.range(d)).collect();
        let scatter_velocity = |rng: &mut rand_chacha::ChaCha8Rng| -> Vec<Vec<f64>> {
            (0..n)
                .map(|_| {
                    (0..dims)
                        .map(|d| (rng.random::<f64>() * 2.0 - 1.0) * 0.1 * vmax[d])
                        .collect()
                })
                .collect()
        };
        let mut v = scatter_velocity(&mut rng);
        let mut full = evaluate_all(problem, &x, pool);
        let mut fx: Vec<f64> = full.iter().map(|f| f[0]).collect();
        let mut pbest = x.clone();
        let mut pbest_f = fx.clone();
        let mut pbest_full = full.clone();
        let mut evaluations = n;
        let mut best = best_of(&pbest, &pbest_f, &pbest_full);
        let mut history = vec![best.f[0]];
        let mut stagnant = 0;
        report(&mut observe, 0, evaluations, &x, &full, &best);

        for iteration in 1..=cfg.iterations {
            if cfg.restart_after.is_some_and(|k| stagnant >= k) {
                x = (0..n).map(|_| random_point(bounds, &mut rng)).collect();
                v = scatter_velocity(&mut rng);
                full = evaluate_all(problem, &x, pool);
                fx = full.iter().map(|f| f[0]).collect();
                pbest.clone_from(&x);
                pbest_f.clone_from(&fx);
                pbest_full.clone_from(&full);
                stagnant = 0;
            } else {
                let leaders: Vec<usize> = (0..n).map(|i| leader(cfg.topology, i, &pbest_f)).collect();
                for i in 0..n {
                    let l = leaders[i];
                    for d in 0..dims {
                        let (r1, r2): (f64, f64) = (rng.random(), rng.random());
                        let vel = cfg.inertia * v[i][d]
                            + cfg.cognitive * r1 * (pbest[i][d] - x[i][d])
                            + cfg.social * r2 * (pbest[l][d] - x[i][d]);
                        v[i][d] = vel.clamp(-vmax[d], vmax[d]);
                        let moved = x[i][d] + v[i][d];
                        // Absorbing walls: stop at the bound rather than fly on outside it.
                        if moved < bounds.lower[d] || moved > bounds.upper[d] {
                            v[i][d] = 0.0;
                        }
                        x[i][d] = moved.clamp(bounds.lower[d], bounds.upper[d]);
                    }
                }
                full = evaluate_all(problem, &x, pool);
                fx = full.iter().map(|f| f[0]).collect();
                let swarm_best = pbest_f.iter().copied().fold(f64::INFINITY, f64::min);
                for i in 0..n {
                    if fx[i] < pbest_f[i] {
                        pbest_f[i] = fx[i];
                        pbest[i].clone_from(&x[i]);
                        pbest_full[i].clone_from(&full[i]);
                    }
                }
                // Creeping down a local minimum's floor is not progress.
                let threshold = swarm_best - 1e-6 * swarm_best.abs().max(1.0);
                let improved = pbest_f.iter().copied().fold(f64::INFINITY, f64::min) < threshold;
                stagnant = if improved { 0 } else { stagnant + 1 };
            }
            evaluations += n;
            let swarm_best = best_of(&pbest, &pbest_f, &pbest_full);
            if swarm_best.f[0] < best.f[0] {
                best = swarm_best;
            }
            history.push(best.f[0]);
            report(&mut observe, iteration, evaluations, &x, &full, &best);
        }
        PsoResult {
            best,
            history,
            evaluations,
        }
    }
}

fn report(
    observe: &mut impl FnMut(&IterationView),
    iteration: usize,
    evaluations: usize,
    x: &[Vec<f64>],
    objectives: &[Vec<f64>],
    best: &Solution,
) {
    observe(&IterationView {
        iteration,
        evaluations,
        positions: x,
        objectives,
        best: std::slice::from_ref(best),
    });
}

/// The lowest value, first index on ties, with all its objectives.
fn best_of(points: &[Vec<f64>], values: &[f64], objectives: &[Vec<f64>]) -> Solution {
    let i = argmin(values, 0..values.len());
    Solution {
        x: points[i].clone(),
        f: objectives[i].clone(),
    }
}

fn argmin(values: &[f64], candidates: impl Iterator<Item = usize>) -> usize {
    let mut best = usize::MAX;
    for c in candidates {
        if best == usize::MAX || values[c] < values[best] {
            best = c;
        }
    }
    best
}

fn leader(topology: Topology, i: usize, pbest_f: &[f64]) -> usize {
    let n = pbest_f.len();
    match topology {
        Topology::Global => argmin(pbest_f, 0..n),
        Topology::Ring(k) => {
            let k = k.min((n - 1) / 2);
            argmin(pbest_f, (0..=2 * k).map(|o| (i + n + o - k) % n))
        }
    }
}
