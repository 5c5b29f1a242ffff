//! The checks of a decoded state (feature `serde`): a restored optimiser is
//! accepted only if every invariant that valid calls keep holds, so that it
//! continues as the state it claims to be or is refused with
//! [`Error::Decode`] saying which invariant failed.

use crate::real::{self, Real};
use alloc::vec::Vec;

use super::{config::Variant, Rlpf, MAX_COUNT};
use crate::bounds::Bounds;
use crate::error::{Error, Result};
use crate::lineage::Search;
use crate::niche::Niches;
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
        self.check_reachable()?;
        self.history.try_reserve()?;
        self.rederive();
        self.check_rederived()?;
        // Each lineage's factor of C, recomputed as every update made it.
        if self.lineages.as_mut().is_some_and(|l| !l.rederive()) {
            return Err(Error::Decode {
                reason:
                    "a lineage's covariance is not positive definite, or a step exceeds its clip",
            });
        }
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
            || self.lineages.as_ref().is_some_and(|l| {
                let first = self.config.first_point();
                l.options() != (self.config.covariance, self.config.sigma0, first.as_deref())
                    || !l.is_consistent(&self.config.bounds, self.told)
            })
        {
            return bad(
                "lineages do not match the search, the covariance, sigma0, the first trial or the bounds",
            );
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
        // The counters against the particles are checked with the rest of
        // what only the history explains, in `check_reachable`.
        if self.best.is_some() != (self.told > 0) {
            return bad("best particle or counters are inconsistent");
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
            let gap = real::fabs((hi - lo) - (w - c));
            let tolerance = 8.0
                * Real::EPSILON
                * (real::fabs(hi) + real::fabs(lo) + real::fabs(w) + real::fabs(c));
            if gap.is_nan() || gap > tolerance {
                return bad("the CDF does not match the weights");
            }
        }
        Ok(())
    }

    // ---- Reachability: what only the history of valid calls explains. ----
    //
    // `check_state` makes a state usable; these make it one that some
    // sequence of valid calls leaves. Fields that follow from the primary
    // data (rewards, θ, the caller's weights) are recomputed by `rederive`;
    // the others are checked against it here. Run after `check_state`, so
    // every length is known to match.

    /// The counters, the best particle, the transform's statistics and the
    /// niche counts against the particles.
    fn check_reachable(&self) -> Result<()> {
        let bad = |reason| Err(Error::Decode { reason });
        let n = self.particles.len();
        let rewards = self.particles.rewards();
        // Counters. Asks and tells are independent (a θ may be told without
        // having been asked), but every particle was told: SIS keeps each
        // told particle, SIR resamples only after a tell.
        if self.trials > MAX_COUNT || self.told > MAX_COUNT {
            return bad("counters are out of range");
        }
        if self.told < n as u64 || (self.sir.is_none() && self.told != n as u64) {
            return bad("the tell count does not match the particle count");
        }
        let max_sigma = self.lineages.is_some().then_some(crate::lineage::MAX_SIGMA);
        if !self.history.is_reachable(self.trials, max_sigma) {
            return bad("the history of the asks does not match the trial count");
        }
        // Resampling keeps what the last one left plus the tells since; the
        // set is resampled as soon as it reaches the capacity.
        if let Some(sir) = &self.sir {
            let kept = sir.resampled_len.checked_add(sir.since_resample);
            if kept != Some(n)
                || (sir.resamplings == 0) != (sir.resampled_len == 0)
                || sir.resamplings > self.told
                || (sir.resamplings == 0 && self.told != n as u64)
                || self.config.capacity.is_some_and(|c| n >= c)
            {
                return bad("the resampling counters do not match the particle count");
            }
            // A particle told since the last resampling is weighted by its own
            // reward, and that resampling's copies share one (found by
            // fuzzing: a particle's reward negated with its best, so that a
            // later checkpoint's best matched no particle).
            let (copies, since) = sir.effective.split_at(sir.resampled_len);
            let same = |a: &Real, b: &Real| a.to_bits() == b.to_bits();
            if !since
                .iter()
                .zip(&rewards[sir.resampled_len..])
                .all(|(a, b)| same(a, b))
                || copies.windows(2).any(|w| !same(&w[0], &w[1]))
            {
                return bad("the effective rewards do not match the rewards told");
            }
        }
        // The best particle: until the first resampling it is the first
        // particle with the highest reward; after, no particle beats it.
        if let Some(best) = &self.best {
            let first_max = (0..n).reduce(|a, i| if rewards[i] > rewards[a] { i } else { a });
            let ok = if self.resamplings() == 0 {
                first_max.is_some_and(|i| {
                    best.reward.to_bits() == rewards[i].to_bits()
                        && best.theta.as_slice() == self.particles.theta(i)
                })
            } else {
                {
                    // The copies' effective rewards stand for mean weights
                    // (the caller's own, with an external transform).
                    let external = self.config.transform == Transform::External;
                    let effective = if external { &[][..] } else { self.weighted() };
                    rewards.iter().chain(effective).all(|&r| r <= best.reward)
                }
            };
            if !ok {
                return bad("the best particle does not match the rewards");
            }
        }
        // The transform's count and statistics are those of the weighted
        // rewards, and its references ones a rebase left.
        if !self.weighting.is_reachable(self.weighted(), self.told) {
            return bad("the transform's statistics do not match the rewards");
        }
        // Sharing: each cell counts the particles in it, and m_i is 1 plus the
        // particles told before i into its cell (1 for resampled copies).
        if let Some(sharing) = &self.sharing {
            let (fresh, crowding) = self.niche_counts();
            if !sharing.niches.same_counts(&fresh) || sharing.crowding != crowding {
                return bad("niche counts do not match the particles");
            }
        }
        Ok(())
    }

    /// The niche table and the m_i that the particles in the set imply.
    fn niche_counts(&self) -> (Niches, Vec<u32>) {
        let (n, b) = (self.particles.len(), &self.config.bounds);
        let copies = self.sir.as_ref().map_or(0, |s| s.resampled_len);
        let mut niches = Niches::default();
        let crowding = (0..n)
            .map(|i| {
                let key = Niches::key(self.particles.theta(i), b.low(), self.noise.eps0());
                let m = niches.add(key);
                if i < copies {
                    1
                } else {
                    m
                }
            })
            .collect();
        (niches, crowding)
    }

    /// Recomputes what follows from the primary data: the CDF's offset is
    /// the transform's, and (but for the caller's external weights) its
    /// prefix sums are the sequential sums of the weights, as every append
    /// and rebuild made them, bit for bit.
    fn rederive(&mut self) {
        self.cdf.set_offset(self.weighting.offset());
        if self.config.transform != Transform::External {
            self.rebuild_cdf();
        }
    }

    /// The recomputed CDF is one a tell could have accepted.
    fn check_rederived(&self) -> Result<()> {
        let n = self.particles.len();
        let total = self.cdf.total();
        if n > 0 && !(total.is_finite() && total > 0.0)
            || !self.cdf.prefix_sums().iter().all(|p| p.is_finite())
        {
            return Err(Error::Decode {
                reason: "the weights of the rewards do not sum to a finite positive total",
            });
        }
        Ok(())
    }
}

/// Forged checkpoints: a state decoded from a valid checkpoint, edited field
/// by field and re-encoded under a matching checksum, is refused, or
/// restored as the state the valid calls left.
#[cfg(test)]
mod tests {
    use super::*;
    use crate::history::History;
    use crate::local_scale::NoiseScale;
    use crate::{Config, Resampling, Transform};

    const HEADER: usize = 22;

    #[test]
    fn lineage_runs_restore_exactly_at_every_step() {
        for (sir, sharing) in [(false, false), (false, true), (true, false), (true, true)] {
            let mut cfg = Config::new(&[(-5.0, 5.0), (-5.0, 5.0)])
                .unwrap()
                .seed(3)
                .search(Search::Lineages)
                .sharing(sharing);
            if sir {
                cfg = cfg
                    .variant(Variant::sir(Resampling::Systematic))
                    .capacity(64);
            }
            let mut opt = Rlpf::new(cfg).unwrap();
            let mut t = [0.0; 2];
            for i in 0..400 {
                opt.ask_into(&mut t).unwrap();
                let r = -(t[0] - 1.0) * (t[0] - 1.0) - 100.0 * (t[1] + 0.5) * (t[1] + 0.5);
                opt.tell(&t, r).unwrap();
                if i % 7 == 0 {
                    let back = Rlpf::from_bytes(&opt.to_bytes()).unwrap();
                    assert_eq!(back, opt, "sir {sir}, sharing {sharing}, trial {i}");
                }
            }
            assert!(opt.lineages().unwrap().0 .0 > 0);
        }
    }

    fn run(cfg: Config, trials: usize) -> Rlpf {
        let mut opt = Rlpf::new(cfg).unwrap();
        let mut t = [0.0; 2];
        for _ in 0..trials {
            opt.ask_into(&mut t).unwrap();
            let r = 10.0 - (t[0] - 0.3).powi(2) - (t[1] + 0.2).powi(2);
            opt.tell(&t, r).unwrap();
        }
        opt
    }

    // The particle search: its CDF, transform and niche state are what
    // most of these forgeries edit.
    fn cfg() -> Config {
        Config::new(&[(-1.0, 1.0), (-1.0, 1.0)])
            .unwrap()
            .seed(11)
            .search(Search::Particles)
    }

    fn sir(cfg: Config) -> Config {
        cfg.variant(Variant::sir(Resampling::Systematic))
            .capacity(64)
    }

    /// `opt`'s checkpoint decoded without any check, edited by `edit`, and
    /// restored from its re-encoding (a valid frame and checksum).
    fn forged(opt: &Rlpf, edit: impl FnOnce(&mut Rlpf)) -> Result<Rlpf> {
        let bytes = opt.to_bytes();
        let mut state: Rlpf = postcard::from_bytes(&bytes[HEADER..]).unwrap();
        state.cdf.reindex();
        assert_eq!(&state, opt);
        edit(&mut state);
        Rlpf::from_bytes(&state.to_bytes())
    }

    fn refused(r: Result<Rlpf>) -> bool {
        matches!(r, Err(Error::Decode { .. }))
    }

    /// One ask and tell, then the next checkpoint must restore.
    fn keeps_working(mut opt: Rlpf) {
        let mut t = [0.0; 2];
        opt.ask_into(&mut t).unwrap();
        opt.tell(&t, -1.0).unwrap();
        assert_eq!(Rlpf::from_bytes(&opt.to_bytes()).unwrap(), opt);
    }

    #[test]
    fn a_first_trial_or_sigma0_other_than_the_lineages_is_refused() {
        // As `forged`, but a decoded run has no Cholesky factor until restore
        // derives it, so the decoded state is not compared first.
        fn forged(opt: &Rlpf, edit: impl FnOnce(&mut Rlpf)) -> Result<Rlpf> {
            let mut state: Rlpf = postcard::from_bytes(&opt.to_bytes()[HEADER..]).unwrap();
            edit(&mut state);
            Rlpf::from_bytes(&state.to_bytes())
        }
        let lineages = Config::new(&[(-1.0, 1.0), (-1.0, 1.0)]).unwrap().seed(5);
        let opt = run(lineages.clone().x0(&[0.5, 0.5]).sigma0(0.05), 30);
        assert_eq!(forged(&opt, |_| {}).unwrap(), opt);
        keeps_working(opt.clone());
        let edits: [fn(&mut Rlpf); 5] = [
            |s| s.config.x0 = None,
            |s| s.config.x0 = Some(alloc::vec![0.5, -0.5]),
            |s| s.config.x0 = Some(alloc::vec![0.5, 0.5, 0.5]),
            |s| s.config.x0 = Some(alloc::vec![0.5, 2.0]),
            |s| s.config.sigma0 = 0.2,
        ];
        for (i, edit) in edits.into_iter().enumerate() {
            assert!(refused(forged(&opt, edit)), "edit {i}");
        }
        // Without x0 the lineages keep the centre, which an x0 there matches
        // but an explicit initial phase (no first trial) does not.
        let centre = run(lineages, 30);
        assert!(forged(&centre, |s| s.config.x0 = Some(alloc::vec![0.0, 0.0])).is_ok());
        assert!(refused(forged(&centre, |s| s.config.n_explore = Some(1))));
    }

    #[test]
    fn a_cdf_offset_moved_against_the_prefix_sums_is_recomputed() {
        for c in [
            cfg().transform(Transform::Shift),
            cfg(),
            cfg().transform(Transform::POWER),
        ] {
            for c in [c.clone(), sir(c)] {
                let opt = run(c, 200);
                for shift in [1e-3, 5.0, -0.5 * opt.cdf.weight(0)] {
                    let back = forged(&opt, |s| {
                        let w = s.weighting;
                        let c = s.cdf.offset() + shift;
                        let values: Vec<Real> = (0..s.len())
                            .map(|i| {
                                super::super::shared(w.stored(s.weighted()[i]), s.crowding(i))
                                    - shift
                            })
                            .collect();
                        s.cdf.rebuild(values);
                        s.cdf.set_offset(c);
                    });
                    let back = back.unwrap();
                    assert_eq!(back, opt, "{shift}");
                    keeps_working(back);
                }
            }
        }
    }

    #[test]
    fn a_moved_shift_reference_is_refused() {
        for c in [
            cfg().transform(Transform::Shift),
            sir(cfg().transform(Transform::Shift)),
        ] {
            let opt = run(c, 200);
            // The smallest of them is a few hundred ulps of the reference.
            let small: Real = if cfg!(feature = "f32") { 1e-3 } else { 1e-9 };
            for delta in [small, 0.5, -3.0] {
                let r = forged(&opt, |s| {
                    *s.weighting.count_and_reference_mut().1 += delta;
                    // The prefix sums and the offset made to match it.
                    s.rebuild_cdf();
                    s.cdf.set_offset(s.weighting.offset());
                });
                assert!(refused(r), "{delta}");
            }
        }
    }

    #[test]
    fn other_references_are_checked_against_the_rewards() {
        let opt = run(cfg(), 200);
        // Exp: M̃ above the maximum reward.
        assert!(refused(forged(&opt, |s| {
            *s.weighting.count_and_reference_mut().1 += 1.0;
            s.rebuild_cdf();
        })));
        let opt = run(cfg().transform(Transform::POWER), 200);
        // Power with rewards >= 0: m̃ = 0 exactly.
        assert!(refused(forged(&opt, |s| {
            *s.weighting.count_and_reference_mut().1 = -1.0;
            s.rebuild_cdf();
        })));
    }

    #[test]
    fn a_transform_count_near_2_64_is_refused() {
        for c in [cfg(), sir(cfg()), cfg().transform(Transform::External)] {
            let mut opt = Rlpf::new(c).unwrap();
            let mut t = [0.0; 2];
            for _ in 0..100 {
                opt.ask_into(&mut t).unwrap();
                if opt.config.transform == Transform::External {
                    opt.tell_weighted(&t, &[t[0]], &[1.0 + t[0]]).unwrap();
                } else {
                    opt.tell(&t, t[0]).unwrap();
                }
            }
            for count in [usize::MAX, usize::MAX - 1, opt.len() + 1] {
                let r = forged(&opt, |s| *s.weighting.count_and_reference_mut().0 = count);
                assert!(refused(r), "{count}");
            }
        }
    }

    #[test]
    fn the_best_particle_is_checked_against_the_rewards() {
        let opt = run(cfg(), 200);
        let best = |s: &mut Rlpf| s.best.as_mut().unwrap().clone();
        assert!(refused(
            forged(&opt, |s| s.best.as_mut().unwrap().reward = Real::MAX / 2.0)
        ));
        assert!(refused(forged(&opt, |s| {
            let b = s.best.as_mut().unwrap();
            b.reward = b.reward.next_down(); // one ulp below
        })));
        // The reward of the best, the θ of another particle.
        assert!(refused(forged(&opt, |s| {
            let t = s.particles.theta(3).to_vec();
            best(s);
            s.best.as_mut().unwrap().theta = t;
        })));
        // SIR after resamplings: the best may be gone from the set, but no
        // particle in it is better.
        let opt = run(sir(cfg()), 300);
        assert!(opt.resamplings() > 0);
        let top = opt
            .particles
            .rewards()
            .iter()
            .copied()
            .fold(Real::MIN, Real::max);
        assert!(refused(
            forged(&opt, |s| s.best.as_mut().unwrap().reward = top - 1e-6)
        ));
        assert!(forged(&opt, |s| s.best.as_mut().unwrap().reward += 1.0).is_ok());
    }

    #[test]
    fn counters_that_no_calls_leave_are_refused() {
        let opt = run(cfg(), 100);
        assert!(refused(forged(&opt, |s| s.told += 1)));
        assert!(refused(forged(&opt, |s| s.told -= 1)));
        let opt = run(sir(cfg()), 300);
        assert!(refused(forged(&opt, |s| {
            s.told = 0;
            s.best = None;
        })));
        assert!(refused(forged(&opt, |s| s
            .sir
            .as_mut()
            .unwrap()
            .since_resample += 1)));
        assert!(refused(forged(&opt, |s| s
            .sir
            .as_mut()
            .unwrap()
            .resamplings = 0)));
        // The exploration record covers exactly the trials, each at most once
        // (one more ask that did not explore is a state valid calls leave).
        assert!(refused(forged(&opt, |s| s.trials = 0)));
        assert!(forged(&opt, |s| s.trials += 1).is_ok());
        assert!(refused(forged(&opt, |s| s.history = History::none_in(100))));
        assert!(forged(&opt, |s| s.history = History::none_in(300)).is_ok());
        // Tells of θ never asked are valid: told may exceed trials.
        let mut told_only = Rlpf::new(cfg()).unwrap();
        told_only.tell(&[0.5, 0.5], 1.0).unwrap();
        assert_eq!((told_only.trials(), told_only.told()), (0, 1));
        assert!(Rlpf::from_bytes(&told_only.to_bytes()).is_ok());
    }

    #[test]
    fn effective_rewards_follow_the_rewards_told() {
        // Before and after resamplings: a particle's reward moved apart from
        // its effective one, or one copy's from the others', is refused.
        for trials in [1, 300] {
            let opt = run(sir(cfg()), trials);
            let sir = opt.sir.as_ref().unwrap();
            assert_eq!(sir.resamplings > 0, trials == 300);
            let n = opt.len();
            // (As the fuzzer's input did: the best moved with the reward.)
            assert!(refused(forged(&opt, |s| {
                let r = &mut s.particles.rewards_mut()[n - 1];
                *r = -*r;
                if s.best.as_ref().is_some_and(|b| b.reward == -*r) {
                    s.best.as_mut().unwrap().reward = *r;
                }
            })));
            if sir.resampled_len >= 2 {
                assert!(refused(forged(&opt, |s| s
                    .sir
                    .as_mut()
                    .unwrap()
                    .effective[0] += 1.0)));
            }
        }
    }

    #[test]
    fn the_last_trial_counts_leave_a_readable_checkpoint() {
        let opt = run(cfg(), 50);
        assert!(refused(forged(&opt, |s| s.trials = MAX_COUNT + 1)));
        let mut last = forged(&opt, |s| {
            s.trials = MAX_COUNT - 2;
            s.history = History::none_in(s.trials);
        })
        .unwrap();
        let mut rows = [0.0; 6];
        assert!(last.ask_batch_into(&mut rows, 3).is_err());
        let mut t = [0.0; 2];
        last.ask_into(&mut t).unwrap();
        last.ask_into(&mut t).unwrap();
        assert!(last.ask_into(&mut t).is_err());
        assert!(last.ask_into_with(&mut t, 0.5).is_err());
        assert_eq!(last.trials(), MAX_COUNT);
        assert_eq!(Rlpf::from_bytes(&last.to_bytes()).unwrap(), last);
        let mut full = forged(&opt, |s| s.told = MAX_COUNT).map(|_| ()).err();
        // told = len under SIS: the tell limit is reached only under SIR.
        assert!(full.take().is_some());
        let opt = run(sir(cfg()), 300);
        let mut last = forged(&opt, |s| s.told = MAX_COUNT).unwrap();
        last.ask_into(&mut t).unwrap();
        assert!(last.tell(&t, 1.0).is_err());
        assert_eq!(Rlpf::from_bytes(&last.to_bytes()).unwrap(), last);
    }

    #[test]
    fn open_asks_exist_only_with_the_local_scale() {
        let mut global = Rlpf::new(cfg().noise_scale(NoiseScale::Global)).unwrap();
        let mut local = Rlpf::new(cfg().noise_scale(NoiseScale::Local)).unwrap();
        global.tell(&[0.5, 0.5], 1.0).unwrap();
        local.tell(&[0.5, 0.5], 1.0).unwrap();
        let mut t = [0.0; 2];
        for _ in 0..5 {
            // Exploiting asks of particle 0, never told.
            local.ask_into_with(&mut t, 0.0).unwrap();
        }
        assert!(local.local.as_ref().unwrap().pending() > 0);
        assert!(refused(forged(&global, |s| s.local = local.local.clone())));
    }

    #[test]
    fn niche_counts_are_those_of_the_particles() {
        let mut opt = run(cfg().sharing(true), 100);
        // Valid tells into one cell: its count grows with each.
        let key = |o: &Rlpf| Niches::key(&[0.01, 0.01], o.config.bounds.low(), o.noise.eps0());
        for _ in 0..300 {
            opt.tell(&[0.01, 0.01], 1.0).unwrap();
        }
        let n = opt.sharing.as_ref().unwrap().niches.count(key(&opt));
        assert!(n >= 300);
        let mut back = Rlpf::from_bytes(&opt.to_bytes()).unwrap();
        back.tell(&[0.01, 0.01], 1.0).unwrap();
        assert_eq!(
            *back.sharing.as_ref().unwrap().crowding.last().unwrap(),
            n + 1
        );
        for count in [u32::MAX, n + 1, n - 1] {
            let r = forged(&opt, |s| {
                let k = key(s);
                s.sharing.as_mut().unwrap().niches.set_count(k, count);
            });
            assert!(refused(r), "{count}");
        }
        // m_i larger than the particles before it in its cell, the weights made to match.
        assert!(refused(forged(&opt, |s| {
            *s.sharing.as_mut().unwrap().crowding.last_mut().unwrap() += 1;
            s.rebuild_cdf();
        })));
        assert!(refused(forged(&opt, |s| {
            s.sharing.as_mut().unwrap().crowding[0] = 2;
            s.rebuild_cdf();
        })));
    }

    /// The prefix sums a restore recomputes are the stored ones, bit for
    /// bit, whatever the transform, variant and sharing (the property the
    /// recomputation relies on; the fixtures check it on real checkpoints).
    #[test]
    fn recomputed_prefix_sums_are_the_stored_bits() {
        let transforms = [
            Transform::default(),
            Transform::Exp {
                beta: 3.0,
                relative: false,
            },
            Transform::Shift,
            Transform::POWER,
            Transform::Identity,
        ];
        for (k, &t) in transforms.iter().enumerate() {
            for seed in 0..6u64 {
                let mut c = cfg().seed(seed).transform(t).sharing(seed % 2 == 0);
                if seed % 3 != 0 {
                    c = c
                        .variant(Variant::sir(Resampling::Residual))
                        .capacity(16 + 8 * seed as usize);
                }
                let mut opt = Rlpf::new(c).unwrap();
                let mut rows = [0.0; 8];
                for step in 0..150 {
                    opt.ask_batch_into(&mut rows, 4).unwrap();
                    let r: Vec<Real> = rows
                        .chunks(2)
                        .map(|x| match t {
                            Transform::Identity => 1.0 + x[0] * x[0],
                            _ => (step as Real).sin() * 1e3 * x[1] - x[0] * 7.0,
                        })
                        .collect();
                    opt.tell_batch(&rows, &r).unwrap();
                    let mut again = opt.clone();
                    again.rederive();
                    #[allow(clippy::useless_conversion)] // from u32 for f32
                    let bits = |o: &Rlpf| -> Vec<u64> {
                        o.cdf
                            .prefix_sums()
                            .iter()
                            .map(|p| u64::from(p.to_bits()))
                            .collect()
                    };
                    assert_eq!(bits(&again), bits(&opt), "{k} {seed} {step}");
                    assert_eq!(again, opt, "{k} {seed} {step}");
                    assert!(opt.check_reachable().is_ok(), "{k} {seed} {step}");
                }
            }
        }
    }
}
