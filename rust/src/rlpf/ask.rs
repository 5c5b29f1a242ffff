//! Algorithm 1, lines 4–20: the next trial's θ_n, by exploration or by
//! particle-filter sampling.

use crate::real::Real;
use alloc::vec::Vec;
use rand::RngExt;

use super::{check_count, check_len, Rlpf};
use crate::error::{Error, Result};
use crate::lineage::Drawn;
use crate::schedule::{check_probability, Schedule};
use crate::Variant;

impl Rlpf {
    /// Lines 4–20 for the next trial: writes θ_n into `theta` (length d).
    /// No allocation. Errors only on a wrong length, or with the
    /// `External` schedule, which needs [`Rlpf::ask_into_with`].
    pub fn ask_into(&mut self, theta: &mut [Real]) -> Result<()> {
        self.builtin_schedule("ask_into_with")?;
        check_len("theta", theta.len(), self.dim())?;
        check_count("more asks", self.trials, 1)?;
        let l = self.initial_length();
        let p = self.config.schedule.p_explore(self.trials + 1, l);
        self.step(theta, p, 1);
        Ok(())
    }

    /// As [`Rlpf::ask_into`], with P_explore(n) given by the caller.
    pub fn ask_into_with(&mut self, theta: &mut [Real], p_explore: Real) -> Result<()> {
        check_probability("p_explore", p_explore)?;
        check_len("theta", theta.len(), self.dim())?;
        check_count("more asks", self.trials, 1)?;
        self.step(theta, p_explore, 1);
        Ok(())
    }

    /// `m` asks at once into `thetas` (length m·d, row-major): the trial
    /// counter advances per draw. Under SIR the parents of the exploiting
    /// draws come from the resampling scheme (low variance); under SIS each
    /// is an independent inversion, exactly as `m` single asks.
    pub fn ask_batch_into(&mut self, thetas: &mut [Real], m: usize) -> Result<()> {
        self.builtin_schedule("ask_batch_into_with")?;
        let (l, schedule) = (self.initial_length(), self.config.schedule);
        let first = self.trials + 1;
        self.batch(thetas, m, |j| schedule.p_explore(first + j as u64, l))
    }

    /// As [`Rlpf::ask_batch_into`], with P_explore of each draw given (length m).
    pub fn ask_batch_into_with(&mut self, thetas: &mut [Real], p_explore: &[Real]) -> Result<()> {
        p_explore
            .iter()
            .try_for_each(|&p| check_probability("p_explore", p))?;
        self.batch(thetas, p_explore.len(), |j| p_explore[j])
    }

    /// [`crate::Config::initial_length`], computed once.
    fn initial_length(&mut self) -> u64 {
        let config = &self.config;
        *self
            .scratch
            .initial_length
            .get_or_insert_with(|| config.initial_length())
    }

    fn builtin_schedule(&self, needs: &'static str) -> Result<()> {
        if self.config.schedule == Schedule::External {
            Err(Error::Unsupported {
                what: "ask with an external schedule",
                needs,
            })
        } else {
            Ok(())
        }
    }

    /// One draw of lines 4–20, with `left` draws of its batch still to
    /// come, itself included.
    fn step(&mut self, theta: &mut [Real], p_explore: Real, left: usize) {
        self.trials += 1;
        let (explored, sigma) = if self.decide(p_explore) {
            self.explore(theta);
            (true, None)
        } else if let Some(lineages) = &mut self.lineages {
            match lineages.ask(
                &mut self.rng,
                theta,
                &self.config.bounds,
                self.config.boundary,
                left as u64,
            ) {
                Drawn::Sampled(sigma) => (false, Some(sigma)),
                Drawn::Probed => (false, None),
                Drawn::Explored => (true, None),
            }
        } else {
            // Lines 14–17: k = ⌈h⁻¹(z)⌉.
            let k = self.cdf.invert(self.rng.random());
            self.exploit(theta, k);
            (false, None)
        };
        self.history.record(self.trials, explored, sigma);
    }

    /// Lines 4–5: v ~ U(0,1); explore if v < P_explore(n), or when there is
    /// nothing to exploit.
    fn decide(&mut self, p_explore: Real) -> bool {
        let v: Real = self.rng.random();
        let idle = self.lineages.as_ref().is_some_and(|l| !l.can_exploit());
        self.particles.is_empty() || idle || v < p_explore
    }

    /// Line 7: θ_n ~ U(Θ); the first trial is `x0` instead when given, or
    /// the lineages' default first trial, the box's centre, where the first
    /// run starts ([`crate::Config::first_trial`], [`crate::lineage`]).
    fn explore(&mut self, theta: &mut [Real]) {
        if !(self.trials == 1 && self.config.first_trial(theta)) {
            self.config.bounds.sample_uniform(&mut self.rng, theta);
        }
    }

    /// Lines 18–19: θ_n = θ_k + ε_n, ε_n scaled by the own scale of the tip
    /// of particle k's lineage with the local noise scale.
    fn exploit(&mut self, theta: &mut [Real], k: usize) {
        let (k, scale) = match &mut self.local {
            Some(local) => {
                let tip = local.tip(k);
                (tip, local.scale(tip))
            }
            None => (k, 1.0),
        };
        let l = self.initial_length();
        self.noise.perturb(
            &mut self.rng,
            self.particles.theta(k),
            theta,
            self.trials,
            l,
            scale,
            &self.config.bounds,
            self.config.boundary,
        );
        if let Some(local) = &mut self.local {
            local.asked(theta, k);
        }
    }

    fn batch(&mut self, thetas: &mut [Real], m: usize, p: impl Fn(usize) -> Real) -> Result<()> {
        let d = self.dim();
        check_len("thetas", thetas.len(), m.saturating_mul(d))?;
        check_count("more asks", self.trials, m)?;
        let resampling = match self.config.variant {
            Variant::Sir { resampling, .. }
                if !self.particles.is_empty() && self.lineages.is_none() =>
            {
                resampling
            }
            _ => {
                for (j, row) in thetas.chunks_exact_mut(d).enumerate() {
                    self.step(row, p(j), m - j);
                }
                return Ok(());
            }
        };
        // SIR: decide every draw first, then take all exploiting parents from the scheme.
        let explore: Vec<bool> = (0..m).map(|j| self.decide(p(j))).collect();
        let exploit = explore.iter().filter(|&&e| !e).count();
        let mut parents = core::mem::take(&mut self.scratch.indices);
        parents.clear();
        resampling.draw(&self.cdf, exploit, &mut self.rng, &mut parents);
        let mut next = parents.iter().copied();
        for (row, &e) in thetas.chunks_exact_mut(d).zip(&explore) {
            self.trials += 1;
            self.history.record(self.trials, e, None);
            // The scheme drew exactly one parent per exploiting draw.
            match if e { None } else { next.next() } {
                Some(k) => self.exploit(row, k),
                None => self.explore(row),
            }
        }
        self.scratch.indices = parents;
        Ok(())
    }
}
