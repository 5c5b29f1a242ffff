//! # rlpf — direct policy search reinforcement learning by particle filtering
//!
//! RLPF (Kormushev & Caldwell, "Direct Policy Search Reinforcement Learning
//! based on Particle Filtering") searches a box Θ of policy parameters
//! globally. Every trial becomes a particle ⟨θ, R⟩; each new θ is either drawn
//! uniformly from Θ (exploration) or taken from a particle chosen in
//! proportion to g(R), by inverting the prefix-sum CDF of the weights, plus a
//! decaying noise (exploitation).
//!
//! This crate is `#![no_std]` with `alloc`: an embedded loop runs with a fixed
//! `capacity`, no allocation per trial, and a postcard checkpoint (feature
//! `serde`). Feature `std` adds atomic file checkpoints; `std` and `serde` are
//! the defaults.
//!
//! | Algorithm 1 | module |
//! |---|---|
//! | Θ, line 7 | [`bounds`] |
//! | S, lines 2, 24–25 | [`particles`] |
//! | P_explore(n), lines 4–7 | [`schedule`]; which asks explored in [`history`] |
//! | g, line 11 | [`transform`]; sharing within niches in [`niche`] |
//! | h and h⁻¹, lines 10–17 | [`cdf`] |
//! | ε_n, lines 18–19 | [`noise`]; a per-particle scale in [`local_scale`] |
//! | lines 14–19 with a CMA-ES per lineage (the default search) | [`lineage`] |
//! | SIR resampling, section 5 | [`resample`] |
//! | the loop, ask/tell | [`rlpf`] |
//! | the distinct optima found | [`modes`] |
//!
//! # Example
//! ```
//! use rlpf::{Config, Rlpf};
//! let mut opt = Rlpf::new(Config::new(&[(0.0, 5.0)])?.seed(1).n_explore(20))?;
//! let mut theta = [0.0];
//! for _ in 0..100 {
//!     opt.ask_into(&mut theta)?;
//!     opt.tell(&theta, (theta[0] * 2.7).sin())?;
//! }
//! assert!(opt.best().unwrap().1 > 0.99);
//! # Ok::<(), rlpf::Error>(())
//! ```

#![no_std]
#![cfg_attr(docsrs, feature(doc_cfg))]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
// The constants are written to f64's precision, and an f32 build rounds them once.
#![cfg_attr(feature = "f32", allow(clippy::excessive_precision))]

extern crate alloc;
#[cfg(feature = "std")]
extern crate std;

pub mod bounds;
pub mod cdf;
#[cfg(feature = "serde")]
#[cfg_attr(docsrs, doc(cfg(feature = "serde")))]
pub mod checkpoint;
pub mod error;
mod hash;
pub mod history;
pub mod lineage;
pub mod local_scale;
pub mod modes;
pub mod niche;
pub mod noise;
pub mod particles;
pub mod real;
pub mod resample;
pub mod rlpf;
pub mod schedule;
pub mod transform;

pub use bounds::Bounds;
pub use cdf::Cdf;
pub use error::{Error, IoKind, Result};
pub use history::HistoryView;
pub use lineage::{Covariance, Search};
pub use local_scale::NoiseScale;
pub use modes::{MinReward, Mode};
pub use noise::{Boundary, Noise, NoiseKind};
pub use particles::{Particle, ParticleSet};
pub use real::Real;
pub use resample::Resampling;
pub use rlpf::config;
pub use rlpf::{Config, Rlpf, Variant, MAX_COUNT};
pub use schedule::Schedule;
pub use transform::Transform;
