//! The float type of the whole crate, [`Real`]: `f64` by default, `f32` with
//! the feature `f32`.
//!
//! `f32` is for cores whose FPU is single precision (a Cortex-M4F does no
//! `f64` arithmetic in hardware) or that are short of RAM: every θ, reward,
//! weight and prefix sum takes half the bytes. The price is a 24-bit mantissa:
//! the prefix sums of the CDF resolve a weight of about 2⁻²⁴ of the total, and
//! θ is resolved to about 10⁻⁷ of its magnitude.
//!
//! One alias rather than a type parameter: the crate has one float type per
//! build, so every function, the checkpoint layout and the error values keep
//! their plain signatures. A cargo feature is not additive here: a build graph
//! holds one `rlpf`, so any crate that enables `f32` makes it `f32` for all
//! (the Python binding refuses to build then, see [`require_f64`](crate::require_f64)).
//!
//! The functions below are the `libm` functions of [`Real`], under their
//! `f64` names, so that the code reads the same for both.

/// The float type of the crate (`f64`; `f32` with the feature `f32`).
#[cfg(not(feature = "f32"))]
pub type Real = f64;
/// The float type of the crate (`f64`; `f32` with the feature `f32`).
#[cfg(feature = "f32")]
pub type Real = f32;

/// The width of [`Real`] in bits: 64, or 32 with the feature `f32`.
pub const BITS: u32 = 8 * core::mem::size_of::<Real>() as u32;

/// Stops the build of the crate that invokes it, with `message`, unless
/// [`Real`] is `f64`: for a crate written for the `f64` core, which some other
/// crate of the build could turn to `f32`. The message comes first, before
/// the type errors the other width causes, as macros expand before types are
/// checked (an assertion on [`BITS`] would come after them, if at all).
#[cfg(not(feature = "f32"))]
#[macro_export]
macro_rules! require_f64 {
    ($message:literal) => {};
}

/// Stops the build of the crate that invokes it, with `message`, unless
/// [`Real`] is `f64`: for a crate written for the `f64` core, which some other
/// crate of the build could turn to `f32`. The message comes first, before
/// the type errors the other width causes, as macros expand before types are
/// checked (an assertion on [`BITS`] would come after them, if at all).
#[cfg(feature = "f32")]
#[macro_export]
macro_rules! require_f64 {
    ($message:literal) => {
        compile_error!($message);
    };
}

#[cfg(not(feature = "f32"))]
mod imp {
    pub use libm::{exp, fabs, floor, fmax, fmin, fmod, log, pow, sqrt};
}

#[cfg(feature = "f32")]
mod imp {
    pub use libm::{
        expf as exp, fabsf as fabs, floorf as floor, fmaxf as fmax, fminf as fmin, fmodf as fmod,
        logf as log, powf as pow, sqrtf as sqrt,
    };
}

pub use imp::*;

/// A test tolerance stated for `f64`, as the same number of ulps of [`Real`]
/// (for `f32`, 2²⁹ ≈ 5.4·10⁸ times larger): the tests state their tolerances
/// once, for `f64`, and hold them to the precision of the build.
#[cfg(test)]
pub(crate) fn tol(tolerance: Real) -> Real {
    tolerance * (Real::EPSILON / f64::EPSILON as Real)
}
