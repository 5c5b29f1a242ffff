//! Resampling schemes of the SIR variant (Douc & Cappé 2005, "Comparison of
//! resampling schemes for particle filtering").
//!
//! Each draws `m` parent indices with `E[count_i] = m·w_i` from the CDF:
//!
//! | scheme | points inverted |
//! |---|---|
//! | `Multinomial` | m independent U(0,1) |
//! | `Stratified` | (j + U_j)/m, one U_j per stratum |
//! | `Systematic` | (j + U)/m, a single U |
//! | `Residual` | ⌊m·w_i⌋ copies of each i, the rest multinomial on the residuals |
//!
//! Stratified, systematic and residual have a lower variance of the counts
//! than multinomial; systematic is the default.
//!
//! # Example
//! ```
//! use rlpf::{Cdf, Resampling};
//! use rand::SeedableRng;
//! let mut cdf = Cdf::new();
//! for w in [1.0, 2.0, 1.0] {
//!     cdf.push(w);
//! }
//! let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
//! let mut parents = Vec::new();
//! Resampling::Systematic.draw(&cdf, 4, &mut rng, &mut parents);
//! assert_eq!(parents.iter().filter(|&&i| i == 1).count(), 2); // 4 · 2/4
//! ```

use crate::real::{self, Real};
use alloc::vec::Vec;
use rand::{Rng, RngExt};

use crate::cdf::Cdf;

/// A resampling scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Resampling {
    /// Independent draws.
    Multinomial,
    /// One draw per stratum [j/m, (j+1)/m).
    Stratified,
    /// One draw shifted through all strata.
    #[default]
    Systematic,
    /// Deterministic integer parts, multinomial residuals.
    Residual,
}

impl Resampling {
    /// Appends `m` parent indices drawn from the non-empty `cdf` to `out`
    /// (sorted for every scheme but `Multinomial`).
    pub fn draw<R: Rng + ?Sized>(&self, cdf: &Cdf, m: usize, rng: &mut R, out: &mut Vec<usize>) {
        if m == 0 || cdf.is_empty() {
            return;
        }
        out.reserve(m);
        let inv_m = 1.0 / m as Real;
        match self {
            Resampling::Multinomial => {
                out.extend((0..m).map(|_| cdf.invert(rng.random())));
            }
            Resampling::Stratified => {
                out.extend((0..m).map(|j| cdf.invert((j as Real + rng.random::<Real>()) * inv_m)));
            }
            Resampling::Systematic => {
                let u: Real = rng.random();
                out.extend((0..m).map(|j| cdf.invert((j as Real + u) * inv_m)));
            }
            Resampling::Residual => {
                let total = cdf.total();
                let mut residual = Cdf::with_capacity(cdf.len());
                let mut assigned = 0;
                for i in 0..cdf.len() {
                    let expected = m as Real * cdf.weight(i) / total;
                    let whole = (real::floor(expected) as usize).min(m - assigned);
                    out.extend(core::iter::repeat_n(i, whole));
                    assigned += whole;
                    // max keeps the residual CDF increasing when rounding makes it negative.
                    residual.push((expected - whole as Real).max(0.0));
                }
                if assigned < m {
                    if residual.total() > 0.0 {
                        out.extend((assigned..m).map(|_| residual.invert(rng.random())));
                    } else {
                        // Rounding left no residual mass: fall back on the weights themselves.
                        out.extend((assigned..m).map(|_| cdf.invert(rng.random())));
                    }
                    out.sort_unstable();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn every_scheme_draws_m_valid_indices() {
        let mut cdf = Cdf::new();
        for w in [0.1, 5.0, 0.3, 2.0] {
            cdf.push(w);
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        for s in [
            Resampling::Multinomial,
            Resampling::Stratified,
            Resampling::Systematic,
            Resampling::Residual,
        ] {
            for m in [1, 2, 7, 100] {
                let mut out = Vec::new();
                s.draw(&cdf, m, &mut rng, &mut out);
                assert_eq!(out.len(), m, "{s:?}");
                assert!(out.iter().all(|&i| i < 4));
            }
        }
    }

    #[test]
    fn residual_keeps_integer_parts() {
        let mut cdf = Cdf::new();
        for w in [1.0, 1.0, 2.0] {
            cdf.push(w);
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut out = Vec::new();
        Resampling::Residual.draw(&cdf, 8, &mut rng, &mut out);
        assert_eq!(out, [0, 0, 1, 1, 2, 2, 2, 2]);
    }
}
