//! Arrays from Python: anything numpy can read as numbers, checked for shape
//! and finiteness, with the argument named in every message.

use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::bad_input;

/// `obj` as contiguous float64 numbers of the given shape (`None` in `shape` takes any length).
pub fn float_array(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str, shape: &[Option<usize>]) -> PyResult<Vec<f64>> {
    let numpy = py.import("numpy")?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let converted = numpy
        .call_method("ascontiguousarray", (obj,), Some(&kwargs))
        .map_err(|e| bad_input(format!("{name}: expected an array of numbers ({})", e.value(py))))?;
    let array = converted
        .cast_into::<PyArrayDyn<f64>>()
        .map_err(|_| bad_input(format!("{name}: expected an array of numbers")))?;
    let got = array.shape().to_vec();
    let fits = got.len() == shape.len() && got.iter().zip(shape).all(|(g, want)| want.is_none_or(|w| w == *g));
    if !fits {
        let want: Vec<String> = shape.iter().map(|d| d.map_or("n".into(), |d| d.to_string())).collect();
        return Err(bad_input(format!(
            "{name}: expected shape ({}), got {got:?}",
            want.join(", ")
        )));
    }
    let values = array
        .readonly()
        .as_slice()
        .map(<[f64]>::to_vec)
        .map_err(|e| bad_input(format!("{name}: {e}")))?;
    Ok(values)
}

/// `values` as finite numbers, or an error naming the first that is not.
pub fn require_finite(name: &str, values: &[f64]) -> PyResult<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(bad_input(format!(
            "{name}[{i}] is {}: expected finite numbers",
            values[i]
        ))),
        None => Ok(()),
    }
}

/// `obj` as robot ids: whole numbers from 0 up.
pub fn id_array(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<u32>> {
    let values = float_array(py, obj, name, &[None])?;
    values
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            if v.fract() == 0.0 && (0.0..=f64::from(u32::MAX)).contains(&v) {
                Ok(v as u32)
            } else {
                Err(bad_input(format!(
                    "{name}[{i}] is {v}: robot ids are whole numbers from 0"
                )))
            }
        })
        .collect()
}
