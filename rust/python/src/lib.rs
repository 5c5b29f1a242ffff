//! The PyO3 binding of rlpf: it converts options, arrays and errors, runs
//! the Python callables, and releases the GIL for batch work. The algorithm
//! and every default live in the `rlpf` crate.
//!
//! | file | job |
//! |---|---|
//! | `errors.rs` | core errors as Python exceptions |
//! | `conversion.rs` | numpy arrays in and out |
//! | `options.rs` | the keyword options, into a `Config`; `DEFAULTS` |
//! | `optimizer.rs` | `RLPF` |
//! | `mode.rs` | `Mode` and `min_reward` |

mod conversion;
mod errors;
mod mode;
mod optimizer;
mod options;

use pyo3::prelude::*;

// Python's floats and numpy's float64 arrays pass to the core without a
// conversion, and its checkpoints are those of every other f64 build.
rlpf::require_f64!("the Python binding needs the f64 core: build rlpf without its feature f32");

// Safe without the GIL: the class is frozen and its state sits behind a Mutex.
#[pymodule(gil_used = false)]
fn _rlpf(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<optimizer::PyRlpf>()?;
    m.add_class::<mode::PyMode>()?;
    m.add("CheckpointError", py.get_type::<errors::CheckpointError>())?;
    m.add("DEFAULTS", options::defaults(py)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("FORMAT_VERSION", rlpf::checkpoint::FORMAT_VERSION)?;
    Ok(())
}
