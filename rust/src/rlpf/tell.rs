//! Algorithm 1, lines 23–25: a told trial becomes the particle ⟨θ, R⟩.
//!
//! A tell runs in three steps. `check` validates the arguments; `stage`
//! computes everything the tell will change (the transform's new
//! references, each row's niche count, the new weights) and refuses a
//! weight that would not be finite and > 0; `commit` applies it and cannot
//! fail. A refused tell therefore changes nothing.

use super::{check_count, check_len, shared, Best, Rlpf};
use crate::error::{Error, Result};
use crate::niche::Niches;
use crate::real::Real;
use crate::transform::{Transform, Weighting};

/// What `stage` found: the weighting after the tell, and how the CDF takes
/// the new weights.
struct Staged {
    weighting: Weighting,
    cdf: Append,
    // The CDF before a tentative append.
    mark: (usize, Real),
}

enum Append {
    /// The new values are already appended to the CDF.
    Done,
    /// The caller's weights are appended at commit (external transform).
    External,
    /// The references moved: every weight changes, the CDF is rebuilt at commit.
    Rebuild,
}

impl Rlpf {
    /// Lines 23–25: adds the particle ⟨θ, R⟩. θ must lie in the bounds and R
    /// be finite; a rejected tell changes nothing.
    pub fn tell(&mut self, theta: &[Real], reward: Real) -> Result<()> {
        self.tell_all(theta, core::slice::from_ref(&reward), None, false)
    }

    /// Tells `rewards.len()` particles whose θ are the rows of `thetas`
    /// (row-major, length m·d). All are validated first: a rejected batch
    /// changes nothing.
    pub fn tell_batch(&mut self, thetas: &[Real], rewards: &[Real]) -> Result<()> {
        self.tell_all(thetas, rewards, None, true)
    }

    /// Tells with the weight g(R) computed by the caller (the `External`
    /// transform, e.g. a Python callable).
    pub fn tell_weighted(
        &mut self,
        thetas: &[Real],
        rewards: &[Real],
        weights: &[Real],
    ) -> Result<()> {
        self.tell_all(thetas, rewards, Some(weights), true)
    }

    /// Checks θ rows and rewards as `tell_batch` would (lengths, bounds,
    /// finiteness), without changing anything. Lets a caller validate before
    /// computing external weights.
    pub fn check_tell(&self, thetas: &[Real], rewards: &[Real]) -> Result<()> {
        self.check_inputs(thetas, rewards, true)
    }

    fn tell_all(
        &mut self,
        thetas: &[Real],
        rewards: &[Real],
        weights: Option<&[Real]>,
        batch: bool,
    ) -> Result<()> {
        self.check(thetas, rewards, weights, batch)?;
        if rewards.is_empty() {
            return Ok(());
        }
        self.reserve(rewards.len())?;
        let staged = self.stage(thetas, rewards, weights, batch)?;
        if let Some(sharing) = &mut self.sharing {
            // Last, as it may rehash the table: nothing after it can fail.
            // Room for the rows that open a cell (m = 1), so the table grows
            // as far as adding them one by one would take it.
            let opened = self.scratch.cells.iter().filter(|c| c.1 == 1).count();
            if let Err(e) = sharing.try_reserve(opened) {
                if let Append::Done = staged.cdf {
                    self.cdf.rollback(staged.mark);
                }
                return Err(e);
            }
        }
        self.commit(thetas, rewards, weights, staged);
        Ok(())
    }

    /// Room for `additional` more tells, as `Vec::try_reserve`: the particle
    /// set, the CDF and each particle's state grow to hold them, and the
    /// niche table as if each opened a cell, so that those tells neither
    /// reallocate nor rehash it; each running lineage's buffers grow to hold
    /// a whole generation. A loop that knows its budget can reserve it
    /// once. Only capacities change, and the table's layout: no ask or tell
    /// computes anything different (the checkpoint's bytes may differ). An
    /// allocation that fails is an error that changes nothing.
    pub fn try_reserve(&mut self, additional: usize) -> Result<()> {
        self.reserve(additional)?;
        if let Some(lineages) = &mut self.lineages {
            lineages.try_reserve()?;
        }
        match &mut self.sharing {
            Some(sharing) => sharing.try_reserve(additional),
            None => Ok(()),
        }
    }

    /// Room for `m` more particles in every buffer a tell appends to, so
    /// that a failed allocation is an error that changes nothing instead of
    /// an abort. Only capacities change, never the state.
    fn reserve(&mut self, m: usize) -> Result<()> {
        self.particles.try_reserve(m)?;
        self.cdf.try_reserve(m)?;
        if let Some(sir) = &mut self.sir {
            crate::error::reserve(&mut sir.effective, m, "effective rewards")?;
        }
        if let Some(local) = &mut self.local {
            local.try_reserve(m)?;
        }
        if let Some(sharing) = &mut self.sharing {
            crate::error::reserve(&mut sharing.crowding, m, "niche counts")?;
            crate::error::reserve(&mut self.scratch.cells, m, "niche counts")?;
            crate::error::reserve(&mut self.scratch.indices, m, "niche counts")?;
        }
        Ok(())
    }

    fn check(
        &self,
        thetas: &[Real],
        rewards: &[Real],
        weights: Option<&[Real]>,
        batch: bool,
    ) -> Result<()> {
        let external = self.config.transform == Transform::External;
        if external != weights.is_some() {
            return Err(if external {
                Error::Unsupported {
                    what: "tell with an external transform",
                    needs: "tell_weighted",
                }
            } else {
                Error::Unsupported {
                    what: "tell_weighted",
                    needs: "the external transform",
                }
            });
        }
        self.check_inputs(thetas, rewards, batch)?;
        check_count("more tells", self.told, rewards.len())?;
        if let Some(w) = weights {
            check_len("weights", w.len(), rewards.len())?;
        }
        Ok(())
    }

    fn check_inputs(&self, thetas: &[Real], rewards: &[Real], batch: bool) -> Result<()> {
        let d = self.dim();
        let what = if batch { "thetas" } else { "theta" };
        check_len(what, thetas.len(), rewards.len().saturating_mul(d))?;
        let pos = |i: usize| batch.then_some(i);
        for (i, (theta, &r)) in thetas.chunks_exact(d).zip(rewards).enumerate() {
            self.config.bounds.check(pos(i), theta)?;
            if !r.is_finite() {
                return Err(Error::NonFiniteReward {
                    index: pos(i),
                    value: r,
                });
            }
        }
        Ok(())
    }

    /// Everything the tell will change, computed on copies; on an error the
    /// state is as before (a tentative append to the CDF is rolled back).
    fn stage(
        &mut self,
        thetas: &[Real],
        rewards: &[Real],
        weights: Option<&[Real]>,
        batch: bool,
    ) -> Result<Staged> {
        let m = rewards.len();
        let pos = |i: usize| batch.then_some(i);
        let mut weighting = self.weighting;
        let mut rebuild = false;
        for (i, &r) in rewards.iter().enumerate() {
            rebuild |= weighting.observe(self.user(r));
            if let Some(w) = weights {
                if !(w[i].is_finite() && w[i] > 0.0) {
                    return Err(Error::InvalidWeight {
                        index: pos(i),
                        reward: r,
                        weight: w[i],
                    });
                }
            }
        }
        self.stage_cells(thetas);
        let too_large = |total: Real| Error::InvalidWeight {
            index: pos(m - 1),
            reward: rewards[m - 1],
            weight: total,
        };
        let n = self.len();
        let mark = self.cdf.mark();
        if let Some(w) = weights {
            let total = self.cdf.total() + w.iter().sum::<Real>();
            if !total.is_finite() {
                return Err(too_large(total));
            }
            return Ok(Staged {
                weighting,
                cdf: Append::External,
                mark,
            });
        }
        if !rebuild {
            // The common case: append tentatively, one g(R) per reward, and
            // roll back on a bad weight.
            let c = weighting.offset();
            for (i, &r) in rewards.iter().enumerate() {
                let u = shared(weighting.stored(self.user(r)), self.staged_crowding(i));
                if !(u + c).is_finite() || u + c <= 0.0 {
                    self.cdf.rollback(mark);
                    return Err(Error::InvalidWeight {
                        index: pos(i),
                        reward: r,
                        weight: u + c,
                    });
                }
                self.cdf.push(u);
            }
            let total = self.cdf.prefix_sums()[n + m - 1] + (n + m) as Real * c;
            if !total.is_finite() {
                self.cdf.rollback(mark);
                return Err(too_large(total));
            }
            return Ok(Staged {
                weighting,
                cdf: Append::Done,
                mark,
            });
        }
        // New references: every weight changes. Every transform is monotone,
        // so checking each new reward and the extremes covers them all.
        let user_error = |e| self.user_error(e);
        for (i, &r) in rewards.iter().enumerate() {
            weighting.check(pos(i), self.user(r)).map_err(user_error)?;
        }
        weighting.check_range(pos(m - 1)).map_err(user_error)?;
        let old: Real = self.weighted().iter().map(|&r| weighting.stored(r)).sum();
        let new: Real = rewards
            .iter()
            .map(|&r| weighting.stored(self.user(r)))
            .sum();
        let total = old + new + (n + m) as Real * weighting.offset();
        if !total.is_finite() {
            return Err(too_large(total));
        }
        Ok(Staged {
            weighting,
            cdf: Append::Rebuild,
            mark,
        })
    }

    /// Sharing: each row's (cell, m) into the scratch buffer, read without
    /// changing the counts; rows of a batch that share a cell count the
    /// earlier ones.
    fn stage_cells(&mut self, thetas: &[Real]) {
        let mut cells = core::mem::take(&mut self.scratch.cells);
        cells.clear();
        if let Some(sharing) = &self.sharing {
            let b = &self.config.bounds;
            for theta in thetas.chunks_exact(self.dim()) {
                let key = Niches::key(theta, b.low(), self.noise.eps0());
                cells.push((key, sharing.niches.count(key).saturating_add(1)));
            }
            let m = cells.len();
            if m > 1 {
                let mut order = core::mem::take(&mut self.scratch.indices);
                order.clear();
                order.extend(0..m);
                order.sort_unstable_by_key(|&i| (cells[i].0, i));
                for w in 1..m {
                    let (prev, i) = (order[w - 1], order[w]);
                    if cells[prev].0 == cells[i].0 {
                        cells[i].1 = cells[prev].1.saturating_add(1);
                    }
                }
                self.scratch.indices = order;
            }
        }
        self.scratch.cells = cells;
    }

    /// Row i's niche count in the tell being staged (1 without sharing).
    fn staged_crowding(&self, i: usize) -> u32 {
        self.scratch.cells.get(i).map_or(1, |&(_, m)| m)
    }

    /// Applies a staged tell; nothing here can fail.
    fn commit(
        &mut self,
        thetas: &[Real],
        rewards: &[Real],
        weights: Option<&[Real]>,
        staged: Staged,
    ) {
        self.weighting = staged.weighting;
        let d = self.dim();
        for (i, (theta, &r)) in thetas.chunks_exact(d).zip(rewards).enumerate() {
            let r = self.user(r);
            if let Some(local) = &mut self.local {
                local.told(theta, r, self.particles.rewards());
            }
            if let Some(lineages) = &mut self.lineages {
                lineages.told(theta, r, &self.config.bounds);
            }
            self.particles.push(theta, r);
            if let Some(sir) = &mut self.sir {
                sir.effective.push(r);
            }
            if let (Append::External, Some(w)) = (&staged.cdf, weights) {
                self.cdf.push(w[i]);
            }
            if let Some(sharing) = &mut self.sharing {
                let (key, m) = self.scratch.cells[i];
                let counted = sharing.niches.add(key);
                debug_assert_eq!(counted, m);
                sharing.crowding.push(m);
            }
            match &mut self.best {
                Some(best) if r <= best.reward => {}
                Some(best) => {
                    best.reward = r;
                    best.theta.clear();
                    best.theta.extend_from_slice(theta);
                }
                None => {
                    self.best = Some(Best {
                        theta: theta.to_vec(),
                        reward: r,
                    })
                }
            }
            self.told += 1;
        }
        if matches!(staged.cdf, Append::Rebuild) {
            self.rebuild_cdf();
        }
        debug_assert_eq!(self.cdf.len(), self.particles.len());
        self.cdf.set_offset(self.weighting.offset());
        if let Some(sir) = &mut self.sir {
            sir.since_resample += rewards.len();
        }
        self.maybe_resample();
    }

    /// Errors from the weighting carry internal rewards; report them in the caller's sense.
    fn user_error(&self, e: Error) -> Error {
        match e {
            Error::InvalidWeight {
                index,
                reward,
                weight,
            } => Error::InvalidWeight {
                index,
                reward: self.user(reward),
                weight,
            },
            e => e,
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::{Config, Error, Real, Rlpf, Transform, Variant};

    fn told(cfg: Config) -> Rlpf {
        let mut opt = Rlpf::new(cfg).unwrap();
        let mut theta = [0.0; 2];
        for _ in 0..50 {
            opt.ask_into(&mut theta).unwrap();
            opt.tell(&theta, 1.0 + theta[0]).unwrap();
        }
        opt
    }

    #[test]
    fn a_refused_batch_changes_nothing() {
        let cfg = || Config::new(&[(0.0, 1.0), (0.0, 1.0)]).unwrap().seed(2);
        for cfg in [
            cfg(),
            cfg().transform(Transform::Identity),
            cfg().variant(Variant::sir(crate::Resampling::Stratified)),
            cfg().sharing(false),
        ] {
            let mut opt = told(cfg);
            let before = opt.clone();
            // The last row is bad in each way a tell can be: after staging
            // the others (weights appended tentatively) it must roll back.
            let thetas = [0.2, 0.2, 0.3, 0.3, 0.4, 0.4];
            for (rewards, bad) in [
                ([2.0, 3.0, Real::NAN], "reward"),
                ([2.0, 3.0, -5.0], "weight"),
            ] {
                let e = opt.tell_batch(&thetas, &rewards);
                if bad == "weight" && opt.config().transform_kind() != Transform::Identity {
                    // Only the identity refuses a negative reward; undo the accepted batch.
                    assert!(e.is_ok());
                    opt = before.clone();
                    continue;
                }
                assert!(e.is_err(), "{bad}");
                assert_eq!(opt, before, "{bad}");
            }
            assert!(matches!(
                opt.tell_batch(&[0.2, 0.2, 1.5, 0.3], &[1.0, 1.0]),
                Err(Error::ThetaOutOfBounds {
                    index: Some(1),
                    dim: 0,
                    ..
                })
            ));
            assert_eq!(opt, before);
        }
    }

    #[test]
    fn tells_within_a_reservation_neither_reallocate_nor_rehash() {
        let cfg = || Config::new(&[(0.0, 1.0); 3]).unwrap().seed(3);
        for cfg in [
            cfg(),
            cfg().sharing(false),
            cfg().search(crate::Search::Particles),
        ] {
            let mut plain = Rlpf::new(cfg).unwrap();
            let mut theta = [0.0; 3];
            plain.ask_into(&mut theta).unwrap();
            plain.tell(&theta, 0.0).unwrap();
            let mut reserved = plain.clone();
            reserved.try_reserve(300).unwrap();
            // Where the buffers are, and the niche table's size: a
            // reallocation moves the first two, a rehash changes the third.
            let places = |o: &Rlpf| {
                let slots = o.sharing.as_ref().map(|s| s.niches.slots());
                (o.theta(0).as_ptr(), o.cdf().prefix_sums().as_ptr(), slots)
            };
            let before = places(&reserved);
            for _ in 0..300 {
                for opt in [&mut plain, &mut reserved] {
                    opt.ask_into(&mut theta).unwrap();
                    opt.tell(&theta, theta[0] - theta[1]).unwrap();
                }
            }
            assert_eq!(places(&reserved), before);
            assert_ne!(places(&plain), places(&reserved));
            // Nothing any ask or tell computed differs.
            assert_eq!(plain.particles(), reserved.particles());
            assert_eq!(plain.cdf().prefix_sums(), reserved.cdf().prefix_sums());
        }
    }

    #[test]
    fn a_batch_is_the_same_as_its_rows_told_one_by_one() {
        let cfg = || Config::new(&[(0.0, 1.0), (0.0, 1.0)]).unwrap().seed(9);
        let (mut a, mut b) = (told(cfg()), told(cfg()));
        let thetas = [0.1, 0.9, 0.1, 0.9, 0.5, 0.5];
        let rewards = [1.5, 1.7, 1.2];
        a.tell_batch(&thetas, &rewards).unwrap();
        for (t, &r) in thetas.chunks_exact(2).zip(&rewards) {
            b.tell(t, r).unwrap();
        }
        assert_eq!(a, b);
        // Rows opening several cells at once: the same counts and the same
        // run after, whatever the table's layout.
        let rows: alloc::vec::Vec<Real> = (0..200).map(|i| (i as Real * 0.618).fract()).collect();
        let rewards = [1.25; 100];
        a.tell_batch(&rows, &rewards).unwrap();
        for (t, &r) in rows.chunks_exact(2).zip(&rewards) {
            b.tell(t, r).unwrap();
        }
        let (mut x, mut y) = ([0.0; 2], [0.0; 2]);
        for _ in 0..200 {
            a.ask_into(&mut x).unwrap();
            b.ask_into(&mut y).unwrap();
            assert_eq!(x, y);
            a.tell(&x, x[1]).unwrap();
            b.tell(&y, y[1]).unwrap();
        }
        assert_eq!(a.particles(), b.particles());
        assert_eq!(a.cdf(), b.cdf());
    }

    #[test]
    fn external_weights_need_the_external_transform() {
        let mut opt = Rlpf::new(Config::new(&[(0.0, 1.0)]).unwrap()).unwrap();
        assert!(matches!(
            opt.tell_weighted(&[0.5], &[1.0], &[1.0]),
            Err(Error::Unsupported { .. })
        ));
        let ext = Config::new(&[(0.0, 1.0)])
            .unwrap()
            .transform(Transform::External);
        let mut opt = Rlpf::new(ext).unwrap();
        assert!(opt.tell(&[0.5], 1.0).is_err());
        assert!(opt.tell_weighted(&[0.5], &[1.0], &[0.0]).is_err());
        opt.tell_weighted(&[0.5], &[1.0], &[2.0]).unwrap();
        assert_eq!(opt.weight(0), 2.0);
    }
}
