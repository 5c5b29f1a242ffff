//! The reward transformation g of Algorithm 1, line 11: `w_i ∝ g(R_i)`.
//!
//! The paper asks for weights that are > 0 and finite (so that h is strictly
//! increasing and invertible) and suggests g = identity, the shift
//! `R + |inf R|` (section 4) and `(1 + R)²` (section 6). Each transform here
//! keeps every weight > 0 and finite and keeps `tell` amortised O(1):
//!
//! | transform | g(R) | stored in the CDF | rebuild when |
//! |---|---|---|---|
//! | `Identity` | R (needs R > 0) | R | never |
//! | `Shift` | R − m + δ, m = running min | (R − r₀)/4 (r₀ a fixed reference) | never: the offset (r₀ − m + δ)/4 moves instead |
//! | `Power { p }` | (1 + R − m̃)^p, m̃ = min(0, …) ≤ min R | itself | a reward falls below m̃ (m̃ then drops by the spread, at least 1) |
//! | `Exp { beta, relative }` | exp(β (R − M̃)), M̃ ≈ max R | itself | β (R − M̃) > 64; relative β: the spread doubles |
//! | `External` | given by the caller with each tell | itself | never |
//!
//! Edge cases, documented because the paper is silent:
//! - all rewards equal (or a single particle): every transform gives equal
//!   weights, so selection is uniform over the particles;
//! - `Shift`: δ = 1% of the reward spread (at least a few ulps of the rewards'
//!   magnitude), so the worst particle keeps weight ≈ 1/101 of the best's;
//! - `Power`: m̃ = 0 while every reward is ≥ 0, so g is then the paper's
//!   `(1 + R)^p` exactly;
//! - `Exp` with `relative = true` (the scale-free default): β = beta / spread,
//!   the spread taken at the last rebuild, so the best particle outweighs the
//!   worst by about e^beta ([`DEFAULT_BETA`]) whatever the reward units; the exponent is clamped
//!   to ≥ −700 (−79 for `f32`) so that huge or tiny rewards never underflow a weight to 0;
//! - a weight that would still be non-finite or ≤ 0 (identity on R ≤ 0, a
//!   power of a huge reward, a sum that overflows) rejects the tell with
//!   [`Error::InvalidWeight`] and changes nothing.
//!
//! # Example
//! ```
//! use rlpf::{Config, Rlpf, Transform};
//! let cfg = Config::new(&[(0.0, 1.0)]).unwrap().transform(Transform::Power { p: 2.0 });
//! let mut opt = Rlpf::new(cfg).unwrap();
//! opt.tell(&[0.1], 1.0).unwrap();
//! opt.tell(&[0.2], 3.0).unwrap();
//! assert_eq!(opt.weight(0), 4.0); // (1 + 1)²
//! assert_eq!(opt.weight(1), 16.0); // (1 + 3)²
//! ```

use crate::error::{Error, Result};
use crate::real::{self, Real};

/// Which g to apply to the rewards.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Transform {
    /// g(R) = R; rewards must be > 0.
    Identity,
    /// g(R) = R − min R + δ: the paper's `R + |inf R|` over the rewards seen.
    Shift,
    /// g(R) = (1 + R − m̃)^p with m̃ ≤ min R; the paper's example is p = 2.
    Power {
        /// The exponent p > 0.
        p: Real,
    },
    /// g(R) = exp(β (R − M̃)); with `relative`, β = beta / (reward spread).
    Exp {
        /// β, or β times the reward spread when `relative`.
        beta: Real,
        /// Whether β is divided by the observed reward spread.
        relative: bool,
    },
    /// The caller computes g(R) and passes it with each tell.
    External,
}

impl Default for Transform {
    /// [`Transform::EXP`]: scale-free exponential weighting.
    fn default() -> Self {
        Transform::EXP
    }
}

impl Transform {
    /// The exponential with its defaults: `exp(β (R − max R) / spread)`,
    /// β = [`DEFAULT_BETA`], relative ([`DEFAULT_RELATIVE_BETA`]).
    pub const EXP: Transform = Transform::Exp {
        beta: DEFAULT_BETA,
        relative: DEFAULT_RELATIVE_BETA,
    };
    /// The power with its default exponent [`DEFAULT_POWER`].
    pub const POWER: Transform = Transform::Power { p: DEFAULT_POWER };
}

impl Transform {
    pub(crate) fn validate(&self) -> Result<()> {
        match *self {
            // Beyond p = 100 the round trip of SIR's mean weight through
            // (1 + R)^p loses every digit and can overflow the rebuilt CDF.
            Transform::Power { p } if !(p > 0.0 && p <= 100.0) => Err(Error::InvalidOption {
                name: "power",
                value: p,
                expected: "in (0, 100]",
            }),
            Transform::Exp { beta, .. } if !(beta.is_finite() && beta > 0.0 && beta <= 300.0) => {
                Err(Error::InvalidOption {
                    name: "beta",
                    value: beta,
                    expected: "in (0, 300]",
                })
            }
            _ => Ok(()),
        }
    }
}

/// The default β of the relative exponential transform: the best particle
/// outweighs the worst by about e^20. Chosen on the paper's tasks with the
/// local noise scale: β = 10 gives a few more alternatives on the 2D problem,
/// β = 20 much less spread across runs on the 1D one (see the README).
pub const DEFAULT_BETA: Real = 20.0;

/// Whether β of [`Transform::Exp`] is relative to the reward spread by
/// default: yes, which makes the default weighting scale-free.
pub const DEFAULT_RELATIVE_BETA: bool = true;

/// The default exponent p of [`Transform::Power`]: the paper's `(1 + R)²`
/// (section 6).
pub const DEFAULT_POWER: Real = 2.0;

// Exponents above this rebase the exponential's reference (e^64 = 2^92 leaves
// room for 2^900 particles before f64 prefix sums could overflow, 2^35 for f32).
const REBASE_EXP: Real = 64.0;
// The exponential's exponent is clamped below so no weight underflows to 0:
// e^8 above the smallest normal number, e^-708 for f64 and e^-87 for f32.
#[cfg(not(feature = "f32"))]
const MIN_EXP: Real = -700.0;
#[cfg(feature = "f32")]
const MIN_EXP: Real = -79.0;
// The shift's floor δ as a fraction of the reward spread.
const SHIFT_FLOOR: Real = 0.01;
// The shift's weights are scaled by 1/4 (normalised weights are unchanged)
// so that rewards spanning ±Real::MAX still give finite weights.
const SHIFT_SCALE: Real = 0.25;

/// The transform with the reward statistics and references its weights
/// depend on: everything needed to turn an (effective) reward into the value
/// stored in the CDF, and the CDF's offset.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Weighting {
    pub(crate) transform: Transform,
    // Min and max of the rewards in the set (meaningless while `count == 0`).
    min: Real,
    max: Real,
    count: usize,
    // r₀ (shift), m̃ (power) or M̃ (exp).
    reference: Real,
    // β in use (exp); the spread it was derived from (relative exp).
    beta: Real,
    spread_ref: Real,
}

impl Weighting {
    pub(crate) fn new(transform: Transform) -> Self {
        Weighting {
            transform,
            min: 0.0,
            max: 0.0,
            count: 0,
            reference: 0.0,
            beta: 0.0,
            spread_ref: 0.0,
        }
    }

    fn spread(&self) -> Real {
        self.max - self.min
    }

    /// Records reward `r`; returns true when the references changed, so every
    /// stored value must be recomputed (a rebuild).
    pub(crate) fn observe(&mut self, r: Real) -> bool {
        if self.count == 0 {
            self.min = r;
            self.max = r;
            self.count = 1;
            self.rebase();
            return true;
        }
        self.count += 1;
        self.min = self.min.min(r);
        self.max = self.max.max(r);
        let stale = match self.transform {
            Transform::Identity | Transform::Shift | Transform::External => false,
            Transform::Power { .. } => r < self.reference,
            Transform::Exp { relative, .. } => {
                let spread = self.spread();
                // spread_ref = 0 (no spread yet) rebuilds as soon as one appears.
                (relative && spread > 2.0 * self.spread_ref)
                    || self.beta * (r - self.reference) > REBASE_EXP
            }
        };
        if stale {
            self.rebase();
        }
        stale
    }

    /// Forgets the statistics, then observes `rewards` (after resampling).
    pub(crate) fn reset<I: IntoIterator<Item = Real>>(&mut self, rewards: I) {
        self.count = 0;
        for r in rewards {
            self.observe(r);
        }
        self.rebase();
    }

    /// Sets the references from the current statistics.
    fn rebase(&mut self) {
        let spread = self.spread();
        match self.transform {
            Transform::Shift => self.reference = self.max,
            // (1 + R)^p exactly while rewards are >= 0; below, drop by the spread
            // (at least 1) so that a slowly falling minimum rebuilds rarely.
            Transform::Power { .. } => {
                self.reference = if self.min >= 0.0 {
                    0.0
                } else if self.count <= 1 {
                    self.min
                } else {
                    self.min - spread.max(1.0)
                };
            }
            Transform::Exp { beta, relative } => {
                self.reference = self.max;
                self.spread_ref = spread;
                self.beta = if !relative {
                    beta
                } else if spread > 0.0 {
                    // An infinite spread (rewards near ±Real::MAX) gives β = 0: uniform.
                    beta / spread
                } else {
                    0.0
                };
            }
            Transform::Identity | Transform::External => {}
        }
    }

    /// The value stored in the CDF for reward `r` (not for `External`).
    #[inline]
    pub(crate) fn stored(&self, r: Real) -> Real {
        match self.transform {
            Transform::Identity | Transform::External => r,
            Transform::Shift => SHIFT_SCALE * r - SHIFT_SCALE * self.reference,
            Transform::Power { p } => real::pow(1.0 + (r - self.reference), p),
            // Real::max maps a NaN exponent (0·∞) to the clamp as well.
            Transform::Exp { .. } => real::exp((self.beta * (r - self.reference)).max(MIN_EXP)),
        }
    }

    /// The CDF offset c (non-zero only for the shift).
    pub(crate) fn offset(&self) -> Real {
        match self.transform {
            Transform::Shift if self.count > 0 => {
                let spread = SHIFT_SCALE * self.max - SHIFT_SCALE * self.min;
                let ulps = 2.0 * Real::EPSILON * self.max.abs().max(self.min.abs());
                let delta = (SHIFT_FLOOR * spread).max(ulps).max(Real::MIN_POSITIVE);
                SHIFT_SCALE * self.reference - SHIFT_SCALE * self.min + delta
            }
            _ => 0.0,
        }
    }

    /// The weight g(r) under the current references.
    pub(crate) fn weight(&self, r: Real) -> Real {
        self.stored(r) + self.offset()
    }

    /// The reward whose weight is `w`: the inverse of g, used to give the
    /// copies of a resampling their mean weight. `None` for `External`.
    pub(crate) fn inverse(&self, w: Real) -> Option<Real> {
        let r = match self.transform {
            Transform::Identity => w,
            Transform::Shift => (w - self.offset()) / SHIFT_SCALE + self.reference,
            Transform::Power { p } => real::pow(w, 1.0 / p) - 1.0 + self.reference,
            Transform::Exp { .. } if self.beta > 0.0 => self.reference + real::log(w) / self.beta,
            // β = 0: every weight is 1 and any reward in range has it.
            Transform::Exp { .. } => self.max,
            Transform::External => return None,
        };
        // A mean weight lies between the extreme weights, so its reward lies in
        // [min, max]; the round trip can overflow (a tiny β or p) or round
        // outside, and NaN would poison every later weight.
        Some(if r.is_nan() {
            self.max
        } else {
            r.clamp(self.min, self.max)
        })
    }

    /// Whether `r` lies within the observed [min, max]: true of every reward
    /// the weights were computed from; used after decoding.
    #[cfg(feature = "serde")]
    pub(crate) fn covers(&self, r: Real) -> bool {
        self.count > 0 && self.min <= r && r <= self.max
    }

    /// Whether the references are usable; used after decoding.
    #[cfg(feature = "serde")]
    pub(crate) fn is_consistent(&self) -> bool {
        // β and the reference spread may be +inf in a valid state (a relative β
        // over a subnormal spread; the spread of ±1e308), never NaN or < 0.
        self.count == 0
            || [self.min, self.max, self.reference]
                .iter()
                .all(|v| v.is_finite())
                && self.min <= self.max
                && self.beta >= 0.0
                && self.spread_ref >= 0.0
    }

    /// Whether the statistics and references are ones that observing
    /// `weighted` (the rewards the weights come from, in order) since the
    /// last reset could have left, `told` rewards in all; used after
    /// decoding. Min, max and count are those of the rewards; each reference
    /// satisfies the relation its last rebase and every later non-stale
    /// observation keep (no rebuild is due).
    #[cfg(feature = "serde")]
    pub(crate) fn is_reachable(&self, weighted: &[Real], told: u64) -> bool {
        let fresh = Weighting::new(self.transform);
        if self.transform == Transform::External {
            // The caller's weights: only the count is used, and the
            // statistics are never reset by a resampling.
            return told == self.count as u64
                && (self.count > 0 || *self == fresh)
                && (self.reference, self.beta, self.spread_ref) == (0.0, 0.0, 0.0);
        }
        if weighted.len() != self.count {
            return false;
        }
        if self.count == 0 {
            return *self == fresh;
        }
        let min = weighted.iter().copied().fold(Real::INFINITY, Real::min);
        let max = weighted.iter().copied().fold(Real::NEG_INFINITY, Real::max);
        if !(self.min == min && self.max == max) {
            return false;
        }
        let (reference, beta, spread_ref) = (self.reference, self.beta, self.spread_ref);
        match self.transform {
            Transform::Identity | Transform::External => {
                (reference, beta, spread_ref) == (0.0, 0.0, 0.0)
            }
            // r₀ is the maximum at the first observation after a reset: the
            // first reward, or the copies' common effective reward.
            Transform::Shift => reference == weighted[0] && (beta, spread_ref) == (0.0, 0.0),
            // m̃ = 0 while every reward is >= 0; below 0 a rebase puts it under the minimum.
            Transform::Power { .. } => {
                (beta, spread_ref) == (0.0, 0.0)
                    && if min >= 0.0 {
                        reference == 0.0
                    } else {
                        reference <= min
                    }
            }
            Transform::Exp {
                beta: given,
                relative,
            } => {
                let spread = self.spread();
                // NaN (0·∞: an infinite β over no spread) never rebases.
                let exponent = beta * (max - reference);
                let beta_ok = if !relative {
                    beta == given
                } else if spread_ref > 0.0 {
                    beta == given / spread_ref
                } else {
                    beta == 0.0
                };
                // M̃ was the maximum at the last rebase; spreads only grow
                // since, and by at most a factor 2 with a relative β.
                beta_ok
                    && min <= reference
                    && reference <= max
                    && spread_ref <= spread
                    && !(relative && spread > 2.0 * spread_ref)
                    && (exponent.is_nan() || exponent <= REBASE_EXP)
            }
        }
    }

    /// The count and the reference, for tests that forge a checkpoint.
    #[cfg(all(test, feature = "serde"))]
    pub(crate) fn count_and_reference_mut(&mut self) -> (&mut usize, &mut Real) {
        (&mut self.count, &mut self.reference)
    }

    /// Checks that reward `r` (of particle `index`) gets a weight that is finite and > 0.
    pub(crate) fn check(&self, index: Option<usize>, r: Real) -> Result<()> {
        let w = self.weight(r);
        if w.is_finite() && w > 0.0 {
            Ok(())
        } else {
            Err(Error::InvalidWeight {
                index,
                reward: r,
                weight: w,
            })
        }
    }

    /// Checks the extreme rewards: every transform is monotone, so the
    /// weights of all rewards in [min, max] are then valid.
    pub(crate) fn check_range(&self, index: Option<usize>) -> Result<()> {
        if self.count == 0 || self.transform == Transform::External {
            return Ok(());
        }
        self.check(index, self.min)?;
        self.check(index, self.max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::tol;

    fn weights(t: Transform, rewards: &[Real]) -> alloc::vec::Vec<Real> {
        let mut w = Weighting::new(t);
        for &r in rewards {
            w.observe(r);
        }
        rewards.iter().map(|&r| w.weight(r)).collect()
    }

    #[test]
    fn identity_and_power_match_formulas() {
        assert_eq!(weights(Transform::Identity, &[1.0, 2.0]), [1.0, 2.0]);
        assert_eq!(
            weights(Transform::Power { p: 2.0 }, &[0.0, 1.0, 3.0]),
            [1.0, 4.0, 16.0]
        );
    }

    #[test]
    fn shift_is_reward_minus_min_plus_floor() {
        let w = weights(Transform::Shift, &[5.0, -5.0, 15.0]);
        // Stored at a quarter scale, which leaves the normalised weights unchanged.
        let delta = 0.2;
        for (x, want) in w.iter().zip([10.0 + delta, delta, 20.0 + delta]) {
            assert!(
                (x / SHIFT_SCALE - want).abs() < tol(1e-12) * want,
                "{x} vs {want}"
            );
        }
    }

    #[test]
    fn relative_exp_is_scale_free() {
        let t = Transform::Exp {
            beta: 5.0,
            relative: true,
        };
        let a = weights(t, &[0.0, 0.5, 1.0]);
        let b = weights(t, &[0.0, 5e8, 1e9]);
        for (x, y) in a.iter().zip(&b) {
            assert!((x / a[2] - y / b[2]).abs() < tol(1e-12));
        }
        // β = 5 / spread, the spread taken at the last rebuild (within a factor 2).
        let ratio = a[0] / a[2];
        assert!(
            ratio >= real::exp(-10.0) - tol(1e-15) && ratio <= real::exp(-5.0) + tol(1e-15),
            "{ratio}"
        );
    }

    #[test]
    fn equal_rewards_give_equal_weights() {
        for t in [
            Transform::Shift,
            Transform::Power { p: 2.0 },
            Transform::default(),
        ] {
            let w = weights(t, &[3.0, 3.0, 3.0]);
            assert!(w.iter().all(|&x| x == w[0] && x > 0.0), "{t:?}: {w:?}");
        }
    }

    #[test]
    fn huge_and_tiny_rewards_stay_positive_and_finite() {
        let huge = Real::MAX / 1e8;
        let rewards = [huge, -huge, Real::from_bits(1), 0.0, Real::MAX, -Real::MAX];
        for t in [
            Transform::Shift,
            Transform::default(),
            Transform::Exp {
                beta: 300.0,
                relative: false,
            },
        ] {
            let mut w = Weighting::new(t);
            for &r in &rewards {
                w.observe(r);
            }
            for &r in &rewards {
                let x = w.weight(r);
                assert!(x.is_finite() && x > 0.0, "{t:?} {r}: {x}");
            }
        }
    }

    #[test]
    fn inverse_undoes_weight() {
        for t in [
            Transform::Identity,
            Transform::Shift,
            Transform::Power { p: 2.0 },
            Transform::default(),
        ] {
            let mut w = Weighting::new(t);
            for r in [1.0, 2.0, 4.0] {
                w.observe(r);
            }
            let r = w.inverse(w.weight(3.0)).unwrap();
            assert!((r - 3.0).abs() < 1e-9, "{t:?}: {r}");
        }
    }
}
