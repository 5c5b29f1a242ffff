//! Algorithm 1 (RLPF) as an ask/tell object.
//!
//! `ask` is lines 4–20 (choose exploration or particle-filter sampling and
//! produce θ_n; `rlpf/ask.rs`), the caller runs the trial (lines 21–22),
//! `tell` is lines 23–25 (add the particle; `rlpf/tell.rs`). The SIR
//! variant adds a resampling step after `tell` (section 5; `rlpf/sir.rs`).
//! The options and their defaults are in [`config`]; the checks of a
//! restored state in `rlpf/restore.rs`.
//!
//! # Example: the embedded loop
//! A fixed `capacity` bounds memory; `ask_into` and `tell` allocate nothing
//! once the set has reached it.
//! ```
//! # fn run_trial(theta: &[rlpf::Real]) -> rlpf::Real {
//! #     1000.0 - rlpf::Real::min((theta[0] + 25.0).abs(), (theta[0] - 25.0).abs()).powi(2)
//! # }
//! # fn main() -> Result<(), rlpf::Error> {
//! let cfg = rlpf::Config::new(&[(-50.0, 50.0), (-50.0, 50.0)])?
//!     .seed(7)
//!     .n_explore(400)
//!     .variant(rlpf::Variant::sir(rlpf::Resampling::Systematic))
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

mod ask;
pub mod config;
#[cfg(feature = "serde")]
mod restore;
mod sir;
mod tell;

use crate::real::Real;
use alloc::vec::Vec;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

pub use config::{
    Config, Variant, DEFAULT_DECAY, DEFAULT_EPS0_FRACTION, DEFAULT_ESS_THRESHOLD,
    DEFAULT_EXPLORE_PER_DIM, DEFAULT_LOCAL_DECAY, DEFAULT_SHARING,
};

use crate::cdf::Cdf;
use crate::error::{Error, Result};
use crate::history::{History, HistoryView};
use crate::lineage::{Lineages, Search};
use crate::local_scale::LocalScales;
use crate::niche::Sharing;
use crate::noise::Noise;
use crate::particles::ParticleSet;
use crate::transform::{Transform, Weighting};
use sir::Sir;

/// The RLPF optimiser: the particle set, its CDF, and the generator.
///
/// State that only one option uses lives in an `Option` that is `Some`
/// exactly under that option: `sir` under [`Variant::Sir`], `local` under
/// [`NoiseScale::Local`](crate::NoiseScale::Local) (with [`Search::Particles`]), `lineages` under
/// [`Search::Lineages`], `sharing` when [`Config::shares`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Rlpf {
    config: Config,
    noise: Noise,
    particles: ParticleSet,
    cdf: Cdf,
    weighting: Weighting,
    #[cfg_attr(feature = "serde", serde(with = "rng_state"))]
    rng: Xoshiro256PlusPlus,
    trials: u64,
    told: u64,
    best: Option<Best>,
    sir: Option<Sir>,
    local: Option<LocalScales>,
    lineages: Option<Lineages>,
    sharing: Option<Sharing>,
    history: History,
    #[cfg_attr(feature = "serde", serde(skip))]
    scratch: Scratch,
}

/// The best particle ever told, kept apart from the set (SIR may resample it
/// away). Its reward is in the internal, maximised sense.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Best {
    theta: Vec<Real>,
    reward: Real,
}

// Reused buffers, so that resampling allocates nothing once they have grown.
#[derive(Debug, Clone, Default)]
struct Scratch {
    indices: Vec<usize>,
    // Sharing: (cell key, m) of each particle of the tell in progress.
    cells: Vec<(u64, u32)>,
    particles: Option<ParticleSet>,
    // L, once asked for: λ0 takes a logarithm, and every ask needs L.
    initial_length: Option<u64>,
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
        Ok(Rlpf {
            noise,
            particles: ParticleSet::new(config.bounds.dim()),
            cdf: Cdf::new(),
            weighting: Weighting::new(config.transform),
            rng: Xoshiro256PlusPlus::seed_from_u64(config.seed),
            trials: 0,
            told: 0,
            best: None,
            sir: config.is_sir().then(Sir::default),
            local: config.has_local_scales().then(LocalScales::default),
            lineages: (config.search == Search::Lineages)
                .then(|| Lineages::new(config.covariance, config.sigma0, config.first_point())),
            sharing: config.shares().then(Sharing::default),
            history: History::default(),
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
        self.sir.as_ref().map_or(0, |s| s.resamplings)
    }

    /// The particle set (rewards in the internal, maximised sense).
    pub fn particles(&self) -> &ParticleSet {
        &self.particles
    }

    /// What the asks did, over the trials: per bin of trials, how many
    /// explored (lines 4–7) and the σ of the last lineage drawn from, in at
    /// most [`history::BINS`](crate::history::BINS) bins (see [`history`](crate::history)).
    pub fn history(&self) -> HistoryView<'_> {
        self.history.view(self.trials)
    }

    /// The local noise scale of each particle (empty with the global scale).
    pub fn local_scales(&self) -> &[Real] {
        self.local.as_ref().map_or(&[], |l| l.scales())
    }

    /// With [`Search::Lineages`]: lineages founded and retired so far, and
    /// of the running one (the one exploitation samples; while none runs,
    /// the best founder) the step size σ (a fraction of the width),
    /// population λ, tip reward (in the caller's sense) and the mean of its
    /// search distribution (the tip, for a founder).
    pub fn lineages(&self) -> Option<((u64, u64), Option<(Real, u32, Real, Vec<Real>)>)> {
        self.lineages.as_ref().map(|l| {
            let live = l
                .summary()
                .map(|(s, n, r, m)| (s, n, self.user(r), m.to_vec()));
            (l.counts(), live)
        })
    }

    /// The CDF of the weights.
    pub fn cdf(&self) -> &Cdf {
        &self.cdf
    }

    /// θ of particle i.
    pub fn theta(&self, i: usize) -> &[Real] {
        self.particles.theta(i)
    }

    /// R of particle i, in the caller's sense.
    pub fn reward(&self, i: usize) -> Real {
        self.user(self.particles.rewards()[i])
    }

    /// The (unnormalised) weight g(R_i) of particle i.
    pub fn weight(&self, i: usize) -> Real {
        // From the reward, not as a difference of prefix sums: a weight below
        // half an ulp of the running sum would read as 0 there.
        match self.config.transform {
            Transform::External => self.cdf.weight(i),
            _ => {
                shared(self.weighting.stored(self.weighted()[i]), self.crowding(i))
                    + self.weighting.offset()
            }
        }
    }

    /// The best particle ever told (θ, R in the caller's sense).
    pub fn best(&self) -> Option<(&[Real], Real)> {
        self.best
            .as_ref()
            .map(|b| (b.theta.as_slice(), self.user(b.reward)))
    }

    /// A reward between the caller's sense and the internal, maximised one
    /// (the map is its own inverse).
    #[inline]
    fn user(&self, r: Real) -> Real {
        if self.config.maximize {
            r
        } else {
            -r
        }
    }

    /// The rewards the weights are computed from: under SIR the effective
    /// rewards of the resampled copies, else the particles' own.
    fn weighted(&self) -> &[Real] {
        match &self.sir {
            Some(sir) => &sir.effective,
            None => self.particles.rewards(),
        }
    }

    /// Particle i's niche count m_i (1 without sharing).
    fn crowding(&self, i: usize) -> u32 {
        self.sharing.as_ref().map_or(1, |s| s.crowding[i])
    }

    /// Recomputes every prefix sum from the weighted rewards.
    fn rebuild_cdf(&mut self) {
        let w = self.weighting;
        let mut cdf = core::mem::take(&mut self.cdf);
        cdf.rebuild(
            self.weighted()
                .iter()
                .enumerate()
                .map(|(i, &r)| shared(w.stored(r), self.crowding(i))),
        );
        self.cdf = cdf;
    }
}

/// The most asks, and the most tells, one optimiser takes: 2^62, which
/// would take millennia. A call that would pass it is refused, so every
/// counter a valid call leaves is one a checkpoint may hold.
pub const MAX_COUNT: u64 = 1 << 62;

/// Refuses `m` more asks or tells (`what`) beyond [`MAX_COUNT`].
fn check_count(what: &'static str, count: u64, m: usize) -> Result<()> {
    match count.checked_add(m as u64) {
        Some(total) if total <= MAX_COUNT => Ok(()),
        _ => Err(Error::Unsupported {
            what,
            needs: "a new optimiser (at most 2^62 in all)",
        }),
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<()> {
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

/// A stored weight divided by its niche's count m; unshared where the
/// division would underflow to 0 (subnormal weights), so it stays > 0.
#[inline]
fn shared(u: Real, m: u32) -> Real {
    let w = u / m as Real;
    if w > 0.0 {
        w
    } else {
        u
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
