//! The command line's bench, callable from Python, so a benchmark script can
//! time `Simulation.step` against the same step of the same scene in one process.

use pyo3::prelude::*;
use swarmsim_runner::bench::{BenchScene, SceneKind, measure};

use crate::errors::run_error;

fn scene(robots: u32, obstacles: u32, behaviour: &str) -> BenchScene {
    BenchScene {
        robots,
        obstacles,
        behaviour: format!("{{ type = \"{behaviour}\" }}"),
        collisions: "block".into(),
        preset: "disc".into(),
        kind: SceneKind::Jammed,
        horizon: None,
    }
}

/// The scenario text `swarmsim bench --robots N --obstacles M --behaviour B` steps.
#[pyfunction]
#[pyo3(signature = (robots, obstacles=0, behaviour="go_to_goal", steps=1000))]
pub fn bench_scenario(robots: u32, obstacles: u32, behaviour: &str, steps: u64) -> String {
    scene(robots, obstacles, behaviour).scenario_text(steps)
}

/// Robot-steps per second of `swarmsim bench`'s loop on that scene (no recording).
#[pyfunction]
#[pyo3(signature = (robots, obstacles=0, behaviour="go_to_goal", warmup=5, steps=50, threads=1))]
pub fn bench_measure(
    py: Python<'_>,
    robots: u32,
    obstacles: u32,
    behaviour: &str,
    warmup: u64,
    steps: u64,
    threads: usize,
) -> PyResult<f64> {
    let scene = scene(robots, obstacles, behaviour);
    py.detach(|| measure(&scene, warmup, steps, threads, None))
        .map(|r| r.robot_steps_per_second())
        .map_err(run_error)
}
