//! The auxiliary function h of Algorithm 1 (lines 10–17): a prefix-sum CDF
//! of the particle weights, inverted by binary search.
//!
//! The paper rebuilds `h(i) = h(i−1) + w_i` before every exploitation step,
//! O(n) per trial. Here the prefix sums `P_k = Σ_{i≤k} u_i` are append-only
//! (amortised O(1) per tell) and normalisation is left to the inversion:
//! `k = min{i : H(i) ≥ z·H(n)}`, O(log n) per ask. A uniform `offset` c turns
//! the stored values into weights `w_i = u_i + c`, `H(k) = P_k + k·c`: the
//! shift transform moves c when the running minimum moves, without a rebuild.
//!
//! # Example
//! ```
//! let mut cdf = rlpf::Cdf::new();
//! for w in [1.0, 3.0, 0.5] {
//!     cdf.push(w);
//! }
//! assert_eq!(cdf.total(), 4.5);
//! assert_eq!(cdf.invert(0.0), 0);       // z·H(n) = 0   -> particle 0
//! assert_eq!(cdf.invert(0.5), 1);       // 2.25 ∈ (1, 4] -> particle 1
//! assert_eq!(cdf.invert(0.999), 2);
//! cdf.set_offset(1.0);                  // weights 2, 4, 1.5
//! assert_eq!(cdf.total(), 7.5);
//! assert_eq!(cdf.weight(1), 4.0);
//! ```

use crate::real::Real;
use alloc::vec::Vec;

/// Append-only prefix sums with a uniform additive offset per element.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Cdf {
    prefix: Vec<Real>,
    offset: Real,
    // Σ u_i², so that the effective sample size needs no pass over the weights.
    sum_sq: Real,
    // Every BLOCK-th prefix sum: a small index that stays in cache, so a search
    // over millions of particles misses the cache a few times instead of ~log n.
    #[cfg_attr(feature = "serde", serde(skip))]
    top: Vec<Real>,
}

const BLOCK: usize = 64;

impl Cdf {
    /// An empty CDF with offset 0.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty CDF with room for `n` weights.
    pub fn with_capacity(n: usize) -> Self {
        Cdf {
            prefix: Vec::with_capacity(n),
            offset: 0.0,
            sum_sq: 0.0,
            top: Vec::with_capacity(n / BLOCK),
        }
    }

    /// Room for `m` more weights, or an error and no change.
    pub(crate) fn try_reserve(&mut self, m: usize) -> crate::Result<()> {
        crate::error::reserve(&mut self.prefix, m, "CDF")?;
        crate::error::reserve(&mut self.top, m / BLOCK + 1, "CDF")
    }

    /// Number of weights.
    pub fn len(&self) -> usize {
        self.prefix.len()
    }

    /// Whether there are no weights.
    pub fn is_empty(&self) -> bool {
        self.prefix.is_empty()
    }

    /// Removes every weight, keeping the allocation.
    pub fn clear(&mut self) {
        self.prefix.clear();
        self.top.clear();
        self.sum_sq = 0.0;
    }

    /// Algorithm 1, line 12: appends `u` (its weight is `u + offset`).
    #[inline]
    pub fn push(&mut self, u: Real) {
        let last = self.prefix.last().copied().unwrap_or(0.0);
        self.prefix.push(last + u);
        self.sum_sq += u * u;
        if self.prefix.len() % BLOCK == 0 {
            self.top.push(last + u);
        }
    }

    /// The uniform offset c added to every stored value.
    pub fn offset(&self) -> Real {
        self.offset
    }

    /// Sets the offset c: every weight becomes `u_i + c`, in O(1).
    pub fn set_offset(&mut self, c: Real) {
        self.offset = c;
    }

    /// H(k) = P_k + k·c for k in 0..=len (H(0) = 0).
    #[inline]
    pub fn cumulative(&self, k: usize) -> Real {
        if k == 0 {
            0.0
        } else {
            self.prefix[k - 1] + k as Real * self.offset
        }
    }

    /// H(n), the normaliser Σ w_j of line 11.
    #[inline]
    pub fn total(&self) -> Real {
        self.cumulative(self.len())
    }

    /// The weight of element `i` (0-based), `H(i+1) − H(i)`.
    pub fn weight(&self, i: usize) -> Real {
        self.cumulative(i + 1) - self.cumulative(i)
    }

    /// The raw prefix sums P_k (without the offset).
    pub fn prefix_sums(&self) -> &[Real] {
        &self.prefix
    }

    /// Algorithm 1, lines 14–17: the 0-based index of `min{i : H(i) ≥ z·H(n)}`
    /// for `z` in [0, 1), by binary search. Requires a non-empty CDF.
    #[inline]
    pub fn invert(&self, z: Real) -> usize {
        let target = z * self.total();
        let c = self.offset;
        // H(k) for the block boundaries k = (j+1)·BLOCK, then inside the block.
        let j = lower_bound(&self.top, target, c, BLOCK);
        let start = j * BLOCK;
        let end = (start + BLOCK).min(self.len());
        let i = start + lower_bound(&self.prefix[start..end], target - start as Real * c, c, 1);
        // Rounding can put target above H(n); the last particle is then the answer.
        i.min(self.len().saturating_sub(1))
    }

    /// Replaces the contents by the given stored values (used by rebuilds and resampling).
    pub fn rebuild<I: IntoIterator<Item = Real>>(&mut self, values: I) {
        self.clear();
        for u in values {
            self.push(u);
        }
    }

    /// The length and Σu² now, to [`Cdf::rollback`] tentative pushes.
    pub(crate) fn mark(&self) -> (usize, Real) {
        (self.len(), self.sum_sq)
    }

    /// Undoes the pushes since `mark` exactly.
    pub(crate) fn rollback(&mut self, mark: (usize, Real)) {
        self.prefix.truncate(mark.0);
        self.top.truncate(mark.0 / BLOCK);
        self.sum_sq = mark.1;
    }

    /// Rebuilds the block index from the prefix sums (after decoding).
    #[cfg(any(test, feature = "serde"))]
    pub(crate) fn reindex(&mut self) {
        self.top = self
            .prefix
            .iter()
            .skip(BLOCK - 1)
            .step_by(BLOCK)
            .copied()
            .collect();
    }

    /// Effective sample size `(Σw)² / Σw²` of the weights `w_i = u_i + c`, in [1, n].
    pub fn ess(&self) -> Real {
        let n = self.len() as Real;
        if self.is_empty() {
            return 0.0;
        }
        let (c, sum_u) = (self.offset, self.prefix[self.len() - 1]);
        let sq = self.sum_sq + 2.0 * c * sum_u + n * c * c;
        let ess = self.total() * self.total() / sq;
        // Cancellation in sq can only push the estimate out of its exact range.
        if ess.is_finite() {
            ess.clamp(1.0, n)
        } else {
            n
        }
    }
}

/// The first j with `p[j] + (j+1)·step·c ≥ target`: a lower bound on an
/// increasing sequence (the weights are > 0), by binary search.
#[inline]
fn lower_bound(p: &[Real], target: Real, c: Real, step: usize) -> usize {
    if c == 0.0 {
        return p.partition_point(|&x| x < target);
    }
    let (mut lo, mut hi) = (0, p.len());
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if p[mid] + ((mid + 1) * step) as Real * c < target {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    lo
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(w: &[Real], z: Real) -> usize {
        let total: Real = w.iter().sum();
        let mut h = 0.0;
        for (i, &x) in w.iter().enumerate() {
            h += x;
            if h >= z * total {
                return i;
            }
        }
        w.len() - 1
    }

    #[test]
    fn invert_matches_linear_scan() {
        let w = [0.5, 2.0, 0.25, 1.0, 3.0];
        let mut cdf = Cdf::new();
        w.iter().for_each(|&x| cdf.push(x));
        for k in 0..1000 {
            let z = k as Real / 1000.0;
            assert_eq!(cdf.invert(z), naive(&w, z), "z = {z}");
        }
    }

    #[test]
    fn block_index_agrees_with_linear_scan_across_blocks() {
        let w: alloc::vec::Vec<Real> = (0..1000).map(|i| 0.5 + ((i * 37) % 11) as Real).collect();
        let mut cdf = Cdf::new();
        w.iter().for_each(|&x| cdf.push(x - 0.25));
        cdf.set_offset(0.25);
        for k in 0..5000 {
            let z = k as Real / 5000.0;
            assert_eq!(cdf.invert(z), naive(&w, z), "z = {z}");
        }
        let mark = cdf.mark();
        cdf.push(1.0);
        cdf.rollback(mark);
        let mut fresh = cdf.clone();
        fresh.reindex();
        assert_eq!(fresh, cdf);
    }

    #[test]
    fn offset_is_a_uniform_shift() {
        let mut cdf = Cdf::new();
        for u in [-1.0, 0.0, 2.0] {
            cdf.push(u);
        }
        cdf.set_offset(1.5);
        let w = [0.5, 1.5, 3.5];
        for (i, &x) in w.iter().enumerate() {
            assert!((cdf.weight(i) - x).abs() < 1e-12);
        }
        for k in 0..100 {
            let z = k as Real / 100.0;
            assert_eq!(cdf.invert(z), naive(&w, z));
        }
    }

    #[test]
    fn single_element_and_rebuild() {
        let mut cdf = Cdf::new();
        cdf.push(7.0);
        assert_eq!(cdf.invert(0.0), 0);
        assert_eq!(cdf.invert(0.999_999), 0);
        cdf.rebuild([1.0, 1.0]);
        assert_eq!(cdf.len(), 2);
        assert_eq!(cdf.total(), 2.0);
        assert_eq!(cdf.ess(), 2.0);
    }

    #[test]
    fn ess_with_offset() {
        let mut cdf = Cdf::new();
        for u in [-1.0, 0.0, 2.0] {
            cdf.push(u);
        }
        cdf.set_offset(1.5);
        let w = [0.5 as Real, 1.5, 3.5];
        let s: Real = w.iter().sum();
        let sq: Real = w.iter().map(|x| x * x).sum();
        assert!((cdf.ess() - s * s / sq).abs() < 1e-12);
    }
}
