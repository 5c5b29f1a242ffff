//! The error type of every fallible operation in rlpf.
//!
//! User input never panics: constructors and `tell` validate and return
//! [`Error`], whose `Display` names the argument and the value so that the
//! Python binding can pass the message on unchanged as a `ValueError`.

use crate::real::Real;
use core::fmt;

/// Everything that can go wrong in rlpf, each variant naming what was wrong.
// The fields are what each variant's doc names.
#[allow(missing_docs)]
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// The box Θ has no dimension.
    EmptyBounds,
    /// A dimension of Θ is not a finite interval with `low < high`.
    InvalidBounds { dim: usize, low: Real, high: Real },
    /// A slice has the wrong length for the dimension (`what` names it).
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// A reward is NaN or infinite.
    /// `index` is the position in a batch, `None` for a single tell.
    NonFiniteReward { index: Option<usize>, value: Real },
    /// A θ component is NaN, infinite or outside Θ.
    ThetaOutOfBounds {
        index: Option<usize>,
        dim: usize,
        value: Real,
        low: Real,
        high: Real,
    },
    /// A reward whose transformed weight g(R) is not finite and > 0.
    InvalidWeight {
        index: Option<usize>,
        reward: Real,
        weight: Real,
    },
    /// A configuration option has an invalid value (`name` is the option).
    InvalidOption {
        name: &'static str,
        value: Real,
        expected: &'static str,
    },
    /// A point given as an option (`name`, such as `x0`) is NaN, infinite or
    /// outside Θ in dimension `dim`.
    OutOfBounds {
        name: &'static str,
        dim: usize,
        value: Real,
        low: Real,
        high: Real,
    },
    /// An operation needs an option that the configuration does not have.
    Unsupported {
        what: &'static str,
        needs: &'static str,
    },
    /// A checkpoint could not be decoded (`reason` says why).
    Decode { reason: &'static str },
    /// Memory for `elements` more entries of `what` could not be allocated;
    /// nothing was changed.
    Memory { what: &'static str, elements: usize },
    /// A file operation failed (std only); `kind` says which class of failure.
    Io {
        kind: IoKind,
        reason: alloc::string::String,
    },
}

/// The class of a failed file operation, without `std`: what a caller can
/// act on (a missing file, a refused permission) apart from the rest.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum IoKind {
    /// The file or a folder of its path does not exist.
    NotFound,
    /// The operating system refused the access.
    PermissionDenied,
    /// Any other failure.
    Other,
}

#[cfg(feature = "std")]
impl From<&std::io::Error> for IoKind {
    fn from(e: &std::io::Error) -> Self {
        match e.kind() {
            std::io::ErrorKind::NotFound => IoKind::NotFound,
            std::io::ErrorKind::PermissionDenied => IoKind::PermissionDenied,
            _ => IoKind::Other,
        }
    }
}

/// `Result` with rlpf's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::EmptyBounds => write!(f, "bounds must have at least one dimension, got 0"),
            Error::InvalidBounds { dim, low, high } => write!(
                f,
                "bounds[{dim}] must be finite with low < high, got [{low:?}, {high:?}]"
            ),
            Error::Length {
                what,
                expected,
                got,
            } => {
                write!(f, "{what} must have length {expected}, got {got}")
            }
            Error::NonFiniteReward { index, value } => {
                write!(f, "reward{} must be finite, got {value:?}", Pos(*index))
            }
            Error::ThetaOutOfBounds {
                index,
                dim,
                value,
                low,
                high,
            } => write!(
                f,
                "theta{}[{dim}] must lie in the bounds [{low:?}, {high:?}], got {value:?}",
                Pos(*index)
            ),
            Error::InvalidWeight {
                index,
                reward,
                weight,
            } => write!(
                f,
                "transform of reward{} = {reward:?} must be finite and > 0, got {weight:?}",
                Pos(*index)
            ),
            Error::InvalidOption {
                name,
                value,
                expected,
            } => {
                write!(f, "{name} must be {expected}, got {value:?}")
            }
            Error::OutOfBounds {
                name,
                dim,
                value,
                low,
                high,
            } => write!(
                f,
                "{name}[{dim}] must lie in the bounds [{low:?}, {high:?}], got {value:?}"
            ),
            Error::Unsupported { what, needs } => write!(f, "{what} needs {needs}"),
            Error::Decode { reason } => write!(f, "cannot restore state: {reason}"),
            Error::Memory { what, elements } => write!(
                f,
                "out of memory: {elements} more entries of {what} could not be allocated"
            ),
            Error::Io { reason, .. } => write!(f, "checkpoint file error: {reason}"),
        }
    }
}

impl core::error::Error for Error {}

/// Reserves room for `additional` more elements of `v`, or says which
/// buffer could not grow. Amortised like `push`, so reserving before every
/// append costs nothing once the buffer has grown.
pub(crate) fn reserve<T>(
    v: &mut alloc::vec::Vec<T>,
    additional: usize,
    what: &'static str,
) -> Result<()> {
    v.try_reserve(additional).map_err(|_| Error::Memory {
        what,
        elements: additional,
    })
}

/// `[i]` for the i-th element of a batch, nothing for a single value.
struct Pos(Option<usize>);

impl fmt::Display for Pos {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(i) => write!(f, "[{i}]"),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::string::ToString;

    #[test]
    fn messages_name_argument_and_value() {
        let e = Error::NonFiniteReward {
            index: Some(3),
            value: Real::NAN,
        };
        assert_eq!(e.to_string(), "reward[3] must be finite, got NaN");
        let e = Error::NonFiniteReward {
            index: None,
            value: Real::INFINITY,
        };
        assert_eq!(e.to_string(), "reward must be finite, got inf");
        let e = Error::InvalidOption {
            name: "decay",
            value: 0.0,
            expected: "in (0, 1]",
        };
        assert_eq!(e.to_string(), "decay must be in (0, 1], got 0.0");
        let e = Error::InvalidBounds {
            dim: 1,
            low: 2.0,
            high: 1.0,
        };
        assert!(e.to_string().contains("bounds[1]"));
        let e = Error::OutOfBounds {
            name: "x0",
            dim: 1,
            value: Real::NAN,
            low: 0.0,
            high: 5.0,
        };
        assert_eq!(
            e.to_string(),
            "x0[1] must lie in the bounds [0.0, 5.0], got NaN"
        );
    }
}
