//! MOPSO after Coello, Pulido and Lechuga (2004), "Handling multiple
//! objectives with particle swarm optimization", IEEE TEC 8(3):
//! - an external repository of the non-dominated points found so far, kept on
//!   an adaptive hypercube grid over objective space;
//! - each particle's leader is drawn from the repository by roulette over the
//!   occupied hypercubes, fitness 10 / (members in the cube), so sparse parts
//!   of the front pull harder;
//! - v <- W v + r1 (pbest - x) + r2 (leader - x), W = 0.4; a particle leaving
//!   the box stops at the bound and reverses its velocity;
//! - a mutation that hits every particle early and fades out, its probability
//!   and reach (1 - t / (T rate))^1.5 (the authors' code, rate 0.5);
//! - pbest is replaced when the new point dominates it, kept when it dominates
//!   the new point, and otherwise replaced on a coin flip;
//! - a full repository drops members from its most crowded hypercube (here
//!   the one nearest a neighbour, not one at random).

use std::collections::BTreeMap;
use swarmsim_math as math;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{Bounds, IterationView, Problem, Solution, dominates, evaluate_all, initial_swarm, solutions};
use swarmsim_math::stream::derive_stream;

/// How a particle's velocity is updated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VelocityRule {
    /// The paper's rule: v <- W v + r1 (pbest - x) + r2 (leader - x).
    Inertia {
        /// W, the share of the previous velocity kept.
        inertia: f64,
    },
    /// SMPSO's (Nebro et al. 2009): c1, c2 drawn in [1.5, 2.5], Clerc's
    /// constriction of the sum and each step capped at half the variable's
    /// range, so particles neither stall nor fly to the bounds.
    Constricted {
        /// W, the share of the previous velocity kept (before the constriction).
        inertia: f64,
    },
}

/// How particles are perturbed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MutationRule {
    /// The paper's: probability and reach (1 - t / (T rate))^1.5, gone after `rate` of the run.
    Fading {
        /// Share of the run after which the mutation is gone (0.5: the first half).
        rate: f64,
    },
    /// The paper's fading mutation, plus polynomial mutation (distribution
    /// index `eta`, each variable with probability 1 / n) on every
    /// `every`-th particle throughout, as in SMPSO.
    FadingAndPolynomial {
        /// Share of the run after which the fading mutation is gone.
        rate: f64,
        /// Every `every`-th particle (by index) gets the polynomial mutation.
        every: usize,
        /// The polynomial mutation's distribution index (larger: smaller steps).
        eta: f64,
    },
}

/// MOPSO's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct MopsoConfig {
    /// Swarm size.
    pub particles: usize,
    /// Iterations after the initial swarm (each evaluates every particle once).
    pub iterations: usize,
    /// Most non-dominated points the repository keeps.
    pub repository_size: usize,
    /// Grid divisions per objective.
    pub divisions: usize,
    /// How a particle's velocity is updated.
    pub velocity: VelocityRule,
    /// How particles are perturbed.
    pub mutation: MutationRule,
    /// Seed of every random draw: a seed gives the same run on any thread count.
    pub seed: u64,
    /// Points placed in the initial swarm as they are.
    pub initial: Vec<Vec<f64>>,
}

impl MopsoConfig {
    /// Coello, Pulido and Lechuga's MOPSO as published: inertia 0.4 and the fading mutation.
    pub fn coello_2004() -> Self {
        Self {
            velocity: VelocityRule::Inertia { inertia: 0.4 },
            mutation: MutationRule::Fading { rate: 0.5 },
            ..Self::default()
        }
    }
}

impl Default for MopsoConfig {
    /// The paper's repository, grid, roulette and pbest rules with SMPSO's
    /// constricted velocity and polynomial mutation: the published update
    /// stalls at 67-76% of the ZDT1-3 hypervolume in 25,000 evaluations.
    fn default() -> Self {
        Self {
            particles: 100,
            iterations: 100,
            repository_size: 100,
            divisions: 30,
            velocity: VelocityRule::Constricted { inertia: 0.1 },
            mutation: MutationRule::FadingAndPolynomial {
                rate: 0.5,
                every: 6,
                eta: 20.0,
            },
            seed: 0,
            initial: Vec::new(),
        }
    }
}

/// The final repository (sorted by the first objective) and the evaluations spent.
#[derive(Clone, Debug, PartialEq)]
pub struct MopsoResult {
    /// The non-dominated points found, sorted by the first objective.
    pub front: Vec<Solution>,
    /// Objective evaluations spent.
    pub evaluations: usize,
}

/// The multi-objective optimiser, with its settings.
pub struct Mopso {
    /// The settings it runs with.
    pub config: MopsoConfig,
}

impl Mopso {
    /// An optimiser with these settings.
    pub fn new(config: MopsoConfig) -> Self {
        Self { config }
    }

    /// Minimises every objective of `problem`, evaluating on `pool` when given and calling
    /// `observe` after every iteration; returns the final repository.
    pub fn run<P: Problem + ?Sized>(
        &self,
        problem: &P,
        pool: Option<&rayon::ThreadPool>,
        mut observe: impl FnMut(&IterationView),
    ) -> MopsoResult {
        let cfg = &self.config;
        let bounds = problem.bounds();
        let dims = bounds.dimensions();
        let n = cfg.particles.max(1);
        let mut rng = derive_stream(cfg.seed, 0, "mopso");
        let mut x = initial_swarm(&cfg.initial, bounds, n, &mut rng);
        let mut v = vec![vec![0.0; dims]; n];
        let mut fx = evaluate_all(problem, &x, pool);
        let mut pbest = solutions(&x, &fx);
        let mut repository = Repository::new(cfg.repository_size.max(1), cfg.divisions.max(1));
        repository.insert_all(&pbest);
        let mut evaluations = n;
        observe(&IterationView {
            iteration: 0,
            evaluations,
            positions: &x,
            objectives: &fx,
            best: &repository.members,
        });

        for iteration in 1..=cfg.iterations {
            let grid = repository.grid();
            let (rate, polynomial) = match cfg.mutation {
                MutationRule::Fading { rate } => (rate, None),
                MutationRule::FadingAndPolynomial { rate, every, eta } => (rate, Some((every.max(1), eta))),
            };
            let fading = mutation_strength(iteration - 1, cfg.iterations, rate);
            for i in 0..n {
                // An empty repository (every point so far failed) leaves the particle its own guide.
                let leader = match repository.members.is_empty() {
                    true => &pbest[i].x,
                    false => &repository.members[grid.roulette(&mut rng)].x,
                };
                step_particle(
                    cfg.velocity,
                    bounds,
                    &mut x[i],
                    &mut v[i],
                    &pbest[i].x,
                    leader,
                    &mut rng,
                );
                if fading > 0.0 && rng.random::<f64>() < fading {
                    mutate(&mut x[i], bounds, fading, &mut rng);
                }
                if let Some((every, eta)) = polynomial
                    && i % every == 0
                {
                    polynomial_mutation(&mut x[i], bounds, eta, &mut rng);
                }
            }
            fx = evaluate_all(problem, &x, pool);
            evaluations += n;
            let swarm = solutions(&x, &fx);
            repository.insert_all(&swarm);
            for (best, new) in pbest.iter_mut().zip(swarm) {
                let replace = if dominates(&new.f, &best.f) {
                    true
                } else if dominates(&best.f, &new.f) {
                    false
                } else {
                    rng.random::<bool>()
                };
                if replace {
                    *best = new;
                }
            }
            observe(&IterationView {
                iteration,
                evaluations,
                positions: &x,
                objectives: &fx,
                best: &repository.members,
            });
        }
        let mut front = repository.members;
        front.sort_by(|a, b| {
            a.f.iter()
                .zip(&b.f)
                .fold(std::cmp::Ordering::Equal, |o, (p, q)| o.then(p.total_cmp(q)))
        });
        MopsoResult { front, evaluations }
    }
}

/// Moves one particle by `rule`; a particle leaving the box stops at the bound
/// and reverses that velocity component.
fn step_particle(
    rule: VelocityRule,
    bounds: &Bounds,
    x: &mut [f64],
    v: &mut [f64],
    pbest: &[f64],
    leader: &[f64],
    rng: &mut ChaCha8Rng,
) {
    let (inertia, constricted) = match rule {
        VelocityRule::Inertia { inertia } => (inertia, false),
        VelocityRule::Constricted { inertia } => (inertia, true),
    };
    let (c1, c2, chi) = if constricted {
        let c1 = rng.random_range(1.5..=2.5);
        let c2 = rng.random_range(1.5..=2.5);
        let phi: f64 = c1 + c2;
        let chi = if phi > 4.0 {
            2.0 / (2.0 - phi - (phi * phi - 4.0 * phi).sqrt()).abs()
        } else {
            1.0
        };
        (c1, c2, chi)
    } else {
        (1.0, 1.0, 1.0)
    };
    // SMPSO draws r1 and r2 once per particle; the paper per variable.
    let (pr1, pr2): (f64, f64) = (rng.random(), rng.random());
    for d in 0..x.len() {
        let (r1, r2): (f64, f64) = if constricted {
            (pr1, pr2)
        } else {
            (rng.random(), rng.random())
        };
        let mut vel = chi * (inertia * v[d] + c1 * r1 * (pbest[d] - x[d]) + c2 * r2 * (leader[d] - x[d]));
        if constricted {
            let cap = bounds.range(d) / 2.0;
            vel = vel.clamp(-cap, cap);
        }
        v[d] = vel;
        x[d] += vel;
        if x[d] < bounds.lower[d] || x[d] > bounds.upper[d] {
            x[d] = x[d].clamp(bounds.lower[d], bounds.upper[d]);
            v[d] = -v[d];
        }
    }
}

/// Deb's polynomial mutation: each variable with probability 1 / n, its
/// perturbation shaped by the distribution index `eta` (larger: smaller steps).
fn polynomial_mutation(x: &mut [f64], bounds: &Bounds, eta: f64, rng: &mut ChaCha8Rng) {
    let probability = 1.0 / x.len() as f64;
    for ((value, &lo), &hi) in x.iter_mut().zip(&bounds.lower).zip(&bounds.upper) {
        if rng.random::<f64>() >= probability || hi <= lo {
            continue;
        }
        let y = *value;
        let (delta1, delta2) = ((y - lo) / (hi - lo), (hi - y) / (hi - lo));
        let u: f64 = rng.random();
        let power = 1.0 / (eta + 1.0);
        let dq = if u < 0.5 {
            let base = 2.0 * u + (1.0 - 2.0 * u) * math::powf(1.0 - delta1, eta + 1.0);
            math::powf(base, power) - 1.0
        } else {
            let base = 2.0 * (1.0 - u) + 2.0 * (u - 0.5) * math::powf(1.0 - delta2, eta + 1.0);
            1.0 - math::powf(base, power)
        };
        *value = (y + dq * (hi - lo)).clamp(lo, hi);
    }
}

/// Probability and relative reach of the mutation at iteration `t` of `total`.
fn mutation_strength(t: usize, total: usize, rate: f64) -> f64 {
    let span = total as f64 * rate;
    if span <= 0.0 {
        return 0.0;
    }
    let left = 1.0 - t as f64 / span;
    if left <= 0.0 { 0.0 } else { math::powf(left, 1.5) }
}

/// Re-draws one variable uniformly within `strength` of its range around its value.
fn mutate(x: &mut [f64], bounds: &Bounds, strength: f64, rng: &mut ChaCha8Rng) {
    let d = rng.random_range(0..x.len());
    let reach = strength * bounds.range(d);
    let lo = (x[d] - reach).max(bounds.lower[d]);
    let hi = (x[d] + reach).min(bounds.upper[d]);
    x[d] = lo + rng.random::<f64>() * (hi - lo);
}

/// The external archive of non-dominated solutions.
struct Repository {
    members: Vec<Solution>,
    capacity: usize,
    divisions: usize,
}

impl Repository {
    fn new(capacity: usize, divisions: usize) -> Self {
        Self {
            members: Vec::new(),
            capacity,
            divisions,
        }
    }

    /// Adds the points no member dominates (dropping the members they dominate),
    /// then trims the most crowded hypercubes back to capacity.
    fn insert_all(&mut self, candidates: &[Solution]) {
        for s in candidates {
            if s.f.iter().any(|v| !v.is_finite()) {
                continue;
            }
            if self.members.iter().any(|m| dominates(&m.f, &s.f) || m.f == s.f) {
                continue;
            }
            self.members.retain(|m| !dominates(&s.f, &m.f));
            self.members.push(s.clone());
        }
        while self.members.len() > self.capacity {
            let grid = self.grid();
            let victim = self.most_redundant(grid.most_crowded());
            self.members.swap_remove(victim);
        }
    }

    /// Of `candidates` (one hypercube), the member nearest another member in
    /// objective space, scaled by the repository's extent: dropping it loses
    /// the least of the front. (The paper drops one at random.)
    fn most_redundant(&self, candidates: &[usize]) -> usize {
        let objectives = self.members[0].f.len();
        let extent: Vec<f64> = (0..objectives)
            .map(|k| {
                let (lo, hi) = self
                    .members
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), m| {
                        (lo.min(m.f[k]), hi.max(m.f[k]))
                    });
                if hi > lo { hi - lo } else { 1.0 }
            })
            .collect();
        let nearest = |i: usize| {
            self.members
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, m)| {
                    (0..objectives)
                        .map(|k| ((m.f[k] - self.members[i].f[k]) / extent[k]).powi(2))
                        .sum::<f64>()
                })
                .fold(f64::INFINITY, f64::min)
        };
        let mut best = candidates[0];
        let mut best_gap = nearest(best);
        for &c in &candidates[1..] {
            let gap = nearest(c);
            if gap < best_gap {
                best = c;
                best_gap = gap;
            }
        }
        best
    }

    fn grid(&self) -> Grid {
        Grid::over(&self.members, self.divisions)
    }
}

/// The adaptive hypercube grid: the repository's objective box, inflated a
/// little so the extremes fall inside, cut into `divisions` per objective.
struct Grid {
    /// Members of each occupied cube, in cube order (deterministic).
    cubes: Vec<Vec<usize>>,
}

impl Grid {
    fn over(members: &[Solution], divisions: usize) -> Self {
        let objectives = members.first().map_or(0, |m| m.f.len());
        let mut lo = vec![f64::INFINITY; objectives];
        let mut hi = vec![f64::NEG_INFINITY; objectives];
        for m in members {
            for k in 0..objectives {
                lo[k] = lo[k].min(m.f[k]);
                hi[k] = hi[k].max(m.f[k]);
            }
        }
        let mut by_cube: BTreeMap<Vec<usize>, Vec<usize>> = BTreeMap::new();
        for (i, m) in members.iter().enumerate() {
            let cube: Vec<usize> = (0..objectives)
                .map(|k| {
                    let pad = (hi[k] - lo[k]) * 0.5 / divisions as f64;
                    let (a, b) = (lo[k] - pad, hi[k] + pad);
                    if b > a {
                        (((m.f[k] - a) / (b - a) * divisions as f64) as usize).min(divisions - 1)
                    } else {
                        0
                    }
                })
                .collect();
            by_cube.entry(cube).or_default().push(i);
        }
        Self {
            cubes: by_cube.into_values().collect(),
        }
    }

    /// A member drawn by roulette over cubes (fitness 10 / count), then uniformly in the cube.
    fn roulette(&self, rng: &mut ChaCha8Rng) -> usize {
        let total: f64 = self.cubes.iter().map(|c| 10.0 / c.len() as f64).sum();
        let mut spin = rng.random::<f64>() * total;
        let mut chosen = &self.cubes[self.cubes.len() - 1];
        for cube in &self.cubes {
            let fitness = 10.0 / cube.len() as f64;
            if spin < fitness {
                chosen = cube;
                break;
            }
            spin -= fitness;
        }
        chosen[rng.random_range(0..chosen.len())]
    }

    /// The members of the fullest cube (the first such cube on ties).
    fn most_crowded(&self) -> &[usize] {
        let mut best = &self.cubes[0];
        for cube in &self.cubes {
            if cube.len() > best.len() {
                best = cube;
            }
        }
        best
    }
}
