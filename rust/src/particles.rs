//! The set S of policy particles `p_i = ⟨θ_i, R_i⟩` (Algorithm 1, lines 2, 24–25).
//!
//! Flat, contiguous storage: θ of particle i is `thetas[i·d .. (i+1)·d]`.
//! With the CDF entry of each particle, that is (d + 2)·8 bytes a particle.
//! The trial record τ_i of the paper stays with the caller: only R_i is needed.
//!
//! # Example
//! ```
//! let mut s = rlpf::ParticleSet::new(2);
//! s.push(&[0.5, 1.5], 3.0);
//! assert_eq!(s.len(), 1);
//! assert_eq!(s.get(0).theta, &[0.5, 1.5]);
//! assert_eq!(s.get(0).reward, 3.0);
//! ```

use crate::real::Real;
use alloc::vec::Vec;

/// A view of one particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Particle<'a> {
    /// The policy parameters θ_i.
    pub theta: &'a [Real],
    /// The reward R_i of its trial (internally always maximised).
    pub reward: Real,
}

/// The particle set, in tell order (or resampling order after a resampling).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParticleSet {
    dim: usize,
    thetas: Vec<Real>,
    rewards: Vec<Real>,
}

impl ParticleSet {
    /// An empty set of d-dimensional particles.
    pub fn new(dim: usize) -> Self {
        ParticleSet {
            dim,
            thetas: Vec::new(),
            rewards: Vec::new(),
        }
    }

    /// An empty set with room for `n` particles.
    pub fn with_capacity(dim: usize, n: usize) -> Self {
        ParticleSet {
            dim,
            thetas: Vec::with_capacity(n * dim),
            rewards: Vec::with_capacity(n),
        }
    }

    /// The dimension d.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// Room for `m` more particles, or an error and no change.
    pub(crate) fn try_reserve(&mut self, m: usize) -> crate::Result<()> {
        let values = m.checked_mul(self.dim).ok_or(crate::Error::Memory {
            what: "particles",
            elements: usize::MAX,
        })?;
        crate::error::reserve(&mut self.thetas, values, "particles")?;
        crate::error::reserve(&mut self.rewards, m, "particles")
    }

    /// Line 25: S = S ∪ {p_n}. `theta` must have length d.
    #[inline]
    pub fn push(&mut self, theta: &[Real], reward: Real) {
        debug_assert_eq!(theta.len(), self.dim);
        self.thetas.extend_from_slice(theta);
        self.rewards.push(reward);
    }

    /// Particle i.
    pub fn get(&self, i: usize) -> Particle<'_> {
        Particle {
            theta: self.theta(i),
            reward: self.rewards[i],
        }
    }

    /// θ_i.
    #[inline]
    pub fn theta(&self, i: usize) -> &[Real] {
        &self.thetas[i * self.dim..(i + 1) * self.dim]
    }

    /// All θ, flat (n·d).
    pub fn thetas(&self) -> &[Real] {
        &self.thetas
    }

    /// All R, in order.
    pub fn rewards(&self) -> &[Real] {
        &self.rewards
    }

    /// The rewards, to forge a state in tests.
    #[cfg(test)]
    pub(crate) fn rewards_mut(&mut self) -> &mut [Real] {
        &mut self.rewards
    }

    /// Replaces the set by the particles at `indices` (repeats allowed),
    /// using `spare` as the new storage so that no allocation is needed once
    /// it has grown; `spare` receives the old storage.
    pub(crate) fn gather(&mut self, indices: &[usize], spare: &mut ParticleSet) {
        spare.thetas.clear();
        spare.rewards.clear();
        // Match the current storage's room exactly, so that after the first
        // resampling neither buffer ever grows again under a fixed capacity
        // (`reserve` may round up, and the two buffers would then outgrow
        // each other by turns).
        spare.thetas.reserve_exact(self.thetas.capacity());
        spare.rewards.reserve_exact(self.rewards.capacity());
        spare.dim = self.dim;
        for &i in indices {
            spare.thetas.extend_from_slice(self.theta(i));
            spare.rewards.push(self.rewards[i]);
        }
        core::mem::swap(self, spare);
    }

    /// Whether the storage is consistent (used after decoding a checkpoint).
    #[cfg(feature = "serde")]
    pub(crate) fn is_consistent(&self) -> bool {
        self.dim > 0 && self.thetas.len() == self.rewards.len().saturating_mul(self.dim)
    }
}
