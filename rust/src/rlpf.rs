//! Algorithm 1 (RLPF) as an ask/tell object.
//!
//! `ask` is lines 4–20 (choose exploration or particle-filter sampling and
//! produce θ_n), the caller runs the trial (lines 21–22), `tell` is lines
//! 23–25 (add the particle). The SIR variant adds a resampling step after
//! `tell` (section 5).
//!
//! # Example: the embedded loop
//! A fixed `capacity` bounds memory; `ask_into` and `tell` allocate nothing
//! once the set has reached it.
//! ```
//! # fn run_trial(theta: &[f64]) -> f64 {
//! #     1000.0 - f64::min((theta[0] + 25.0).abs(), (theta[0] - 25.0).abs()).powi(2)
//! # }
//! # fn main() -> Result<(), rlpf::Error> {
//! let cfg = rlpf::Config::new(&[(-50.0, 50.0), (-50.0, 50.0)])?
//!     .seed(7)
//!     .n_explore(400)
//!     .variant(rlpf::Variant::Sir { resampling: rlpf::Resampling::Systematic, ess_threshold: 0.5 })
//!     .capacity(1024); // memory bounded: at 1024 particles the set is resampled to 512
//! let mut opt = rlpf::Rlpf::new(cfg)?;
//! let mut theta = [0.0; 2];
//! for _ in 0..2000 {
//!     opt.ask_into(&mut theta)?; // no allocation per trial
//!     let r = run_trial(&theta);
//!     opt.tell(&theta, r)?;
//! }
//! let checkpoint: Vec<u8> = opt.to_bytes(); // feature "serde": magic, version, checksum, postcard
//! # assert!(opt.len() <= 1024 && opt.resamplings() > 0);
//! # let (best, reward) = opt.best().unwrap();
//! # assert!(reward > 999.0 && (best[0].abs() - 25.0).abs() < 1.0);
//! # assert_eq!(rlpf::Rlpf::from_bytes(&checkpoint)?, opt);
//! # Ok(())
//! # }
//! ```

use alloc::vec::Vec;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::bounds::Bounds;
use crate::cdf::Cdf;
use crate::error::{Error, Result};
use crate::local_scale::{LocalScales, NoiseScale};
use crate::niche::Niches;
use crate::noise::{Boundary, Noise, NoiseKind};
use crate::particles::ParticleSet;
use crate::resample::Resampling;
use crate::schedule::Schedule;
use crate::transform::{Transform, Weighting};

/// SIS (the paper's algorithm) or SIR (with a resampling step).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Variant {
    /// Sequential importance sampling: every told particle stays in the set.
    #[default]
    Sis,
    /// Sequential importance resampling: when the effective sample size
    /// falls below `ess_threshold`·n, or the set reaches the capacity, the set
    /// is resampled with `resampling`, and the parents of a batch ask come
    /// from the same scheme.
    Sir {
        /// The scheme of resampling and of batch parents.
        resampling: Resampling,
        /// Resample when ESS < ess_threshold·n.
        ess_threshold: f64,
    },
}

/// The default fraction of each dimension's width used for ε0.
pub const DEFAULT_EPS0_FRACTION: f64 = 0.05;
/// The default noise decay λ with the paper's global noise scale.
pub const DEFAULT_DECAY: f64 = 0.999;
/// The default noise decay λ with the local noise scale: none, the local
/// scale refines each mode by itself.
pub const DEFAULT_LOCAL_DECAY: f64 = 1.0;

/// Options of Algorithm 1, built from the bounds; validated by [`Rlpf::new`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Config {
    bounds: Bounds,
    seed: u64,
    n_explore: Option<u64>,
    schedule: Schedule,
    noise_kind: NoiseKind,
    eps0: Option<Vec<f64>>,
    decay: Option<f64>,
    noise_scale: NoiseScale,
    sharing: bool,
    transform: Transform,
    boundary: Boundary,
    variant: Variant,
    capacity: Option<usize>,
    maximize: bool,
}

impl Config {
    /// Defaults for the box Θ given as `[(low, high), ...]`; see each setter.
    pub fn new(bounds: &[(f64, f64)]) -> Result<Self> {
        Ok(Self::from_bounds(Bounds::new(bounds)?))
    }

    /// Defaults for a validated box.
    pub fn from_bounds(bounds: Bounds) -> Self {
        Config {
            bounds,
            seed: 0,
            n_explore: None,
            schedule: Schedule::default(),
            noise_kind: NoiseKind::default(),
            eps0: None,
            decay: None,
            noise_scale: NoiseScale::default(),
            sharing: true,
            transform: Transform::default(),
            boundary: Boundary::default(),
            variant: Variant::default(),
            capacity: None,
            maximize: true,
        }
    }

    /// Seed of the generator (default 0).
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// L, the length of the initial exploration phase (default 10·d).
    pub fn n_explore(mut self, l: u64) -> Self {
        self.n_explore = Some(l);
        self
    }

    /// P_explore(n) (default [`Schedule::Initial`] with floor 0.1).
    pub fn schedule(mut self, s: Schedule) -> Self {
        self.schedule = s;
        self
    }

    /// Gaussian (default) or uniform noise.
    pub fn noise(mut self, kind: NoiseKind) -> Self {
        self.noise_kind = kind;
        self
    }

    /// ε0, the same in every dimension (default 5% of each dimension's width).
    pub fn eps0(mut self, eps0: f64) -> Self {
        self.eps0 = Some(alloc::vec![eps0; self.bounds.dim()]);
        self
    }

    /// ε0 per dimension.
    pub fn eps0_per_dim(mut self, eps0: &[f64]) -> Self {
        self.eps0 = Some(eps0.to_vec());
        self
    }

    /// λ, the noise decay per trial (default 1 with the local noise scale,
    /// 0.999 with the global one).
    pub fn decay(mut self, decay: f64) -> Self {
        self.decay = Some(decay);
        self
    }

    /// A local scale per particle on top of the paper's ε_n (default), or
    /// the paper's global schedule alone ([`crate::local_scale`]).
    pub fn noise_scale(mut self, s: NoiseScale) -> Self {
        self.noise_scale = s;
        self
    }

    /// Divide each weight by the crowding of its cell of width ε0 when it is
    /// told ([`crate::niche`]; default on). Not with the shift or the
    /// external transform.
    pub fn sharing(mut self, on: bool) -> Self {
        self.sharing = on;
        self
    }

    /// g (default [`Transform::Exp`] with relative β = 20).
    pub fn transform(mut self, t: Transform) -> Self {
        self.transform = t;
        self
    }

    /// Boundary handling (default [`Boundary::Reflect`]).
    pub fn boundary(mut self, b: Boundary) -> Self {
        self.boundary = b;
        self
    }

    /// SIS (default) or SIR.
    pub fn variant(mut self, v: Variant) -> Self {
        self.variant = v;
        self
    }

    /// The most particles the set may hold (SIR only): on reaching it the set
    /// is resampled down to half of it, which bounds memory.
    pub fn capacity(mut self, c: usize) -> Self {
        self.capacity = Some(c);
        self
    }

    /// Minimise costs instead of maximising rewards: values are negated
    /// inside and reported in the caller's sense.
    pub fn minimize(mut self) -> Self {
        self.maximize = false;
        self
    }

    /// The box Θ.
    pub fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    /// The seed.
    pub fn seed_value(&self) -> u64 {
        self.seed
    }

    /// The boundary handling.
    pub fn boundary_kind(&self) -> Boundary {
        self.boundary
    }

    /// L in use.
    pub fn initial_length(&self) -> u64 {
        self.n_explore.unwrap_or(10 * self.bounds.dim() as u64)
    }

    /// Whether rewards are maximised.
    pub fn maximizes(&self) -> bool {
        self.maximize
    }

    /// The transform g.
    pub fn transform_kind(&self) -> Transform {
        self.transform
    }

    /// The schedule.
    pub fn schedule_kind(&self) -> Schedule {
        self.schedule
    }

    /// The variant.
    pub fn variant_kind(&self) -> Variant {
        self.variant
    }

    /// Whether weights are shared within niches.
    pub fn shares(&self) -> bool {
        // The shift adds its offset to every stored value, which may be
        // negative: only transforms without an offset can be divided.
        self.sharing && !matches!(self.transform, Transform::External | Transform::Shift)
    }

    /// The noise scale.
    pub fn noise_scale_kind(&self) -> NoiseScale {
        self.noise_scale
    }

    /// The capacity, if any.
    pub fn capacity_limit(&self) -> Option<usize> {
        self.capacity
    }

    fn build_noise(&self) -> Result<Noise> {
        let d = self.bounds.dim();
        let eps0 = match &self.eps0 {
            Some(e) if e.len() != d => {
                return Err(Error::Length {
                    what: "eps0",
                    expected: d,
                    got: e.len(),
                })
            }
            Some(e) => e.clone(),
            None => (0..d)
                .map(|j| DEFAULT_EPS0_FRACTION * self.bounds.width(j))
                .collect(),
        };
        let decay = self.decay.unwrap_or(match self.noise_scale {
            NoiseScale::Global => DEFAULT_DECAY,
            NoiseScale::Local => DEFAULT_LOCAL_DECAY,
        });
        Noise::new(self.noise_kind, eps0, decay)
    }

    fn validate(&self) -> Result<()> {
        self.schedule.validate()?;
        self.transform.validate()?;
        if let Variant::Sir { ess_threshold, .. } = self.variant {
            if !(ess_threshold > 0.0 && ess_threshold <= 1.0) {
                return Err(Error::InvalidOption {
                    name: "ess_threshold",
                    value: ess_threshold,
                    expected: "in (0, 1]",
                });
            }
        }
        match (self.capacity, self.variant) {
            (Some(c), _) if c < 2 => Err(Error::InvalidOption {
                name: "capacity",
                value: c as f64,
                expected: "at least 2",
            }),
            (Some(c), Variant::Sis) => Err(Error::InvalidOption {
                name: "capacity",
                value: c as f64,
                expected: "unset with variant sis (a capacity needs variant sir)",
            }),
            _ => Ok(()),
        }
    }
}

/// The RLPF optimiser: the particle set, its CDF, and the generator.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Rlpf {
    config: Config,
    noise: Noise,
    particles: ParticleSet,
    // SIR only: the reward each particle is weighted by. Resampled copies
    // carry the mean weight (the equal weights of SIR), expressed as the
    // reward whose weight that is, so later particles weigh on the same scale.
    effective: Vec<f64>,
    // NoiseScale::Local only: each particle's scale and the open asks.
    local: LocalScales,
    // Sharing only: the particles per cell, and each particle's m_i.
    niches: Niches,
    crowding: Vec<u32>,
    cdf: Cdf,
    weighting: Weighting,
    #[cfg_attr(feature = "serde", serde(with = "rng_state"))]
    rng: Xoshiro256PlusPlus,
    trials: u64,
    told: u64,
    best_theta: Vec<f64>,
    best_reward: f64,
    // SIR bookkeeping: tells since, and size after, the last resampling.
    since_resample: usize,
    resampled_len: usize,
    resamplings: u64,
    #[cfg_attr(feature = "serde", serde(skip))]
    scratch: Scratch,
}

// Reused buffers, so that resampling allocates nothing once they have grown.
#[derive(Debug, Clone, Default)]
struct Scratch {
    indices: Vec<usize>,
    // Sharing: (cell key, m) of each particle of the tell in progress.
    cells: Vec<(u64, u32)>,
    particles: Option<ParticleSet>,
}

impl PartialEq for Scratch {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl Rlpf {
    /// Validates the configuration and builds an empty optimiser.
    pub fn new(config: Config) -> Result<Self> {
        config.validate()?;
        let noise = config.build_noise()?;
        let d = config.bounds.dim();
        let cap = config.capacity.unwrap_or(0);
        let sir = matches!(config.variant, Variant::Sir { .. });
        let local = config.noise_scale == NoiseScale::Local;
        Ok(Rlpf {
            noise,
            particles: ParticleSet::with_capacity(d, cap),
            effective: Vec::with_capacity(if sir { cap } else { 0 }),
            local: LocalScales::with_capacity(if local { cap } else { 0 }),
            niches: Niches::default(),
            crowding: Vec::new(),
            cdf: Cdf::with_capacity(cap),
            weighting: Weighting::new(config.transform),
            rng: Xoshiro256PlusPlus::seed_from_u64(config.seed),
            trials: 0,
            told: 0,
            best_theta: Vec::with_capacity(d),
            best_reward: f64::NEG_INFINITY,
            since_resample: 0,
            resampled_len: 0,
            resamplings: 0,
            scratch: Scratch::default(),
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The noise in use (ε0 resolved from the defaults).
    pub fn noise(&self) -> &Noise {
        &self.noise
    }

    /// The dimension d.
    pub fn dim(&self) -> usize {
        self.config.bounds.dim()
    }

    /// Particles in the set.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// Whether no particle was told yet (or all were resampled away).
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// Asks made so far: the paper's trial counter n of the last ask.
    pub fn trials(&self) -> u64 {
        self.trials
    }

    /// Tells accepted so far.
    pub fn told(&self) -> u64 {
        self.told
    }

    /// Resamplings done so far (SIR).
    pub fn resamplings(&self) -> u64 {
        self.resamplings
    }

    /// The particle set (rewards in the internal, maximised sense).
    pub fn particles(&self) -> &ParticleSet {
        &self.particles
    }

    /// The local noise scale of each particle (empty with the global scale).
    pub fn local_scales(&self) -> &[f64] {
        self.local.scales()
    }

    /// The CDF of the weights.
    pub fn cdf(&self) -> &Cdf {
        &self.cdf
    }

    /// θ of particle i.
    pub fn theta(&self, i: usize) -> &[f64] {
        self.particles.theta(i)
    }

    /// R of particle i, in the caller's sense.
    pub fn reward(&self, i: usize) -> f64 {
        self.user(self.particles.rewards()[i])
    }

    /// The (unnormalised) weight g(R_i) of particle i.
    pub fn weight(&self, i: usize) -> f64 {
        // From the reward, not as a difference of prefix sums: a weight below
        // half an ulp of the running sum would read as 0 there.
        match self.config.transform {
            Transform::External => self.cdf.weight(i),
            _ => {
                let m = self.crowding.get(i).map_or(1, |&m| m);
                shared(self.weighting.stored(self.weighted()[i]), m) + self.weighting.offset()
            }
        }
    }

    /// The best particle ever told (θ, R in the caller's sense).
    pub fn best(&self) -> Option<(&[f64], f64)> {
        if self.told == 0 {
            None
        } else {
            Some((&self.best_theta, self.user(self.best_reward)))
        }
    }

    #[inline]
    fn user(&self, r: f64) -> f64 {
        if self.config.maximize {
            r
        } else {
            -r
        }
    }

    fn check_len(&self, what: &'static str, got: usize, expected: usize) -> Result<()> {
        if got == expected {
            Ok(())
        } else {
            Err(Error::Length {
                what,
                expected,
                got,
            })
        }
    }

    /// Lines 4–20 for the next trial: writes θ_n into `theta` (length d).
    /// No allocation. Errors only on a wrong length, or with the
    /// `External` schedule, which needs [`Rlpf::ask_into_with`].
    pub fn ask_into(&mut self, theta: &mut [f64]) -> Result<()> {
        if self.config.schedule == Schedule::External {
            return Err(Error::Unsupported {
                what: "ask with an external schedule",
                needs: "ask_into_with",
            });
        }
        self.check_len("theta", theta.len(), self.dim())?;
        let p = self
            .config
            .schedule
            .p_explore(self.trials + 1, self.config.initial_length());
        self.step(theta, p);
        Ok(())
    }

    /// As [`Rlpf::ask_into`], with P_explore(n) given by the caller.
    pub fn ask_into_with(&mut self, theta: &mut [f64], p_explore: f64) -> Result<()> {
        check_probability(p_explore)?;
        self.check_len("theta", theta.len(), self.dim())?;
        self.step(theta, p_explore);
        Ok(())
    }

    /// One draw of lines 4–20.
    fn step(&mut self, theta: &mut [f64], p_explore: f64) {
        self.trials += 1;
        if self.decide(p_explore) {
            self.explore(theta);
        } else {
            // Lines 14–17: k = ⌈h⁻¹(z)⌉.
            let k = self.cdf.invert(self.rng.random());
            self.exploit(theta, k);
        }
    }

    /// Lines 4–5: v ~ U(0,1); explore if v < P_explore(n), or when there is
    /// nothing to exploit.
    fn decide(&mut self, p_explore: f64) -> bool {
        let v: f64 = self.rng.random();
        self.particles.is_empty() || v < p_explore
    }

    /// Line 7: θ_n ~ U(Θ).
    fn explore(&mut self, theta: &mut [f64]) {
        self.config.bounds.sample_uniform(&mut self.rng, theta);
    }

    /// Lines 18–19: θ_n = θ_k + ε_n, ε_n scaled by particle k's own scale
    /// with the local noise scale.
    fn exploit(&mut self, theta: &mut [f64], k: usize) {
        let local = self.config.noise_scale == NoiseScale::Local;
        let k = if local { self.local.tip(k) } else { k };
        self.noise.perturb(
            &mut self.rng,
            self.particles.theta(k),
            theta,
            self.trials,
            self.config.initial_length(),
            if local { self.local.scale(k) } else { 1.0 },
            &self.config.bounds,
            self.config.boundary,
        );
        if local {
            self.local.asked(theta, k);
        }
    }

    /// `m` asks at once into `thetas` (length m·d, row-major): the trial
    /// counter advances per draw. Under SIR the parents of the exploiting
    /// draws come from the resampling scheme (low variance); under SIS each
    /// is an independent inversion, exactly as `m` single asks.
    pub fn ask_batch_into(&mut self, thetas: &mut [f64], m: usize) -> Result<()> {
        if self.config.schedule == Schedule::External {
            return Err(Error::Unsupported {
                what: "ask with an external schedule",
                needs: "ask_batch_into_with",
            });
        }
        let (l, schedule) = (self.config.initial_length(), self.config.schedule);
        let first = self.trials + 1;
        self.batch(thetas, m, |j| schedule.p_explore(first + j as u64, l))
    }

    /// As [`Rlpf::ask_batch_into`], with P_explore of each draw given (length m).
    pub fn ask_batch_into_with(&mut self, thetas: &mut [f64], p_explore: &[f64]) -> Result<()> {
        p_explore.iter().try_for_each(|&p| check_probability(p))?;
        self.batch(thetas, p_explore.len(), |j| p_explore[j])
    }

    fn batch(&mut self, thetas: &mut [f64], m: usize, p: impl Fn(usize) -> f64) -> Result<()> {
        let d = self.dim();
        self.check_len("thetas", thetas.len(), m.saturating_mul(d))?;
        let resampling = match self.config.variant {
            Variant::Sir { resampling, .. } if !self.particles.is_empty() => resampling,
            _ => {
                for (j, row) in thetas.chunks_exact_mut(d).enumerate() {
                    self.step(row, p(j));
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
            // The scheme drew exactly one parent per exploiting draw.
            match if e { None } else { next.next() } {
                Some(k) => self.exploit(row, k),
                None => self.explore(row),
            }
        }
        self.scratch.indices = parents;
        Ok(())
    }

    /// Lines 23–25: adds the particle ⟨θ, R⟩. θ must lie in the bounds and R
    /// be finite; a rejected tell changes nothing.
    pub fn tell(&mut self, theta: &[f64], reward: f64) -> Result<()> {
        self.tell_all(theta, core::slice::from_ref(&reward), None, false)
    }

    /// Tells `rewards.len()` particles whose θ are the rows of `thetas`
    /// (row-major, length m·d). All are validated first: a rejected batch
    /// changes nothing.
    pub fn tell_batch(&mut self, thetas: &[f64], rewards: &[f64]) -> Result<()> {
        self.tell_all(thetas, rewards, None, true)
    }

    /// Tells with the weight g(R) computed by the caller (the `External`
    /// transform, e.g. a Python callable).
    pub fn tell_weighted(
        &mut self,
        thetas: &[f64],
        rewards: &[f64],
        weights: &[f64],
    ) -> Result<()> {
        self.tell_all(thetas, rewards, Some(weights), true)
    }

    /// Checks θ rows and rewards as `tell_batch` would (lengths, bounds,
    /// finiteness), without changing anything. Lets a caller validate before
    /// computing external weights.
    pub fn check_tell(&self, thetas: &[f64], rewards: &[f64]) -> Result<()> {
        self.check_inputs(thetas, rewards, true)
    }

    fn check_inputs(&self, thetas: &[f64], rewards: &[f64], batch: bool) -> Result<()> {
        let d = self.dim();
        let what = if batch { "thetas" } else { "theta" };
        self.check_len(what, thetas.len(), rewards.len().saturating_mul(d))?;
        let pos = |i: usize| if batch { Some(i) } else { None };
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

    fn tell_all(
        &mut self,
        thetas: &[f64],
        rewards: &[f64],
        weights: Option<&[f64]>,
        batch: bool,
    ) -> Result<()> {
        let m = rewards.len();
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
        if let Some(w) = weights {
            self.check_len("weights", w.len(), m)?;
        }
        if m == 0 {
            return Ok(());
        }
        let pos = |i: usize| if batch { Some(i) } else { None };
        // Validate the weights against a copy of the weighting before changing anything.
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
        let n = self.len();
        // Sharing: each row's m, read without changing the counts (a rejected
        // tell leaves them as they were); rows of a batch that share a cell
        // count the earlier ones.
        let sharing = self.config.shares();
        let mut cells = core::mem::take(&mut self.scratch.cells);
        cells.clear();
        if sharing {
            let b = &self.config.bounds;
            for theta in thetas.chunks_exact(self.dim()) {
                let key = Niches::key(theta, b.low(), self.noise.eps0());
                cells.push((key, self.niches.count(key) + 1));
            }
            if m > 1 {
                let mut order = core::mem::take(&mut self.scratch.indices);
                order.clear();
                order.extend(0..m);
                order.sort_unstable_by_key(|&i| (cells[i].0, i));
                for w in 1..m {
                    let (prev, i) = (order[w - 1], order[w]);
                    if cells[prev].0 == cells[i].0 {
                        cells[i].1 = cells[prev].1 + 1;
                    }
                }
                self.scratch.indices = order;
            }
        }
        let share = |i: usize| cells.get(i).map_or(1, |&(_, m)| m);
        if let Some(w) = weights {
            let total = self.cdf.total() + w.iter().sum::<f64>();
            if !total.is_finite() {
                return Err(Error::InvalidWeight {
                    index: pos(m - 1),
                    reward: rewards[m - 1],
                    weight: total,
                });
            }
        } else if !rebuild {
            // The common case: append tentatively, one g(R) per reward, and roll back on a bad weight.
            let (c, mark) = (weighting.offset(), self.cdf.mark());
            for (i, &r) in rewards.iter().enumerate() {
                let u = shared(weighting.stored(self.user(r)), share(i));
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
            let total = self.cdf.prefix_sums()[n + m - 1] + (n + m) as f64 * c;
            if !total.is_finite() {
                self.cdf.rollback(mark);
                return Err(Error::InvalidWeight {
                    index: pos(m - 1),
                    reward: rewards[m - 1],
                    weight: total,
                });
            }
        } else {
            // New references: every weight changes. Every transform is monotone, so
            // checking each new reward and the extremes covers them all.
            for (i, &r) in rewards.iter().enumerate() {
                weighting
                    .check(pos(i), self.user(r))
                    .map_err(|e| self.user_error(e))?;
            }
            weighting
                .check_range(pos(m - 1))
                .map_err(|e| self.user_error(e))?;
            let old: f64 = self.weighted().iter().map(|&r| weighting.stored(r)).sum();
            let new: f64 = rewards
                .iter()
                .map(|&r| weighting.stored(self.user(r)))
                .sum();
            let total = old + new + (n + m) as f64 * weighting.offset();
            if !total.is_finite() {
                return Err(Error::InvalidWeight {
                    index: pos(m - 1),
                    reward: rewards[m - 1],
                    weight: total,
                });
            }
        }
        // Commit.
        let d = self.dim();
        self.weighting = weighting;
        let sir = matches!(self.config.variant, Variant::Sir { .. });
        let local = self.config.noise_scale == NoiseScale::Local;
        for (i, (theta, &r)) in thetas.chunks_exact(d).zip(rewards).enumerate() {
            let r = self.user(r);
            if local {
                self.local.told(theta, r, self.particles.rewards());
            }
            self.particles.push(theta, r);
            if sir {
                self.effective.push(r);
            }
            if let Some(w) = weights {
                self.cdf.push(w[i]);
            }
            if sharing {
                let m = self.niches.add(cells[i].0);
                debug_assert_eq!(m, cells[i].1);
                self.crowding.push(m);
            }
            if self.told == 0 || r > self.best_reward {
                self.best_reward = r;
                self.best_theta.clear();
                self.best_theta.extend_from_slice(theta);
            }
            self.told += 1;
        }
        self.scratch.cells = cells;
        if rebuild && !external {
            self.rebuild_cdf();
        }
        debug_assert_eq!(self.cdf.len(), self.particles.len());
        self.cdf.set_offset(self.weighting.offset());
        self.since_resample += m;
        if sir {
            self.maybe_resample();
        }
        Ok(())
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

    /// The rewards the weights are computed from.
    fn weighted(&self) -> &[f64] {
        if matches!(self.config.variant, Variant::Sir { .. }) {
            &self.effective
        } else {
            self.particles.rewards()
        }
    }

    fn rebuild_cdf(&mut self) {
        let w = self.weighting;
        let mut cdf = core::mem::take(&mut self.cdf);
        let m = |i: usize| self.crowding.get(i).map_or(1, |&m| m);
        cdf.rebuild(
            self.weighted()
                .iter()
                .enumerate()
                .map(|(i, &r)| shared(w.stored(r), m(i))),
        );
        self.cdf = cdf;
    }

    /// SIR: resample when the set reaches the capacity, or when the effective
    /// sample size falls below the threshold (checked only after half as many
    /// tells as the last resampling kept, which keeps tell amortised O(1)).
    fn maybe_resample(&mut self) {
        let Variant::Sir {
            resampling,
            ess_threshold,
        } = self.config.variant
        else {
            return;
        };
        let n = self.len();
        let target = match self.config.capacity {
            Some(c) if n >= c => c.div_ceil(2),
            _ if self.since_resample >= (self.resampled_len / 2).max(1)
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
        if self.config.noise_scale == NoiseScale::Local {
            self.local.gather(&indices);
        }
        if self.config.shares() {
            // The copies carry the mean weight, unshared; their cells stay crowded.
            self.niches.clear();
            for i in 0..m {
                let key = Niches::key(
                    self.particles.theta(i),
                    self.config.bounds.low(),
                    self.noise.eps0(),
                );
                self.niches.add(key);
            }
            self.crowding.clear();
            self.crowding.resize(m, 1);
        }
        self.scratch.particles = Some(spare);
        self.effective.clear();
        match self.weighting.inverse(mean) {
            Some(r) => {
                self.effective.resize(m, r);
                let rs = &self.effective;
                self.weighting.reset(rs.iter().copied());
                self.rebuild_cdf();
            }
            None => {
                // External transform: the copies keep the mean weight itself.
                self.effective.resize(m, 0.0);
                self.cdf.rebuild(core::iter::repeat_n(mean, m));
            }
        }
        self.cdf.set_offset(self.weighting.offset());
        self.scratch.indices = indices;
        self.since_resample = 0;
        self.resampled_len = m;
        self.resamplings += 1;
    }

    /// Rebuilds what a checkpoint does not store (the CDF's block index).
    #[cfg(feature = "serde")]
    pub(crate) fn reindex(&mut self) {
        self.cdf.reindex();
    }

    /// Whether the state is internally consistent; used after decoding.
    #[cfg(feature = "serde")]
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
        if self.effective.len() != if sir { n } else { 0 } {
            return bad("effective rewards do not match the particle count");
        }
        if !self.local.is_consistent(
            self.particles.rewards(),
            self.config.noise_scale == NoiseScale::Local,
        ) {
            return bad("local noise scales do not match the particle count");
        }
        let crowding = if self.config.shares() { n } else { 0 };
        if self.crowding.len() != crowding
            || self.crowding.contains(&0)
            || !self.niches.is_consistent()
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
        if !self.effective.iter().all(|r| r.is_finite()) {
            return bad("an effective reward is not finite");
        }
        // The shift's offset comes from the observed minimum: a minimum above
        // a weighted reward would make that weight negative after a tell.
        if self.config.transform != Transform::External
            && !self.weighted().iter().all(|&r| self.weighting.covers(r))
        {
            return bad("a reward lies outside the transform's observed range");
        }
        if (self.told > 0 && self.best_theta.len() != d) || self.told < n as u64 && !sir {
            return bad("best particle or counters are inconsistent");
        }
        // 2^62 trials would take millennia; more is corruption, and would
        // overflow on the next ask.
        if self.trials > 1 << 62 || self.told > 1 << 62 {
            return bad("counters are out of range");
        }
        if self.told > 0 && !(b.contains(&self.best_theta) && self.best_reward.is_finite()) {
            return bad("the best particle lies outside the bounds or has a non-finite reward");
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

/// The generator as its 32 state bytes, which `from_seed` restores exactly
/// (rand_xoshiro's own serde support would pull in serde's std feature).
#[cfg(feature = "serde")]
mod rng_state {
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(rng: &Xoshiro256PlusPlus, s: S) -> Result<S::Ok, S::Error> {
        rng.state().serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Xoshiro256PlusPlus, D::Error> {
        <[u8; 32]>::deserialize(d).map(Xoshiro256PlusPlus::from_seed)
    }
}

/// A stored weight divided by its niche's count m; unshared where the
/// division would underflow to 0 (subnormal weights), so it stays > 0.
#[inline]
fn shared(u: f64, m: u32) -> f64 {
    let w = u / m as f64;
    if w > 0.0 {
        w
    } else {
        u
    }
}

fn check_probability(p: f64) -> Result<()> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(Error::InvalidOption {
            name: "p_explore",
            value: p,
            expected: "a probability in [0, 1]",
        })
    }
}
