//! `swarmsim.Batch`: many worlds of one scenario stepped in Rust across
//! threads, writing observations, rewards and flags into numpy arrays the
//! batch owns and hands back on every call.

use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use swarmsim_envs::{Batch, BatchConfig, ObservationSpec, RewardWeights, StepBuffers};
use swarmsim_runner::engine;

use crate::arrays::float_array;
use crate::errors::{bad_input, env_error, guard};
use crate::state;

/// Independent worlds of one scenario; one agent per `external` robot.
#[pyclass(module = "swarmsim._core", name = "Batch")]
pub struct PyBatch {
    batch: Batch,
    observations: Py<PyArray3<f32>>,
    rewards: Py<PyArray2<f32>>,
    terminated: Py<PyArray2<bool>>,
    truncated: Py<PyArray1<bool>>,
}

/// Reads a settings dict's keys into `apply`, refusing keys it does not know.
fn settings(
    what: &str,
    dict: Option<&Bound<'_, PyDict>>,
    known: &[&str],
    mut apply: impl FnMut(&str, &Bound<'_, PyAny>) -> PyResult<()>,
) -> PyResult<()> {
    let Some(dict) = dict else { return Ok(()) };
    for (key, value) in dict.iter() {
        let key: String = key
            .extract()
            .map_err(|_| bad_input(format!("{what}: keys must be strings")))?;
        if !known.contains(&key.as_str()) {
            return Err(bad_input(format!(
                "{what}: unknown key `{key}`; known keys: {}",
                known.join(", ")
            )));
        }
        apply(&key, &value).map_err(|e| bad_input(format!("{what}.{key}: {e}")))?;
    }
    Ok(())
}

fn observation_spec(dict: Option<&Bound<'_, PyDict>>) -> PyResult<ObservationSpec> {
    let mut spec = ObservationSpec::default();
    let known = ["velocity", "goal", "sonar", "k_robots", "k_obstacles", "radius"];
    settings("observation", dict, &known, |key, value| {
        match key {
            "velocity" => spec.velocity = value.extract()?,
            "goal" => spec.goal = value.extract()?,
            "sonar" => spec.sonar = value.extract()?,
            "k_robots" => spec.k_robots = value.extract()?,
            "k_obstacles" => spec.k_obstacles = value.extract()?,
            _ => spec.radius = value.extract()?,
        }
        Ok(())
    })?;
    Ok(spec)
}

fn reward_weights(dict: Option<&Bound<'_, PyDict>>) -> PyResult<RewardWeights> {
    let mut weights = RewardWeights::default();
    settings(
        "reward",
        dict,
        &["progress", "collision", "arrival", "time"],
        |key, value| {
            let w: f64 = value.extract()?;
            match key {
                "progress" => weights.progress = w,
                "collision" => weights.collision = w,
                "arrival" => weights.arrival = w,
                _ => weights.time = w,
            }
            Ok(())
        },
    )?;
    Ok(weights)
}

impl PyBatch {
    fn world_index(&self, i: usize) -> PyResult<usize> {
        if i < self.batch.num_envs() {
            Ok(i)
        } else {
            Err(bad_input(format!(
                "world {i} does not exist: the batch has {} worlds",
                self.batch.num_envs()
            )))
        }
    }
}

#[pymethods]
impl PyBatch {
    #[new]
    #[pyo3(signature = (scenario, num_envs, seed=0, threads=1, observation=None, reward=None, max_steps=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scenario: &str,
        num_envs: i64,
        seed: u64,
        threads: i64,
        observation: Option<&Bound<'_, PyDict>>,
        reward: Option<&Bound<'_, PyDict>>,
        max_steps: Option<u64>,
    ) -> PyResult<Self> {
        // Counts are taken as signed, so a negative one is refused by name (not as an overflow).
        let count = |value: i64, name: &str| {
            usize::try_from(value).map_err(|_| bad_input(format!("{name} must be at least 1, not {value}")))
        };
        let (num_envs, threads) = (count(num_envs, "num_envs")?, count(threads, "threads")?);
        let observation = observation_spec(observation)?;
        let reward = reward_weights(reward)?;
        // The text and file name as the loader would give them, so errors are located the same way.
        let parsed = crate::simulation::load_scenario(scenario, Default::default())?;
        let config = BatchConfig {
            scenario_text: parsed.source.text.clone(),
            file: parsed.source.file.clone(),
            num_envs,
            seed,
            threads,
            observation,
            reward,
            max_steps,
        };
        let batch = py.detach(|| guard(|| Batch::new(engine(), config).map_err(env_error)))?;
        let (n, a, d) = (batch.num_envs(), batch.num_agents(), batch.layout().dim());
        Ok(Self {
            observations: PyArray3::zeros(py, [n, a, d], false).unbind(),
            rewards: PyArray2::zeros(py, [n, a], false).unbind(),
            terminated: PyArray2::from_vec2(py, &vec![vec![false; a]; n])?.unbind(),
            truncated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            batch,
        })
    }

    /// Resets every world (re-seeding the batch with `seed` when given); returns the observations.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let observations = self.observations.bind(py).clone();
        {
            let mut obs = observations.readwrite();
            let obs = obs.as_slice_mut().expect("the batch's own array is contiguous");
            let batch = &mut self.batch;
            py.detach(|| guard(|| batch.reset(seed, obs).map_err(env_error)))?;
        }
        Ok(observations)
    }

    /// Steps every world with `actions` ((num_envs, num_agents, 2): v, omega) and returns
    /// (observations, rewards, terminated, truncated), the batch's own arrays.
    fn step<'py>(&mut self, py: Python<'py>, actions: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTuple>> {
        let (n, a) = (self.batch.num_envs(), self.batch.num_agents());
        let actions = float_array(py, actions, "actions", &[Some(n), Some(a), Some(2)])?;
        let (observations, rewards, terminated, truncated) = (
            self.observations.bind(py).clone(),
            self.rewards.bind(py).clone(),
            self.terminated.bind(py).clone(),
            self.truncated.bind(py).clone(),
        );
        {
            let (mut o, mut r, mut te, mut tr) = (
                observations.readwrite(),
                rewards.readwrite(),
                terminated.readwrite(),
                truncated.readwrite(),
            );
            let buffers = StepBuffers {
                observations: o.as_slice_mut().expect("contiguous"),
                rewards: r.as_slice_mut().expect("contiguous"),
                terminated: te.as_slice_mut().expect("contiguous"),
                truncated: tr.as_slice_mut().expect("contiguous"),
            };
            let batch = &mut self.batch;
            py.detach(|| guard(|| batch.step(&actions, buffers).map_err(env_error)))?;
        }
        PyTuple::new(
            py,
            [
                observations.into_any(),
                rewards.into_any(),
                terminated.into_any(),
                truncated.into_any(),
            ],
        )
    }

    /// Worlds in the batch.
    #[getter]
    fn num_envs(&self) -> usize {
        self.batch.num_envs()
    }

    /// Agents per world.
    #[getter]
    fn num_agents(&self) -> usize {
        self.batch.num_agents()
    }

    /// Numbers per observation row.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.batch.layout().dim()
    }

    /// Each observation column's name.
    #[getter]
    fn obs_names(&self) -> Vec<String> {
        self.batch.layout().names.clone()
    }

    /// Each observation column's lowest value.
    #[getter]
    fn obs_low<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_vec(py, self.batch.layout().low.clone())
    }

    /// Each observation column's highest value.
    #[getter]
    fn obs_high<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_vec(py, self.batch.layout().high.clone())
    }

    /// Per agent, the lowest action accepted: (v, omega), or (ux, uy) for `mode = "point"`.
    #[getter]
    fn action_low<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let rows: Vec<Vec<f32>> = self
            .batch
            .agents()
            .iter()
            .map(|a| a.action_box().0.map(|x| x as f32).to_vec())
            .collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }

    /// Per agent, the highest action accepted.
    #[getter]
    fn action_high<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let rows: Vec<Vec<f32>> = self
            .batch
            .agents()
            .iter()
            .map(|a| a.action_box().1.map(|x| x as f32).to_vec())
            .collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }

    /// The agents' robot ids.
    #[getter]
    fn agent_ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        PyArray1::from_vec(py, self.batch.agents().iter().map(|a| a.id.0).collect())
    }

    /// The agents' robot names.
    #[getter]
    fn agent_names(&self) -> Vec<String> {
        self.batch.agents().iter().map(|a| a.name.clone()).collect()
    }

    /// Episode length, steps.
    #[getter]
    fn max_steps(&self) -> u64 {
        self.batch.max_steps()
    }

    /// World `i`'s per-robot columns (as `Simulation.state`).
    fn state<'py>(&mut self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        let i = self.world_index(i)?;
        state::columns(py, self.batch.world_mut(i).expect("checked").world_mut())
    }

    /// World `i`'s last step's events.
    fn events<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyList>> {
        let i = self.world_index(i)?;
        state::events(py, self.batch.world(i).expect("checked").world())
    }

    /// World `i`'s state hash.
    fn state_hash(&self, i: usize) -> PyResult<u64> {
        Ok(self.batch.world(self.world_index(i)?).expect("checked").state_hash())
    }

    /// World `i`'s completed steps in its current episode.
    fn step_count(&self, i: usize) -> PyResult<u64> {
        Ok(self.batch.world(self.world_index(i)?).expect("checked").step_count())
    }

    /// World `i`'s episode (0 for the first).
    fn episode(&self, i: usize) -> PyResult<u64> {
        Ok(self.batch.episode(self.world_index(i)?).expect("checked"))
    }
}

use pyo3::types::PyTuple;
