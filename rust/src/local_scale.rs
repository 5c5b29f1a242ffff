//! A local noise scale: every particle carries its own step size.
//!
//! The paper's noise ε_n = ε0·λ^(n−L−1) shrinks on one global clock, so a
//! mode found late is barely refined and a mode refined early keeps a noise
//! too small to leave it. With [`NoiseScale::Local`] the exploitation noise of
//! a child of particle k is ε_n·s_k, where s_k is particle k's own scale, and
//! every told child updates its parent's scale by the 1/5th success rule
//! (Rechenberg 1973) in the multiplicative form of Kern et al. (2004) and
//! Auger (2009) for the (1+1)-ES:
//!
//! - the child is at least as good as its parent (a success; a tie counts,
//!   so that on a plateau the steps grow until they leave it): s_k ← s_k·e^(1/3);
//! - otherwise: s_k ← s_k·e^(−1/12);
//!
//! so the scale is stationary at a success rate of 1/5. The child starts
//! from its parent's updated scale; exploration (uniform) particles start at
//! s = 1. A child that improves on its parent replaces it, as the offspring of
//! a (1+1)-ES does: an exploiting ask that picks a particle through the CDF
//! perturbs the tip of its lineage (the chain of improving children), and a
//! quarter of the failing children defer to their parent likewise. The
//! particle filter still decides where effort goes; the lineages make each
//! mode's effort refine its best point instead of scattering over its cloud. Each particle is thus the parent of a (1+1)-ES whose lineage
//! carries its step size, as in the self-organising state-space model
//! (Kitagawa 1998), where a particle filter carries its own noise parameters
//! in the state. Each mode's lineages shrink their steps as they close in on
//! its peak, whatever the global clock, and the global search is untouched.
//! The scale stays within [[`MIN_SCALE`], [`MAX_SCALE`]].
//!
//! A child is matched to its parent through the θ it was asked with: every
//! exploiting ask records (a hash of θ, the parent); a tell with a θ that was
//! never asked, or asked too long ago (more than [`MAX_PENDING`] asks still
//! open), counts as an exploration particle. An ask that is never told (a
//! failed trial) holds its entry until [`MAX_PENDING`] newer asks push it
//! out; the newest and the oldest open ask are matched in O(1), so neither a
//! one-at-a-time loop nor a batch told in order pays for such entries.
//! Resampling renumbers the particles, so it forgets the open asks.
//!
//! # Example
//! ```
//! use rlpf::{Config, NoiseScale, Rlpf};
//! let cfg = Config::new(&[(-5.0, 5.0)])?.seed(2).noise_scale(NoiseScale::Local);
//! let mut opt = Rlpf::new(cfg)?;
//! let mut theta = [0.0];
//! for _ in 0..3000 {
//!     opt.ask_into(&mut theta)?;
//!     opt.tell(&theta, -(theta[0] - 1.0).powi(2))?;
//! }
//! // Far below the initial noise ε0 = 0.5: the reward is within 1e-6 of the peak.
//! let (theta, reward) = opt.best().unwrap();
//! assert!((theta[0] - 1.0).abs() < 1e-3 && reward > -1e-6);
//! # Ok::<(), rlpf::Error>(())
//! ```

use crate::real::Real;
use alloc::collections::VecDeque;
use alloc::vec::Vec;

/// Where exploitation takes its noise scale from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum NoiseScale {
    /// The paper's schedule only: ε_n = ε0·λ^(n−L−1), the same for every
    /// particle.
    Global,
    /// ε_n times the parent's own scale, adapted by the 1/5th success rule
    /// (the default).
    #[default]
    Local,
}

/// e^(1/3): the step-size factor after a success (Kern et al. 2004).
pub const SUCCESS_FACTOR: Real = 1.395_612_425_086_089_5;
/// e^(−1/12): the factor after a failure; 4 failures undo one success.
pub const FAILURE_FACTOR: Real = 0.920_044_414_629_323_2;
/// The smallest scale, relative to ε_n: far below any useful precision, but
/// it keeps the noise a normal float.
pub const MIN_SCALE: Real = 1e-12;
/// The largest scale: never more noise than the paper's ε_n.
pub const MAX_SCALE: Real = 1.0;
/// Open asks remembered for matching children to parents; older ones are
/// forgotten (their children count as exploration particles).
pub const MAX_PENDING: usize = 1 << 16;

const NO_CHILD: u32 = u32::MAX;

#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Pending {
    key: u64,
    parent: u64,
}

/// The scales of the particles and the open asks.
#[derive(Debug, Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct LocalScales {
    scales: Vec<Real>,
    // The best child that improved on each particle (u32::MAX: none yet).
    better: Vec<u32>,
    pending: VecDeque<Pending>,
    #[cfg_attr(feature = "serde", serde(skip))]
    spare: Vec<Real>,
}

// The spare buffer is scratch space, not state.
impl PartialEq for LocalScales {
    fn eq(&self, other: &Self) -> bool {
        self.scales == other.scales && self.better == other.better && self.pending == other.pending
    }
}

use crate::hash::theta_key as key;

impl LocalScales {
    /// The scale of particle `i`.
    #[inline]
    pub(crate) fn scale(&self, i: usize) -> Real {
        self.scales[i]
    }

    /// The scales, one per particle.
    pub(crate) fn scales(&self) -> &[Real] {
        &self.scales
    }

    /// Open asks.
    #[cfg(test)]
    pub(crate) fn pending(&self) -> usize {
        self.pending.len()
    }

    /// The tip of particle `k`'s lineage: following each particle to the best
    /// child that improved on it, as a (1+1)-ES replaces its parent by a
    /// better offspring. Paths are compressed, so this is amortised O(1).
    pub(crate) fn tip(&mut self, k: usize) -> usize {
        let mut t = k;
        while self.better[t] != NO_CHILD {
            t = self.better[t] as usize;
        }
        let mut i = k;
        while self.better[i] != NO_CHILD && self.better[i] as usize != t {
            let next = self.better[i] as usize;
            self.better[i] = t as u32;
            i = next;
        }
        t
    }

    /// Room for `m` more particles, or an error and no change.
    pub(crate) fn try_reserve(&mut self, m: usize) -> crate::Result<()> {
        crate::error::reserve(&mut self.scales, m, "local scales")?;
        crate::error::reserve(&mut self.better, m, "local scales")
    }

    /// Records that `theta` was asked as a child of `parent`.
    pub(crate) fn asked(&mut self, theta: &[Real], parent: usize) {
        if self.pending.len() == MAX_PENDING {
            self.pending.pop_front();
        }
        self.pending.push_back(Pending {
            key: key(theta),
            parent: parent as u64,
        });
    }

    /// A told particle: updates its parent's scale by the success rule and
    /// appends the child's. `rewards` are the particles' rewards (maximised).
    pub(crate) fn told(&mut self, theta: &[Real], reward: Real, rewards: &[Real]) {
        let k = key(theta);
        let found = crate::hash::find_open(&self.pending, |p| p.key == k);
        // A quarter of the failing children defer to their parent: picking one
        // continues the parent's lineage, which concentrates effort on refining
        // it. The coin is the top two bits of θ's hash, so a tell draws no
        // random number. Deferring every failure refines fastest but collapses
        // the cloud (on the paper's 2D task, 870 instead of about 1060
        // above-threshold alternatives); a quarter keeps the alternatives.
        let mut defer = NO_CHILD;
        let child = match found.and_then(|i| self.pending.remove(i)) {
            Some(Pending { parent, .. }) => {
                let parent = parent as usize;
                // A tie counts as a success: on a plateau the steps grow until
                // they leave it, instead of freezing where rewards are equal.
                let success = reward >= rewards[parent];
                let b = self.better[parent];
                if success && (b == NO_CHILD || reward >= rewards[b as usize]) {
                    self.better[parent] = self.scales.len() as u32;
                }
                let factor = if success {
                    SUCCESS_FACTOR
                } else {
                    if k >> 62 == 0 {
                        defer = parent as u32;
                    }
                    FAILURE_FACTOR
                };
                let s = (self.scales[parent] * factor).clamp(MIN_SCALE, MAX_SCALE);
                self.scales[parent] = s;
                s
            }
            None => MAX_SCALE,
        };
        self.scales.push(child);
        self.better.push(defer);
    }

    /// Resampling: the copies keep the scales of their originals.
    pub(crate) fn gather(&mut self, indices: &[usize]) {
        self.spare.clear();
        self.spare.extend(indices.iter().map(|&i| self.scales[i]));
        core::mem::swap(&mut self.scales, &mut self.spare);
        self.better.clear();
        self.better.resize(indices.len(), NO_CHILD);
        self.pending.clear();
    }

    /// Whether the state fits particles with these `rewards`; used after
    /// decoding. Every lineage link goes up in (reward, index) order, as the
    /// links are only ever made (a child at least as good, later; a parent
    /// strictly better; a compressed path to a tip), so no chain can cycle
    /// and `tip` always ends.
    #[cfg(any(test, feature = "serde"))]
    pub(crate) fn is_consistent(&self, rewards: &[Real]) -> bool {
        let n = rewards.len();
        let expected = n;
        let up = |i: usize, b: usize| rewards[b] > rewards[i] || rewards[b] == rewards[i] && b > i;
        self.scales.len() == expected
            && self.better.len() == expected
            && self
                .better
                .iter()
                .enumerate()
                .all(|(i, &b)| b == NO_CHILD || (b as usize) < n && up(i, b as usize))
            && self
                .scales
                .iter()
                .all(|s| (MIN_SCALE..=MAX_SCALE).contains(s))
            && self.pending.len() <= MAX_PENDING
            && self.pending.iter().all(|p| p.parent < n as u64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::{self, tol};

    #[test]
    fn factors_are_the_one_fifth_rule() {
        assert!((SUCCESS_FACTOR - real::exp(1.0 / 3.0)).abs() < tol(1e-15));
        assert!((FAILURE_FACTOR - real::exp(-1.0 / 12.0)).abs() < tol(1e-15));
        // One success and four failures leave the scale where it was.
        assert!((SUCCESS_FACTOR * real::pow(FAILURE_FACTOR, 4.0) - 1.0).abs() < tol(1e-14));
    }

    #[test]
    fn a_child_updates_its_parent_and_inherits_the_scale() {
        let mut ls = LocalScales::default();
        ls.told(&[0.0], 1.0, &[]); // never asked: an exploration particle
        assert_eq!(ls.scales(), &[1.0]);
        ls.asked(&[0.5], 0);
        ls.told(&[0.5], 0.5, &[1.0]); // worse than its parent
        assert_eq!(ls.scales(), &[FAILURE_FACTOR, FAILURE_FACTOR]);
        ls.asked(&[0.25], 1);
        ls.told(&[0.25], 2.0, &[1.0, 0.5]); // better: grows, capped at 1
        assert_eq!(ls.scales()[1], 1.0);
        assert_eq!(ls.scales()[2], 1.0);
        assert_eq!(ls.pending(), 0);
    }

    #[test]
    fn a_cycle_of_lineage_links_is_refused() {
        let mut ls = LocalScales::default();
        ls.told(&[0.0], 1.0, &[]);
        ls.told(&[1.0], 1.0, &[1.0]);
        assert!(ls.is_consistent(&[1.0, 1.0]));
        ls.better = alloc::vec![1, 0]; // a damaged checkpoint
        assert!(!ls.is_consistent(&[1.0, 1.0]));
        ls.better = alloc::vec![1, NO_CHILD];
        assert!(ls.is_consistent(&[1.0, 1.0]));
    }

    #[test]
    fn on_a_plateau_the_scale_grows() {
        let mut ls = LocalScales::default();
        ls.told(&[0.0], 1.0, &[]);
        ls.asked(&[0.5], 0);
        ls.scales[0] = 0.5;
        ls.told(&[0.5], 1.0, &[1.0]); // a tie: a success
        assert_eq!(ls.scales()[0], 0.5 * SUCCESS_FACTOR);
        assert_eq!(ls.tip(0), 1, "the tying child continues the lineage");
    }

    #[test]
    fn out_of_order_tells_find_their_parents() {
        let mut ls = LocalScales::default();
        ls.told(&[0.0], 1.0, &[]);
        ls.told(&[1.0], 1.0, &[1.0]);
        ls.asked(&[0.1], 0);
        ls.asked(&[0.9], 1);
        ls.told(&[0.9], 0.0, &[1.0, 1.0]);
        assert_eq!(ls.scales(), &[1.0, FAILURE_FACTOR, FAILURE_FACTOR]);
        ls.told(&[0.1], 0.0, &[1.0, 1.0, 0.0]);
        assert_eq!(ls.scales()[0], FAILURE_FACTOR);
        assert!(ls.is_consistent(&[1.0, 1.0, 0.0, 0.0]));
    }

    #[test]
    fn asks_never_told_do_not_hide_later_children() {
        let mut ls = LocalScales::default();
        ls.told(&[0.0], 1.0, &[]);
        for i in 0..100 {
            ls.asked(&[i as Real + 0.5], 0); // failed trials: never told
        }
        ls.asked(&[7.0], 0);
        ls.told(&[7.0], 0.0, &[1.0]);
        assert_eq!(ls.scales(), &[FAILURE_FACTOR, FAILURE_FACTOR]);
        assert_eq!(ls.pending(), 100);
    }

    #[test]
    fn the_scale_never_leaves_its_range() {
        let mut ls = LocalScales::default();
        ls.told(&[0.0], 1.0, &[]);
        let mut rewards = alloc::vec![1.0];
        for i in 0..2000 {
            let theta = [i as Real + 1.0];
            ls.asked(&theta, 0);
            ls.told(&theta, 0.0, &rewards);
            rewards.push(0.0);
        }
        assert_eq!(ls.scale(0), MIN_SCALE);
        assert!(ls.is_consistent(&rewards));
    }
}
