//! Core errors as Python exceptions: each class what a caller can act on.

use pyo3::create_exception;
use pyo3::exceptions::{
    PyFileNotFoundError, PyMemoryError, PyOSError, PyPermissionError, PyValueError,
};
use pyo3::PyErr;

use rlpf::{Error, IoKind};

create_exception!(
    rlpf,
    CheckpointError,
    PyValueError,
    "A checkpoint that is damaged, truncated, foreign or of another format version."
);

/// The exception of a core error: `CheckpointError` for bytes that do not
/// restore, `FileNotFoundError` / `PermissionError` / `OSError` for files,
/// `ValueError` for every bad argument.
pub(crate) fn py_err(e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::Decode { .. } => CheckpointError::new_err(msg),
        Error::Io {
            kind: IoKind::NotFound,
            ..
        } => PyFileNotFoundError::new_err(msg),
        Error::Io {
            kind: IoKind::PermissionDenied,
            ..
        } => PyPermissionError::new_err(msg),
        Error::Io { .. } => PyOSError::new_err(msg),
        Error::Memory { .. } => PyMemoryError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

pub(crate) fn value_error(msg: String) -> PyErr {
    PyValueError::new_err(msg)
}

/// An allocation of `elements` float64 values for `what` failed.
pub(crate) fn memory_error(what: &str, elements: usize) -> PyErr {
    PyMemoryError::new_err(format!(
        "{what} needs {} bytes, which could not be allocated",
        elements.saturating_mul(8)
    ))
}
