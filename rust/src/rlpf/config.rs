//! The options of Algorithm 1 and their defaults.
//!
//! Every default of the crate is a constant or a `Default` impl, here or in
//! the module of its concept, and each setter links it rather than restating
//! it: [`DEFAULT_EXPLORE_PER_DIM`], [`DEFAULT_FLOOR`], [`DEFAULT_EPS0_FRACTION`],
//! [`DEFAULT_DECAY`], [`DEFAULT_LOCAL_DECAY`], [`DEFAULT_BETA`],
//! [`DEFAULT_RELATIVE_BETA`], [`DEFAULT_POWER`], [`DEFAULT_ESS_THRESHOLD`], [`DEFAULT_SHARING`] and the
//! `Default` impls of [`Schedule`], [`NoiseKind`], [`NoiseScale`], [`Covariance`],
//! [`Transform`], [`Boundary`], [`Variant`] and [`Resampling`]. The Python
//! binding exports the same values and lets the crate decide every default.

use crate::real::Real;
use alloc::vec::Vec;

use crate::bounds::Bounds;
use crate::error::{Error, Result};
use crate::lineage::{Covariance, Search, MAX_SIGMA, SIGMA0};
use crate::local_scale::NoiseScale;
use crate::noise::{Boundary, Noise, NoiseKind};
use crate::resample::Resampling;
#[allow(unused_imports)] // linked from the docs
use crate::schedule::{Schedule, DEFAULT_FLOOR};
#[allow(unused_imports)] // linked from the docs
use crate::transform::{Transform, DEFAULT_BETA, DEFAULT_POWER, DEFAULT_RELATIVE_BETA};

/// The default L per dimension: the initial exploration phase is 10·d trials.
pub const DEFAULT_EXPLORE_PER_DIM: u64 = 10;
/// The default fraction of each dimension's width used for ε0.
pub const DEFAULT_EPS0_FRACTION: Real = 0.05;
/// The default noise decay λ with the paper's global noise scale.
pub const DEFAULT_DECAY: Real = 0.999;
/// The default noise decay λ with the local noise scale: none, the local
/// scale refines each mode by itself.
pub const DEFAULT_LOCAL_DECAY: Real = 1.0;
/// The default ESS threshold of the SIR variant: resample when ESS < n/2.
pub const DEFAULT_ESS_THRESHOLD: Real = 0.5;
/// Sharing is on by default ([`crate::niche`]).
pub const DEFAULT_SHARING: bool = true;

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
        ess_threshold: Real,
    },
}

impl Variant {
    /// SIR with `resampling` and [`DEFAULT_ESS_THRESHOLD`].
    pub fn sir(resampling: Resampling) -> Self {
        Variant::Sir {
            resampling,
            ess_threshold: DEFAULT_ESS_THRESHOLD,
        }
    }
}

/// Options of Algorithm 1, built from the bounds; validated by
/// [`Rlpf::new`](crate::Rlpf::new).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Config {
    pub(crate) bounds: Bounds,
    pub(crate) seed: u64,
    pub(crate) n_explore: Option<u64>,
    pub(crate) x0: Option<Vec<Real>>,
    pub(crate) sigma0: Real,
    pub(crate) schedule: Schedule,
    pub(crate) noise_kind: NoiseKind,
    pub(crate) eps0: Option<Vec<Real>>,
    pub(crate) decay: Option<Real>,
    pub(crate) noise_scale: NoiseScale,
    pub(crate) search: Search,
    pub(crate) covariance: Covariance,
    pub(crate) sharing: bool,
    pub(crate) transform: Transform,
    pub(crate) boundary: Boundary,
    pub(crate) variant: Variant,
    pub(crate) capacity: Option<usize>,
    pub(crate) maximize: bool,
}

impl Config {
    /// Defaults for the box Θ given as `[(low, high), ...]`; see each setter.
    pub fn new(bounds: &[(Real, Real)]) -> Result<Self> {
        Ok(Self::from_bounds(Bounds::new(bounds)?))
    }

    /// Defaults for a validated box.
    pub fn from_bounds(bounds: Bounds) -> Self {
        Config {
            bounds,
            seed: 0,
            n_explore: None,
            x0: None,
            sigma0: SIGMA0,
            schedule: Schedule::default(),
            noise_kind: NoiseKind::default(),
            eps0: None,
            decay: None,
            noise_scale: NoiseScale::default(),
            search: Search::default(),
            covariance: Covariance::default(),
            sharing: DEFAULT_SHARING,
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

    /// L, the length of the initial exploration phase (default: see
    /// [`Config::initial_length`]).
    pub fn n_explore(mut self, l: u64) -> Self {
        self.n_explore = Some(l);
        self
    }

    /// θ_1, the first trial asked (default: the box's centre with the
    /// lineages' default initial phase, else a uniform draw): a start the
    /// caller knows, such as a policy trained before. With the
    /// lineages the first run starts there once it is told, as CMA-ES starts
    /// from its x0; the other draws of its batch, or of an initial phase of
    /// `n_explore` trials, found the restarts. It must have length d and lie
    /// in the box.
    pub fn x0(mut self, x0: &[Real]) -> Self {
        self.x0 = Some(x0.to_vec());
        self
    }

    /// σ0 of the lineages' first run, a fraction of each dimension's width
    /// in (0, 1] (default [`SIGMA0`], which the restarts keep): with
    /// [`Config::x0`] a small σ0 searches near a start the caller trusts,
    /// while the restarts stay global. The particle search has no runs.
    pub fn sigma0(mut self, sigma0: Real) -> Self {
        self.sigma0 = sigma0;
        self
    }

    /// P_explore(n) (default [`Schedule::default`]: the initial phase, then
    /// [`DEFAULT_FLOOR`]).
    pub fn schedule(mut self, s: Schedule) -> Self {
        self.schedule = s;
        self
    }

    /// Gaussian or uniform noise (default [`NoiseKind::default`]).
    pub fn noise(mut self, kind: NoiseKind) -> Self {
        self.noise_kind = kind;
        self
    }

    /// ε0, the same in every dimension (default [`DEFAULT_EPS0_FRACTION`] of
    /// each dimension's width).
    pub fn eps0(mut self, eps0: Real) -> Self {
        self.eps0 = Some(alloc::vec![eps0; self.bounds.dim()]);
        self
    }

    /// ε0 per dimension.
    pub fn eps0_per_dim(mut self, eps0: &[Real]) -> Self {
        self.eps0 = Some(eps0.to_vec());
        self
    }

    /// λ, the noise decay per trial (default [`DEFAULT_LOCAL_DECAY`] with the
    /// local noise scale, [`DEFAULT_DECAY`] with the global one).
    pub fn decay(mut self, decay: Real) -> Self {
        self.decay = Some(decay);
        self
    }

    /// A local scale per particle on top of the paper's ε_n, or the paper's
    /// global schedule alone ([`crate::local_scale`]; default
    /// [`NoiseScale::default`]).
    pub fn noise_scale(mut self, s: NoiseScale) -> Self {
        self.noise_scale = s;
        self
    }

    /// How exploitation picks and perturbs a parent: a particle through the
    /// CDF of g(R) (the paper's), or the best lineage with its own CMA-ES
    /// ([`crate::lineage`]; default [`Search::default`], the lineages).
    pub fn search(mut self, s: Search) -> Self {
        self.search = s;
        self
    }

    /// The shape of each lineage's covariance C, full or diagonal
    /// ([`Covariance`]; default [`Covariance::default`], full). Only with
    /// [`Search::Lineages`].
    pub fn covariance(mut self, c: Covariance) -> Self {
        self.covariance = c;
        self
    }

    /// The paper's Algorithm 1 as published: the global noise schedule
    /// ε_n = ε0·λ^(n−L−1) with the defaults [`DEFAULT_EPS0_FRACTION`] and
    /// [`DEFAULT_DECAY`], no sharing, exploitation over every particle. The
    /// other options keep their defaults.
    pub fn paper(bounds: &[(Real, Real)]) -> Result<Self> {
        Ok(Self::new(bounds)?
            .search(Search::Particles)
            .noise_scale(NoiseScale::Global)
            .sharing(false))
    }

    /// Divide each weight by the crowding of its cell of width ε0 when it is
    /// told ([`crate::niche`]; default [`DEFAULT_SHARING`]). Not with the
    /// shift or the external transform.
    pub fn sharing(mut self, on: bool) -> Self {
        self.sharing = on;
        self
    }

    /// g (default [`Transform::default`]).
    pub fn transform(mut self, t: Transform) -> Self {
        self.transform = t;
        self
    }

    /// Boundary handling (default [`Boundary::default`]).
    pub fn boundary(mut self, b: Boundary) -> Self {
        self.boundary = b;
        self
    }

    /// SIS or SIR (default [`Variant::default`]).
    pub fn variant(mut self, v: Variant) -> Self {
        self.variant = v;
        self
    }

    /// The most particles the set may hold (SIR only; default none): on
    /// reaching it the set is resampled down to half of it, which bounds
    /// memory.
    pub fn capacity(mut self, c: usize) -> Self {
        self.capacity = Some(c);
        self
    }

    /// Minimise costs instead of maximising rewards (default: maximise):
    /// values are negated inside and reported in the caller's sense.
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

    /// The noise distribution.
    pub fn noise_kind(&self) -> NoiseKind {
        self.noise_kind
    }

    /// The boundary handling.
    pub fn boundary_kind(&self) -> Boundary {
        self.boundary
    }

    /// L in use: as given (L uniform draws, the first of them [`Config::x0`]
    /// when given), or [`DEFAULT_EXPLORE_PER_DIM`]·d with the particle
    /// search, and 1 with the lineages: their first trial, `x0` or else the
    /// box's centre, where the first run starts (see [`crate::lineage`]);
    /// exploration then founds the lineages of the restarts.
    pub fn initial_length(&self) -> u64 {
        self.n_explore.unwrap_or(match self.search {
            Search::Particles => DEFAULT_EXPLORE_PER_DIM * self.bounds.dim() as u64,
            Search::Lineages => 1,
        })
    }

    /// The first trial, when it is not a uniform draw, written into `out`
    /// (length d): [`Config::x0`] if given, else with the lineages' default
    /// initial phase the box's centre ([`Config::initial_length`]). False
    /// when the first trial is a uniform draw, as in Algorithm 1. The
    /// lineages' first run starts from it once told ([`crate::lineage`]).
    pub(crate) fn first_trial(&self, out: &mut [Real]) -> bool {
        if let Some(x0) = &self.x0 {
            out.copy_from_slice(x0);
        } else if self.search == Search::Lineages && self.n_explore.is_none() {
            self.bounds.centre(out);
        } else {
            return false;
        }
        true
    }

    /// [`Config::first_trial`] as a new vector.
    pub(crate) fn first_point(&self) -> Option<Vec<Real>> {
        let mut point = alloc::vec![0.0; self.bounds.dim()];
        self.first_trial(&mut point).then_some(point)
    }

    /// The first trial given ([`Config::x0`]), if any.
    pub fn x0_value(&self) -> Option<&[Real]> {
        self.x0.as_deref()
    }

    /// The first run's σ0 ([`Config::sigma0`]).
    pub fn sigma0_value(&self) -> Real {
        self.sigma0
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

    /// Whether this is the SIR variant.
    pub fn is_sir(&self) -> bool {
        matches!(self.variant, Variant::Sir { .. })
    }

    /// Whether weights are shared within niches.
    pub fn shares(&self) -> bool {
        // The shift adds its offset to every stored value, which may be
        // negative: only transforms without an offset can be divided.
        self.sharing && !matches!(self.transform, Transform::External | Transform::Shift)
    }

    /// The search.
    pub fn search_kind(&self) -> Search {
        self.search
    }

    /// The shape of each lineage's covariance.
    pub fn covariance_kind(&self) -> Covariance {
        self.covariance
    }

    /// Whether each particle carries a local noise scale.
    pub fn has_local_scales(&self) -> bool {
        self.search == Search::Particles && self.noise_scale == NoiseScale::Local
    }

    /// The noise scale.
    pub fn noise_scale_kind(&self) -> NoiseScale {
        self.noise_scale
    }

    /// The capacity, if any.
    pub fn capacity_limit(&self) -> Option<usize> {
        self.capacity
    }

    pub(crate) fn build_noise(&self) -> Result<Noise> {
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

    pub(crate) fn validate(&self) -> Result<()> {
        self.schedule.validate()?;
        if let Some(x0) = &self.x0 {
            let d = self.bounds.dim();
            if x0.len() != d {
                return Err(Error::Length {
                    what: "x0",
                    expected: d,
                    got: x0.len(),
                });
            }
            // The test every told θ passes, named for the option.
            self.bounds.check(None, x0).map_err(|e| match e {
                Error::ThetaOutOfBounds {
                    dim,
                    value,
                    low,
                    high,
                    ..
                } => Error::OutOfBounds {
                    name: "x0",
                    dim,
                    value,
                    low,
                    high,
                },
                e => e,
            })?;
        }
        self.transform.validate()?;
        if self.covariance != Covariance::Full && self.search != Search::Lineages {
            return Err(Error::Unsupported {
                what: "a diagonal covariance",
                needs: "the lineage search",
            });
        }
        // Checked with either search: a checkpoint's value must be one that
        // could have been set.
        if !(self.sigma0 > 0.0 && self.sigma0 <= MAX_SIGMA) {
            return Err(Error::InvalidOption {
                name: "sigma0",
                value: self.sigma0,
                expected: "in (0, 1], a fraction of each width",
            });
        }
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
                value: c as Real,
                expected: "at least 2",
            }),
            (Some(c), Variant::Sis) => Err(Error::InvalidOption {
                name: "capacity",
                value: c as Real,
                expected: "unset with variant sis (a capacity needs variant sir)",
            }),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every default, field by field: a new field fails to compile here
    /// until its default is asserted.
    #[test]
    fn every_default() {
        let Config {
            bounds,
            seed,
            n_explore,
            x0,
            sigma0,
            schedule,
            noise_kind,
            eps0,
            decay,
            noise_scale,
            search,
            covariance,
            sharing,
            transform,
            boundary,
            variant,
            capacity,
            maximize,
        } = Config::new(&[(0.0, 2.0), (-1.0, 1.0), (0.0, 10.0)]).unwrap();
        assert_eq!(bounds.dim(), 3);
        assert_eq!(seed, 0);
        assert_eq!(n_explore, None);
        assert_eq!(x0, None);
        assert_eq!(sigma0, SIGMA0);
        assert_eq!(SIGMA0, 0.2);
        assert_eq!(
            schedule,
            Schedule::Initial {
                floor: DEFAULT_FLOOR
            }
        );
        assert_eq!(DEFAULT_FLOOR, 0.02);
        assert_eq!(noise_kind, NoiseKind::Gaussian);
        assert_eq!(eps0, None);
        assert_eq!(decay, None);
        assert_eq!(noise_scale, NoiseScale::Local);
        assert_eq!(search, Search::Lineages);
        assert_eq!(covariance, Covariance::Full);
        assert_eq!(sharing, DEFAULT_SHARING);
        assert!(DEFAULT_SHARING);
        assert_eq!(
            transform,
            Transform::Exp {
                beta: DEFAULT_BETA,
                relative: true
            }
        );
        assert_eq!(transform, Transform::EXP);
        assert_eq!(DEFAULT_BETA, 20.0);
        assert!(DEFAULT_RELATIVE_BETA);
        assert_eq!(Transform::POWER, Transform::Power { p: DEFAULT_POWER });
        assert_eq!(DEFAULT_POWER, 2.0);
        assert_eq!(boundary, Boundary::Reflect);
        assert_eq!(variant, Variant::Sis);
        assert_eq!(
            Variant::sir(Resampling::default()),
            Variant::Sir {
                resampling: Resampling::Systematic,
                ess_threshold: 0.5
            }
        );
        assert_eq!(DEFAULT_ESS_THRESHOLD, 0.5);
        assert_eq!(capacity, None);
        assert!(maximize);
    }

    #[test]
    fn resolved_defaults() {
        let cfg = Config::new(&[(0.0, 2.0), (-1.0, 1.0), (0.0, 10.0)]).unwrap();
        assert_eq!(
            cfg.clone().search(Search::Particles).initial_length(),
            3 * DEFAULT_EXPLORE_PER_DIM
        );
        assert_eq!(cfg.initial_length(), 1);
        assert_eq!(DEFAULT_EXPLORE_PER_DIM, 10);
        let noise = cfg.build_noise().unwrap();
        assert_eq!(noise.eps0(), &[0.1, 0.1, 0.5]);
        assert_eq!(DEFAULT_EPS0_FRACTION, 0.05);
        assert_eq!(noise.decay(), DEFAULT_LOCAL_DECAY);
        assert_eq!(DEFAULT_LOCAL_DECAY, 1.0);
        let global = cfg.noise_scale(NoiseScale::Global).build_noise().unwrap();
        assert_eq!(global.decay(), DEFAULT_DECAY);
        assert_eq!(DEFAULT_DECAY, 0.999);
    }

    #[test]
    fn invalid_combinations() {
        let cfg = || Config::new(&[(0.0, 1.0)]).unwrap();
        assert!(cfg().capacity(8).validate().is_err());
        assert!(cfg()
            .variant(Variant::sir(Resampling::Residual))
            .capacity(1)
            .validate()
            .is_err());
        assert!(cfg()
            .variant(Variant::sir(Resampling::Residual))
            .capacity(2)
            .validate()
            .is_ok());
        let bad = Variant::Sir {
            resampling: Resampling::Systematic,
            ess_threshold: 0.0,
        };
        assert!(cfg().variant(bad).validate().is_err());
        assert!(cfg().eps0_per_dim(&[0.1, 0.1]).build_noise().is_err());
        let diagonal = cfg().covariance(Covariance::Diagonal);
        assert!(diagonal.clone().validate().is_ok());
        assert!(diagonal.search(Search::Particles).validate().is_err());
        for bad in [0.0, -0.1, 1.5, Real::NAN] {
            assert!(cfg().sigma0(bad).validate().is_err(), "{bad}");
        }
        assert!(cfg().sigma0(1.0).validate().is_ok());
    }
}
