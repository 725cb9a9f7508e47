//! `swarmsim._core.Tuner` and `evaluate_f2`: `swarmsim tune`'s search as ask
//! and tell, so that Python can evaluate each iteration's particles anywhere
//! (on Ray) and still reach the front the command line reaches.

use pyo3::prelude::*;
use swarmsim_optimise::{Problem, evaluate_all, worker_pool};
use swarmsim_runner::config::TuneMethod;
use swarmsim_runner::tune::{F2Tuning, Search, problem};

use crate::errors::{bad_input, guard, run_error, to_py};

fn method(name: &str) -> PyResult<TuneMethod> {
    match name {
        "pso" => Ok(TuneMethod::Pso),
        "mopso" => Ok(TuneMethod::Mopso),
        other => Err(bad_input(format!("method is \"pso\" or \"mopso\", not {other:?}"))),
    }
}

/// A tuning search over F2's (k, P, Q, c, rho0) on `scenarios`, as `swarmsim tune` runs it.
#[pyclass(module = "swarmsim._core", name = "Tuner")]
pub struct PyTuner {
    problem: F2Tuning,
    search: Option<Search>,
}

#[pymethods]
impl PyTuner {
    /// `method` is "pso" or "mopso"; the initial swarm holds the first
    /// scenario's own parameters, as the command line's does.
    #[new]
    #[pyo3(signature = (scenarios, method="mopso", particles=30, iterations=30, seed=1))]
    fn new(
        py: Python<'_>,
        scenarios: Vec<String>,
        method: &str,
        particles: usize,
        iterations: usize,
        seed: u64,
    ) -> PyResult<Self> {
        let kind = self::method(method)?;
        if scenarios.is_empty() || particles == 0 {
            return Err(bad_input("a tuning needs at least one scenario and one particle"));
        }
        let problem = py.detach(|| guard(|| problem(&scenarios, kind).map_err(run_error)))?;
        let search = Search::new(kind, particles, iterations, seed, problem.defaults(), problem.bounds());
        Ok(Self {
            problem,
            search: Some(search),
        })
    }

    /// The points to evaluate next (each a list of five parameters).
    fn ask(&mut self) -> PyResult<Vec<Vec<f64>>> {
        Ok(self.live()?.ask())
    }

    /// The asked points with their objective values, in the same order.
    fn tell(&mut self, points: Vec<Vec<f64>>, values: Vec<Vec<f64>>) -> PyResult<()> {
        self.live()?
            .tell(&points, &values)
            .map_err(|e| bad_input(e.to_string()))
    }

    /// Evaluates `points` here, on `threads` threads (what the local executor does).
    #[pyo3(signature = (points, threads=1))]
    fn evaluate(&self, py: Python<'_>, points: Vec<Vec<f64>>, threads: usize) -> PyResult<Vec<Vec<f64>>> {
        let pool = worker_pool(threads.max(1)).map_err(|e| to_py(false, e.to_string()))?;
        py.detach(|| guard(|| Ok(evaluate_all(&self.problem, &points, pool.as_ref()))))
    }

    /// Whether the iteration budget is spent.
    #[getter]
    fn finished(&self) -> PyResult<bool> {
        Ok(self.search.as_ref().ok_or_else(spent)?.is_finished())
    }

    /// Ends the search: (best parameters, front as [(x, f)], evaluations).
    fn result(&mut self) -> PyResult<(Vec<f64>, Vec<(Vec<f64>, Vec<f64>)>, usize)> {
        let search = self.search.take().ok_or_else(spent)?;
        if search.view().evaluations == 0 {
            return Err(bad_input("nothing has been told yet"));
        }
        let (best, front, evaluations) = search.finish();
        Ok((best, front.into_iter().map(|s| (s.x, s.f)).collect(), evaluations))
    }
}

impl PyTuner {
    fn live(&mut self) -> PyResult<&mut Search> {
        self.search.as_mut().ok_or_else(spent)
    }
}

fn spent() -> PyErr {
    bad_input("this search has ended (result() was called)")
}

/// The objective values of each of `points` on `scenarios` for `method`: one
/// worker's share of an iteration.
#[pyfunction]
#[pyo3(signature = (scenarios, method, points))]
pub fn evaluate_f2(
    py: Python<'_>,
    scenarios: Vec<String>,
    method: &str,
    points: Vec<Vec<f64>>,
) -> PyResult<Vec<Vec<f64>>> {
    let kind = self::method(method)?;
    py.detach(|| {
        guard(|| {
            let problem = problem(&scenarios, kind).map_err(run_error)?;
            Ok(evaluate_all(&problem, &points, None))
        })
    })
}
