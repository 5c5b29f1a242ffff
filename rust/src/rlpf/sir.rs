//! The SIR variant's resampling step (section 5): after a tell, when the
//! set has reached its capacity or its effective sample size has fallen
//! below the threshold, the particles are redrawn in proportion to their
//! weights and the copies weigh the same.

use crate::real::Real;
use alloc::vec::Vec;

use super::Rlpf;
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
    pub(crate) effective: Vec<Real>,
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
                && self.cdf.ess() < ess_threshold * n as Real =>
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
        let mut mean = self.cdf.total() / m as Real;
        // Summed m times, as the rebuilt CDF sums it, the mean can round past
        // the largest float when the total is within a few ulps of it: take
        // the largest mean whose m copies sum finitely.
        // (Only a total above half the largest float can get there, so the
        // check costs no O(m) sum otherwise.)
        while mean > 0.0
            && self.cdf.total() > Real::MAX / 2.0
            && !core::iter::repeat_n(mean, m).sum::<Real>().is_finite()
        {
            mean = mean.next_down();
        }
        let mut spare = self
            .scratch
            .particles
            .take()
            .unwrap_or_else(|| ParticleSet::new(self.dim()));
        self.particles.gather(&indices, &mut spare);
        self.scratch.particles = Some(spare);
        if let Some(local) = &mut self.local {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::tol;

    /// A long SIR run under a capacity: after every resampling and append the
    /// prefix sums are those of the weights g(R_i), rebuilt fresh or summed
    /// exactly (compensated), to a few ulps of the total.
    #[test]
    fn long_sir_run_keeps_the_prefix_sums_exact() {
        use crate::{Cdf, Config, Resampling, Transform};
        for transform in [Transform::default(), Transform::Shift] {
            let cfg = Config::new(&[(-50.0, 50.0), (-50.0, 50.0)])
                .unwrap()
                .seed(4)
                .transform(transform)
                .variant(Variant::Sir {
                    resampling: Resampling::Systematic,
                    ess_threshold: 0.5,
                })
                .capacity(256);
            let mut opt = Rlpf::new(cfg).unwrap();
            let mut theta = [0.0; 2];
            for trial in 1..=100_000 {
                opt.ask_into(&mut theta).unwrap();
                let r = 1000.0 - (theta[0].abs() - 25.0).powi(2) - theta[1] * theta[1];
                opt.tell(&theta, r).unwrap();
                if trial % 10_000 != 0 {
                    continue;
                }
                let mut fresh = Cdf::new();
                let (mut sum, mut comp) = (0.0 as Real, 0.0 as Real);
                let total = opt.cdf().total();
                for i in 0..opt.len() {
                    let w = opt.weight(i);
                    assert!(w.is_finite() && w > 0.0);
                    fresh.push(w);
                    let t = sum + w;
                    comp += if sum.abs() >= w.abs() {
                        (sum - t) + w
                    } else {
                        (w - t) + sum
                    };
                    sum = t;
                    let h = opt.cdf().cumulative(i + 1);
                    assert!((h - fresh.cumulative(i + 1)).abs() <= tol(1e-12) * total);
                    assert!(
                        (h - (sum + comp)).abs() <= tol(1e-12) * total,
                        "{transform:?} {trial}"
                    );
                }
            }
            assert!(opt.resamplings() > 300);
        }
    }

    #[test]
    fn a_capacity_bounds_the_set_and_resampled_copies_weigh_the_same() {
        let cfg = crate::Config::new(&[(0.0, 1.0)])
            .unwrap()
            .seed(1)
            // ESS >= 1 > 0.01·n: only the capacity triggers a resampling.
            .variant(Variant::Sir {
                resampling: Resampling::Residual,
                ess_threshold: 0.01,
            })
            .capacity(8);
        let mut opt = Rlpf::new(cfg).unwrap();
        let mut theta = [0.0];
        for _ in 0..8 {
            opt.ask_into(&mut theta).unwrap();
            opt.tell(&theta, theta[0]).unwrap();
        }
        // At the capacity the set was resampled down to half of it.
        assert_eq!((opt.len(), opt.resamplings()), (4, 1));
        let w0 = opt.weight(0);
        assert!((0..4).all(|i| (opt.weight(i) - w0).abs() <= 1e-12 * w0));
        assert_eq!(opt.told(), 8);
    }
}
