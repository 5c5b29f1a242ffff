//! The policy parameter space Θ: a box `[low_j, high_j]` per dimension.
//!
//! Algorithm 1, line 1 (input Θ) and line 7 (θ_n ~ U(Θ)).
//!
//! # Example
//! ```
//! let b = rlpf::Bounds::new(&[(-50.0, 50.0), (0.0, 1.0)]).unwrap();
//! assert_eq!(b.dim(), 2);
//! assert!(b.contains(&[0.0, 0.5]));
//! assert!(rlpf::Bounds::new(&[(1.0, 1.0)]).is_err());
//! ```

use crate::real::Real;
use alloc::vec::Vec;
use rand::{Rng, RngExt};

use crate::error::{Error, Result};

/// A validated box: finite `low < high` in every dimension, at least one dimension.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Bounds {
    low: Vec<Real>,
    high: Vec<Real>,
}

impl Bounds {
    /// Validates `[(low, high), ...]`.
    pub fn new(bounds: &[(Real, Real)]) -> Result<Self> {
        let (low, high) = bounds.iter().copied().unzip();
        Self::from_vecs(low, high)
    }

    /// Validates separate `low` and `high` vectors of equal length.
    pub fn from_vecs(low: Vec<Real>, high: Vec<Real>) -> Result<Self> {
        if low.len() != high.len() {
            return Err(Error::Length {
                what: "bounds high",
                expected: low.len(),
                got: high.len(),
            });
        }
        if low.is_empty() {
            return Err(Error::EmptyBounds);
        }
        for (dim, (&l, &h)) in low.iter().zip(&high).enumerate() {
            // `h - l` must be finite too: the uniform draw and reflection use the width.
            if !(l.is_finite() && h.is_finite() && l < h && (h - l).is_finite()) {
                return Err(Error::InvalidBounds {
                    dim,
                    low: l,
                    high: h,
                });
            }
        }
        Ok(Bounds { low, high })
    }

    /// The dimension d of Θ.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// Lower corners.
    pub fn low(&self) -> &[Real] {
        &self.low
    }

    /// Upper corners.
    pub fn high(&self) -> &[Real] {
        &self.high
    }

    /// Width `high_j - low_j` of dimension `j`.
    pub fn width(&self, j: usize) -> Real {
        self.high[j] - self.low[j]
    }

    /// Whether every component is finite and inside the box (closed).
    pub fn contains(&self, theta: &[Real]) -> bool {
        theta.len() == self.dim() && self.check(None, theta).is_ok()
    }

    /// Checks one θ (its length must be d), naming particle `index` in the error.
    pub(crate) fn check(&self, index: Option<usize>, theta: &[Real]) -> Result<()> {
        for (dim, ((&x, &l), &h)) in theta.iter().zip(&self.low).zip(&self.high).enumerate() {
            // Written so that NaN fails too.
            if !(x >= l && x <= h) {
                return Err(Error::ThetaOutOfBounds {
                    index,
                    dim,
                    value: x,
                    low: l,
                    high: h,
                });
            }
        }
        Ok(())
    }

    /// The centre of the box, written into `out` (length d).
    pub(crate) fn centre(&self, out: &mut [Real]) {
        for ((o, &l), &h) in out.iter_mut().zip(&self.low).zip(&self.high) {
            *o = l + 0.5 * (h - l);
        }
    }

    /// Algorithm 1, line 7: θ ~ U(Θ), written into `out` (length d).
    pub(crate) fn sample_uniform<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [Real]) {
        for ((o, &l), &h) in out.iter_mut().zip(&self.low).zip(&self.high) {
            let u: Real = rng.random();
            // l + u·(h − l) with u in [0, 1) may round up to h; min keeps it inside.
            *o = (l + u * (h - l)).min(h);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::tol;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn rejects_invalid_boxes() {
        assert_eq!(Bounds::new(&[]), Err(Error::EmptyBounds));
        assert!(Bounds::new(&[(0.0, 0.0)]).is_err());
        assert!(Bounds::new(&[(1.0, 0.0)]).is_err());
        assert!(Bounds::new(&[(Real::NAN, 1.0)]).is_err());
        assert!(Bounds::new(&[(0.0, Real::INFINITY)]).is_err());
        assert!(Bounds::new(&[(-Real::MAX, Real::MAX)]).is_err());
        assert!(Bounds::from_vecs(alloc::vec![0.0], alloc::vec![]).is_err());
    }

    #[test]
    fn uniform_samples_stay_inside() {
        let b =
            Bounds::new(&[(-1e-9, 1e-9), (-1e9, 1e9), (3.0, 3.0 + Real::EPSILON * 4.0)]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut x = [0.0; 3];
        for _ in 0..10_000 {
            b.sample_uniform(&mut rng, &mut x);
            assert!(b.contains(&x), "{x:?}");
        }
    }

    #[test]
    fn contains_rejects_nan_and_outside() {
        let b = Bounds::new(&[(0.0, 1.0)]).unwrap();
        assert!(b.contains(&[1.0]));
        assert!(!b.contains(&[Real::NAN]));
        assert!(!b.contains(&[1.0 + tol(1e-12)]));
        assert!(!b.contains(&[0.5, 0.5]));
    }
}
