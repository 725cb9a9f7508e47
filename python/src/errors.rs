//! Engine errors as Python exceptions: bad input is a `ScenarioError` (a
//! `ValueError`), anything else a `SimulationError`; a panic inside Rust
//! becomes a `SimulationError` too, never an abort.

use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    swarmsim,
    ScenarioError,
    PyValueError,
    "Bad input: a scenario, parameter, snapshot or array the engine refuses (the message says where)."
);
create_exception!(
    swarmsim,
    SimulationError,
    PyRuntimeError,
    "The engine failed: I/O, a recording, or an internal error."
);

/// Maps an error that knows whether it is the caller's input.
pub fn to_py(bad_input: bool, message: String) -> PyErr {
    if bad_input {
        ScenarioError::new_err(message)
    } else {
        SimulationError::new_err(message)
    }
}

/// A `ScenarioError` with `message`.
pub fn bad_input(message: impl Into<String>) -> PyErr {
    ScenarioError::new_err(message.into())
}

/// From the runner's errors.
pub fn run_error(e: swarmsim_runner::RunError) -> PyErr {
    to_py(e.is_bad_input(), e.to_string())
}

/// From the core's errors.
pub fn engine_error(e: swarmsim_core::EngineError) -> PyErr {
    to_py(e.is_bad_input(), e.to_string())
}

/// From the environments' errors.
pub fn env_error(e: swarmsim_envs::EnvError) -> PyErr {
    to_py(e.is_bad_input(), e.to_string())
}

/// From the recorder's errors.
pub fn record_error(e: swarmsim_record::RecordError) -> PyErr {
    to_py(e.is_bad_input(), e.to_string())
}

/// Runs `f`, turning a panic into a `SimulationError` naming it as a bug.
pub fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|payload| Err(panic_error(payload)))
}

/// The exception for a caught panic.
pub fn panic_error(payload: Box<dyn std::any::Any + Send>) -> PyErr {
    let what = swarmsim_runner::error::panic_message(payload.as_ref()).unwrap_or_else(|| "unknown panic".to_owned());
    SimulationError::new_err(format!(
        "internal error in the engine (a bug; the simulation is no longer usable): {what}"
    ))
}
