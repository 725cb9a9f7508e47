//! Particle swarm optimisation of one objective; it minimises a problem's
//! first objective, and the others ride along for observers.
//!
//! Three ways of following, by [`Topology`]:
//! - a leader's best, as in Kennedy and Eberhart's PSO with Clerc's
//!   constriction ([`PsoConfig::clerc`]): v <- w v + c1 r1 (pbest - x) +
//!   c2 r2 (leader - x), the leader the swarm's best ([`Topology::Global`])
//!   or the best of a ring neighbourhood ([`Topology::Ring`]);
//! - comprehensive learning (CLPSO: Liang, Qin, Suganthan and Baskar 2006,
//!   "Comprehensive learning particle swarm optimizer for global optimization
//!   of multimodal functions", IEEE TEC 10(3); [`PsoConfig::clpso`]): each
//!   variable follows the personal best of a particle of its own (an
//!   exemplar: the better of two others drawn at random, or the particle
//!   itself), so the swarm does not collapse on one local minimum:
//!   v_d <- w v_d + c r_d (pbest_{e(d)}(d) - x_d);
//! - HCLPSO's heterogeneous swarm (Lynn and Suganthan 2015; the default,
//!   [`PsoConfig::hclpso`]): a share of the particles learn as in CLPSO from
//!   each other only and keep exploring; the rest also follow the swarm's
//!   best and close in. It reaches the global basin of Rastrigin's and
//!   Ackley's functions in 30 variables (300,000 evaluations), and on a
//!   smooth 5-variable problem at 30 x 30 evaluations does better than
//!   global-best PSO.
//!
//! Then x <- x + v, inside the bounds (a particle that would leave the box
//! stops at the bound, its velocity component zeroed). [`PsoState`] runs it
//! by ask/tell; [`Pso::run`] is a loop over it.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{
    AskTell, Bounds, IterationView, OptimiseError, Problem, Solution, check_told, initial_swarm, random_point,
    run_to_end,
};
use swarmsim_math as math;
use swarmsim_math::stream::derive_stream;

/// Whose best a particle follows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Topology {
    /// The whole swarm's best (the report's gbest).
    Global,
    /// The best of the particle and its `k` neighbours on each side of a ring:
    /// slower to converge, far less prone to stall in a local minimum.
    Ring(usize),
    /// CLPSO's comprehensive learning: each variable follows one particle's
    /// personal best, its exemplar. Particle i (of n) takes another's with
    /// probability 0.05 + 0.45 (e^(10 i / (n - 1)) - 1) / (e^10 - 1) per
    /// variable (the better of two drawn at random), its own otherwise, and
    /// at least one variable from another; the exemplars are redrawn when
    /// its personal best has not improved for `refresh` iterations. The pull
    /// is `cognitive` towards its own best and `social` towards another's.
    Comprehensive {
        /// Iterations without improvement before a particle's exemplars are redrawn (CLPSO: 7).
        refresh: usize,
    },
    /// HCLPSO's heterogeneous swarm (Lynn and Suganthan 2015, "Heterogeneous
    /// comprehensive learning particle swarm optimization with enhanced
    /// exploration and exploitation", Swarm and Evolutionary Computation 24):
    /// the first `explorers` share of the particles learn comprehensively
    /// from each other's bests only, c falling from 3 to 1.5 over the run;
    /// the rest learn from the whole swarm's bests and also follow the
    /// swarm's best, c1 falling from 2.5 to 0.5 and c2 rising from 0.5 to
    /// 2.5. The explorers keep looking while the others close in. It has its
    /// own c's: `cognitive` and `social` are not used.
    Heterogeneous {
        /// Share of the particles that explore (HCLPSO: 15 of 40).
        explorers: f64,
        /// Iterations without improvement before a particle's exemplars are redrawn (HCLPSO: 5).
        refresh: usize,
    },
}

/// PSO settings. The default is HCLPSO as published ([`PsoConfig::hclpso`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PsoConfig {
    /// Swarm size.
    pub particles: usize,
    /// Iterations after the initial swarm (each evaluates every particle once).
    pub iterations: usize,
    /// w, the share of the previous velocity kept (at the first iteration, if it falls).
    pub inertia: f64,
    /// The inertia at the last iteration, falling linearly from `inertia`; `None`: constant.
    pub final_inertia: Option<f64>,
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

impl PsoConfig {
    /// HCLPSO (Lynn and Suganthan 2015) as published: 40 particles, 15 of
    /// them explorers ([`Topology::Heterogeneous`]), w from 0.99 to 0.2,
    /// steps capped at 20% of the range, exemplars redrawn after 5
    /// iterations without improvement. The default.
    pub fn hclpso() -> Self {
        Self {
            particles: 40,
            iterations: 100,
            inertia: 0.99,
            final_inertia: Some(0.2),
            cognitive: 1.49445,
            social: 1.49445,
            max_velocity: 0.2,
            topology: Topology::Heterogeneous {
                explorers: 15.0 / 40.0,
                refresh: 5,
            },
            restart_after: None,
            seed: 0,
            initial: Vec::new(),
        }
    }

    /// CLPSO (Liang et al. 2006) as published: 40 particles, w from 0.9 to
    /// 0.4, c = 1.49445, steps capped at 20% of the range, exemplars redrawn
    /// after 7 iterations without improvement.
    pub fn clpso() -> Self {
        Self {
            inertia: 0.9,
            final_inertia: Some(0.4),
            topology: Topology::Comprehensive { refresh: 7 },
            ..Self::hclpso()
        }
    }

    /// Global-best PSO with Clerc's constriction (w = 0.7298, c1 = c2 =
    /// 1.49618, steps capped at half the range), 30 particles: the default
    /// before HCLPSO, and the same runs, seed for seed.
    pub fn clerc() -> Self {
        Self {
            particles: 30,
            iterations: 100,
            inertia: 0.7298,
            final_inertia: None,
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

impl Default for PsoConfig {
    /// HCLPSO ([`PsoConfig::hclpso`]).
    fn default() -> Self {
        Self::hclpso()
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

    /// A fresh ask/tell state over `bounds` with these settings.
    pub fn state(&self, bounds: &Bounds) -> PsoState {
        PsoState::new(self.config.clone(), bounds.clone())
    }

    /// Minimises the first objective of `problem`; `observe` sees every
    /// iteration. A loop over [`AskTell::ask`] and [`AskTell::tell`].
    ///
    /// # Panics
    /// When `problem` returns no objective values, or vectors of different lengths.
    pub fn run<P: Problem + ?Sized>(
        &self,
        problem: &P,
        pool: Option<&rayon::ThreadPool>,
        observe: impl FnMut(&IterationView),
    ) -> PsoResult {
        run_to_end(self.state(problem.bounds()), problem, pool, observe)
    }
}

/// What the outstanding points are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
enum Asked {
    /// The swarm moved (or the initial swarm).
    Moved,
    /// A fresh scatter after stagnation: the personal bests start again from it.
    Restart,
}

/// Everything a PSO run is: settings, swarm, personal bests, the best so far
/// and the random stream. It serialises, so a run can stop after any `ask`
/// or `tell` and resume, from the deserialised state, exactly as if it had
/// not stopped.
///
/// `ask` gives the points to evaluate next (the first call: the initial
/// swarm); `tell` takes them back with their objective values (the first is
/// minimised). [`PsoConfig::iterations`] is the budget [`Pso::run`] spends
/// and [`PsoState::is_finished`] reports; `ask` carries on past it if called.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PsoState {
    config: PsoConfig,
    bounds: Bounds,
    rng: ChaCha8Rng,
    /// Objectives per point, fixed by the first batch told.
    objectives: Option<usize>,
    /// Iterations told after the initial swarm; `None` until the initial swarm is told.
    iteration: Option<usize>,
    evaluations: usize,
    /// The points last told and their objective values.
    positions: Vec<Vec<f64>>,
    values: Vec<Vec<f64>>,
    velocities: Vec<Vec<f64>>,
    pbest: Vec<Vec<f64>>,
    pbest_f: Vec<f64>,
    pbest_full: Vec<Vec<f64>>,
    /// The best point told so far (also across restarts).
    best: Option<Solution>,
    history: Vec<f64>,
    /// Iterations since the swarm's best last improved (for `restart_after`).
    stagnant: usize,
    /// Comprehensive learning: each particle's exemplar per variable, and
    /// iterations since its personal best last improved.
    exemplars: Vec<Vec<usize>>,
    stalled: Vec<usize>,
    /// The points asked and not yet told.
    pending: Option<(Vec<Vec<f64>>, Asked)>,
}

impl PsoState {
    /// A run over `bounds` with these settings, nothing asked yet.
    pub fn new(config: PsoConfig, bounds: Bounds) -> Self {
        let rng = derive_stream(config.seed, 0, "pso");
        Self {
            config,
            bounds,
            rng,
            objectives: None,
            iteration: None,
            evaluations: 0,
            positions: Vec::new(),
            values: Vec::new(),
            velocities: Vec::new(),
            pbest: Vec::new(),
            pbest_f: Vec::new(),
            pbest_full: Vec::new(),
            best: None,
            history: Vec::new(),
            stagnant: 0,
            exemplars: Vec::new(),
            stalled: Vec::new(),
            pending: None,
        }
    }

    fn particles(&self) -> usize {
        self.config.particles.max(1)
    }

    /// How many particles (the first ones) explore, for [`Topology::Heterogeneous`]; 0 otherwise.
    fn explorers(&self) -> usize {
        match self.config.topology {
            Topology::Heterogeneous { explorers, .. } => {
                let n = self.particles();
                ((explorers.clamp(0.0, 1.0) * n as f64).round() as usize).min(n)
            }
            _ => 0,
        }
    }

    /// The largest step per variable.
    fn vmax(&self) -> Vec<f64> {
        (0..self.bounds.dimensions())
            .map(|d| self.config.max_velocity * self.bounds.range(d))
            .collect()
    }

    /// Small random velocities, a tenth of the cap at most.
    fn scatter_velocity(&mut self) -> Vec<Vec<f64>> {
        let vmax = self.vmax();
        (0..self.particles())
            .map(|_| {
                vmax.iter()
                    .map(|&cap| (self.rng.random::<f64>() * 2.0 - 1.0) * 0.1 * cap)
                    .collect()
            })
            .collect()
    }

    /// The swarm after one move.
    fn moved(&mut self) -> Vec<Vec<f64>> {
        let cfg = &self.config;
        let n = self.positions.len();
        let vmax = self.vmax();
        // The share of the run done, for the schedules (w, and HCLPSO's c's).
        let progress = (self.iteration.unwrap_or(0) as f64 / cfg.iterations.max(1) as f64).min(1.0);
        let inertia = match cfg.final_inertia {
            None => cfg.inertia,
            Some(last) => cfg.inertia + (last - cfg.inertia) * progress,
        };
        let mut x = self.positions.clone();
        match cfg.topology {
            Topology::Global | Topology::Ring(_) => {
                let leaders: Vec<usize> = (0..n).map(|i| leader(cfg.topology, i, &self.pbest_f)).collect();
                for i in 0..n {
                    let l = leaders[i];
                    for d in 0..x[i].len() {
                        let (r1, r2): (f64, f64) = (self.rng.random(), self.rng.random());
                        let vel = inertia * self.velocities[i][d]
                            + cfg.cognitive * r1 * (self.pbest[i][d] - x[i][d])
                            + cfg.social * r2 * (self.pbest[l][d] - x[i][d]);
                        self.velocities[i][d] = vel.clamp(-vmax[d], vmax[d]);
                        absorb(&self.bounds, d, &mut x[i][d], &mut self.velocities[i][d]);
                    }
                }
            }
            Topology::Comprehensive { .. } | Topology::Heterogeneous { .. } => {
                let heterogeneous = matches!(cfg.topology, Topology::Heterogeneous { .. });
                let explorers = self.explorers();
                let g = argmin(&self.pbest_f, 0..n);
                for (i, xi) in x.iter_mut().enumerate() {
                    for (d, xd) in xi.iter_mut().enumerate() {
                        let e = self.exemplars[i][d];
                        let pull = if !heterogeneous {
                            let c = if e == i { cfg.cognitive } else { cfg.social };
                            let r: f64 = self.rng.random();
                            c * r * (self.pbest[e][d] - *xd)
                        } else if i < explorers {
                            let c = 3.0 - 1.5 * progress;
                            let r: f64 = self.rng.random();
                            c * r * (self.pbest[e][d] - *xd)
                        } else {
                            let (c1, c2) = (2.5 - 2.0 * progress, 0.5 + 2.0 * progress);
                            let (r1, r2): (f64, f64) = (self.rng.random(), self.rng.random());
                            c1 * r1 * (self.pbest[e][d] - *xd) + c2 * r2 * (self.pbest[g][d] - *xd)
                        };
                        let vel = inertia * self.velocities[i][d] + pull;
                        self.velocities[i][d] = vel.clamp(-vmax[d], vmax[d]);
                        absorb(&self.bounds, d, xd, &mut self.velocities[i][d]);
                    }
                }
            }
        }
        x
    }

    /// CLPSO's exemplars for particle `i`: per variable, with its learning
    /// probability, the better personal best of two other particles drawn
    /// at random, else its own; at least one variable learns from another.
    fn draw_exemplars(&mut self, i: usize) -> Vec<usize> {
        let n = self.pbest.len();
        let dims = self.bounds.dimensions();
        if n < 2 {
            return vec![i; dims];
        }
        let rank = i as f64 / (n - 1) as f64;
        let pc = 0.05 + 0.45 * (math::exp(10.0 * rank) - 1.0) / (math::exp(10.0) - 1.0);
        let mut exemplars: Vec<usize> = (0..dims)
            .map(|_| match self.rng.random::<f64>() < pc {
                true => self.tournament(i),
                false => i,
            })
            .collect();
        if exemplars.iter().all(|&e| e == i) {
            let d = self.rng.random_range(0..dims);
            exemplars[d] = self.tournament(i);
        }
        exemplars
    }

    /// The better personal best of two particles other than `i`, drawn at random.
    fn tournament(&mut self, i: usize) -> usize {
        let explorers = self.explorers();
        let n = match explorers >= 2 && i < explorers {
            true => explorers,
            false => self.pbest.len(),
        };
        let mut other = || {
            let j = self.rng.random_range(0..n - 1);
            if j >= i { j + 1 } else { j }
        };
        let (a, b) = (other(), other());
        if self.pbest_f[b] < self.pbest_f[a] { b } else { a }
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
    pub fn config(&self) -> &PsoConfig {
        &self.config
    }

    /// The best point told so far (`None` before the first tell).
    pub fn best(&self) -> Option<&Solution> {
        self.best.as_ref()
    }

    /// The best point, the best value after each iteration and the
    /// evaluations told; `None` before the first tell.
    pub fn result(&self) -> Option<PsoResult> {
        self.clone().into_result_checked()
    }

    fn into_result_checked(self) -> Option<PsoResult> {
        Some(PsoResult {
            best: self.best?,
            history: self.history,
            evaluations: self.evaluations,
        })
    }
}

impl AskTell for PsoState {
    type Output = PsoResult;
    const NAME: &'static str = "PSO";

    /// The points to evaluate next: the initial swarm first, then the swarm
    /// after each move (or a fresh scatter, after `restart_after` iterations
    /// without progress). Asking again before telling gives the same points.
    fn ask(&mut self) -> Vec<Vec<f64>> {
        if let Some((points, _)) = &self.pending {
            return points.clone();
        }
        let n = self.particles();
        let (points, asked) = if self.iteration.is_none() {
            let x = initial_swarm(&self.config.initial, &self.bounds, n, &mut self.rng);
            self.velocities = self.scatter_velocity();
            (x, Asked::Moved)
        } else if self.config.restart_after.is_some_and(|k| self.stagnant >= k) {
            let x = (0..n).map(|_| random_point(&self.bounds, &mut self.rng)).collect();
            self.velocities = self.scatter_velocity();
            (x, Asked::Restart)
        } else {
            (self.moved(), Asked::Moved)
        };
        self.pending = Some((points.clone(), asked));
        points
    }

    /// Takes the asked points back with their objective values (the first is
    /// minimised; +infinity for "as bad as it gets"). The points must be as
    /// many as were asked and inside the bounds (an evaluator that had to
    /// adjust one tells the point it evaluated); every objective vector as
    /// long as the first batch's, at least 1, and none NaN. On an error
    /// nothing changes, and the points are still outstanding.
    fn tell(&mut self, points: &[Vec<f64>], values: &[Vec<f64>]) -> Result<(), OptimiseError> {
        let (asked, kind) = match &self.pending {
            Some((p, kind)) => (p.len(), *kind),
            None => return Err(OptimiseError::NothingAsked),
        };
        self.objectives = Some(check_told(&self.bounds, asked, points, values, self.objectives)?);
        self.pending = None;
        self.evaluations += points.len();
        self.positions = points.to_vec();
        self.values = values.to_vec();
        let f: Vec<f64> = values.iter().map(|v| v[0]).collect();
        match (self.iteration, kind) {
            (None, _) | (Some(_), Asked::Restart) => {
                self.pbest = points.to_vec();
                self.pbest_f = f;
                self.pbest_full = values.to_vec();
                self.stagnant = 0;
                self.stalled = vec![0; points.len()];
                if let Topology::Comprehensive { .. } | Topology::Heterogeneous { .. } = self.config.topology {
                    self.exemplars = (0..points.len()).map(|i| self.draw_exemplars(i)).collect();
                }
            }
            (Some(_), Asked::Moved) => {
                let swarm_best = self.pbest_f.iter().copied().fold(f64::INFINITY, f64::min);
                for i in 0..points.len() {
                    if f[i] < self.pbest_f[i] {
                        self.pbest_f[i] = f[i];
                        self.pbest[i].clone_from(&points[i]);
                        self.pbest_full[i].clone_from(&values[i]);
                        self.stalled[i] = 0;
                    } else {
                        self.stalled[i] += 1;
                    }
                }
                if let Topology::Comprehensive { refresh } | Topology::Heterogeneous { refresh, .. } =
                    self.config.topology
                {
                    for i in 0..points.len() {
                        if self.stalled[i] >= refresh.max(1) {
                            self.exemplars[i] = self.draw_exemplars(i);
                            self.stalled[i] = 0;
                        }
                    }
                }
                // Creeping down a local minimum's floor is not progress.
                let threshold = swarm_best - 1e-6 * swarm_best.abs().max(1.0);
                let improved = self.pbest_f.iter().copied().fold(f64::INFINITY, f64::min) < threshold;
                self.stagnant = if improved { 0 } else { self.stagnant + 1 };
            }
        }
        let swarm_best = best_of(&self.pbest, &self.pbest_f, &self.pbest_full);
        if self.best.as_ref().is_none_or(|b| swarm_best.f[0] < b.f[0]) {
            self.best = Some(swarm_best);
        }
        self.history.push(self.best.as_ref().map_or(f64::INFINITY, |b| b.f[0]));
        self.iteration = Some(self.iteration.map_or(0, |t| t + 1));
        Ok(())
    }

    /// What [`Pso::run`] shows its observer: the points last told, their
    /// values and the best point so far.
    fn view(&self) -> IterationView<'_> {
        IterationView {
            iteration: self.iteration.unwrap_or(0),
            evaluations: self.evaluations,
            positions: &self.positions,
            objectives: &self.values,
            best: self.best.as_slice(),
        }
    }

    /// Whether the initial swarm and [`PsoConfig::iterations`] iterations have been told.
    fn is_finished(&self) -> bool {
        self.iteration.is_some_and(|t| t >= self.config.iterations)
    }

    /// [`PsoState::result`], consuming the state.
    ///
    /// # Panics
    /// Before the first tell.
    fn into_result(self) -> PsoResult {
        self.into_result_checked()
            .expect("PSO: a result needs at least the initial swarm told")
    }
}

/// Moves `x` by `v`; absorbing walls: a particle that would leave the box
/// stops at the bound, its velocity zeroed, rather than fly on outside it.
fn absorb(bounds: &Bounds, d: usize, x: &mut f64, v: &mut f64) {
    let moved = *x + *v;
    if moved < bounds.lower[d] || moved > bounds.upper[d] {
        *v = 0.0;
    }
    *x = moved.clamp(bounds.lower[d], bounds.upper[d]);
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
        Topology::Ring(k) => {
            let k = k.min((n - 1) / 2);
            argmin(pbest_f, (0..=2 * k).map(|o| (i + n + o - k) % n))
        }
        Topology::Global | Topology::Comprehensive { .. } | Topology::Heterogeneous { .. } => argmin(pbest_f, 0..n),
    }
}
