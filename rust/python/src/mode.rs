//! `rlpf.Mode`: one distinct optimum returned by `RLPF.modes()`.

use numpy::PyArray1;
use pyo3::prelude::*;

use rlpf::{MinReward, Mode};

use crate::conversion::repr;
use crate::errors::value_error;

/// One distinct optimum found: `theta`, `reward`, `count` (particles in its
/// basin) and `spread` (their RMS distance to `theta`).
#[pyclass(module = "rlpf._rlpf", name = "Mode", frozen)]
pub(crate) struct PyMode {
    pub(crate) mode: Mode,
}

#[pymethods]
impl PyMode {
    /// θ of the best particle of the basin, shape (d,).
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.mode.theta)
    }

    /// Its reward, in the caller's sense.
    #[getter]
    fn reward(&self) -> f64 {
        self.mode.reward
    }

    /// Particles in the basin.
    #[getter]
    fn count(&self) -> usize {
        self.mode.count
    }

    /// RMS distance of the basin's particles to theta, in parameter units.
    #[getter]
    fn spread(&self) -> f64 {
        self.mode.spread
    }

    /// The particle's index in `thetas` and `rewards`.
    #[getter]
    fn index(&self) -> usize {
        self.mode.index
    }

    fn __repr__(&self) -> String {
        format!(
            "Mode(theta={:?}, reward={}, count={}, spread={})",
            self.mode.theta, self.mode.reward, self.mode.count, self.mode.spread
        )
    }
}

/// `min_reward` of `modes`: a number (absolute) or a string "p%" with p in
/// (0, 100] (a fraction of the best).
pub(crate) struct MinRewardArg(pub(crate) MinReward);

impl<'a, 'py> FromPyObject<'a, 'py> for MinRewardArg {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let bad = || {
            value_error(format!(
                "min_reward must be a number or a percentage string such as \"95%\", got {}",
                repr(&obj)
            ))
        };
        if let Ok(text) = obj.extract::<String>() {
            let p: f64 = text
                .trim()
                .strip_suffix('%')
                .and_then(|p| p.trim().parse().ok())
                .ok_or_else(bad)?;
            if !(p > 0.0 && p <= 100.0) {
                return Err(value_error(format!(
                    "min_reward as a percentage must be in (0%, 100%], got {}",
                    repr(&obj)
                )));
            }
            return Ok(MinRewardArg(MinReward::Fraction(p / 100.0)));
        }
        if obj.is_instance_of::<pyo3::types::PyBool>() {
            return Err(bad());
        }
        obj.extract::<f64>()
            .map(|r| MinRewardArg(MinReward::Absolute(r)))
            .map_err(|_| bad())
    }
}
