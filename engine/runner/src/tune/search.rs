//! A tuning search as ask and tell: the optimiser's state plus the front
//! bookkeeping `tune` reports. `tune` drives it with local evaluations; the
//! Python package drives the same search with evaluations on Ray, so both
//! give the same front for one seed.

use serde::{Deserialize, Serialize};
use swarmsim_optimise::{
    AskTell, Bounds, IterationView, MopsoConfig, MopsoState, OptimiseError, PsoConfig, PsoState, Solution,
    non_dominated,
};

use crate::config::TuneMethod;

/// The optimiser's state.
#[derive(Clone, Debug, Serialize, Deserialize)]
enum State {
    Pso(PsoState),
    Mopso(MopsoState),
}

/// One tuning search, from the first `ask` to the front.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Search {
    state: State,
    /// PSO's non-dominated (f1, f2) over every evaluation (MOPSO keeps its own archive).
    seen: Vec<Solution>,
    defaults: Vec<f64>,
}

impl Search {
    /// A search by `method` with `particles` over `iterations`, its initial
    /// swarm holding `defaults` (the scenario's own parameters, the point to beat).
    pub fn new(
        method: TuneMethod,
        particles: usize,
        iterations: usize,
        seed: u64,
        defaults: Vec<f64>,
        bounds: &Bounds,
    ) -> Self {
        let state = match method {
            TuneMethod::Pso => State::Pso(PsoState::new(
                PsoConfig {
                    particles,
                    iterations,
                    seed,
                    initial: vec![defaults.clone()],
                    ..PsoConfig::default()
                },
                bounds.clone(),
            )),
            TuneMethod::Mopso => State::Mopso(MopsoState::new(
                MopsoConfig {
                    particles,
                    iterations,
                    seed,
                    initial: vec![defaults.clone()],
                    ..MopsoConfig::default()
                },
                bounds.clone(),
            )),
        };
        Self {
            state,
            seen: Vec::new(),
            defaults,
        }
    }

    /// The points to evaluate next.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        match &mut self.state {
            State::Pso(s) => s.ask(),
            State::Mopso(s) => s.ask(),
        }
    }

    /// The asked points with their objective values (NaN counts as worst).
    pub fn tell(&mut self, points: &[Vec<f64>], values: &[Vec<f64>]) -> Result<(), OptimiseError> {
        let values: Vec<Vec<f64>> = values
            .iter()
            .map(|f| f.iter().map(|&v| if v.is_nan() { f64::INFINITY } else { v }).collect())
            .collect();
        match &mut self.state {
            State::Pso(s) => {
                s.tell(points, &values)?;
                // Keep PSO's non-dominated (f1, f2) points for the front.
                for (x, f) in points.iter().zip(&values) {
                    self.seen.push(Solution {
                        x: x.clone(),
                        f: f[1..].to_vec(),
                    });
                }
                self.seen = non_dominated(&self.seen);
            }
            State::Mopso(s) => s.tell(points, &values)?,
        }
        Ok(())
    }

    /// What the last `tell` left, for progress and the optimisation record.
    pub fn view(&self) -> IterationView<'_> {
        match &self.state {
            State::Pso(s) => s.view(),
            State::Mopso(s) => s.view(),
        }
    }

    /// Whether the iteration budget is spent.
    pub fn is_finished(&self) -> bool {
        match &self.state {
            State::Pso(s) => s.is_finished(),
            State::Mopso(s) => s.is_finished(),
        }
    }

    /// The chosen parameters (PSO's best, or the front member with the lowest
    /// f1 + f2), the finite front sorted by f1, and the evaluations spent.
    pub fn finish(self) -> (Vec<f64>, Vec<Solution>, usize) {
        let (best, mut front, evaluations) = match self.state {
            State::Pso(s) => {
                let result = s.into_result();
                (result.best.x, self.seen, result.evaluations)
            }
            State::Mopso(s) => {
                let result = s.into_result();
                let best = result
                    .front
                    .iter()
                    .min_by(|a, b| (a.f[0] + a.f[1]).total_cmp(&(b.f[0] + b.f[1])))
                    .map_or_else(|| self.defaults.clone(), |s| s.x.clone());
                (best, result.front, result.evaluations)
            }
        };
        front.retain(|s| s.f.iter().all(|v| v.is_finite()));
        front.sort_by(|a, b| a.f[0].total_cmp(&b.f[0]));
        (best, front, evaluations)
    }
}
