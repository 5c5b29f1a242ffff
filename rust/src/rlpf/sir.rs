//! The SIR variant's resampling step (section 5): after a tell, when the
//! set has reached its capacity or its effective sample size has fallen
//! below the threshold, the particles are redrawn in proportion to their
//! weights and the copies weigh the same.

use alloc::vec::Vec;

use super::Rlpf;
use crate::local_scale::NoiseScale;
use crate::niche::Niches;
use crate::particles::ParticleSet;
use crate::resample::Resampling;
use crate::Variant;

/// What only the SIR variant keeps.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Sir {
    // The reward each particle is weighted by. Resampled copies carry the
    // mean weight (the equal weights of SIR), expressed as the reward whose
    // weight that is, so later particles weigh on the same scale.
    pub(crate) effective: Vec<f64>,
    // Tells since, and size after, the last resampling.
    pub(crate) since_resample: usize,
    pub(crate) resampled_len: usize,
    pub(crate) resamplings: u64,
}

impl Rlpf {
    /// Resamples when the set reaches the capacity, or when the effective
    /// sample size falls below the threshold (checked only after half as many
    /// tells as the last resampling kept, which keeps tell amortised O(1)).
    pub(super) fn maybe_resample(&mut self) {
        let (
            Variant::Sir {
                resampling,
                ess_threshold,
            },
            Some(sir),
        ) = (self.config.variant, &self.sir)
        else {
            return;
        };
        let n = self.len();
        let target = match self.config.capacity {
            Some(c) if n >= c => c.div_ceil(2),
            _ if sir.since_resample >= (sir.resampled_len / 2).max(1)
                && self.cdf.ess() < ess_threshold * n as f64 =>
            {
                n
            }
            _ => return,
        };
        self.resample(resampling, target);
    }

    fn resample(&mut self, scheme: Resampling, m: usize) {
        let mut indices = core::mem::take(&mut self.scratch.indices);
        indices.clear();
        scheme.draw(&self.cdf, m, &mut self.rng, &mut indices);
        let mean = self.cdf.total() / m as f64;
        let mut spare = self
            .scratch
            .particles
            .take()
            .unwrap_or_else(|| ParticleSet::new(self.dim()));
        self.particles.gather(&indices, &mut spare);
        self.scratch.particles = Some(spare);
        if let Some(local) = &mut self.local {
            debug_assert_eq!(self.config.noise_scale, NoiseScale::Local);
            local.gather(&indices);
        }
        if let Some(sharing) = &mut self.sharing {
            // The copies carry the mean weight, unshared; their cells stay crowded.
            sharing.niches.clear();
            for i in 0..m {
                let key = Niches::key(
                    self.particles.theta(i),
                    self.config.bounds.low(),
                    self.noise.eps0(),
                );
                sharing.niches.add(key);
            }
            sharing.crowding.clear();
            sharing.crowding.resize(m, 1);
        }
        let mut sir = self.sir.take().unwrap_or_default();
        sir.effective.clear();
        match self.weighting.inverse(mean) {
            Some(r) => {
                sir.effective.resize(m, r);
                self.weighting.reset(sir.effective.iter().copied());
                self.sir = Some(sir);
                self.rebuild_cdf();
            }
            None => {
                // External transform: the copies keep the mean weight itself.
                sir.effective.resize(m, 0.0);
                self.sir = Some(sir);
                self.cdf.rebuild(core::iter::repeat_n(mean, m));
            }
        }
        self.cdf.set_offset(self.weighting.offset());
        self.scratch.indices = indices;
        if let Some(sir) = &mut self.sir {
            sir.since_resample = 0;
            sir.resampled_len = m;
            sir.resamplings += 1;
        }
    }
}
