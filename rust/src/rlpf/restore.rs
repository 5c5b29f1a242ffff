//! The checks of a decoded state (feature `serde`): a restored optimiser is
//! accepted only if every invariant that valid calls keep holds, so that it
//! continues as the state it claims to be or is refused with
//! [`Error::Decode`] saying which invariant failed.

use super::{config::Variant, Rlpf};
use crate::bounds::Bounds;
use crate::error::{Error, Result};
use crate::lineage::Search;
use crate::noise::Noise;
use crate::transform::Transform;

impl Rlpf {
    /// A decoded state made ready for use: what a checkpoint does not store
    /// is rebuilt (the CDF's block index), then every invariant is checked.
    /// Options that do not validate are a damaged checkpoint, not a caller's
    /// mistake, and are reported as such.
    pub(crate) fn restored(mut self) -> Result<Self> {
        self.cdf.reindex();
        self.check_state().map_err(|e| match e {
            Error::Decode { .. } => e,
            _ => Error::Decode {
                reason: "the configuration in the checkpoint is invalid",
            },
        })?;
        Ok(self)
    }

    /// Whether the state is internally consistent.
    pub(crate) fn check_state(&self) -> Result<()> {
        let bad = |reason| Err(Error::Decode { reason });
        // The box first: every other check measures against it.
        let b = &self.config.bounds;
        if b.dim() == 0 || Bounds::from_vecs(b.low().to_vec(), b.high().to_vec()).is_err() {
            return bad("the bounds are not a valid box");
        }
        self.config.validate()?;
        let d = self.dim();
        let n = self.particles.len();
        if !self.particles.is_consistent() || self.particles.dim() != d {
            return bad("particle storage does not match the dimension");
        }
        if self.cdf.len() != n {
            return bad("CDF length does not match the particle count");
        }
        let sir = matches!(self.config.variant, Variant::Sir { .. });
        if self.sir.is_some() != sir || self.sir.as_ref().is_some_and(|s| s.effective.len() != n) {
            return bad("effective rewards do not match the particle count");
        }
        let local = self.config.has_local_scales();
        if self.local.is_some() != local
            || self
                .local
                .as_ref()
                .is_some_and(|l| !l.is_consistent(self.particles.rewards()))
        {
            return bad("local noise scales do not match the particle count");
        }
        let lineages = self.config.search_kind() == Search::Lineages;
        if self.lineages.is_some() != lineages
            || self
                .lineages
                .as_ref()
                .is_some_and(|l| !l.is_consistent(&self.config.bounds))
        {
            return bad("lineages do not match the search or the bounds");
        }
        if self.sharing.is_some() != self.config.shares()
            || self
                .sharing
                .as_ref()
                .is_some_and(|s| s.crowding.len() != n || !s.is_consistent())
        {
            return bad("sharing counts do not match the particle count");
        }
        if self.noise.eps0().len() != d
            || Noise::new(
                self.noise.kind(),
                self.noise.eps0().to_vec(),
                self.noise.decay(),
            )
            .is_err()
        {
            return bad("noise does not match the dimension");
        }
        if self.weighting.transform != self.config.transform || !self.weighting.is_consistent() {
            return bad(
                "transform does not match the configuration, or its references are not finite",
            );
        }
        if !self.noise.is_consistent() {
            return bad("the cached noise decay does not match λ");
        }
        if !self.weighted().iter().all(|r| r.is_finite()) {
            return bad("an effective reward is not finite");
        }
        // The shift's offset comes from the observed minimum: a minimum above
        // a weighted reward would make that weight negative after a tell.
        if self.config.transform != Transform::External
            && !self.weighted().iter().all(|&r| self.weighting.covers(r))
        {
            return bad("a reward lies outside the transform's observed range");
        }
        if self.best.is_some() != (self.told > 0) || self.told < n as u64 && !sir {
            return bad("best particle or counters are inconsistent");
        }
        // 2^62 trials would take millennia; more is corruption, and would
        // overflow on the next ask.
        if self.trials > 1 << 62 || self.told > 1 << 62 {
            return bad("counters are out of range");
        }
        if let Some(best) = &self.best {
            if best.theta.len() != d || !(b.contains(&best.theta) && best.reward.is_finite()) {
                return bad("the best particle lies outside the bounds or has a non-finite reward");
            }
        }
        if self.config.capacity.is_some_and(|c| n > c) {
            return bad("more particles than the capacity");
        }
        for i in 0..n {
            if self
                .config
                .bounds
                .check(None, self.particles.theta(i))
                .is_err()
                || !self.particles.rewards()[i].is_finite()
            {
                return bad("a particle lies outside the bounds or has a non-finite reward");
            }
        }
        let mut prev = 0.0;
        for k in 1..=n {
            let h = self.cdf.cumulative(k);
            if !(h.is_finite() && h >= prev) {
                return bad("CDF is not finite and non-decreasing");
            }
            prev = h;
        }
        let total = self.cdf.total();
        if n > 0 && (total.is_nan() || total <= 0.0) {
            return bad("CDF total is not positive");
        }
        // Every weight g(R_i) finite and not negative, and the prefix sums those
        // of the weights: P_{i+1} − P_i is the stored value w_i − c, up to the one
        // rounding of the running sum at i and of these few operations. So tight
        // a test also catches a damaged transform reference that the checksum was
        // made to match. (A weight may read 0: a subnormal g(R) shared in a
        // crowded niche, or a caller's weight far below the running sum.)
        let (prefix, c) = (self.cdf.prefix_sums(), self.cdf.offset());
        for i in 0..n {
            let w = self.weight(i);
            if !(w.is_finite() && w >= 0.0) {
                return bad("a weight is not finite and >= 0");
            }
            let (hi, lo) = (prefix[i], if i == 0 { 0.0 } else { prefix[i - 1] });
            let gap = libm::fabs((hi - lo) - (w - c));
            let tolerance = 8.0
                * f64::EPSILON
                * (libm::fabs(hi) + libm::fabs(lo) + libm::fabs(w) + libm::fabs(c));
            if gap.is_nan() || gap > tolerance {
                return bad("the CDF does not match the weights");
            }
        }
        Ok(())
    }
}
