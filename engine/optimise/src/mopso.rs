//! Multi-objective PSO. The default is SMPSO (Nebro, Durillo, García-Nieto,
//! Coello Coello, Luna and Alba 2009, "SMPSO: a new PSO-based metaheuristic
//! for multi-objective optimization", IEEE MCDM; [`MopsoConfig::smpso`] as
//! published) with two changes, both measured on ZDT1-4 and ZDT6:
//! - an external archive of at most 100 non-dominated points; when it
//!   overflows, the member with the smallest crowding distance goes;
//! - each particle's leader is the archive member with the larger crowding
//!   distance of two drawn at random (binary tournament);
//! - v <- chi (W v + c1 r1 (pbest - x) + c2 r2 (leader - x)), c1 and c2 drawn
//!   in [1.5, 2.5] and r1, r2 in [0, 1) per particle and iteration,
//!   chi = 2 / (2 - phi - sqrt(phi^2 - 4 phi)) for phi = c1 + c2 > 4, else 1,
//!   each component then capped at half the variable's range; a particle
//!   leaving the box stops at the bound and its velocity component reverses.
//!   Taken literally, as the paper writes it and jMetal codes it, chi is
//!   negative (-1 to -0.38) whenever phi > 4, about half the draws: those
//!   moves push away from pbest and leader, the others pull past them. That
//!   is what gets SMPSO off ZDT4's local fronts: with chi's magnitude (Clerc's
//!   constriction) it stays at a share of 0 there. SMPSO has W = 0.1; the
//!   default has W = 0 (change 1), which with chi's sign flipping from one
//!   move to the next only adds noise;
//! - pbest is replaced by the new point unless it dominates the new point;
//! - every 6th particle (by index) is perturbed by polynomial mutation
//!   (distribution index 20, each variable with probability 1 / n). SMPSO
//!   mutates the particle after its move; the default (change 2) instead puts
//!   it on a mutated copy of its leader, a local search around the archive
//!   ([`MutationRule::LeaderPolynomial`]): on ZDT3 it converges within
//!   25,000 evaluations on every one of 40 seeds tried (share >= 0.997),
//!   where SMPSO stalls below 0.98 on some.
//!
//! MOPSO as Coello, Pulido and Lechuga published it (2004, "Handling
//! multiple objectives with particle swarm optimization", IEEE TEC 8(3)) is
//! [`MopsoConfig::coello_2004`]:
//! - the archive (repository) is kept on an adaptive hypercube grid over
//!   objective space; a leader is drawn by roulette over the occupied
//!   hypercubes, fitness 10 / (members in the cube), so sparse parts of the
//!   front pull harder; a full repository drops members from its most
//!   crowded hypercube (here the one nearest a neighbour, not one at random);
//! - v <- W v + r1 (pbest - x) + r2 (leader - x), W = 0.4; a particle leaving
//!   the box stops at the bound and reverses its velocity;
//! - a mutation that hits every particle early and fades out, its probability
//!   and reach (1 - t / (T rate))^1.5 (the authors' code, rate 0.5);
//! - pbest is replaced when the new point dominates it, kept when it dominates
//!   the new point, and otherwise replaced on a coin flip.
//!
//! Both run by [`MopsoState`]'s ask/tell; [`Mopso::run`] is a loop over it.

use std::collections::BTreeMap;
use swarmsim_math as math;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{
    AskTell, Bounds, IterationView, OptimiseError, Problem, Solution, check_told, dominates, initial_swarm, run_to_end,
    solutions,
};
use swarmsim_math::stream::derive_stream;

/// How a particle's velocity is updated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum VelocityRule {
    /// Coello 2004's rule: v <- W v + r1 (pbest - x) + r2 (leader - x), r1
    /// and r2 drawn per variable.
    Inertia {
        /// W, the share of the previous velocity kept.
        inertia: f64,
    },
    /// SMPSO's (Nebro et al. 2009): c1, c2 drawn in [1.5, 2.5] and r1, r2 in
    /// [0, 1) per particle, v <- chi (W v + c1 r1 (pbest - x) + c2 r2 (leader - x))
    /// with chi = 2 / (2 - phi - sqrt(phi^2 - 4 phi)) for phi = c1 + c2 > 4 (1
    /// otherwise), and each component capped at half the variable's range.
    Constricted {
        /// W, the share of the previous velocity kept (before the constriction).
        inertia: f64,
        /// Use chi as the formula gives it (negative for phi > 4, as in the
        /// paper and jMetal) rather than its magnitude (Clerc's constriction).
        signed: bool,
    },
}

/// How particles are perturbed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum MutationRule {
    /// Coello 2004's: probability and reach (1 - t / (T rate))^1.5, gone after `rate` of the run.
    Fading {
        /// Share of the run after which the mutation is gone (0.5: the first half).
        rate: f64,
    },
    /// SMPSO's: polynomial mutation (distribution index `eta`, each variable
    /// with probability 1 / n) of every `every`-th particle, every iteration.
    Polynomial {
        /// Every `every`-th particle (by index, from 0) is mutated.
        every: usize,
        /// The polynomial mutation's distribution index (larger: smaller steps).
        eta: f64,
    },
    /// Every `every`-th particle does not move with the swarm: it jumps to a
    /// copy of its leader (drawn as for a move), perturbed by polynomial
    /// mutation (distribution index `eta`, each variable with probability
    /// 1 / n), its velocity reset to zero. A local search around the archive,
    /// with the swarm's leader selection deciding where.
    LeaderPolynomial {
        /// Every `every`-th particle (by index, from 0) is a mutated leader.
        every: usize,
        /// The polynomial mutation's distribution index (larger: smaller steps).
        eta: f64,
    },
    /// Both: the fading mutation, and the polynomial one on every `every`-th particle.
    FadingAndPolynomial {
        /// Share of the run after which the fading mutation is gone.
        rate: f64,
        /// Every `every`-th particle (by index) gets the polynomial mutation.
        every: usize,
        /// The polynomial mutation's distribution index (larger: smaller steps).
        eta: f64,
    },
}

/// How the archive of non-dominated points is pruned and leaders are drawn from it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ArchiveRule {
    /// Coello 2004's adaptive hypercube grid: leaders by roulette over the
    /// occupied cubes (fitness 10 / members), and a full archive loses a
    /// member of its fullest cube.
    Grid {
        /// Grid divisions per objective.
        divisions: usize,
    },
    /// NSGA-II's crowding distance, as in SMPSO: leaders by binary tournament
    /// (the larger crowding distance of two random members), and a full
    /// archive loses the member with the smallest crowding distance.
    Crowding,
}

/// When a particle's personal best is replaced by its new point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MemoryRule {
    /// Coello 2004's: replaced when the new point dominates it, kept when it
    /// dominates the new point, otherwise a coin flip.
    CoinFlip,
    /// SMPSO's: replaced unless it dominates the new point.
    UnlessDominated,
}

/// MOPSO's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MopsoConfig {
    /// Swarm size.
    pub particles: usize,
    /// Iterations after the initial swarm (each evaluates every particle once).
    pub iterations: usize,
    /// Most non-dominated points the archive keeps.
    pub repository_size: usize,
    /// How the archive is pruned and leaders drawn from it.
    pub archive: ArchiveRule,
    /// How a particle's velocity is updated.
    pub velocity: VelocityRule,
    /// How particles are perturbed.
    pub mutation: MutationRule,
    /// When a particle's personal best is replaced.
    pub memory: MemoryRule,
    /// Seed of every random draw: a seed gives the same run on any thread count.
    pub seed: u64,
    /// Points placed in the initial swarm as they are.
    pub initial: Vec<Vec<f64>>,
}

impl MopsoConfig {
    /// Coello, Pulido and Lechuga's MOPSO as published: the hypercube grid
    /// (30 divisions), inertia 0.4, the fading mutation and the coin-flip pbest.
    pub fn coello_2004() -> Self {
        Self {
            archive: ArchiveRule::Grid { divisions: 30 },
            velocity: VelocityRule::Inertia { inertia: 0.4 },
            mutation: MutationRule::Fading { rate: 0.5 },
            memory: MemoryRule::CoinFlip,
            ..Self::default()
        }
    }

    /// SMPSO as Nebro et al. (2009) published it and jMetal implements it:
    /// the crowding archive, inertia 0.1 under the signed constriction,
    /// polynomial mutation of every 6th moved particle, and pbest replaced
    /// unless it dominates the new point.
    pub fn smpso() -> Self {
        Self {
            particles: 100,
            iterations: 100,
            repository_size: 100,
            archive: ArchiveRule::Crowding,
            velocity: VelocityRule::Constricted {
                inertia: 0.1,
                signed: true,
            },
            mutation: MutationRule::Polynomial { every: 6, eta: 20.0 },
            memory: MemoryRule::UnlessDominated,
            seed: 0,
            initial: Vec::new(),
        }
    }
}

impl Default for MopsoConfig {
    /// SMPSO ([`MopsoConfig::smpso`]) with two changes: no inertia (W = 0),
    /// and every 6th particle a mutated copy of its leader rather than a
    /// mutated swarm move ([`MutationRule::LeaderPolynomial`]). At 25,000
    /// evaluations they lift ZDT3 from 0.993 to 0.998 of the analytic
    /// hypervolume (5 seeds) and change ZDT1, 2, 4 and 6 by under 0.001.
    fn default() -> Self {
        Self {
            velocity: VelocityRule::Constricted {
                inertia: 0.0,
                signed: true,
            },
            mutation: MutationRule::LeaderPolynomial { every: 6, eta: 20.0 },
            ..Self::smpso()
        }
    }
}

/// The final archive (sorted by the first objective) and the evaluations spent.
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

    /// A fresh ask/tell state over `bounds` with these settings.
    pub fn state(&self, bounds: &Bounds) -> MopsoState {
        MopsoState::new(self.config.clone(), bounds.clone())
    }

    /// Minimises every objective of `problem`, evaluating on `pool` when given and calling
    /// `observe` after every iteration; returns the final archive. A loop over
    /// [`AskTell::ask`] and [`AskTell::tell`].
    ///
    /// # Panics
    /// When `problem` returns objective vectors of different lengths.
    pub fn run<P: Problem + ?Sized>(
        &self,
        problem: &P,
        pool: Option<&rayon::ThreadPool>,
        observe: impl FnMut(&IterationView),
    ) -> MopsoResult {
        run_to_end(self.state(problem.bounds()), problem, pool, observe)
    }
}

/// Everything a MOPSO run is: settings, swarm, personal bests, archive and
/// random stream. It serialises, so a run can stop after any `ask` or `tell`
/// and resume, from the deserialised state, exactly as if it had not stopped.
///
/// `ask` gives the points to evaluate next (the first call: the initial
/// swarm); `tell` takes them back with their objective values, and the swarm
/// moves on. [`MopsoConfig::iterations`] is the budget [`Mopso::run`] spends
/// and [`MopsoState::is_finished`] reports; `ask` carries on past it if called.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MopsoState {
    config: MopsoConfig,
    bounds: Bounds,
    rng: ChaCha8Rng,
    /// Objectives per point, fixed by the first batch told.
    objectives: Option<usize>,
    /// Iterations told after the initial swarm; `None` until the initial swarm is told.
    iteration: Option<usize>,
    evaluations: usize,
    /// The points last told and their values.
    positions: Vec<Vec<f64>>,
    values: Vec<Vec<f64>>,
    velocities: Vec<Vec<f64>>,
    pbest: Vec<Solution>,
    archive: Archive,
    /// The points asked and not yet told.
    pending: Option<Vec<Vec<f64>>>,
}

impl MopsoState {
    /// A run over `bounds` with these settings, nothing asked yet.
    pub fn new(config: MopsoConfig, bounds: Bounds) -> Self {
        let n = config.particles.max(1);
        let rng = derive_stream(config.seed, 0, "mopso");
        let archive = Archive::new(config.repository_size.max(1), config.archive);
        Self {
            velocities: vec![vec![0.0; bounds.dimensions()]; n],
            config,
            bounds,
            rng,
            objectives: None,
            iteration: None,
            evaluations: 0,
            positions: Vec::new(),
            values: Vec::new(),
            pbest: Vec::new(),
            archive,
            pending: None,
        }
    }

    /// The swarm moved for iteration `iteration` (from 1): leaders, velocities, mutation.
    fn moved(&mut self, iteration: usize) -> Vec<Vec<f64>> {
        let cfg = &self.config;
        let mut x = self.positions.clone();
        let leaders = Leaders::over(&self.archive);
        let (rate, polynomial, around_leader) = match cfg.mutation {
            MutationRule::Fading { rate } => (rate, None, false),
            MutationRule::Polynomial { every, eta } => (0.0, Some((every.max(1), eta)), false),
            MutationRule::LeaderPolynomial { every, eta } => (0.0, Some((every.max(1), eta)), true),
            MutationRule::FadingAndPolynomial { rate, every, eta } => (rate, Some((every.max(1), eta)), false),
        };
        let fading = mutation_strength(iteration - 1, cfg.iterations, rate);
        for (i, (x, v)) in x.iter_mut().zip(&mut self.velocities).enumerate() {
            // An empty archive (every point so far failed) leaves the particle its own guide.
            let leader = match leaders.pick(&mut self.rng) {
                Some(l) => &self.archive.members[l].x,
                None => &self.pbest[i].x,
            };
            let mutant = polynomial.filter(|(every, _)| i % every == 0);
            if let Some((_, eta)) = mutant
                && around_leader
            {
                // A mutated copy of the leader, at rest, instead of a swarm move.
                x.copy_from_slice(leader);
                v.fill(0.0);
                polynomial_mutation(x, &self.bounds, eta, &mut self.rng);
                continue;
            }
            step_particle(
                cfg.velocity,
                &self.bounds,
                x,
                v,
                &self.pbest[i].x,
                leader,
                &mut self.rng,
            );
            if fading > 0.0 && self.rng.random::<f64>() < fading {
                mutate(x, &self.bounds, fading, &mut self.rng);
            }
            if let Some((_, eta)) = mutant {
                polynomial_mutation(x, &self.bounds, eta, &mut self.rng);
            }
        }
        x
    }

    /// Iterations told after the initial swarm (0 before it is told, too).
    pub fn iteration(&self) -> usize {
        self.iteration.unwrap_or(0)
    }

    /// Objective evaluations told so far.
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }

    /// The settings.
    pub fn config(&self) -> &MopsoConfig {
        &self.config
    }

    /// The archive of non-dominated points so far (in archive order).
    pub fn front(&self) -> &[Solution] {
        &self.archive.members
    }

    /// The archive sorted by the first objective, and the evaluations told.
    pub fn result(&self) -> MopsoResult {
        self.clone().into_result()
    }
}

impl AskTell for MopsoState {
    type Output = MopsoResult;
    const NAME: &'static str = "MOPSO";

    /// The points to evaluate next: the initial swarm first, then the swarm
    /// after each move. Asking again before telling gives the same points.
    fn ask(&mut self) -> Vec<Vec<f64>> {
        if let Some(points) = &self.pending {
            return points.clone();
        }
        let points = match self.iteration {
            None => initial_swarm(
                &self.config.initial,
                &self.bounds,
                self.config.particles.max(1),
                &mut self.rng,
            ),
            Some(done) => self.moved(done + 1),
        };
        self.pending = Some(points.clone());
        points
    }

    /// Takes the asked points back with their objective values (all minimised;
    /// +infinity for "as bad as it gets"). The points must be as many as were
    /// asked and inside the bounds (an evaluator that had to adjust one tells
    /// the point it evaluated); every objective vector as long as the first
    /// batch's, and none NaN. On an error nothing changes, and the points are
    /// still outstanding.
    fn tell(&mut self, points: &[Vec<f64>], values: &[Vec<f64>]) -> Result<(), OptimiseError> {
        let asked = self.pending.as_ref().ok_or(OptimiseError::NothingAsked)?.len();
        self.objectives = Some(check_told(&self.bounds, asked, points, values, self.objectives)?);
        self.pending = None;
        self.positions = points.to_vec();
        self.values = values.to_vec();
        self.evaluations += points.len();
        let swarm = solutions(points, values);
        self.archive.insert_all(&swarm);
        match self.iteration {
            None => {
                self.pbest = swarm;
                self.iteration = Some(0);
            }
            Some(done) => {
                for (best, new) in self.pbest.iter_mut().zip(swarm) {
                    let replace = if dominates(&new.f, &best.f) {
                        true
                    } else if dominates(&best.f, &new.f) {
                        false
                    } else {
                        match self.config.memory {
                            MemoryRule::CoinFlip => self.rng.random::<bool>(),
                            MemoryRule::UnlessDominated => true,
                        }
                    };
                    if replace {
                        *best = new;
                    }
                }
                self.iteration = Some(done + 1);
            }
        }
        Ok(())
    }

    /// What [`Mopso::run`] shows its observer: the points last told, their
    /// values and the archive.
    fn view(&self) -> IterationView<'_> {
        IterationView {
            iteration: self.iteration.unwrap_or(0),
            evaluations: self.evaluations,
            positions: &self.positions,
            objectives: &self.values,
            best: &self.archive.members,
        }
    }

    /// Whether the initial swarm and [`MopsoConfig::iterations`] iterations have been told.
    fn is_finished(&self) -> bool {
        self.iteration.is_some_and(|t| t >= self.config.iterations)
    }

    /// [`MopsoState::result`], consuming the state.
    fn into_result(self) -> MopsoResult {
        let mut front = self.archive.members;
        front.sort_by(|a, b| {
            a.f.iter()
                .zip(&b.f)
                .fold(std::cmp::Ordering::Equal, |o, (p, q)| o.then(p.total_cmp(q)))
        });
        MopsoResult {
            front,
            evaluations: self.evaluations,
        }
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
    let (inertia, constricted, signed) = match rule {
        VelocityRule::Inertia { inertia } => (inertia, false, false),
        VelocityRule::Constricted { inertia, signed } => (inertia, true, signed),
    };
    let (c1, c2, chi) = if constricted {
        let c1 = rng.random_range(1.5..=2.5);
        let c2 = rng.random_range(1.5..=2.5);
        let phi: f64 = c1 + c2;
        let chi = if phi > 4.0 {
            let chi = 2.0 / (2.0 - phi - (phi * phi - 4.0 * phi).sqrt());
            if signed { chi } else { chi.abs() }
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Archive {
    members: Vec<Solution>,
    capacity: usize,
    rule: ArchiveRule,
}

impl Archive {
    fn new(capacity: usize, rule: ArchiveRule) -> Self {
        let rule = match rule {
            ArchiveRule::Grid { divisions } => ArchiveRule::Grid {
                divisions: divisions.max(1),
            },
            ArchiveRule::Crowding => ArchiveRule::Crowding,
        };
        Self {
            members: Vec::new(),
            capacity,
            rule,
        }
    }

    /// Adds the points no member dominates or equals (dropping the members
    /// they dominate) and trims back to capacity: the grid after the batch,
    /// from the fullest hypercubes; crowding after each point, the member
    /// with the smallest crowding distance.
    fn insert_all(&mut self, candidates: &[Solution]) {
        for s in candidates {
            if self.add(s) && self.rule == ArchiveRule::Crowding && self.members.len() > self.capacity {
                let distances = crowding_distances(&self.members);
                let victim = argmin(&distances);
                self.members.remove(victim);
            }
        }
        if let ArchiveRule::Grid { divisions } = self.rule {
            while self.members.len() > self.capacity {
                let grid = Grid::over(&self.members, divisions);
                let victim = self.most_redundant(grid.most_crowded());
                self.members.swap_remove(victim);
            }
        }
    }

    /// Adds `s` unless it is not finite or a member dominates or equals it; drops the members it dominates.
    fn add(&mut self, s: &Solution) -> bool {
        if s.f.iter().any(|v| !v.is_finite()) {
            return false;
        }
        if self.members.iter().any(|m| dominates(&m.f, &s.f) || m.f == s.f) {
            return false;
        }
        self.members.retain(|m| !dominates(&s.f, &m.f));
        self.members.push(s.clone());
        true
    }

    /// Of `candidates` (one hypercube), the member nearest another member in
    /// objective space, scaled by the archive's extent: dropping it loses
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
}

/// The first index of the smallest value.
fn argmin(values: &[f64]) -> usize {
    let mut best = 0;
    for (i, v) in values.iter().enumerate() {
        if *v < values[best] {
            best = i;
        }
    }
    best
}

/// NSGA-II's crowding distance of each member: per objective, sorted, the
/// gap between its two neighbours over the objective's extent, summed; the
/// extremes (and every member of a set of two or fewer) get infinity.
fn crowding_distances(members: &[Solution]) -> Vec<f64> {
    let m = members.len();
    if m <= 2 {
        return vec![f64::INFINITY; m];
    }
    let mut distance = vec![0.0; m];
    let mut order: Vec<usize> = (0..m).collect();
    for k in 0..members[0].f.len() {
        order.sort_by(|&a, &b| members[a].f[k].total_cmp(&members[b].f[k]).then(a.cmp(&b)));
        let (lo, hi) = (members[order[0]].f[k], members[order[m - 1]].f[k]);
        distance[order[0]] = f64::INFINITY;
        distance[order[m - 1]] = f64::INFINITY;
        if hi > lo {
            for j in 1..m - 1 {
                distance[order[j]] += (members[order[j + 1]].f[k] - members[order[j - 1]].f[k]) / (hi - lo);
            }
        }
    }
    distance
}

/// How this iteration's leaders are drawn from the archive.
enum Leaders {
    /// None to draw from.
    Empty,
    /// Roulette over the grid's cubes.
    Grid(Grid),
    /// Binary tournament on these crowding distances.
    Crowding(Vec<f64>),
}

impl Leaders {
    fn over(archive: &Archive) -> Self {
        if archive.members.is_empty() {
            return Self::Empty;
        }
        match archive.rule {
            ArchiveRule::Grid { divisions } => Self::Grid(Grid::over(&archive.members, divisions)),
            ArchiveRule::Crowding => Self::Crowding(crowding_distances(&archive.members)),
        }
    }

    /// A member's index, or `None` from an empty archive.
    fn pick(&self, rng: &mut ChaCha8Rng) -> Option<usize> {
        match self {
            Self::Empty => None,
            Self::Grid(grid) => Some(grid.roulette(rng)),
            Self::Crowding(distance) => {
                let a = rng.random_range(0..distance.len());
                let b = rng.random_range(0..distance.len());
                Some(if distance[a] >= distance[b] { a } else { b })
            }
        }
    }
}

/// The adaptive hypercube grid: the archive's objective box, inflated a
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
