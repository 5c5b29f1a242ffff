//! Arrays and values between numpy and the core: every array read by index
//! in logical (C) order, whatever its memory layout, dtype or byte order.

use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::{memory_error, value_error};

/// Reads an array-like as float64 values in logical order, with its shape;
/// `name` names it in errors.
pub(crate) fn floats(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<f64>, Vec<usize>)> {
    if obj.is_none() {
        // numpy would read None as NaN.
        return Err(value_error(format!(
            "{name} must be a number or an array of numbers, got None"
        )));
    }
    let arr: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj.extract().map_err(|e| {
        value_error(format!(
            "{name} must be an array of numbers, got {}: {e}",
            repr(obj)
        ))
    })?;
    let shape = arr.shape().to_vec();
    let view = arr.as_array();
    let mut data = Vec::new();
    data.try_reserve_exact(view.len())
        .map_err(|_| memory_error(name, view.len()))?;
    // ndarray's slice is only the standard (C-order) layout; its iterator
    // walks any other layout in logical order.
    match view.as_slice() {
        Some(s) => data.extend_from_slice(s),
        None => data.extend(view.iter().copied()),
    }
    Ok((data, shape))
}

/// An (rows, cols) array of `data` in row-major order.
pub(crate) fn matrix(
    py: Python<'_>,
    rows: usize,
    cols: usize,
    data: Vec<f64>,
) -> PyResult<Bound<'_, PyArray2<f64>>> {
    Array2::from_shape_vec((rows, cols), data)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| value_error(format!("array of shape ({rows}, {cols}): {e}")))
}

/// A buffer of `len` zeros for the core to fill, allocated fallibly.
pub(crate) fn zeros(what: &str, len: usize) -> PyResult<Vec<f64>> {
    let mut out = Vec::new();
    out.try_reserve_exact(len)
        .map_err(|_| memory_error(what, len))?;
    out.resize(len, 0.0);
    Ok(out)
}

pub(crate) fn repr(obj: &Bound<'_, PyAny>) -> String {
    obj.repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "<unprintable>".into())
}

pub(crate) fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        s => format!(
            "({})",
            s.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}
