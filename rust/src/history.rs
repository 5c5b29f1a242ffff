//! What the asks did, over the trials, in a bounded record: how many
//! explored (Algorithm 1, lines 4–7) and, under [`Search::Lineages`], the
//! step size σ of the lineage that drew the others.
//!
//! The particle set cannot say how the search spent its trials: under SIR
//! it holds what resampling kept, and a particle does not remember whether
//! its θ was drawn uniformly or from a parent. So every ask is recorded in
//! at most [`BINS`] bins of equal width that cover trials 1 to n: while
//! n ≤ [`BINS`] a bin is one trial, and when the trials outgrow the bins,
//! neighbouring bins merge pairwise and the width doubles. The width is
//! thus a function of n alone (the smallest power of two w with
//! ⌈n / w⌉ ≤ [`BINS`]), the record costs O(1) amortised per ask and a fixed
//! [`BINS`]·(8 + size of [`Real`]) bytes whatever the run's length, and any
//! run shows what its asks did at a resolution of 1/[`BINS`] of its trials.
//!
//! Per bin it keeps the explorations counted and the σ (a fraction of the
//! box's width, as [`Rlpf::lineages`](crate::Rlpf::lineages) reports it) of
//! the bin's last draw from a lineage, 0 if none; a merged bin keeps the
//! later σ. A bin thus shows the σ in use at its end, as a plot of a
//! CMA-ES's σ per iteration does.
//!
//! # Example
//! ```
//! use rlpf::{Config, Rlpf};
//! let mut opt = Rlpf::new(Config::new(&[(0.0, 1.0)])?.seed(3).n_explore(10))?;
//! let mut theta = [0.0];
//! for _ in 0..200 {
//!     opt.ask_into(&mut theta)?;
//!     opt.tell(&theta, -theta[0])?;
//! }
//! let h = opt.history();
//! assert_eq!((h.width, h.explored.len()), (4, 50)); // 200 trials in bins of 4
//! assert_eq!(h.explored[..3], [4, 4, 2]); // the first 10 trials explore
//! assert_eq!(h.asked(2), 4);
//! assert!(h.sigma[40..].iter().any(|&s| s > 0.0 && s < h.sigma[3])); // the lineage closed in
//! # Ok::<(), rlpf::Error>(())
//! ```
//!
//! [`Search::Lineages`]: crate::Search::Lineages

use crate::real::Real;
use alloc::vec::Vec;

/// The most bins of the record (a power of two: bins merge in pairs, and
/// the bin width is found by shifting by its logarithm).
pub const BINS: usize = 64;

/// The record of the asks so far, per bin of trials.
#[derive(Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct History {
    explored: Vec<u64>,
    sigma: Vec<Real>,
}

/// The record of a run, as [`Rlpf::history`](crate::Rlpf::history) shows it:
/// bin i covers trials i·`width` + 1 to min((i + 1)·`width`, `trials`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HistoryView<'a> {
    /// Trials per bin, a power of two.
    pub width: u64,
    /// The trials (asks) covered: every ask so far.
    pub trials: u64,
    /// Asks that explored, per bin.
    pub explored: &'a [u64],
    /// σ of the last draw from a lineage in each bin, 0 if none.
    pub sigma: &'a [Real],
}

impl HistoryView<'_> {
    /// The asks in bin `i`: `width`, but for a last bin not yet full.
    pub fn asked(&self, i: usize) -> u64 {
        let first = (i as u64).saturating_mul(self.width);
        self.width.min(self.trials.saturating_sub(first))
    }
}

impl Default for History {
    fn default() -> Self {
        // Allocated once, so that no ask allocates.
        History {
            explored: Vec::with_capacity(BINS),
            sigma: Vec::with_capacity(BINS),
        }
    }
}

impl Clone for History {
    // With room for every bin, as the original has: a copy's asks allocate
    // nothing either.
    fn clone(&self) -> Self {
        let mut copy = History::default();
        copy.explored.extend_from_slice(&self.explored);
        copy.sigma.extend_from_slice(&self.sigma);
        copy
    }
}

/// The width of a bin after `trials` asks: the smallest power of two w with
/// ⌈trials / w⌉ ≤ [`BINS`].
pub(crate) fn width(trials: u64) -> u64 {
    // ⌈n / w⌉ ≤ BINS ⟺ w ≥ ⌈n / BINS⌉; shifts, as a 32-bit target divides
    // 64-bit integers in software (n ≤ 2⁶², so n + BINS − 1 cannot overflow).
    const SHIFT: u32 = BINS.trailing_zeros();
    ((trials + BINS as u64 - 1) >> SHIFT)
        .max(1)
        .next_power_of_two()
}

impl History {
    /// Records ask number `n` (1-based; the asks before it are recorded):
    /// whether it explored, and the σ of the lineage it was drawn from.
    pub(crate) fn record(&mut self, n: u64, explored: bool, sigma: Option<Real>) {
        let w = width(n);
        let bin = ((n - 1) >> w.trailing_zeros()) as usize;
        if bin + 1 < self.explored.len() {
            // The width doubled at this ask (the bins were full): merge them pairwise.
            for i in 0..BINS / 2 {
                self.explored[i] = self.explored[2 * i] + self.explored[2 * i + 1];
                let later = self.sigma[2 * i + 1];
                self.sigma[i] = if later > 0.0 {
                    later
                } else {
                    self.sigma[2 * i]
                };
            }
            self.explored.truncate(BINS / 2);
            self.sigma.truncate(BINS / 2);
        }
        if bin == self.explored.len() {
            self.explored.push(0);
            self.sigma.push(0.0);
        }
        self.explored[bin] += u64::from(explored);
        if let Some(s) = sigma {
            self.sigma[bin] = s;
        }
    }

    /// The record after `trials` asks.
    pub(crate) fn view(&self, trials: u64) -> HistoryView<'_> {
        HistoryView {
            width: width(trials),
            trials,
            explored: &self.explored,
            sigma: &self.sigma,
        }
    }

    /// Whether some sequence of `trials` asks records this: one bin per
    /// [`width`] trials begun, none counting more explorations than asks,
    /// every σ 0 or one a lineage can have (in (0, `max_sigma`]), and none
    /// but 0 without lineages.
    #[cfg(feature = "serde")]
    pub(crate) fn is_reachable(&self, trials: u64, max_sigma: Option<Real>) -> bool {
        let view = self.view(trials);
        let bins = trials.div_ceil(view.width);
        let sigma_ok = |s: Real| {
            s == 0.0 && s.is_sign_positive() || max_sigma.is_some_and(|m| s > 0.0 && s <= m)
        };
        self.explored.len() as u64 == bins
            && self.sigma.len() == self.explored.len()
            && self
                .explored
                .iter()
                .enumerate()
                .all(|(i, &c)| c <= view.asked(i))
            && self.sigma.iter().all(|&s| sigma_ok(s))
    }

    /// Room for every bin, so that no ask allocates after a restore.
    #[cfg(feature = "serde")]
    pub(crate) fn try_reserve(&mut self) -> crate::Result<()> {
        let more = BINS.saturating_sub(self.explored.len());
        let memory = |_| crate::Error::Memory {
            what: "the history of the asks",
            elements: more,
        };
        self.explored.try_reserve_exact(more).map_err(memory)?;
        self.sigma.try_reserve_exact(more).map_err(memory)
    }
}

#[cfg(test)]
impl History {
    /// The record of `trials` asks none of which explored or drew from a lineage.
    pub(crate) fn none_in(trials: u64) -> Self {
        let mut h = History::default();
        let bins = trials.div_ceil(width(trials)) as usize;
        h.explored.resize(bins, 0);
        h.sigma.resize(bins, 0.0);
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_width_is_the_smallest_power_of_two_that_fits() {
        assert_eq!(width(0), 1);
        assert_eq!(width(64), 1);
        assert_eq!(width(65), 2);
        assert_eq!(width(128), 2);
        assert_eq!(width(129), 4);
        assert_eq!(width(1 << 62), 1 << 56);
        // Against the definition, by search.
        let by_search = |n: u64| {
            (0..)
                .map(|k| 1u64 << k)
                .find(|w| n.div_ceil(*w) <= 64)
                .unwrap()
        };
        let near_powers = (6..62).flat_map(|k| [(1u64 << k) - 1, 1 << k, (1 << k) + 1]);
        for n in (0..5000).chain(near_powers) {
            assert_eq!(width(n), by_search(n), "n = {n}");
        }
    }

    #[test]
    fn merged_bins_count_what_single_bins_would() {
        // Explore on every third ask, draw from a lineage of σ = 1/n on every
        // fifth; compare with a direct count per bin.
        let mut h = History::default();
        for n in 1..=10_000u64 {
            let sigma = (n % 5 == 0).then(|| 1.0 / n as Real);
            h.record(n, n % 3 == 0, sigma);
            let view = h.view(n);
            let w = view.width;
            let trials = |b: u64| b * w + 1..=((b + 1) * w).min(n);
            let explored: Vec<u64> = (0..n.div_ceil(w))
                .map(|b| trials(b).filter(|t| t % 3 == 0).count() as u64)
                .collect();
            let sigmas: Vec<Real> = (0..n.div_ceil(w))
                .map(|b| {
                    trials(b)
                        .rev()
                        .find(|t| t % 5 == 0)
                        .map_or(0.0, |t| 1.0 / t as Real)
                })
                .collect();
            assert_eq!(view.explored, explored.as_slice(), "after {n} asks");
            assert_eq!(view.sigma, sigmas.as_slice(), "after {n} asks");
            assert!(h.explored.len() <= BINS);
            #[cfg(feature = "serde")]
            assert!(h.is_reachable(n, Some(1.0)));
            assert_eq!((0..h.explored.len()).map(|i| view.asked(i)).sum::<u64>(), n);
        }
        assert_eq!((h.explored.capacity(), h.sigma.capacity()), (BINS, BINS));
        let copy = h.clone();
        assert_eq!(copy, h);
        assert_eq!(
            (copy.explored.capacity(), copy.sigma.capacity()),
            (BINS, BINS)
        );
        // Bins past the last are empty, however far.
        let view = h.view(10_000);
        assert_eq!((view.asked(64), view.asked(usize::MAX)), (0, 0));
    }

    #[test]
    #[cfg(feature = "serde")]
    fn unreachable_records_are_told_apart() {
        let mut h = History::default();
        for n in 1..=100u64 {
            h.record(n, true, Some(0.5));
        }
        let ok = |h: &History, n| h.is_reachable(n, Some(1.0));
        assert!(ok(&h, 100) && !ok(&h, 99) && !ok(&h, 129));
        assert!(!h.is_reachable(100, None), "σ without lineages");
        // Bins of width 2; the last covers trials 99 and 100.
        h.explored[0] = 3;
        assert!(!ok(&h, 100));
        h.explored[0] = 2;
        assert!(ok(&h, 100) && !ok(&h, 101));
        let mut odd = h.clone();
        odd.record(101, true, None);
        assert!(ok(&odd, 101));
        odd.explored[50] = 2; // bin 50 covers trial 101 alone
        assert!(!ok(&odd, 101));
        for bad in [-0.0, -1.0, 1.5, Real::NAN, Real::INFINITY] {
            let mut s = h.clone();
            s.sigma[3] = bad;
            assert!(!ok(&s, 100), "σ = {bad}");
        }
        let mut short = h.clone();
        short.sigma.pop();
        assert!(!ok(&short, 100));
    }
}
