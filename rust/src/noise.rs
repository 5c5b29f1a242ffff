//! The exploitation noise of Algorithm 1, lines 18–19:
//! `θ_n = θ_k + ε_n`, `ε_n = ε0 · λ^(n−L−1)` per dimension.
//!
//! L is the length of the initial exploration phase (`n_explore`); the
//! exponent is clamped at 0, so a schedule that exploits during the first L
//! trials uses ε0 itself rather than a noise larger than ε0. The noise is
//! Gaussian with standard deviation ε_n (the default) or uniform on
//! [−ε_n, ε_n]. A perturbed θ that leaves Θ is brought back by the
//! [`Boundary`] rule.
//!
//! # Example
//! ```
//! use rlpf::{Noise, NoiseKind};
//! let noise = Noise::new(NoiseKind::Gaussian, vec![2.0], 0.5).unwrap();
//! assert_eq!(noise.scale(0, 11, 10), 2.0); // n = L + 1: ε0
//! assert_eq!(noise.scale(0, 13, 10), 0.5); // two decays later
//! ```

use crate::real::{self, Real};
use alloc::vec::Vec;
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;

use crate::bounds::Bounds;
use crate::error::{Error, Result};

/// The distribution of the noise before scaling by ε_n.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum NoiseKind {
    /// ε_n · N(0, 1).
    #[default]
    Gaussian,
    /// ε_n · U(−1, 1).
    Uniform,
}

/// What to do with a perturbed component that falls outside Θ. (The
/// lineage search first draws such a child again whole, up to
/// [`crate::lineage::RESAMPLES`] draws; the rule applies to the last, and
/// `Resample` reflects it there.)
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Boundary {
    /// Clamp to the nearest bound (mass piles up on the boundary).
    Clip,
    /// Mirror at the bounds, folding any overshoot back into Θ.
    #[default]
    Reflect,
    /// Draw that component's noise again, up to 16 times, then clip.
    Resample,
}

const RESAMPLE_TRIES: usize = 16;

// Each multiplication of the cached λ^k rounds by up to half an ulp, so the
// cache drifts from pow by up to k/2 ulps after k trials. For f64 that is
// 1e-9 after 10^7 trials, and the cache is never re-anchored (the noise scales
// of an f64 run stay those of earlier releases, bit for bit); for f32 it could
// reach 1e-3 after 10^4 trials, so pow re-anchors it every 256 trials, which
// bounds the drift to 128 ulps (8e-6).
#[cfg(not(feature = "f32"))]
const REANCHOR: u64 = u64::MAX;
#[cfg(feature = "f32")]
const REANCHOR: u64 = 256;
// What a restored cache may differ from pow by: far above the drift, far
// below a damaged value. Below TINY (about 1e18 times the smallest normal
// number) λ^k nears the subnormals, where only a tiny cached value is checked.
#[cfg(all(feature = "serde", not(feature = "f32")))]
const CACHE_TOLERANCE: Real = 1e-6;
#[cfg(all(feature = "serde", not(feature = "f32")))]
const TINY: Real = 1e-290;
#[cfg(all(feature = "serde", feature = "f32"))]
const CACHE_TOLERANCE: Real = 1e-4;
#[cfg(all(feature = "serde", feature = "f32"))]
const TINY: Real = 1e-20;

/// The noise of lines 18–19: kind, ε0 per dimension and decay λ.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Noise {
    kind: NoiseKind,
    eps0: Vec<Real>,
    decay: Real,
    // λ^k for the last k used: successive trials advance k by one or a few,
    // so multiplying up from it replaces a `pow` per ask.
    cached_k: u64,
    cached_factor: Real,
}

impl Noise {
    /// Validates ε0 (finite, > 0, one per dimension) and λ in (0, 1].
    pub fn new(kind: NoiseKind, eps0: Vec<Real>, decay: Real) -> Result<Self> {
        for &e in &eps0 {
            if !(e.is_finite() && e > 0.0) {
                return Err(Error::InvalidOption {
                    name: "eps0",
                    value: e,
                    expected: "finite and > 0",
                });
            }
        }
        if !(decay > 0.0 && decay <= 1.0) {
            return Err(Error::InvalidOption {
                name: "decay",
                value: decay,
                expected: "in (0, 1]",
            });
        }
        Ok(Noise {
            kind,
            eps0,
            decay,
            cached_k: 0,
            cached_factor: 1.0,
        })
    }

    /// The noise kind.
    pub fn kind(&self) -> NoiseKind {
        self.kind
    }

    /// ε0 per dimension.
    pub fn eps0(&self) -> &[Real] {
        &self.eps0
    }

    /// λ.
    pub fn decay(&self) -> Real {
        self.decay
    }

    /// ε_n in dimension `j` for trial `n` with an initial phase of `l` trials.
    pub fn scale(&self, j: usize, n: u64, l: u64) -> Real {
        self.eps0[j] * self.factor(n, l)
    }

    /// λ^max(0, n−L−1).
    fn factor(&self, n: u64, l: u64) -> Real {
        let k = n.saturating_sub(l).saturating_sub(1);
        if self.decay == 1.0 {
            1.0
        } else {
            real::pow(self.decay, k as Real)
        }
    }

    /// [`Noise::factor`] through the cache: a few multiplications by λ when k
    /// moved forward by at most 8 within a stretch of `REANCHOR` trials,
    /// else `pow`. Deterministic given the state, which holds the cache.
    fn advance(&mut self, n: u64, l: u64) -> Real {
        let k = n.saturating_sub(l).saturating_sub(1);
        if self.decay == 1.0 {
            return 1.0;
        }
        let same_stretch = k / REANCHOR == self.cached_k / REANCHOR;
        if k >= self.cached_k && k - self.cached_k <= 8 && same_stretch {
            while self.cached_k < k {
                self.cached_factor *= self.decay;
                self.cached_k += 1;
            }
        } else {
            self.cached_factor = real::pow(self.decay, k as Real);
            self.cached_k = k;
        }
        self.cached_factor
    }

    /// Whether the cached λ^k agrees with λ and k; used after decoding.
    #[cfg(feature = "serde")]
    pub(crate) fn is_consistent(&self) -> bool {
        let (f, exact) = (
            self.cached_factor,
            real::pow(self.decay, self.cached_k as Real),
        );
        // λ^k may underflow to 0 after many trials.
        (0.0..=1.0).contains(&f)
            && (exact < TINY && f < 1e10 * TINY || real::fabs(f / exact - 1.0) < CACHE_TOLERANCE)
    }

    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> Real {
        match self.kind {
            NoiseKind::Gaussian => rng.sample(StandardNormal),
            NoiseKind::Uniform => 2.0 * rng.random::<Real>() - 1.0,
        }
    }

    /// Line 19: writes `parent + ε_n` into `out`, kept inside `bounds`;
    /// `local` multiplies ε_n (the parent's own scale, or 1).
    #[allow(clippy::too_many_arguments)] // each is one input of line 19; a struct would only rename them
    pub(crate) fn perturb<R: Rng + ?Sized>(
        &mut self,
        rng: &mut R,
        parent: &[Real],
        out: &mut [Real],
        n: u64,
        l: u64,
        local: Real,
        bounds: &Bounds,
        boundary: Boundary,
    ) {
        let f = self.advance(n, l) * local;
        for (j, (o, &p)) in out.iter_mut().zip(parent).enumerate() {
            let (lo, hi, eps) = (bounds.low()[j], bounds.high()[j], self.eps0[j] * f);
            let mut x = p + eps * self.draw(rng);
            if boundary == Boundary::Resample {
                for _ in 0..RESAMPLE_TRIES {
                    if x >= lo && x <= hi {
                        break;
                    }
                    x = p + eps * self.draw(rng);
                }
            } else if boundary == Boundary::Reflect && x.is_finite() && !(x >= lo && x <= hi) {
                // An overflow to ±inf is not reflected (fmod would give NaN): it clips.
                x = reflect(x, lo, hi);
            }
            // Clip last in every mode: it also absorbs rounding at the bounds.
            // x is never NaN (p and ε_n are finite), but stay inside if it were.
            *o = if x.is_nan() { p } else { x.clamp(lo, hi) };
        }
    }
}

/// Folds x into [lo, hi] by mirroring at both ends (period 2·(hi − lo)).
pub(crate) fn reflect(x: Real, lo: Real, hi: Real) -> Real {
    let w = hi - lo;
    let y = real::fmod(x - lo, 2.0 * w);
    let y = if y < 0.0 { y + 2.0 * w } else { y };
    if y > w {
        lo + (2.0 * w - y)
    } else {
        lo + y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::tol;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn validates_eps0_and_decay() {
        assert!(Noise::new(NoiseKind::Gaussian, alloc::vec![0.0], 1.0).is_err());
        assert!(Noise::new(NoiseKind::Gaussian, alloc::vec![Real::NAN], 1.0).is_err());
        assert!(Noise::new(NoiseKind::Gaussian, alloc::vec![1.0], 0.0).is_err());
        assert!(Noise::new(NoiseKind::Gaussian, alloc::vec![1.0], 1.5).is_err());
    }

    #[test]
    fn decay_follows_the_paper() {
        let n = Noise::new(NoiseKind::Gaussian, alloc::vec![4.0], 0.5).unwrap();
        assert_eq!(n.scale(0, 1, 10), 4.0); // clamped before the phase ends
        assert_eq!(n.scale(0, 11, 10), 4.0);
        assert_eq!(n.scale(0, 12, 10), 2.0);
    }

    #[test]
    fn cached_factor_matches_pow() {
        let mut n = Noise::new(NoiseKind::Gaussian, alloc::vec![1.0], 0.999).unwrap();
        // The drift the cache allows (see REANCHOR), with room for pow's own error.
        let tolerance: Real = if cfg!(feature = "f32") { 2e-5 } else { 1e-11 };
        for t in (1..20_000).chain([50_000, 50_003, 10, 11]) {
            let (fast, exact) = (n.advance(t, 5), n.factor(t, 5));
            assert!(
                (fast / exact - 1.0).abs() < tolerance,
                "{t}: {fast} vs {exact}"
            );
        }
    }

    #[test]
    fn an_overflowing_perturbation_stays_inside() {
        let b = Bounds::new(&[(-1.0, 1.0), (0.0, 0.95 * Real::MAX)]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let eps = 0.55 * Real::MAX;
        let mut noise = Noise::new(NoiseKind::Gaussian, alloc::vec![eps, eps], 1.0).unwrap();
        for mode in [Boundary::Clip, Boundary::Reflect, Boundary::Resample] {
            let mut out = [0.0; 2];
            for _ in 0..200 {
                noise.perturb(
                    &mut rng,
                    &[0.5, 0.9 * Real::MAX],
                    &mut out,
                    5,
                    0,
                    1.0,
                    &b,
                    mode,
                );
                assert!(b.contains(&out), "{mode:?}: {out:?}");
            }
        }
    }

    #[test]
    fn reflect_folds_into_the_box() {
        assert_eq!(reflect(1.5, 0.0, 1.0), 0.5);
        assert_eq!(reflect(-0.25, 0.0, 1.0), 0.25);
        assert!((reflect(7.3, 0.0, 1.0) - 0.7).abs() < tol(1e-12));
        assert!((reflect(-7.3, 0.0, 1.0) - 0.7).abs() < tol(1e-12));
    }

    #[test]
    fn every_boundary_mode_stays_inside() {
        let b = Bounds::new(&[(0.0, 1.0), (-1e-9, 1e-9)]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        for kind in [NoiseKind::Gaussian, NoiseKind::Uniform] {
            let mut noise = Noise::new(kind, alloc::vec![10.0, 1e-3], 1.0).unwrap();
            for mode in [Boundary::Clip, Boundary::Reflect, Boundary::Resample] {
                let mut out = [0.0; 2];
                for _ in 0..2000 {
                    noise.perturb(&mut rng, &[1.0, 0.0], &mut out, 5, 0, 1.0, &b, mode);
                    assert!(b.contains(&out), "{mode:?}: {out:?}");
                }
            }
        }
    }
}
