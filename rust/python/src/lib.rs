use pyo3::prelude::*;
#[pymodule]
fn _rlpf(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
