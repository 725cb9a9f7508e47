//! `swarmsim._core`: the engine as a Python extension module. The Python
//! package (`python/swarmsim`) builds its environments on these classes.

mod arrays;
mod batch;
mod bench;
mod errors;
mod simulation;
mod state;
mod sweep;
mod tuning;

use pyo3::prelude::*;

/// Panics inside the guard every engine call goes through, with the GIL
/// released as in a step: the tests check that this surfaces as a
/// `SimulationError` and leaves the interpreter running.
#[pyfunction]
#[pyo3(name = "_panic_inside")]
fn panic_inside(py: Python<'_>, message: &str) -> PyResult<()> {
    py.detach(|| errors::guard(|| panic!("{message}")))
}

/// The module Python imports as `swarmsim._core`.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<errors::ScenarioError>())?;
    m.add("SimulationError", py.get_type::<errors::SimulationError>())?;
    m.add_class::<simulation::PySimulation>()?;
    m.add_class::<batch::PyBatch>()?;
    m.add("FORMAT_VERSION", swarmsim_record::mcap_sink::FORMAT_VERSION)?;
    m.add_function(wrap_pyfunction!(bench::bench_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(bench::bench_measure, m)?)?;
    m.add_function(wrap_pyfunction!(panic_inside, m)?)?;
    m.add_class::<sweep::PySweep>()?;
    m.add_function(wrap_pyfunction!(sweep::execute_run, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::plot_sweep, m)?)?;
    m.add_class::<tuning::PyTuner>()?;
    m.add_function(wrap_pyfunction!(tuning::evaluate_f2, m)?)?;
    Ok(())
}
