//! Lineages: a CMA-ES with restarts on every mode the search refines.
//!
//! With [`Search::Lineages`] the exploitation step of Algorithm 1 (lines
//! 14–19: pick a parent through the inverted CDF, perturb it) picks a
//! *lineage* and draws from its search distribution. Every particle that no
//! open ask claims as a child (each uniform draw of exploration, and any θ
//! the caller tells on its own) founds a lineage whose *tip* is that
//! particle. Every child stays in the particle set, so `modes()`, the archive
//! and the paper's counts see every trial; the tip is the best of them.
//!
//! - **Selection.** Exploitation samples the running lineage with the best
//!   tip: one run at a time, as in IPOP-CMA-ES, for one trial per ask and
//!   for batches up to 2λ (one generation takes the whole batch). A batch
//!   larger than that runs several lineages at once, each with its own
//!   generation. Batches smaller than λ round the generation to whole
//!   batches: one that would carry it further past λ than it is short of λ
//!   ends it first (batches of 10 at λ = 12, d = 20, make generations of 10,
//!   not 20: 0.501 → 0.563 of the bbob ECDF at d = 20, against CMA-ES
//!   IPOP's 0.531). When none runs, the next starts from a waiting founder
//!   drawn by the rank of its tip with the CMA-ES log-rank weights
//!   ln(n + ½) − ln i: restarts favour what exploration found best without
//!   all starting in the one basin where the best founders crowd. Pressure
//!   that is invariant to every monotone transform of the reward, where
//!   weights over every particle let thousands of near-equal particles
//!   dilute it. (Sharing the draws among the three best tips, 64/28/8%,
//!   cost 1.6× CMA-ES's evaluations on the 20-D sphere and 0.17 of the bbob
//!   ECDF at d = 20: a population run needs its draws in a row.)
//! - **The first run starts at the box's centre.** The search's first trial
//!   is the centre of the box ([`crate::Config::x0`] when given, and the
//!   first run's σ0 [`crate::Config::sigma0`]; the default initial phase is
//!   that one trial: [`crate::Config::initial_length`]; one the caller sets
//!   is uniform draws), and the first run starts from it once it is told,
//!   also when it was asked in a batch whose other draws are founders too,
//!   where CMA-ES practice puts its mean when it is given none (optuna's
//!   `CmaEsSampler`, nevergrad): for an optimum anywhere in the box it is
//!   the start nearest to it on average, and for a linear policy it is the
//!   zero policy, around which one generation tries every direction.
//!   Exploration founds the lineages of the restarts. (Started from a
//!   founder drawn by rank among λ0 uniform draws, the restarts' rule, the
//!   first run needed 162 episodes of CartPole-v1 to reach 500, median of 100
//!   seeds, against 130 from the centre and CMA-ES's 100; bbob at 1000·d in
//!   batches of 10, three seeds × 15 instances, reached 0.825 / 0.754 /
//!   0.686 / 0.622 / 0.543 at d = 2 / 3 / 5 / 10 / 20 against 0.829 / 0.759
//!   / 0.698 / 0.631 / 0.555 from the centre, and at d = 20 f15–f19 0.282
//!   against 0.305 and f20–f24 0.235 against 0.247, CMA-ES IPOP's 0.298 and
//!   0.241. With the centre first but the first run drawn by rank from the
//!   founders of the first batch: 0.824 / 0.760 / 0.689 / 0.629 / 0.548,
//!   f20–f24 at d = 20 0.212.)
//! - **Search distribution.** A lineage starts when it is first drawn: a
//!   (μ/μ_w, λ)-CMA-ES (Hansen 2016, "The CMA evolution strategy: a
//!   tutorial", the default constants) with its mean at the tip. Its
//!   children are told in any order and any batch: each told child joins
//!   the current generation with its step y = (x − m)/σ measured from the
//!   mean *now*, its Mahalanobis length clipped to √d + 2d/(d + 2) as for an
//!   injected solution (Hansen 2011, "Injecting external solutions into
//!   CMA-ES"), so a child asked before the last update moves the mean no
//!   more than a sample would. A sample that leaves the box is drawn
//!   again, up to [`RESAMPLES`] draws in all, as `cmaes` does (it redraws
//!   up to 100 times, then clips): the distribution then learns from points
//!   it evaluated, not from reflections of points far outside, whose
//!   rewards say little about them. (Reflected at once, the Weierstrass
//!   function f16 of bbob at 1000·d, three seeds × 15 instances, reached
//!   0.82 / 0.52 / 0.35 of its targets at d = 3 / 5 / 10; redrawn, 0.96 /
//!   0.85 / 0.50, and the whole suite 0.739 / 0.654 / 0.593 → 0.748 /
//!   0.684 / 0.617. With a hundred draws the linear slope f5 at d = 20,
//!   instances 1–3, reached 0.82 of its targets instead of all. Optima on
//!   the bounds seemed to pay for redrawing: the CEC 2013 five-uneven-peak
//!   trap, whose two optima are its bounds, had 0.96 of them found over 40
//!   seeds instead of all, and 0.950 after the shift of the restarts below,
//!   until a converged run's mode was recorded where the run converged
//!   rather than at its tip (`Lineage::converged`): all of them since.) When
//!   every draw leaves the box, as for a mean against a bound in several
//!   coordinates, the last is reflected, and x
//!   is the sample itself (the ask keeps it), so a mean against a bound is
//!   not pushed off it by children folded inwards, as in a CMA-ES that
//!   handles bounds by a transformation (pycma's `BoundTransform`).
//!   Otherwise x is the child's θ. (Measured from the reflected θ, the
//!   linear slope f5, optimal in a corner, reached 0.07–0.34 of its
//!   targets; from the sample, all of them.) Once λ children
//!   are told, the mean, the paths, C (rank-one and rank-μ) and σ
//!   (cumulative step-size adaptation) are updated and C is refactored
//!   (Cholesky, C = AAᵀ). Non-elitist: a lucky noisy draw is one of λ ranks,
//!   not a tip the search cannot leave. With [`Covariance::Diagonal`] C is
//!   diagonal (sep-CMA-ES), its variances learned (d + 2)/3 times as fast,
//!   and A their square roots: every step above is O(d). On bbob at 1000·d
//!   (15 instances) it reaches 0.630 of the separable functions' targets at
//!   d = 20 against the full C's 0.624, but 0.208 of the ill-conditioned
//!   ones' against 0.870, whose axes are rotated; on Pendulum-v1's MLP (d =
//!   41, 1000 trials, about 60 generations) its runs reach the swing-up in 9
//!   of 10 seeds against 6, and in 22 of 30 against 17
//!   (`benches/results/bbob/covariance`, `benches/results/gym_bench.md`,
//!   `gym_pendulum_30.md`). So C is full by default. (A full C with
//!   diagonal acceleration, after dd-CMA-ES, Akimoto & Hansen 2020: C =
//!   D·R·D, the scales D learned at sep-CMA-ES's rates, R by the full C's
//!   update and kept a correlation matrix. One trial per ask, seeds 0–2, it
//!   reached 10⁻⁸ on the separable 10-D ellipsoid in 2,300–2,500 trials
//!   instead of 4,000–4,300, and on the rotated one in 3,900–4,500 as
//!   before. But bbob at 1000·d, three seeds × 15 instances, fell from
//!   0.829 / 0.759 / 0.698 / 0.631 / 0.555 at d = 2 / 3 / 5 / 10 / 20 to
//!   0.819 / 0.757 / 0.691 / 0.616 / 0.542, f15–f19 at d = 10 from 0.380
//!   to 0.328, below CMA-ES IPOP's 0.356: on rugged functions the scales
//!   shrink early. With it in the first run alone: 0.831 / 0.755 / 0.691 /
//!   0.620 / 0.543. CartPole-v1 needed 117 episodes over 100 seeds instead
//!   of 130, and Acrobot-v1 reached −147 over 30 seeds instead of −149,
//!   both within the seeds' intervals.)
//! - **Restarts** (BIPOP, Hansen 2009, "Benchmarking a BI-population CMA-ES
//!   on the BBOB-2009 function testbed"). A lineage retires when its step
//!   has collapsed (σ times the longest axis of C below [`TOL_X`] of the
//!   width), when its generations' best rewards have stayed within [`TOL_F`]
//!   of the tip's magnitude for 10 + ⌈30d/λ⌉ generations, when C's condition
//!   exceeds [`MAX_COND`], or when its tip has not improved for
//!   120 + ⌈30d/λ⌉ generations. Its tip stays a particle, and its share of
//!   the effort passes to the next best lineage and to exploration, which
//!   keeps founding new ones. The first run has λ0 = 4 + ⌊3 ln d⌋ and
//!   σ0 = [`crate::Config::sigma0`] (default [`SIGMA0`]), and its trials count as the small regime's, as pycma's
//!   BIPOP counts them; then each start takes the regime that has spent fewer
//!   trials so far (but see the duplicates below): the large one doubles λ
//!   from λ0 at each of its starts (IPOP: Auger & Hansen 2005, the population
//!   that smooths Rastrigin-like landscapes) with σ0 = [`SIGMA0`]; the small
//!   one draws λ = ⌊λ0·(λ_L/(2λ0))^(U²)⌋ and σ0 = [`SIGMA0`]·10^(−2U), U ~
//!   U(0,1) (many short local searches, the ones that find separate modes). So
//!   the first doubled population follows the first run at once. (Counted as
//!   large, the first run's trials bought the small regime as many again
//!   before any doubled population: bbob's ECDF at 1000·d, three seeds, was
//!   0.004–0.018 lower at d = 2, 3, 5, 10, and the step ellipsoid f7 at d = 10
//!   reached 0.37 of its targets instead of 0.70.) A large run that ends
//!   (converged, flat or unable to catch up) with its mode (where it would be
//!   recorded: `Lineage::converged`) within [`DUPLICATE_SIGMA`] of the
//!   width of a converged mode at least as good found nothing the search did
//!   not have: each one raises the small regime's share by one part, up to
//!   [`DUPLICATE_SHIFT`], so the large regime starts only once the small one
//!   has spent k times its trials, k = 1 + those runs. A landscape of many
//!   good optima, where large runs keep converging to found ones, then spends
//!   its restarts on the local searches that find the others, while one where
//!   large runs keep finding better optima (Rastrigin-like) keeps the even
//!   split. A large run is never retired as a duplicate on its way (below): it
//!   may pass a mode on its way to a better one. (At the CEC 2013 budgets the
//!   large runs took three fifths of Shubert's and Vincent's trials, half of
//!   them as duplicates. Over 40 seeds, with both rules, 0.964 of Shubert's
//!   optima were found instead of 0.931, 0.996 of Vincent's instead of 0.947,
//!   and 0.950 of the Five-uneven-peak trap's instead of 0.963; bbob at
//!   1000·d, three seeds, 0.826 / 0.754 / 0.685 / 0.622 instead of 0.825 /
//!   0.748 / 0.684 / 0.617 at d = 2, 3, 5, 10, the Schaffer functions f17 and
//!   f18 at d = 3 0.863 and 0.726 of their targets instead of 0.783 and 0.668,
//!   and at 10⁴·d 0.951 / 0.899 / 0.868 instead of 0.936 / 0.889 / 0.840 at d
//!   = 2, 3, 5. With the shift alone, large runs still retired as duplicates:
//!   Shubert 0.975, Vincent 0.996, bbob at 1000·d 0.826 / 0.749 / 0.685 /
//!   0.618. A fixed 2:1 split gave Shubert and Vincent 0.968 and 0.985 but
//!   cost bbob's f15–f19 at d = 5, 10⁴·d, instances 1–3, 0.773 → 0.627 of
//!   their targets. The adaptive split of NBIPOP-aCMA-ES, Loshchilov 2013,
//!   which gives twice the trials to the regime whose run last raised the best
//!   reward, lets on the CEC niching functions, whose optima are equal, the
//!   large regime that reaches one first keep the budget: Shubert 0.89 and
//!   Vincent 0.84 of their optima over 20 seeds, against 0.92 and 0.96 then.)
//! - **Runs that cannot catch up.** Once a run has a full window of
//!   generations (as for the flat test), it retires when the most its
//!   rewards can still reach is below another lineage's tip: the window's
//!   best plus the larger of twice ([`DOMINATED_MARGIN`]) the improvement a
//!   geometric convergence at the window's rate has still to come, and the
//!   window's range. A local search in a worse basin then stops after about
//!   a window rather than refining its optimum to [`TOL_X`], and its trials
//!   go to the next runs. Its tip is no converged mode (founders are not
//!   tested against it). (Shubert 2D, 18 optima among 760: 0.87 of them
//!   found at the CEC budget, 40 seeds, before, 0.93 after; bbob at 1000·d,
//!   three seeds, +0.006 / +0.001 / +0.006 / +0.002 at d = 2 / 3 / 5 / 10,
//!   most of it on f20–f24. With the range alone a run approaching an
//!   optimum at the bound slowly retired short of it; with the series
//!   alone, runs to optima as good as the best did.)
//! - **Founders in a basin already found** (the hill-valley test of
//!   HillVallEA, Maree et al. 2018). Once some run has converged, a founder
//!   drawn to start is first *probed*: the points [`PROBES`] of the way from
//!   its tip to the nearest converged mode's are asked one at a time, and
//!   one whose reward is below both the founder's and the mode's is a valley
//!   between them: the founder starts, and a small run from it starts with
//!   σ0 at most [`VALLEY_SIGMA`] of its distance to the valley, so that its
//!   first steps stay in the founder's basin rather than falling into the
//!   mode's. If none is, the founder lies in that
//!   mode's basin and retires without a run, unless the next run is a large
//!   one, which searches far beyond its founder's basin. Founders land in
//!   basins in proportion to their volume, so without the test small basins
//!   beside large ones are rarely started (Vincent 2D, 36 optima whose
//!   basins differ 30-fold in width: 21–24 optima found at the CEC budget,
//!   28–35 with the test, and 32–36 with the bound on σ0, seeds 0–9). A
//!   probe is a particle and founds no lineage; it costs at
//!   most five trials per founder, against the hundreds of a run, and
//!   probes take at most a fifth of the trials the runs have had, so a
//!   landscape of one basin, where every founder fails, still restarts.
//! - **Duplicates.** A small run whose tip comes within [`DUPLICATE_STEPS`]
//!   of its steps of a converged mode's tip at least as good, once its steps
//!   are below [`DUPLICATE_SIGMA`] of the width, retires without counting as
//!   a mode: each mode is refined once. A large run does not (see the
//!   restarts). At most [`MAX_LIVE`] lineages are live; a new one beyond
//!   that displaces the worst (but never the first trial before the first
//!   run starts from it).
//!
//! A child is matched to its lineage through the θ it was asked with, as in
//! [`crate::local_scale`].
//!
//! Cost: O(d²) per ask (A·z; up to [`RESAMPLES`] A·z for a child drawn
//! outside the box) and O(d) per tell: a child's step has the length of its
//! z in C's metric, kept from its ask, so only a child clipped into the box
//! or told after its generation ended has it solved for through A (O(d²)).
//! O(λd² + d³) per generation
//! of λ ≥ 4 + ⌊3 ln d⌋ tells (the covariance update and its Cholesky factor;
//! O(MAX_LIVE + d/λ) for the ceiling's test against the other tips);
//! O(MAX_LIVE) when a tip changes (the ranking). With a diagonal C, O(d) per
//! ask and tell and O(λd) per generation. Memory: O(d) per lineage
//! that has not started (and two for its probe), 2d² + (λ + 3)d + 2λ words
//! for one that has (C and A; mean and paths; the generation's steps, their
//! lengths and rewards; (λ + 5)d + 2λ with a diagonal C), and seven words
//! per open ask, plus d for one whose sample was reflected.

use crate::real::{self, Real};
use alloc::boxed::Box;
use alloc::collections::VecDeque;
use alloc::vec::Vec;
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;

use crate::bounds::Bounds;
use crate::noise::{reflect, Boundary};

/// How exploitation picks and perturbs a parent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Search {
    /// A particle drawn in proportion to g(R) through the CDF of every
    /// particle, perturbed by the noise (the paper's Algorithm 1, with the
    /// noise scale of [`crate::NoiseScale`]).
    Particles,
    /// The lineage of the best tip, sampled from its own CMA-ES
    /// distribution, restarted BIPOP-style (this module): the default, for
    /// what it finds per trial (the README's bbob, multimodal and Gymnasium
    /// benchmarks).
    #[default]
    Lineages,
}

/// The shape of each lineage's search distribution, C.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Covariance {
    /// A full C, every correlation between coordinates learned: 2d² words
    /// per run, O(d²) per ask and O(λd² + d³) per generation (the default).
    #[default]
    Full,
    /// A diagonal C (sep-CMA-ES: Ros & Hansen 2008, "A simple modification
    /// in CMA-ES achieving linear time and space complexity"): one variance
    /// per coordinate, learned (d + 2)/3 times as fast (c1 and cμ both
    /// scaled, cμ capped at 1 − c1): C and A take 2d words instead of 2d²,
    /// an ask is O(d) and a generation O(λd). For large d, or a budget of
    /// few generations: it cannot turn to a valley across the axes, but it
    /// learns the scales along them in fewer generations.
    Diagonal,
}

/// The most live lineages at once.
pub const MAX_LIVE: usize = 64;
/// The initial step size of the large regime, a fraction of each width.
pub const SIGMA0: Real = 0.2;
/// A step below this fraction of the width retires the lineage: 10⁻¹², or
/// 10⁻⁶ with the feature `f32`, whose ulp is 1.2·10⁻⁷ of a value (10⁻¹² of
/// the width is no step at all for a θ of the width's magnitude, and the run
/// would retire only by the other rules); 10⁻⁶ is about ten ulps.
pub const TOL_X: Real = if cfg!(feature = "f32") { 1e-6 } else { 1e-12 };
/// A range of rewards below this fraction of the tip's is flat: 10⁻¹², or
/// 10⁻⁶ (about ten ulps) with the feature `f32`, for the reason of [`TOL_X`].
pub const TOL_F: Real = if cfg!(feature = "f32") { 1e-6 } else { 1e-12 };
/// A covariance whose condition number exceeds this retires the lineage:
/// 10¹⁴, or 10⁷ with the feature `f32`. In f64 (ε = 2.2·10⁻¹⁶) 10¹⁴ is far
/// below 1/ε; in f32 (ε = 1.2·10⁻⁷) it is far beyond, where C's smallest
/// axis is lost in the rounding of its largest and the factor fails, so
/// f32 retires at about 1/ε = 8.4·10⁶ instead (axis ratios of 3·10³, not
/// 10⁷). Lower would retire runs on problems conditioned that much as C
/// learns their shape: 10⁶ stops one of the ellipsoid test's runs at 10⁻³.
pub const MAX_COND: Real = if cfg!(feature = "f32") { 1e7 } else { 1e14 };
/// The large regime doubles λ at most this many times (λ ≤ 256·λ0).
pub const MAX_DOUBLINGS: u32 = 8;
/// A lineage within this many of its steps of a better mode is a duplicate…
pub const DUPLICATE_STEPS: Real = 3.0;
/// …once its step is below this fraction of the width.
pub const DUPLICATE_SIGMA: Real = 0.01;
/// Each large run that ends at a converged mode at least as good raises the
/// small regime's share of the restarts' trials by one part, up to this
/// many: from 1:1 to at most 4:1 (see the module). (Measured with large runs
/// retired as duplicates, Shubert and Vincent 2D at the CEC 2013 budgets, 40
/// seeds: with 2, 0.969 and 0.993 of their optima; 3, 0.975 and 0.996; 7,
/// 0.975 and 0.995. bbob at 1000·d and 10⁴·d the same for 2 and 3.)
pub const DUPLICATE_SHIFT: u64 = 3;
/// A run whose rewards, projected on, stay below another lineage's tip
/// retires (see the module and `Run::ceiling`): the projection adds the
/// larger of this many times the improvement a geometric convergence still
/// has to come and the window's range (once). (A margin of 1 gave peak
/// ratios within 0.003 of these on the CEC 2013 niching functions, 40
/// seeds; the larger margin is the safer.)
pub const DOMINATED_MARGIN: Real = 2.0;
/// A child drawn outside the box is drawn again, up to this many draws in
/// all, before the last is reflected (see the module).
pub const RESAMPLES: usize = 10;
/// The most open asks remembered, as in [`crate::local_scale::MAX_PENDING`].
pub const MAX_PENDING: usize = 1 << 12;

// σ beyond the box's width only folds steps back at the bounds.
pub(crate) const MAX_SIGMA: Real = 1.0;

/// The squared distance between `a` and `b` in units of each width.
fn distance2(a: &[Real], b: &[Real], bounds: &Bounds) -> Real {
    (0..a.len())
        .map(|k| {
            let u = (a[k] - b[k]) / bounds.width(k);
            u * u
        })
        .sum()
}

/// The coordinate a sample asks: itself inside [lo, hi], reflected into it
/// outside.
fn fold(x: Real, lo: Real, hi: Real) -> Real {
    if x >= lo && x <= hi {
        x
    } else {
        reflect(x, lo, hi).clamp(lo, hi)
    }
}

/// The default population λ0 = 4 + ⌊3 ln d⌋.
pub fn default_population(d: usize) -> u32 {
    4 + (3.0 * real::log(d.max(1) as Real)) as u32
}

/// One lineage: its tip and, once started, its CMA-ES.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Lineage {
    id: u64,
    tip: Vec<Real>,
    // In the internal, maximised sense.
    reward: Real,
    // Boxed: a waiting founder costs its tip and three words, not a run.
    run: Option<Box<Run>>,
    probe: Probe,
}

impl Lineage {
    /// The mode a converged run found: its tip, or, if its mean ended more
    /// than [`DUPLICATE_SIGMA`] of the width from the tip, the mean (in the
    /// box) with the best reward of its last generation. A run that leaves
    /// its founder's basin (a large one, or a small one whose founder was
    /// the best point of a basin it did not converge in) keeps as its tip a
    /// point of that basin; recorded there, the mode would retire every later
    /// founder of that basin as already found. (The CEC 2013 Five-uneven-peak
    /// trap: a large run from a founder at 29.6 converged to the local peak
    /// at 22.5 with its tip at 29.87, and the founders beside the global
    /// optimum at 30 that came after were all retired by their probes.)
    fn converged(self, bounds: &Bounds) -> (Vec<Real>, Real) {
        let Some(run) = self
            .run
            .filter(|r| distance2(&r.mean, &self.tip, bounds) > DUPLICATE_SIGMA * DUPLICATE_SIGMA)
        else {
            return (self.tip, self.reward);
        };
        // The history ends with the last generation's best and worst.
        let best = run.history.iter().rev().nth(1).copied();
        let mean = (run.mean.iter().enumerate())
            .map(|(k, &m)| m.clamp(bounds.low()[k], bounds.high()[k]))
            .collect();
        (mean, best.unwrap_or(self.reward))
    }
}

/// Where a waiting founder is in its hill-valley test against the nearest
/// converged mode (see the module).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) enum Probe {
    /// Not tested yet, or every point so far was above the floor: the index
    /// into [`PROBES`] of the next point.
    Untested(u8),
    /// The point [`PROBES`]`[k]` is asked; a reward below the floor (the
    /// worse of the founder's and the mode's) is a valley.
    Pending(Real, u8),
    /// A valley was found, or the founder starts a large run: it may start,
    /// a small run with σ0 at most this fraction of the width (see
    /// [`VALLEY_SIGMA`]; [`MAX_SIGMA`] when no valley bounds it).
    Passed(Real),
}

/// A founder that passed the hill-valley test starts a small run with σ0 at
/// most this fraction of its distance to the valley point (a fraction of
/// the width): the valley is outside its basin, and a step of that size
/// would leave it for the mode's. Measured on the CEC 2013 Vincent and
/// Shubert functions at their budgets, the share of optima found at 10⁻⁴
/// (40 seeds; 20 for the three middle rows): 1/4 0.958 and 0.869; 1/8 0.978
/// and 0.85 (one Shubert run at 0.44); 1/2 0.931 and 0.864; 1 0.939 and
/// 0.883; no bound 0.885 and 0.879. On Shubert a larger step can leave a
/// local optimum's basin for a global one; on Vincent every optimum is
/// global. bbob's ECDF moves by less than 0.003 at every d.
pub const VALLEY_SIGMA: Real = 0.25;

/// The points of the hill-valley test, as fractions of the way from the
/// founder to the mode, in the order they are asked.
pub const PROBES: [Real; 5] = [0.5, 0.25, 0.75, 0.125, 0.875];

// The generation of a probe's open ask (no run reaches it: counts stop at 2⁶²).
const PROBE: u64 = u64::MAX;

/// What one exploitation ask of the lineages did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Drawn {
    /// A sample of the running lineage with this σ.
    Sampled(Real),
    /// A point of a founder's hill-valley test.
    Probed,
    /// Every lineage retired just now: a uniform draw.
    Explored,
}

/// A (μ/μ_w, λ)-CMA-ES in the coordinates θ/width.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Run {
    mean: Vec<Real>,
    sigma: Real,
    lambda: u32,
    large: bool,
    // Whether C is diagonal ([`Covariance::Diagonal`]).
    diagonal: bool,
    // C, row-major d×d (its d variances, if diagonal); its lower Cholesky
    // factor A (the d standard deviations) is derived from it (recomputed on
    // restore, not stored).
    c: Vec<Real>,
    #[cfg_attr(feature = "serde", serde(skip))]
    a: Vec<Real>,
    p_sigma: Vec<Real>,
    p_c: Vec<Real>,
    // The steps (d each) and rewards of the children told this generation,
    // and its children asked but not told yet.
    ys: Vec<Real>,
    rs: Vec<Real>,
    // Each step's squared length in C's metric, ‖A⁻¹y‖², known when it is
    // told (for its clip) and read again by the negative weights: ‖z‖² for
    // a step to the sample m + σ·A·z drawn, which is A⁻¹y to rounding, so
    // stored, not recomputed.
    norms: Vec<Real>,
    open: u64,
    generation: u64,
    // The best and the worst reward of each of the last generations, oldest
    // first.
    history: VecDeque<Real>,
    // The tip's reward at the last update, and generations since it rose.
    last: Real,
    stalled: u64,
}

/// The live lineages, their ranking, the open asks and the restart regimes.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Lineages {
    // The shape of C of each run this starts, and the first run's σ0
    // (`Config::sigma0`) and founder: the first trial when it is not a
    // uniform draw (`Config::first_trial`: x0, or the box's centre).
    covariance: Covariance,
    first_sigma: Real,
    first: Option<Vec<Real>>,
    live: Vec<Lineage>,
    // The index into `live` of the best tip.
    best: Option<usize>,
    next_id: u64,
    pending: VecDeque<Open>,
    founded: u64,
    retired: u64,
    started: u64,
    // Starts of the large regime after the first, and the trials told to
    // each regime (large, small).
    doublings: u32,
    spent: [u64; 2],
    // The probes asked (see `probe`).
    probes: u64,
    // Large runs that ended at a converged mode at least as good (see
    // `next_is_large`).
    large_duplicates: u64,
    // The modes of the last lineages retired as converged (at most MAX_LIVE;
    // see `Lineage::converged`), for the duplicate and hill-valley tests.
    done: VecDeque<(Vec<Real>, Real)>,
    // Boxed: inline it would grow every optimiser, the particle search's
    // too, by its size, and the firmware's stack by a copy of it per frame
    // an optimiser moves through.
    #[cfg_attr(feature = "serde", serde(skip))]
    scratch: Box<Scratch>,
}

use crate::hash::theta_key as key;

/// An open ask of a lineage.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Open {
    // The key of the θ asked, its lineage's id and generation.
    key: u64,
    id: u64,
    generation: u64,
    // The sample m + σ·A·z before it was reflected into the box, if it was:
    // the point the update measures the child's step to (see the module).
    sample: Option<Box<[Real]>>,
    // ‖z‖², the step's squared length in C's metric, if the step is measured
    // to that sample (θ inside the box, or the sample kept).
    z2: Option<Real>,
}

// The scratch buffers are not state.
impl PartialEq for Lineages {
    fn eq(&self, o: &Self) -> bool {
        self.covariance == o.covariance
            && self.first_sigma == o.first_sigma
            && self.first == o.first
            && self.live == o.live
            && self.best == o.best
            && self.next_id == o.next_id
            && self.pending == o.pending
            && self.founded == o.founded
            && self.retired == o.retired
            && self.started == o.started
            && self.doublings == o.doublings
            && self.spent == o.spent
            && self.probes == o.probes
            && self.large_duplicates == o.large_duplicates
            && self.done == o.done
    }
}

impl Default for Lineages {
    /// Full C, and the first run's σ0 the restarts' [`SIGMA0`].
    fn default() -> Self {
        Lineages::new(Covariance::default(), SIGMA0, None)
    }
}

impl Lineages {
    /// No lineage yet; each run will have a C of this shape, and the first
    /// σ0 = `first_sigma` and, once told, the founder `first` if given.
    pub(crate) fn new(covariance: Covariance, first_sigma: Real, first: Option<Vec<Real>>) -> Self {
        Lineages {
            covariance,
            first_sigma,
            first,
            live: Vec::new(),
            best: None,
            next_id: 0,
            pending: VecDeque::new(),
            founded: 0,
            retired: 0,
            started: 0,
            doublings: 0,
            spent: [0; 2],
            probes: 0,
            large_duplicates: 0,
            done: VecDeque::new(),
            scratch: Box::default(),
        }
    }

    /// The shape of C of each run, the first run's σ0 and founder (checked
    /// against the configuration on restore).
    #[cfg(feature = "serde")]
    pub(crate) fn options(&self) -> (Covariance, Real, Option<&[Real]>) {
        (self.covariance, self.first_sigma, self.first.as_deref())
    }

    /// σ0 of the next run in the large regime: the first run's, or
    /// [`SIGMA0`] for a restart.
    fn sigma0(&self) -> Real {
        if self.started == 0 {
            self.first_sigma
        } else {
            SIGMA0
        }
    }

    /// Lineages founded and retired so far.
    pub(crate) fn counts(&self) -> (u64, u64) {
        (self.founded, self.retired)
    }

    /// The running lineage's (or, while none runs, the best founder's) step
    /// size σ (a fraction of the width; the σ of the large regime, for one
    /// not started), population λ, tip reward (internal sense) and the mean
    /// of its distribution (the tip, for one not started).
    pub(crate) fn summary(&self) -> Option<(Real, u32, Real, &[Real])> {
        self.best
            .or_else(|| self.best_where(|l| l.run.is_none()))
            .map(|i| {
                let l = &self.live[i];
                match &l.run {
                    Some(run) => (run.sigma, run.lambda, l.reward, &run.mean[..]),
                    None => (
                        self.sigma0(),
                        default_population(l.tip.len()),
                        l.reward,
                        &l.tip[..],
                    ),
                }
            })
    }

    /// Whether exploitation has a lineage to draw.
    pub(crate) fn can_exploit(&self) -> bool {
        !self.live.is_empty()
    }

    /// The lineages waiting to start, by tip, best first (ties: the older
    /// first).
    fn ranked(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.live.len())
            .filter(|&i| {
                let l = &self.live[i];
                l.run.is_none() && !matches!(l.probe, Probe::Pending(..))
            })
            .collect();
        order.sort_by(|&a, &b| self.by_tip(a, b));
        order
    }

    /// The order of the tips: the better first, ties to the older lineage.
    fn by_tip(&self, a: usize, b: usize) -> core::cmp::Ordering {
        let (x, y) = (&self.live[a], &self.live[b]);
        y.reward.total_cmp(&x.reward).then(x.id.cmp(&y.id))
    }

    /// The live lineage with the best tip among those `keep` accepts.
    fn best_where(&self, keep: impl Fn(&Lineage) -> bool) -> Option<usize> {
        (0..self.live.len())
            .filter(|&i| keep(&self.live[i]))
            .min_by(|&a, &b| self.by_tip(a, b))
    }

    /// Lines 14–19 with lineages: writes a sample of the best lineage's
    /// distribution, m + σ·A·z per dimension scaled by the
    /// width, into `out` (or a point of a founder's hill-valley test, before
    /// it starts, or a uniform draw if every lineage retired just now).
    ///
    /// `left` is the asks of its batch still to come, itself included (1
    /// for a single ask): a batch that would carry the running
    /// generation further past λ than it is short of λ (and that finds at
    /// least half of λ told, none out) ends the generation first, so that
    /// generations round to whole batches (batches of 10 at λ = 12 make
    /// generations of 10, not 20).
    pub(crate) fn ask<R: Rng + ?Sized>(
        &mut self,
        rng: &mut R,
        out: &mut [Real],
        bounds: &Bounds,
        boundary: Boundary,
        left: u64,
    ) -> Drawn {
        // Lines 14–17: the running lineage with the best tip, its generation
        // ended first if λ children are in; once 2λ are out, the next one
        // with room, or a new run, so that a batch larger than 2λ runs
        // several lineages at once (see the module).
        let pick = loop {
            let Some(b) = self.best else {
                match self.founder(rng) {
                    Some(f) if self.probe(f, out, bounds) => return Drawn::Probed,
                    Some(f) => break self.begin(f, rng),
                    None => {
                        // Every lineage retired just now: this draw explores.
                        bounds.sample_uniform(rng, out);
                        return Drawn::Explored;
                    }
                }
            };
            let (told, open, lambda) = self.live[b].run.as_ref().map_or((0, 0, 0), |r| {
                (r.rs.len() as u64, r.open, u64::from(r.lambda))
            });
            let rounded = open == 0
                && told >= lambda.div_ceil(2).max(2)
                && (2 * told).saturating_add(left) > 2 * lambda;
            if (told >= lambda || rounded) && self.conclude(b, bounds) {
                continue;
            }
            if told + open < 2 * lambda {
                break b;
            }
            if let Some(k) = self.with_room() {
                break k;
            }
            match self.founder(rng) {
                Some(f) if self.probe(f, out, bounds) => return Drawn::Probed,
                Some(f) => break self.begin(f, rng),
                None => break b,
            }
        };
        let d = out.len();
        let lin = &self.live[pick];
        let Some(run) = &lin.run else {
            return Drawn::Explored;
        };
        let work = &mut self.scratch.work;
        // x = m + σ·A·z (in work[d..], z in work[..d]), drawn again while it
        // leaves the box, at most RESAMPLES times in all (see the module).
        let mut inside = false;
        work.clear();
        work.resize(2 * d, 0.0);
        // The product picked once, before the redraws: a test of the shape
        // inside them cost the full C's asks 25–57 instructions (Callgrind,
        // d = 10), a call through the pointer none.
        let mul = if run.diagonal {
            diagonal_mul
        } else {
            lower_mul
        };
        for _ in 0..RESAMPLES {
            let (z, xs) = work.split_at_mut(d);
            z.iter_mut().for_each(|v| *v = rng.sample(StandardNormal));
            mul(&run.a, z, xs);
            inside = true;
            let boxed = bounds.low().iter().zip(bounds.high());
            for ((x, &m), (&lo, &hi)) in xs.iter_mut().zip(&run.mean).zip(boxed) {
                *x = m + run.sigma * (hi - lo) * *x;
                inside &= *x >= lo && *x <= hi;
            }
            if inside {
                break;
            }
        }
        // The sample stands as drawn unless some coordinate of it cannot be
        // folded to θ, or is clipped, and θ stands for it.
        let mut drawn = inside || boundary != Boundary::Clip;
        if inside {
            // θ is the sample itself: nothing to fold, no sample to keep.
            out.copy_from_slice(&work[d..]);
        } else {
            let boxed = bounds.low().iter().zip(bounds.high());
            for (((o, sample), &m), (&lo, &hi)) in
                out.iter_mut().zip(&mut work[d..]).zip(&run.mean).zip(boxed)
            {
                let mut x = *sample;
                if !(x >= lo && x <= hi) {
                    x = match boundary {
                        Boundary::Clip => x.clamp(lo, hi),
                        _ if x.is_finite() => reflect(x, lo, hi),
                        _ => x.clamp(lo, hi),
                    };
                }
                *o = if x.is_nan() { m } else { x }.clamp(lo, hi);
                if fold(*sample, lo, hi).to_bits() != o.to_bits() {
                    // Not a point that folds to θ (not finite, or a box too
                    // narrow or too wide to reflect in): the θ asked stands for it.
                    *sample = *o;
                    drawn = false;
                }
            }
        }
        let entry = Open {
            key: key(out),
            id: lin.id,
            generation: run.generation,
            // Kept where some coordinate was reflected (a clipped one is
            // measured from the θ asked, as it stands for its sample above).
            sample: (!inside && boundary != Boundary::Clip && work[d..] != out[..])
                .then(|| work[d..].into()),
            z2: drawn.then(|| work[..d].iter().map(|v| v * v).sum()),
        };
        self.open(entry);
        match self.live[pick].run.as_mut() {
            Some(run) => {
                run.open += 1;
                Drawn::Sampled(run.sigma)
            }
            None => Drawn::Explored,
        }
    }

    /// Room for a whole generation (2λ children) in each running lineage's
    /// buffers, and for its update, so that its tells do not grow them (see
    /// `Rlpf::try_reserve`); a new run still allocates its own.
    pub(crate) fn try_reserve(&mut self) -> crate::Result<()> {
        // Room for `total` elements in all (`try_reserve` counts beyond the length).
        fn room<T>(v: &mut Vec<T>, total: usize, what: &'static str) -> crate::Result<()> {
            crate::error::reserve(v, total.saturating_sub(v.len()), what)
        }
        let (mut work, mut children) = (0, 0);
        for run in self.live.iter_mut().filter_map(|l| l.run.as_deref_mut()) {
            let (d, n) = (run.mean.len(), 2 * run.lambda as usize);
            room(&mut run.ys, n * d, "lineage steps")?;
            room(&mut run.rs, n, "lineage rewards")?;
            room(&mut run.norms, n, "lineage steps")?;
            let h = 2 * flat_generations(d, run.lambda) as usize;
            let more = h.saturating_sub(run.history.len());
            let memory = |_| crate::Error::Memory {
                what: "lineage rewards",
                elements: more,
            };
            run.history.try_reserve(more).map_err(memory)?;
            // An ask's z and x, the update's sums (2d + d(d + 1)/2, or 3d
            // for a diagonal C), its factor (d², or d).
            work = work.max(if run.diagonal {
                3 * d
            } else {
                (2 * d + d * (d + 1) / 2).max(d * d)
            });
            children = children.max(n);
        }
        let scratch = &mut self.scratch;
        room(&mut scratch.work, work, "lineage update")?;
        room(&mut scratch.order, children, "lineage update")?;
        room(&mut scratch.w, children, "lineage update")
    }

    /// Remembers an open ask, forgetting the oldest beyond [`MAX_PENDING`].
    fn open(&mut self, entry: Open) {
        if self.pending.len() == MAX_PENDING {
            // A forgotten ask of the current generation is no longer awaited;
            // a founder whose probe is forgotten may start.
            if let Some(o) = self.pending.pop_front() {
                self.close(o.id, o.generation);
                if o.generation == PROBE {
                    if let Some(l) = self.live.iter_mut().find(|l| l.id == o.id) {
                        l.probe = Probe::Passed(MAX_SIGMA);
                    }
                }
            }
        }
        self.pending.push_back(entry);
    }

    /// Whether the next run starts in the large regime: the first, and then
    /// whenever the small regime has spent at least k times the large
    /// regime's trials, k = 1 + the large runs that ended at a converged mode
    /// at least as good, at most 1 + [`DUPLICATE_SHIFT`] (see the module).
    fn next_is_large(&self) -> bool {
        let k = 1 + self.large_duplicates.min(DUPLICATE_SHIFT);
        self.started == 0 || self.spent[1] >= self.spent[0].saturating_mul(k)
    }

    /// Asks into `out` the next point of waiting founder `f`'s hill-valley
    /// test against the nearest converged mode (see the module); false, with
    /// nothing asked, if it has passed or no mode has converged.
    fn probe(&mut self, f: usize, out: &mut [Real], bounds: &Bounds) -> bool {
        let Probe::Untested(next) = self.live[f].probe else {
            return false;
        };
        // Probes take at most a fifth of the trials the runs have had, so a
        // landscape of one basin, where every founder fails, still restarts.
        if 5 * self.probes >= self.spent[0] + self.spent[1] {
            return false;
        }
        let tip = &self.live[f].tip;
        let Some(((mode, r), _)) = self.nearest_mode(tip, bounds) else {
            return false;
        };
        let a = PROBES[usize::from(next)];
        for k in 0..out.len() {
            out[k] = (tip[k] + a * (mode[k] - tip[k])).clamp(bounds.low()[k], bounds.high()[k]);
        }
        let floor = r.min(self.live[f].reward);
        self.live[f].probe = Probe::Pending(floor, next);
        self.probes += 1;
        let entry = Open {
            key: key(out),
            id: self.live[f].id,
            generation: PROBE,
            sample: None,
            z2: None,
        };
        self.open(entry);
        true
    }

    /// The converged mode nearest to `theta` (the first of equals), with its
    /// squared distance in units of each width.
    fn nearest_mode(&self, theta: &[Real], bounds: &Bounds) -> Option<(&(Vec<Real>, Real), Real)> {
        self.done
            .iter()
            .map(|m| (m, distance2(&m.0, theta, bounds)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// A probe of lineage `j` told with reward `r`: a valley passes the
    /// founder; otherwise the next point is tested, and after the last the
    /// founder is the mode's basin again: it retires, unless the next run is
    /// a large one, which searches beyond its founder's basin.
    fn probed(&mut self, j: usize, r: Real, bounds: &Bounds) {
        let Probe::Pending(floor, k) = self.live[j].probe else {
            return;
        };
        self.live[j].probe = if r < floor {
            // The valley lies outside the founder's basin: a small run keeps
            // its first steps well inside that distance.
            let near = self
                .nearest_mode(&self.live[j].tip, bounds)
                .map_or(Real::INFINITY, |(_, d2)| d2);
            let cap = VALLEY_SIGMA * PROBES[usize::from(k)] * real::sqrt(near);
            // (No distance at all is a noisy reward at the mode itself.)
            Probe::Passed(if cap > 0.0 {
                real::fmin(cap, MAX_SIGMA)
            } else {
                MAX_SIGMA
            })
        } else if self.next_is_large() && usize::from(k) + 1 == PROBES.len() {
            Probe::Passed(MAX_SIGMA)
        } else if usize::from(k) + 1 < PROBES.len() {
            Probe::Untested(k + 1)
        } else {
            self.live.swap_remove(j);
            self.retired += 1;
            self.rank();
            return;
        };
    }

    /// A new run at `tip` in the regime [`Self::next_is_large`] picks (the
    /// first with λ0 and σ0, counted as small: see the module).
    fn start<R: Rng + ?Sized>(&mut self, rng: &mut R, tip: &[Real]) -> Run {
        let d = tip.len();
        let base = default_population(d);
        let first = self.started == 0;
        let large = self.next_is_large();
        let (lambda, sigma) = if large {
            if !first {
                self.doublings = (self.doublings + 1).min(MAX_DOUBLINGS);
            }
            (base << self.doublings, self.sigma0())
        } else {
            let u: Real = rng.random();
            let ratio = (base << self.doublings) as Real / (2.0 * base as Real);
            let lambda = (base as Real * real::pow(ratio, u * u)) as u32;
            (lambda.max(2), SIGMA0 * real::pow(10.0, -2.0 * u))
        };
        self.started += 1;
        let diagonal = self.covariance == Covariance::Diagonal;
        let eye = if diagonal {
            alloc::vec![1.0; d]
        } else {
            let mut eye = alloc::vec![0.0; d * d];
            (0..d).for_each(|i| eye[i * d + i] = 1.0);
            eye
        };
        Run {
            mean: tip.to_vec(),
            sigma,
            lambda,
            large: large && !first,
            diagonal,
            c: eye.clone(),
            a: eye,
            p_sigma: alloc::vec![0.0; d],
            p_c: alloc::vec![0.0; d],
            ys: Vec::new(),
            rs: Vec::new(),
            norms: Vec::new(),
            open: 0,
            generation: 0,
            history: VecDeque::new(),
            last: Real::NEG_INFINITY,
            stalled: 0,
        }
    }

    /// A told particle (θ, internal reward r): a child joins its lineage's
    /// generation, any other θ founds a lineage.
    pub(crate) fn told(&mut self, theta: &[Real], r: Real, bounds: &Bounds) {
        let k = key(theta);
        let open = crate::hash::find_open(&self.pending, |p| p.key == k)
            .and_then(|i| self.pending.remove(i));
        if let Some(o) = open.as_ref().filter(|o| o.generation == PROBE) {
            // A probe's θ is a particle, and founds no lineage.
            if let Some(j) = self.index(o.id) {
                self.probed(j, r, bounds);
            }
            return;
        }
        let child = open
            .as_ref()
            .and_then(|o| self.close(o.id, o.generation))
            .filter(|&j| self.live[j].run.is_some());
        match (child, &open) {
            (Some(j), Some(ask)) => self.update(j, ask, theta, r, bounds),
            _ => self.found(theta, r),
        }
    }

    /// An ask of lineage `id` in generation `g` is no longer open; the
    /// lineage's position in `live`, if it is still live.
    fn close(&mut self, id: u64, g: u64) -> Option<usize> {
        let j = self.index(id)?;
        if let Some(run) = self.live[j].run.as_mut().filter(|r| r.generation == g) {
            run.open = run.open.saturating_sub(1);
        }
        Some(j)
    }

    /// The position in `live` of lineage `id`: the running one first (the
    /// lineage of nearly every child), then a scan.
    fn index(&self, id: u64) -> Option<usize> {
        match self.best {
            Some(b) if self.live[b].id == id => Some(b),
            _ => self.live.iter().position(|l| l.id == id),
        }
    }

    fn found(&mut self, theta: &[Real], r: Real) {
        let lineage = Lineage {
            id: self.next_id,
            tip: theta.to_vec(),
            reward: r,
            run: None,
            probe: Probe::Untested(0),
        };
        self.next_id += 1;
        self.founded += 1;
        if self.live.len() == MAX_LIVE {
            // Keep the best MAX_LIVE: the new one displaces the worst, or is
            // dropped; but the first trial, until the first run starts from
            // it, is neither displaced nor dropped.
            let first = |tip: &[Real]| self.started == 0 && self.first.as_deref() == Some(tip);
            let (worst, w) = (self.live.iter().enumerate())
                .filter(|(_, l)| !first(&l.tip))
                .min_by(|a, b| a.1.reward.total_cmp(&b.1.reward))
                .map(|(i, l)| (i, l.reward))
                .unwrap_or((0, Real::INFINITY));
            self.retired += 1;
            if r <= w && !first(theta) {
                return;
            }
            self.live.swap_remove(worst);
        }
        self.live.push(lineage);
        self.rank();
    }

    /// A child of the started lineage `j` told: the tip, the generation and,
    /// once λ children are in, the update and the retirement tests.
    /// `ask` is its open ask: the step is measured to its sample, if it
    /// kept one (the point θ was reflected from), or to θ.
    fn update(&mut self, j: usize, ask: &Open, theta: &[Real], r: Real, bounds: &Bounds) {
        let d = theta.len();
        let lin = &mut self.live[j];
        let better = r > lin.reward;
        if better {
            lin.tip.clear();
            lin.tip.extend_from_slice(theta);
            lin.reward = r;
        }
        let Some(run) = &mut lin.run else { return };
        self.spent[usize::from(!run.large)] += 1;
        // The step from the mean now, clipped in C's metric (see the module).
        let start = run.ys.len();
        // A step below what σ·width resolves (a box of subnormal width) is none.
        let widths = bounds.high().iter().zip(bounds.low()).map(|(h, l)| h - l);
        let sample = ask.sample.as_deref().unwrap_or(theta);
        run.ys
            .extend(sample.iter().zip(&run.mean).zip(widths).map(|((x, m), w)| {
                let y = (x - m) / (run.sigma * w);
                if y.is_finite() {
                    y
                } else {
                    0.0
                }
            }));
        let y = &mut run.ys[start..];
        // A step to a sample of this generation's mean and A has ‖A⁻¹y‖² =
        // ‖z‖² (to rounding); any other is solved for.
        let work = &mut self.scratch.work;
        let mut n2 = match ask.z2 {
            Some(z2) if ask.generation == run.generation => z2,
            _ => metric_norm2(&run.a, run.diagonal, y, work),
        };
        let length = real::sqrt(n2);
        let cap = step_cap(d);
        if length > cap {
            y.iter_mut().for_each(|v| *v *= cap / length);
            // Measured again, not cap²: the length of the step as clipped,
            // which the negative weights read.
            n2 = metric_norm2(&run.a, run.diagonal, y, work);
        }
        run.norms.push(n2);
        run.rs.push(r);
        // A generation ends once λ children are told and none of it is still
        // out, so a batch larger than λ makes one generation; an ask once λ
        // are told ends it too (see `ask`), so asks never told back, or kept
        // out by parallel workers, do not hold it up, and so does a batch
        // that would carry it too far past λ (see `ask`).
        let ready = run.rs.len() as u64 >= u64::from(run.lambda) && run.open == 0;
        if !(ready && self.conclude(j, bounds)) && better {
            // Only j's tip rose, so the best running tip is j's or the old best.
            match self.best {
                Some(b) if b != j && self.by_tip(j, b).is_lt() => self.best = Some(j),
                Some(_) => {}
                None => self.rank(),
            }
        }
    }

    /// Ends the generation of the started lineage `j`: the update, then the
    /// retirement tests. True if it retired (the ranking is updated then).
    fn conclude(&mut self, j: usize, bounds: &Bounds) -> bool {
        let lin = &mut self.live[j];
        let Some(run) = &mut lin.run else {
            return false;
        };
        let d = run.mean.len();
        run.generation(&mut self.scratch, lin.reward, bounds);
        let converged = run.finished(d, lin.reward);
        let (step, large) = (run.step(), run.large);
        // A large run searches beyond its founder's basin, and may pass a
        // mode on its way to a better one: it is no duplicate on the way.
        let lin = &self.live[j];
        let duplicate = !converged
            && !large
            && step < DUPLICATE_SIGMA
            && self.near_a_mode(&lin.tip, lin.reward, DUPLICATE_STEPS * step, bounds);
        if !(converged || duplicate || self.dominated(j, d)) {
            return false;
        }
        let done = self.live.swap_remove(j);
        if converged || large {
            // Where the run would be recorded, for a large one tested against
            // the modes where the earlier runs converged.
            let mode = done.converged(bounds);
            if large && self.near_a_mode(&mode.0, mode.1, DUPLICATE_SIGMA, bounds) {
                self.large_duplicates += 1;
            }
            if converged {
                if self.done.len() == MAX_LIVE {
                    self.done.pop_front();
                }
                self.done.push_back(mode);
            }
        }
        self.retired += 1;
        self.rank();
        true
    }

    /// Whether the run of lineage `j` cannot catch up with the best tip of the
    /// other lineages, live or converged ([`Run::ceiling`]).
    fn dominated(&self, j: usize, d: usize) -> bool {
        let Some(ceiling) = self.live[j].run.as_ref().and_then(|r| r.ceiling(d)) else {
            return false;
        };
        let others = self.live.iter().enumerate().filter(|&(i, _)| i != j);
        others
            .map(|(_, l)| l.reward)
            .chain(self.done.iter().map(|m| m.1))
            .any(|r| r > ceiling)
    }

    /// Whether `point`, of reward `reward`, lies within `reach` (a fraction
    /// of each width) of a converged mode at least as good: for a small
    /// run's tip, [`DUPLICATE_STEPS`] of its steps (a duplicate); for the
    /// mode of a large one that ended ([`Lineage::converged`]),
    /// [`DUPLICATE_SIGMA`] (see the module).
    fn near_a_mode(&self, point: &[Real], reward: Real, reach: Real, bounds: &Bounds) -> bool {
        self.done
            .iter()
            .any(|(mode, r)| *r >= reward && distance2(mode, point, bounds) < reach * reach)
    }

    /// A running lineage with room in its generation (fewer than 2λ told or
    /// out), the best tip first.
    fn with_room(&self) -> Option<usize> {
        self.best_where(|l| {
            l.run
                .as_ref()
                .is_some_and(|r| r.rs.len() as u64 + r.open < 2 * u64::from(r.lambda))
        })
    }

    /// Starts the waiting lineage `f`; returns it.
    fn begin<R: Rng + ?Sized>(&mut self, f: usize, rng: &mut R) -> usize {
        let tip = core::mem::take(&mut self.live[f].tip);
        let mut run = self.start(rng, &tip);
        if let Probe::Passed(cap) = self.live[f].probe {
            if !run.large {
                run.sigma = real::fmin(run.sigma, cap);
            }
        }
        self.live[f].tip = tip;
        self.live[f].run = Some(Box::new(run));
        self.rank();
        f
    }

    /// The running lineage with the best tip (ties: the older), None while
    /// none runs.
    fn rank(&mut self) {
        self.best = self.best_where(|l| l.run.is_some());
    }

    /// The founder the next run starts from: for the first, the first trial
    /// once told, when it is not a uniform draw (see the module); else a
    /// waiting lineage drawn by the rank of its tip with the CMA-ES log-rank
    /// weights ln(n + ½) − ln i, so restarts favour what exploration found
    /// best without all starting in the one basin where the best founders
    /// crowd.
    fn founder<R: Rng + ?Sized>(&self, rng: &mut R) -> Option<usize> {
        // The first trial starts the first run, told alone or in a batch of
        // draws.
        if let (0, Some(first)) = (self.started, &self.first) {
            if let Some(k) = self.live.iter().position(|l| l.tip == *first) {
                return Some(k);
            }
        }
        let order = self.ranked();
        let n = order.len() as Real;
        let weight = |i: usize| real::log(n + 0.5) - real::log(i as Real + 1.0);
        let total: Real = (0..order.len()).map(weight).sum();
        let mut u = rng.random::<Real>() * total;
        for (i, &k) in order.iter().enumerate() {
            u -= weight(i);
            if u < 0.0 {
                return Some(k);
            }
        }
        order.last().copied()
    }

    /// Recomputes what a checkpoint does not store: each run's Cholesky
    /// factor. False if some C has none, or if a step of its generation is
    /// more than twice as long in that metric as the cap it was clipped to,
    /// or its stored length is, or less than half as long as the step
    /// (a damaged checkpoint: C changes only as the steps clear; found by
    /// fuzzing, a forged step far beyond the cap overflowed the paths). Twice,
    /// not exactly: after a factorisation that failed, C is reset to A·Aᵀ,
    /// whose factor rebuilt here matches the run's A only to rounding, and
    /// near the condition limit in f32 that moves a length by tens of
    /// percent.
    #[cfg(feature = "serde")]
    pub(crate) fn rederive(&mut self) -> bool {
        self.live
            .iter_mut()
            .filter_map(|l| l.run.as_mut())
            .all(|run| {
                let d = run.mean.len();
                let mut a = alloc::vec![0.0; run.c.len()];
                if !run.factor(&mut a) {
                    return false;
                }
                run.a = a;
                // Each step's length measured again: at most twice the cap,
                // and its stored length at least half of it, so that no
                // negative weight (w·d/‖A⁻¹y‖²) outgrows a real one by more
                // than 4×.
                let cap2 = 4.0 * step_cap(d) * step_cap(d);
                let mut work = Vec::new();
                run.ys.chunks_exact(d).zip(&run.norms).all(|(y, &n2)| {
                    let m2 = metric_norm2(&run.a, run.diagonal, y, &mut work);
                    m2 <= cap2 && n2 <= cap2 && 4.0 * n2 >= m2
                })
            })
    }

    /// The θ that the sample `x` asked: `x` reflected into the box, as
    /// [`Self::ask`] reflects it.
    #[cfg(feature = "serde")]
    fn folded(x: &[Real], bounds: &Bounds) -> Vec<Real> {
        x.iter()
            .enumerate()
            .map(|(j, &v)| fold(v, bounds.low()[j], bounds.high()[j]))
            .collect()
    }

    /// Whether the state is one valid calls make, for particles in `bounds`
    /// with dimension `d` and `told` trials told; used after decoding (before
    /// [`Self::rederive`]).
    #[cfg(feature = "serde")]
    pub(crate) fn is_consistent(&self, bounds: &Bounds, told: u64) -> bool {
        let d = bounds.dim();
        let mut copy = self.clone();
        copy.rank();
        let finite = |v: &[Real]| v.iter().all(|x| x.is_finite());
        let base = default_population(d);
        let running = self.live.iter().filter(|l| l.run.is_some()).count() as u64;
        let waiting = self.live.len() as u64 - running;
        copy.best == self.best
            && self.live.len() <= MAX_LIVE
            && self.pending.len() <= MAX_PENDING
            && self.pending.iter().all(|p| {
                // A reflected sample reflects to the θ asked; a probe has none,
                // and its founder, while live, waits for it.
                p.id < self.next_id
                    && p.sample.as_deref().is_none_or(|x| {
                        p.generation != PROBE
                            && x.len() == d
                            && finite(x)
                            && key(&Self::folded(x, bounds)) == p.key
                    })
                    // A squared length; a probe is no sample.
                    && p.z2.is_none_or(|z2| p.generation != PROBE && z2 >= 0.0 && z2.is_finite())
                    && (p.generation != PROBE
                        || self.live.iter().filter(|l| l.id == p.id).all(|l| {
                            l.run.is_none() && matches!(l.probe, Probe::Pending(..))
                        }))
            })
            && self.retired <= self.founded
            && self.large_duplicates <= self.retired
            // Ids are handed out as lineages are founded, one per told θ.
            && self.founded == self.next_id
            && self.founded <= told
            && self.live.len() as u64 <= self.founded - self.retired
            // Every lineage founded waits, runs or has retired, and a run
            // starts once: the running ≤ runs started ≤ founded − waiting.
            && running <= self.started
            && self.started <= self.founded - waiting
            && self.doublings <= MAX_DOUBLINGS
            && self.probes <= PROBES.len() as u64 * self.founded
            // Each child told counts once in the trials of its regime.
            && self.spent[0].checked_add(self.spent[1]).is_some_and(|n| n <= told)
            && u64::from(self.doublings) <= self.started.saturating_sub(1)
            && self.live.iter().all(|l| {
                // A waiting lineage has asked nothing but its probe; a run
                // counts as open exactly its generation's asks still pending.
                let open = self
                    .pending
                    .iter()
                    .filter(|p| {
                        p.id == l.id && l.run.as_ref().is_none_or(|r| p.generation == r.generation)
                    })
                    .count() as u64;
                // Ids are handed out in order, so no two live lineages share
                // one (a shared id would credit one's children to the other).
                l.id < self.next_id
                    && self.live.iter().filter(|o| o.id == l.id).count() == 1
                    && l.run.as_ref().map_or(
                        open == u64::from(matches!(l.probe, Probe::Pending(..))),
                        |r| r.open == open,
                    )
                    // No ask is of a generation to come (found by fuzzing: one
                    // counted as open once its generation began, and a later
                    // checkpoint was refused); a waiting lineage's is a probe.
                    && self.pending.iter().filter(|p| p.id == l.id).all(|p| {
                        l.run
                            .as_ref()
                            .map_or(p.generation == PROBE, |r| p.generation <= r.generation)
                    })
                    && match l.probe {
                        Probe::Untested(k) => usize::from(k) < PROBES.len(),
                        Probe::Pending(floor, k) => {
                            l.run.is_none() && floor.is_finite() && usize::from(k) < PROBES.len()
                        }
                        // At most MAX_SIGMA, and above 0: a distance, σ0's bound.
                        Probe::Passed(cap) => cap > 0.0 && cap <= MAX_SIGMA,
                    }
                    && l.tip.len() == d
                    && bounds.contains(&l.tip)
                    && l.reward.is_finite()
                    && l.run.as_ref().is_none_or(|run| {
                        run.mean.len() == d
                            && bounds.contains(&run.mean)
                            && run.sigma > 0.0
                            && run.sigma <= MAX_SIGMA
                            && (2..=base << MAX_DOUBLINGS).contains(&run.lambda)
                            && run.diagonal == (self.covariance == Covariance::Diagonal)
                            && run.c.len() == if run.diagonal { d } else { d * d }
                            && (run.diagonal
                                || (0..d).all(|i| (0..i).all(|k| run.c[i * d + k] == run.c[k * d + i])))
                            && run.p_sigma.len() == d
                            && run.p_c.len() == d
                            && run.open <= self.pending.len() as u64
                            && run.ys.len() == run.rs.len() * d
                            && run.norms.len() == run.rs.len()
                            && finite(&run.c)
                            && finite(&run.p_sigma)
                            && finite(&run.p_c)
                            && finite(&run.ys)
                            && finite(&run.rs)
                            && run.rs.iter().all(|&r| r <= l.reward)
                            && run.history.len() as u64
                                <= 2 * run.generation.min(flat_generations(d, run.lambda))
                            && run.history.len() % 2 == 0
                            && run.history.iter().all(|r| r.is_finite())
                            && (run.generation == 0) == (run.last == Real::NEG_INFINITY)
                            && run.last <= l.reward
                            && run.stalled <= run.generation
                            // Each generation ended with λ ≥ 2 children told.
                            && run
                                .generation
                                .checked_mul(2)
                                .and_then(|g| g.checked_add(run.rs.len() as u64))
                                .is_some_and(|g| g <= told)
                    })
            })
            && self.done.len() <= MAX_LIVE
            && self
                .done
                .iter()
                .all(|(tip, r)| bounds.contains(tip) && r.is_finite())
    }
}

/// The smallest and the largest of `rs`.
fn range(rs: impl IntoIterator<Item = Real>) -> (Real, Real) {
    rs.into_iter()
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(lo, hi), r| {
            (lo.min(r), hi.max(r))
        })
}

/// The longest step a told child keeps, in C's metric: √d + 2d/(d + 2), as
/// for an injected solution (see the module).
fn step_cap(d: usize) -> Real {
    real::sqrt(d as Real) + 2.0 * d as Real / (d as Real + 2.0)
}

/// Generations over which a flat range of rewards retires a run: 10 + ⌈30d/λ⌉.
fn flat_generations(d: usize, lambda: u32) -> u64 {
    10 + (30 * d as u64).div_ceil(u64::from(lambda))
}

/// The recombination weights of a generation of λ children and the CMA-ES
/// constants they give at d (Hansen 2016, eq. 49–53, 55–58): positive for
/// the better half, summing to 1; negative for the rest (active CMA),
/// scaled so that C stays positive definite. Scratch, not state: a run
/// keeps its λ, so nearly every generation reuses them.
#[derive(Debug, Clone, Default)]
pub(crate) struct Weights {
    lambda: usize,
    d: usize,
    diagonal: bool,
    w: Vec<Real>,
    mu: usize,
    mueff: Real,
    cs: Real,
    ds: Real,
    cc: Real,
    c1: Real,
    cmu: Real,
    sum_w: Real,
    chi: Real,
}

impl Weights {
    /// With `diagonal`, C's learning rates c1 and cμ are those of sep-CMA
    /// ([`Covariance::Diagonal`]), and the negative weights are scaled by
    /// them, which keeps every variance positive as it keeps a full C
    /// positive definite.
    fn new(lambda: usize, d: usize, diagonal: bool) -> Self {
        let df = d as Real;
        let half = real::log((lambda as Real + 1.0) / 2.0);
        let mut w: Vec<Real> = (0..lambda)
            .map(|i| half - real::log(i as Real + 1.0))
            .collect();
        let mu = w.iter().filter(|&&v| v > 0.0).count().max(1);
        let (pos, neg) = w.split_at_mut(mu);
        let sum = |v: &[Real]| v.iter().sum::<Real>();
        let squares = |v: &[Real]| v.iter().map(|x| x * x).sum::<Real>();
        let mueff = sum(pos) * sum(pos) / squares(pos);
        let cs = (mueff + 2.0) / (df + mueff + 5.0);
        let ds = 1.0 + 2.0 * real::fmax(0.0, real::sqrt((mueff - 1.0) / (df + 1.0)) - 1.0) + cs;
        let cc = (4.0 + mueff / df) / (df + 4.0 + 2.0 * mueff / df);
        let faster = if diagonal { (df + 2.0) / 3.0 } else { 1.0 };
        let c1 = faster * 2.0 / ((df + 1.3) * (df + 1.3) + mueff);
        let cmu = real::fmin(
            1.0 - c1,
            faster * 2.0 * (mueff - 2.0 + 1.0 / mueff) / ((df + 2.0) * (df + 2.0) + mueff),
        );
        let total = sum(pos);
        pos.iter_mut().for_each(|v| *v /= total);
        let lost = -sum(neg);
        if lost > 0.0 {
            let mueff_neg = lost * lost / squares(neg);
            let alpha = real::fmin(
                real::fmin(1.0 + c1 / cmu, 1.0 + 2.0 * mueff_neg / (mueff + 2.0)),
                (1.0 - c1 - cmu) / (df * cmu),
            );
            neg.iter_mut().for_each(|v| *v *= alpha / lost);
        }
        let sum_w = sum(&w);
        let chi = real::sqrt(df) * (1.0 - 1.0 / (4.0 * df) + 1.0 / (21.0 * df * df));
        Weights {
            lambda,
            d,
            diagonal,
            w,
            mu,
            mueff,
            cs,
            ds,
            cc,
            c1,
            cmu,
            sum_w,
            chi,
        }
    }
}

/// The buffers of an ask and of a generation's update, reused so that
/// neither allocates.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    // An ask's z and x; a clipped child's A⁻¹·y; the update's y_w, A⁻¹·y_w
    // and rank-λ sums, then the new factor.
    work: Vec<Real>,
    order: Vec<usize>,
    weights: Weights,
    // The weights of this generation (the negative ones rescaled per child).
    w: Vec<Real>,
}

impl Run {
    /// Entry i of the diagonal of `m`, C or A.
    fn diagonal_of(&self, m: &[Real], i: usize) -> Real {
        // Branch-free: the index of each is i·stride.
        m[i * (1 + usize::from(!self.diagonal) * self.mean.len())]
    }

    /// The largest standard deviation along an axis, σ·max √C_ii (a
    /// fraction of the width).
    fn step(&self) -> Real {
        let d = self.mean.len();
        self.sigma
            * real::sqrt(
                (0..d)
                    .map(|i| self.diagonal_of(&self.c, i))
                    .fold(0.0, Real::max),
            )
    }

    /// The factor A of C (C = AAᵀ) into `a`: its Cholesky factor, or the
    /// standard deviations of a diagonal C; false if C is not positive
    /// definite to rounding.
    fn factor(&self, a: &mut [Real]) -> bool {
        if !self.diagonal {
            return cholesky(&self.c, a);
        }
        for (a, &c) in a.iter_mut().zip(&self.c) {
            *a = real::sqrt(c);
        }
        self.c.iter().all(|&c| c > 0.0 && c.is_finite())
    }

    /// The update after a generation of λ told children (Hansen 2016, with
    /// its default constants and [`Weights`]). `tip` is the lineage's reward
    /// now.
    fn generation(&mut self, scratch: &mut Scratch, tip: Real, bounds: &Bounds) {
        let d = self.mean.len();
        let lambda = self.rs.len();
        let df = d as Real;
        // Ranks, best first; ties by order of telling.
        let Scratch {
            work,
            order,
            weights,
            w,
        } = scratch;
        order.clear();
        order.extend(0..lambda);
        order.sort_unstable_by(|&a, &b| self.rs[b].total_cmp(&self.rs[a]).then(a.cmp(&b)));
        if (weights.lambda, weights.d, weights.diagonal) != (lambda, d, self.diagonal) {
            *weights = Weights::new(lambda, d, self.diagonal);
        }
        let Weights {
            mu,
            mueff,
            cs,
            ds,
            cc,
            c1,
            cmu,
            sum_w,
            chi,
            ..
        } = *weights;
        w.clear();
        w.extend_from_slice(&weights.w);
        // y_w, the weighted mean step; the mean moves by σ·y_w.
        work.clear();
        work.resize(2 * d, 0.0);
        for (&wi, &k) in w.iter().zip(order.iter()).take(mu) {
            let y = &self.ys[k * d..(k + 1) * d];
            for (acc, &v) in work[..d].iter_mut().zip(y) {
                *acc += wi * v;
            }
        }
        let (yw, white) = work.split_at_mut(d);
        factor_solve(&self.a, self.diagonal, yw, white);
        let gs = real::sqrt(cs * (2.0 - cs) * mueff);
        for j in 0..d {
            self.p_sigma[j] = (1.0 - cs) * self.p_sigma[j] + gs * white[j];
        }
        let ps: Real = real::sqrt(self.p_sigma.iter().map(|v| v * v).sum());
        let g = self.generation as Real + 1.0;
        let hsig =
            ps / real::sqrt(1.0 - real::pow(1.0 - cs, 2.0 * g)) < (1.4 + 2.0 / (df + 1.0)) * chi;
        let gc = if hsig {
            real::sqrt(cc * (2.0 - cc) * mueff)
        } else {
            0.0
        };
        for j in 0..d {
            self.p_c[j] = (1.0 - cc) * self.p_c[j] + gc * yw[j];
        }
        let keep = 1.0 - c1 - cmu * sum_w + if hsig { 0.0 } else { c1 * cc * (2.0 - cc) };
        // A negative weight acts on the step's direction only: w·d/‖A⁻¹y‖².
        for (i, &k) in order.iter().enumerate().skip(mu) {
            let n2 = self.norms[k];
            w[i] = if n2 > 0.0 { w[i] * df / n2 } else { 0.0 };
        }
        // Rank-one and rank-λ; of a full C the lower triangle, mirrored. The
        // rank-λ sums (packed, after y_w) add child by child in rank order,
        // so the inner loop runs over independent entries; each entry's sum
        // is the same.
        let packed = if self.diagonal { d } else { d * (d + 1) / 2 };
        work.resize(2 * d + packed, 0.0);
        let (yw, rank_mu) = work.split_at_mut(2 * d);
        let yw = &yw[..d];
        rank_mu.fill(-0.0);
        let child = |m: usize| (w[m], &self.ys[order[m] * d..(order[m] + 1) * d]);
        if self.diagonal {
            for m in 0..lambda {
                let (wm, y) = child(m);
                for (r, &v) in rank_mu.iter_mut().zip(y) {
                    *r += wm * v * v;
                }
            }
            for ((c, &pc), &r) in self.c.iter_mut().zip(&self.p_c).zip(&*rank_mu) {
                *c = keep * *c + c1 * pc * pc + cmu * r;
            }
        } else {
            let mut m = 0;
            while m + 3 < lambda {
                add_outer(
                    rank_mu,
                    [child(m), child(m + 1), child(m + 2), child(m + 3)],
                );
                m += 4;
            }
            if m + 1 < lambda {
                add_outer(rank_mu, [child(m), child(m + 1)]);
                m += 2;
            }
            if m < lambda {
                add_outer(rank_mu, [child(m)]);
            }
            let mut row = 0;
            for (i, &pc_i) in self.p_c.iter().enumerate() {
                // Row i's lower entries, each mirrored into column i above.
                let (above, rest) = self.c.split_at_mut(i * d);
                let terms = rest[..=i]
                    .iter_mut()
                    .zip(&self.p_c)
                    .zip(&rank_mu[row..=row + i]);
                for (k, ((c, &pc_k), &r)) in terms.enumerate() {
                    *c = keep * *c + c1 * pc_i * pc_k + cmu * r;
                    if k < i {
                        above[k * d + i] = *c;
                    }
                }
                row += i + 1;
            }
        }
        // m ← m + σ·y_w: a convex combination of children in the box, up to
        // rounding (and the clip, which only shortens steps).
        let boxed = bounds.low().iter().zip(bounds.high());
        for ((m, &y), (&lo, &hi)) in self.mean.iter_mut().zip(yw).zip(boxed) {
            *m = (*m + self.sigma * (hi - lo) * y).clamp(lo, hi);
        }
        self.sigma = real::fmin(
            self.sigma * real::exp(real::fmin(1.0, cs / ds * (ps / chi - 1.0))),
            MAX_SIGMA,
        );
        // A factor of the new C; if rounding left it without one, the old
        // shape stays (C is reset to A·Aᵀ).
        // (In the work buffer, so a generation allocates no d×d matrix.)
        work.resize(self.c.len(), 0.0);
        if self.factor(work) {
            self.a.copy_from_slice(work);
        } else if self.diagonal {
            for (c, &a) in self.c.iter_mut().zip(&self.a) {
                *c = a * a;
            }
        } else {
            for i in 0..d {
                for k in 0..d {
                    self.c[i * d + k] = (0..=i.min(k))
                        .map(|m| self.a[i * d + m] * self.a[k * d + m])
                        .sum();
                }
            }
        }
        // The best and the worst reward of the generation: a plateau that
        // every child shares is flat, one the worst children still leave is not.
        let (lo, hi) = range(self.rs.iter().copied());
        if self.history.len() as u64 == 2 * flat_generations(d, self.lambda) {
            self.history.drain(..2);
        }
        self.history.extend([hi, lo]);
        if self.generation > 0 && tip - self.last > TOL_F * real::fabs(self.last) {
            self.stalled = 0;
        } else if self.generation > 0 {
            self.stalled += 1;
        }
        self.last = tip;
        self.generation += 1;
        self.ys.clear();
        self.rs.clear();
        self.norms.clear();
        self.open = 0;
    }

    /// The most the run's rewards can still reach, once a whole window of
    /// generations is in: the best of the window, plus the larger of
    /// [`DOMINATED_MARGIN`] times the improvement still to come at the rate
    /// the window's range shrinks from its first half to its last (a
    /// geometric series: q/(1 − q) times the last half's range, with q the
    /// ratio of the two ranges) and the window's whole range. None while the
    /// window fills, or if the range does not shrink. The series bounds a run
    /// that converges slowly (a slope to an optimum at the bound), whose
    /// window spans little of the way still to go; the range bounds one that
    /// converges fast, where the rate is estimated from few distinct values
    /// (runs to optima as good as the best, on the niching functions).
    fn ceiling(&self, d: usize) -> Option<Real> {
        let w = flat_generations(d, self.lambda) as usize;
        if self.history.len() != 2 * w {
            return None;
        }
        // The history holds each generation's best and worst, oldest first.
        let half = w / 2;
        let (lo1, hi1) = range(self.history.range(..2 * half).copied());
        let (lo2, hi2) = range(self.history.range(2 * (w - half)..).copied());
        let q = (hi2 - lo2) / (hi1 - lo1);
        let (lo, hi) = range(self.history.iter().copied());
        (q < 1.0).then(|| hi + Real::max(DOMINATED_MARGIN * (hi2 - lo2) * q / (1.0 - q), hi - lo))
    }

    /// Whether the run is done: collapsed, flat, ill-conditioned or stalled.
    fn finished(&self, d: usize, tip: Real) -> bool {
        let flat = self.history.len() as u64 == 2 * flat_generations(d, self.lambda) && {
            let (lo, hi) = range(self.history.iter().copied());
            hi - lo <= TOL_F * real::fabs(tip)
        };
        let diag_max = (0..d)
            .map(|i| self.diagonal_of(&self.c, i))
            .fold(0.0, Real::max);
        let pivot_min = (0..d)
            .map(|i| self.diagonal_of(&self.a, i) * self.diagonal_of(&self.a, i))
            .fold(Real::INFINITY, Real::min);
        self.step() < TOL_X
            || flat
            || diag_max > MAX_COND * pivot_min
            || self.stalled >= 120 + (30 * d as u64).div_ceil(u64::from(self.lambda))
    }
}

/// Adds w·y·yᵀ of each of the K children (w, y), one after the other, to
/// the packed lower triangle `packed`: two rows at a time (i and i + 1,
/// i + 1 and i + 2 entries), and two entries of each row per step, held in
/// locals while the K children add to them. The pair of rows shares its
/// loads of y, and the sums are loaded and stored once a pass. Each entry
/// adds its terms child by child, as one child a pass does.
#[inline(always)]
fn add_outer<const K: usize>(packed: &mut [Real], kids: [(Real, &[Real]); K]) {
    let d = kids[0].1.len();
    // Every y cut to length d: each index below is under d, so the compiler
    // can prove it in bounds once rather than check it per product.
    let kids = kids.map(|(w, y)| (w, &y[..d]));
    let mut rows = packed;
    let mut i = 0;
    while i + 1 < d {
        let (pair, rest) = rows.split_at_mut(2 * i + 3);
        let (first, second) = pair.split_at_mut(i + 1);
        let wy: [(Real, Real); K] =
            core::array::from_fn(|c| (kids[c].0 * kids[c].1[i], kids[c].0 * kids[c].1[i + 1]));
        // Entries k and k + 1 of both rows (k < i, i even), then entry i of
        // both and the diagonal entry i + 1 of the second.
        let pairs = first[..i]
            .chunks_exact_mut(2)
            .zip(second[..i].chunks_exact_mut(2))
            .enumerate();
        for (k, (a0, a1)) in pairs {
            let mut s = [a0[0], a0[1], a1[0], a1[1]];
            for c in 0..K {
                let (y0, y1) = (kids[c].1[2 * k], kids[c].1[2 * k + 1]);
                s[0] += wy[c].0 * y0;
                s[1] += wy[c].0 * y1;
                s[2] += wy[c].1 * y0;
                s[3] += wy[c].1 * y1;
            }
            a0.copy_from_slice(&s[..2]);
            a1.copy_from_slice(&s[2..]);
        }
        let mut s = [first[i], second[i], second[i + 1]];
        for c in 0..K {
            s[0] += wy[c].0 * kids[c].1[i];
            s[1] += wy[c].1 * kids[c].1[i];
            s[2] += wy[c].1 * kids[c].1[i + 1];
        }
        (first[i], second[i], second[i + 1]) = (s[0], s[1], s[2]);
        rows = rest;
        i += 2;
    }
    if i < d {
        let wy: [Real; K] = core::array::from_fn(|c| kids[c].0 * kids[c].1[i]);
        for (k, a) in rows[..=i].iter_mut().enumerate() {
            for c in 0..K {
                *a += wy[c] * kids[c].1[k];
            }
        }
    }
}

/// `m·v` into `out`, for the lower-triangular `m` (row-major, d×d with d
/// the length of `v`): A·z, d(d + 1)/2 products. Two rows at a time: a pair
/// shares its loads of `v` and its loop, and each row's sum adds its terms
/// in order from −0, as `sum` does.
fn lower_mul(m: &[Real], v: &[Real], out: &mut [Real]) {
    let d = v.len();
    for (i, rows) in m.chunks_exact(2 * d).enumerate() {
        let i = 2 * i;
        let (first, second) = rows.split_at(d);
        let (mut s0, mut s1): (Real, Real) = (-0.0, -0.0);
        for ((a, b), x) in first[..=i].iter().zip(&second[..=i]).zip(&v[..=i]) {
            s0 += a * x;
            s1 += b * x;
        }
        s1 += second[i + 1] * v[i + 1];
        out[i] = s0;
        out[i + 1] = s1;
    }
    if d % 2 == 1 {
        let row = &m[(d - 1) * d..];
        out[d - 1] = row.iter().zip(v).map(|(a, b)| a * b).sum();
    }
}

/// A·z into `out`, for the diagonal A (its d entries).
fn diagonal_mul(a: &[Real], z: &[Real], out: &mut [Real]) {
    for ((o, &s), &v) in out.iter_mut().zip(a).zip(z) {
        *o = s * v;
    }
}

/// A⁻¹·v into `out`: of the lower-triangular A ([`lower_solve`]), or of the
/// diagonal one.
#[inline(always)]
fn factor_solve(a: &[Real], diagonal: bool, v: &[Real], out: &mut [Real]) {
    if diagonal {
        for ((o, &s), &x) in out.iter_mut().zip(a).zip(v) {
            *o = x / s;
        }
    } else {
        lower_solve(a, v, out);
    }
}

/// A⁻¹·v into `out`, for the lower-triangular A (row-major d×d): forward
/// substitution, d(d − 1)/2 products and d divisions.
fn lower_solve(a: &[Real], v: &[Real], out: &mut [Real]) {
    let d = v.len();
    for (i, row) in a.chunks_exact(d).enumerate() {
        let s: Real = row[..i].iter().zip(&out[..i]).map(|(x, u)| x * u).sum();
        out[i] = (v[i] - s) / row[i];
    }
}

/// ‖A⁻¹·y‖², a step's squared length in C's metric (`work` holds A⁻¹·y).
fn metric_norm2(a: &[Real], diagonal: bool, y: &[Real], work: &mut Vec<Real>) -> Real {
    work.clear();
    work.resize(y.len(), 0.0);
    factor_solve(a, diagonal, y, work);
    work.iter().map(|u| u * u).sum()
}

/// The lower Cholesky factor A of the symmetric C (C = AAᵀ), row-major
/// d×d, into `a`; false if C is not positive definite to rounding.
fn cholesky(c: &[Real], a: &mut [Real]) -> bool {
    let d = real::sqrt(c.len() as Real) as usize;
    a.iter_mut().for_each(|v| *v = 0.0);
    let mut finite = true;
    // Column by column: the entries below a pivot depend only on earlier
    // columns, so their divisions overlap (a row at a time, each waits on the
    // one before). Every entry is the same sum in the same order either way.
    for k in 0..d {
        let s: Real = c[k * d + k] - a[k * d..k * d + k].iter().map(|v| v * v).sum::<Real>();
        if !(s > 0.0 && s.is_finite()) {
            return false;
        }
        a[k * d + k] = real::sqrt(s);
        for i in k + 1..d {
            let (row_k, row_i) = (&a[k * d..k * d + k], &a[i * d..i * d + k]);
            let s: Real = c[i * d + k] - row_i.iter().zip(row_k).map(|(x, y)| x * y).sum::<Real>();
            a[i * d + k] = s / a[k * d + k];
            finite &= a[i * d + k].is_finite();
        }
    }
    // The entries above the diagonal are 0 and the pivots were checked.
    finite
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::tol;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn run(
        ls: &mut Lineages,
        rng: &mut Xoshiro256PlusPlus,
        b: &Bounds,
        f: impl Fn(&[Real]) -> Real,
        batch: usize,
        trials: usize,
    ) -> Real {
        let d = b.dim();
        let mut best = Real::NEG_INFINITY;
        let mut xs = alloc::vec![0.0; batch * d];
        for _ in 0..trials / batch {
            if !ls.can_exploit() {
                break;
            }
            for (i, x) in xs.chunks_exact_mut(d).enumerate() {
                ls.ask(rng, x, b, Boundary::Reflect, (batch - i) as u64);
            }
            for x in xs.chunks_exact(d) {
                let r = f(x);
                best = best.max(r);
                ls.told(x, r, b);
                // Every state these runs reach restores: its factors rebuild
                // and its steps lie within their cap in them.
                #[cfg(feature = "serde")]
                assert!(ls.clone().rederive(), "a reachable state refused");
            }
        }
        best
    }

    #[test]
    fn the_default_population_is_hansens() {
        let want = [
            (1, 4),
            (2, 6),
            (3, 7),
            (5, 8),
            (10, 10),
            (20, 12),
            (100, 17),
        ];
        for (d, l) in want {
            assert_eq!(default_population(d), l, "d = {d}");
        }
    }

    #[test]
    fn a_generation_is_the_same_with_its_buffers_reused() {
        // One scratch carried across runs of other λ and d (the cached
        // weights must follow them) updates each run exactly as a fresh one.
        let b = |d: usize| Bounds::new(&alloc::vec![(-1.0, 1.0); d]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut shared = Scratch::default();
        for (d, lambda) in [(3, 7), (3, 7), (5, 7), (5, 12), (3, 12), (2, 2), (5, 12)] {
            let mut run = Lineages::default().start(&mut rng, &alloc::vec![0.1; d]);
            for _ in 0..4 {
                for _ in 0..lambda {
                    run.ys.extend((0..d).map(|_| rng.random::<Real>() - 0.5));
                    let n2 =
                        metric_norm2(&run.a, false, &run.ys[run.ys.len() - d..], &mut Vec::new());
                    run.norms.push(n2);
                    run.rs.push(rng.random());
                }
                let mut fresh = run.clone();
                fresh.generation(&mut Scratch::default(), 0.5, &b(d));
                run.generation(&mut shared, 0.5, &b(d));
                assert_eq!(run, fresh, "d = {d}, λ = {lambda}");
            }
        }
    }

    #[test]
    fn a_childs_length_in_c_metric_is_its_draw_or_solved_for() {
        // Each child's stored ‖A⁻¹y‖² equals its step measured again through
        // A: ‖z‖² for one drawn in the generation it joins (inside the box,
        // or reflected into it), solved for one clipped or told after its
        // generation ended. Every round holds one child back and tells it a
        // round later, so late children join each generation.
        let b = Bounds::new(&[(-1.0, 1.0); 4]).unwrap();
        let f = |x: &[Real]| -x.iter().map(|v| (v - 0.95) * (v - 0.95)).sum::<Real>();
        for boundary in [Boundary::Reflect, Boundary::Clip] {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
            let mut ls = Lineages::default();
            ls.told(&[0.5; 4], f(&[0.5; 4]), &b);
            let generation = |ls: &Lineages| {
                ls.best.and_then(|j| {
                    ls.live[j]
                        .run
                        .as_ref()
                        .map(|r| (ls.live[j].id, r.generation))
                })
            };
            let (mut held, mut checked, mut late) = (None::<([Real; 4], _)>, 0, 0);
            for _ in 0..200 {
                let mut xs = [[0.0; 4]; 3];
                let mut asked = None;
                for (i, x) in xs.iter_mut().enumerate() {
                    ls.ask(&mut rng, x, &b, boundary, 3 - i as u64);
                    asked = asked.or(generation(&ls));
                }
                if let Some((x, asked)) = held.take() {
                    late += usize::from(generation(&ls) != Some(asked));
                    ls.told(&x, f(&x), &b);
                }
                held = asked.map(|g| (xs[0], g));
                for x in &xs[1..] {
                    ls.told(x, f(x), &b);
                }
                for run in ls.live.iter().filter_map(|l| l.run.as_ref()) {
                    for (y, &n2) in run.ys.chunks_exact(4).zip(&run.norms) {
                        let m2 = metric_norm2(&run.a, false, y, &mut Vec::new());
                        assert!((n2 - m2).abs() <= tol(1e-9) * m2, "{n2} {m2}");
                        checked += 1;
                    }
                }
            }
            assert!(checked > 500 && late > 20, "{checked} {late}");
        }
    }

    #[test]
    fn a_reserved_run_does_not_grow_its_buffers() {
        let b = Bounds::new(&[(-1.0, 1.0); 3]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let sphere = |x: &[Real]| -x.iter().map(|v| v * v).sum::<Real>();
        let mut ls = Lineages::default();
        ls.told(&[0.5, 0.5, 0.5], sphere(&[0.5, 0.5, 0.5]), &b);
        run(&mut ls, &mut rng, &b, sphere, 1, 40);
        // A clone has no room beyond its buffers' lengths.
        let mut ls = ls.clone();
        ls.try_reserve().unwrap();
        let places = |ls: &Lineages| {
            let run = ls.live[ls.best.unwrap()].run.as_deref().unwrap();
            let s = &ls.scratch;
            let rows = (run.ys.as_ptr(), run.rs.as_ptr(), run.norms.as_ptr());
            (rows, s.work.as_ptr(), s.order.as_ptr(), s.w.as_ptr())
        };
        let (before, id) = (places(&ls), ls.live[ls.best.unwrap()].id);
        let generation = |ls: &Lineages| ls.live[ls.best.unwrap()].run.as_ref().unwrap().generation;
        let g = generation(&ls);
        run(&mut ls, &mut rng, &b, sphere, 1, 30);
        assert_eq!(ls.live[ls.best.unwrap()].id, id, "the same run");
        assert!(generation(&ls) >= g + 3, "through several updates");
        assert_eq!(places(&ls), before);
    }

    #[test]
    fn cholesky_factors_and_a_solve_inverts() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let d = 6;
        // C = MMᵀ + I for a random M: symmetric positive definite.
        let m: Vec<Real> = (0..d * d).map(|_| rng.sample(StandardNormal)).collect();
        let c: Vec<Real> = (0..d * d)
            .map(|ik| {
                let (i, k) = (ik / d, ik % d);
                (0..d).map(|j| m[i * d + j] * m[k * d + j]).sum::<Real>() + Real::from(i == k)
            })
            .collect();
        let mut a = alloc::vec![0.0; d * d];
        assert!(cholesky(&c, &mut a));
        for i in 0..d {
            for k in 0..d {
                let aat: Real = (0..d).map(|j| a[i * d + j] * a[k * d + j]).sum();
                assert!((aat - c[i * d + k]).abs() < tol(1e-12), "{i} {k}");
                if k > i {
                    assert_eq!(a[i * d + k], 0.0);
                }
            }
        }
        // A·(A⁻¹·v) = v, and ‖A⁻¹·v‖² = vᵀC⁻¹v: for v = A·u, ‖u‖².
        let v: Vec<Real> = (0..d).map(|_| rng.sample(StandardNormal)).collect();
        let (mut u, mut back) = (alloc::vec![0.0; d], alloc::vec![0.0; d]);
        lower_solve(&a, &v, &mut u);
        lower_mul(&a, &u, &mut back);
        for (x, y) in back.iter().zip(&v) {
            assert!((x - y).abs() < tol(1e-12), "{x} {y}");
        }
        let n2 = metric_norm2(&a, false, &v, &mut Vec::new());
        let want: Real = u.iter().map(|x| x * x).sum();
        assert!((n2 - want).abs() < tol(1e-12) * want, "{n2} {want}");
        // Not positive definite: refused.
        let mut bad = c.clone();
        bad[0] = -1.0;
        assert!(!cholesky(&bad, &mut a));
    }

    #[test]
    fn the_rank_lambda_sums_add_child_by_child_in_every_grouping() {
        // Each packed entry (i, k), k ≤ i, is −0 plus (w·y_i)·y_k of each
        // child in order, to the bit, however the children are grouped into
        // passes and for odd and even d (the last row alone).
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        for d in 1..=7 {
            let kids: Vec<(Real, Vec<Real>)> = (0..7)
                .map(|_| {
                    let y = (0..d).map(|_| rng.sample(StandardNormal)).collect();
                    (rng.sample(StandardNormal), y)
                })
                .collect();
            let mut want = alloc::vec![-0.0; d * (d + 1) / 2];
            for (w, y) in &kids {
                let mut e = 0;
                for i in 0..d {
                    for k in 0..=i {
                        want[e] += (w * y[i]) * y[k];
                        e += 1;
                    }
                }
            }
            let kid = |c: usize| (kids[c].0, kids[c].1.as_slice());
            let mut got = alloc::vec![-0.0; want.len()];
            add_outer(&mut got, [kid(0), kid(1), kid(2), kid(3)]);
            add_outer(&mut got, [kid(4), kid(5)]);
            add_outer(&mut got, [kid(6)]);
            let mut one = alloc::vec![-0.0; want.len()];
            (0..7).for_each(|c| add_outer(&mut one, [kid(c)]));
            let bits = |v: &[Real]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want), "d = {d}");
            assert_eq!(bits(&one), bits(&want), "d = {d}");
        }
    }

    #[test]
    fn a_lineage_reaches_the_optimum_of_an_ill_conditioned_ellipsoid() {
        // Maximise −Σ 10^(6i/(d−1)) x_i², rotated by mixing the coordinates,
        // from one corner: C learns the shape (σ·√C_ii spans ~10³ between
        // the axes) and the tip reaches 1e-10 within 10⁴ trials, for one
        // trial per ask and for batches of 7 (a generation of 7 or more).
        let d = 4;
        let b = Bounds::new(&[(-5.0, 5.0); 4]).unwrap();
        let f = |t: &[Real]| {
            let u = [t[0] + t[1], t[0] - t[1], t[2] + t[3], t[2] - t[3]];
            -(0..d)
                .map(|i| real::pow(10.0, 6.0 * i as Real / 3.0) * u[i] * u[i])
                .sum::<Real>()
        };
        for batch in [1, 7] {
            for seed in 0..5 {
                let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
                let mut ls = Lineages::default();
                let start = [4.0, -3.0, 2.0, 4.5];
                ls.told(&start, f(&start), &b);
                let best = run(&mut ls, &mut rng, &b, f, batch, 10_000);
                // f32 stops a little short of f64 (its tolerances are
                // 1e-6): within 1e-9 for these seeds.
                let goal = if cfg!(feature = "f32") { -1e-8 } else { -1e-10 };
                assert!(best > goal, "batch {batch}, seed {seed}: best {best}");
            }
        }
    }

    /// Trials of one lineage from `start` until its best passes `goal` (at
    /// most `limit`), asked and told in batches of 5.
    fn trials_to(covariance: Covariance, seed: u64, f: impl Fn(&[Real]) -> Real) -> usize {
        let (d, goal, limit) = (10, -1e-8, 40_000);
        let b = Bounds::new(&[(-5.0, 5.0); 10]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut ls = Lineages::new(covariance, SIGMA0, None);
        let start = [3.0; 10];
        ls.told(&start, f(&start), &b);
        let mut xs = alloc::vec![0.0; 5 * d];
        for n in (5..=limit).step_by(5) {
            for (i, x) in xs.chunks_exact_mut(d).enumerate() {
                ls.ask(&mut rng, x, &b, Boundary::Reflect, (5 - i) as u64);
            }
            for x in xs.chunks_exact(d) {
                ls.told(x, f(x), &b);
            }
            let run = ls.live.iter().find_map(|l| l.run.as_ref());
            let diagonal = covariance == Covariance::Diagonal;
            assert!(run.is_none_or(
                |r| r.diagonal == diagonal && r.c.len() == if diagonal { d } else { d * d }
            ));
            if xs.chunks_exact(d).any(|x| f(x) > goal) {
                return n;
            }
        }
        limit
    }

    #[test]
    fn a_diagonal_covariance_learns_the_scales_of_a_separable_ellipsoid_faster() {
        // Maximise −Σ 10^(6i/(d−1)) x_i² at d = 10, whose axes are the
        // coordinates': a diagonal C learns their scales (d + 2)/3 = 4 times
        // as fast, and reaches 1e-8 in fewer trials than a full one. On an
        // ellipsoid whose axes are turned (valleys along the diagonals of
        // pairs of coordinates) it cannot take the shape, and the full C is
        // faster.
        let f = |t: &[Real]| {
            -(0..10)
                .map(|i| real::pow(10.0, 6.0 * i as Real / 9.0) * t[i] * t[i])
                .sum::<Real>()
        };
        // Valleys along (1, 1) in each pair of coordinates, 10³ times as
        // narrow across.
        let rotated = |t: &[Real]| {
            -(0..5)
                .map(|k| {
                    let (a, b) = (t[2 * k], t[2 * k + 1]);
                    (a + b) * (a + b) + 1e6 * (a - b) * (a - b)
                })
                .sum::<Real>()
        };
        // (Seeds 0–3, f64: 1965–2200 trials against 4100–4225; turned, none
        // of 40,000 against 5365–7055. The f32 build passes the same margins.)
        for seed in 0..4 {
            let (diagonal, full) = (
                trials_to(Covariance::Diagonal, seed, f),
                trials_to(Covariance::Full, seed, f),
            );
            assert!(
                10 * diagonal < 7 * full,
                "seed {seed}: {diagonal} against {full}"
            );
            let (diagonal, full) = (
                trials_to(Covariance::Diagonal, seed, rotated),
                trials_to(Covariance::Full, seed, rotated),
            );
            assert!(
                full < 10_000 && diagonal > 3 * full,
                "seed {seed}: {diagonal} against {full}"
            );
        }
    }

    #[test]
    fn an_optimum_in_a_corner_is_reached_through_the_samples_reflected() {
        // Maximise a linear function of [-5, 5]⁵, optimal at a corner. Of
        // the draws of a mean at the corner one in 32 is in the box, so most
        // children are reflected after all ten draws; measured from the
        // θ folded inwards, their steps pushed the mean off the bound and
        // the tip stayed about 2–5 short of the corner after 5000 trials.
        // Measured from the samples, the corner to 1e-8 (1e-4 in f32)
        // within 3100 of them, for every seed tried (0–9).
        let b = Bounds::new(&[(-5.0, 5.0); 5]).unwrap();
        let slope: [Real; 5] = [1.0, -2.0, 3.0, -1.5, 0.5];
        let f = |t: &[Real]| {
            (0..5)
                .map(|i| slope[i] * t[i] - 5.0 * slope[i].abs())
                .sum::<Real>()
        };
        for seed in 0..5 {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut ls = Lineages::default();
            ls.told(&[0.0; 5], f(&[0.0; 5]), &b);
            let mut reflected = 0;
            let mut best = Real::NEG_INFINITY;
            let mut x = [0.0; 5];
            for _ in 0..4000 {
                let drawn = matches!(
                    ls.ask(&mut rng, &mut x, &b, Boundary::Reflect, 1),
                    Drawn::Sampled(_)
                );
                // The sample is kept exactly when it left the box, and it
                // reflects to the θ asked.
                let open = ls.pending.back().filter(|_| drawn);
                if let Some(sample) = open.and_then(|o| o.sample.as_ref()) {
                    reflected += 1;
                    assert!(!b.contains(sample));
                    assert_eq!(Lineages::folded(sample, &b), x);
                }
                let r = f(&x);
                best = best.max(r);
                ls.told(&x, r, &b);
            }
            assert!(reflected > 100, "seed {seed}: {reflected} reflected");
            let goal = if cfg!(feature = "f32") { -1e-4 } else { -1e-8 };
            assert!(best > goal, "seed {seed}: best {best}");
        }
    }

    #[test]
    fn a_child_drawn_outside_the_box_is_drawn_again() {
        // The first run's step is a fifth of the width: from a mean a tenth
        // of the width from a bound, a third of the draws leave the box.
        // Drawn again, the children asked are in the box as drawn (all ten
        // draws out: one ask in 10⁵); reflected at once, about 65 of 200
        // would be.
        let b = Bounds::new(&[(0.0, 1.0); 2]).unwrap();
        for seed in 0..10 {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut ls = Lineages::default();
            ls.told(&[0.1, 0.5], 0.0, &b);
            let mut x = [0.0; 2];
            let mut reflected = 0;
            for _ in 0..200 {
                let drawn = ls.ask(&mut rng, &mut x, &b, Boundary::Reflect, 1);
                assert!(matches!(drawn, Drawn::Sampled(s) if s == SIGMA0));
                reflected += usize::from(ls.pending.back().unwrap().sample.is_some());
            }
            assert!(reflected <= 1, "seed {seed}: {reflected} reflected");
        }
    }

    #[test]
    fn a_kept_sample_must_reflect_to_its_ask() {
        let b = Bounds::new(&[(0.0, 1.0); 2]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let mut ls = Lineages::default();
        ls.told(&[0.99, 0.5], 1.0, &b);
        let mut x = [0.0; 2];
        while ls.pending.back().is_none_or(|o| o.sample.is_none()) {
            ls.ask(&mut rng, &mut x, &b, Boundary::Reflect, 1);
        }
        assert!(ls.is_consistent(&b, u64::MAX));
        for damage in [[0.5, 0.5], [1.5, Real::NAN]] {
            let mut forged = ls.clone();
            forged.pending.back_mut().unwrap().sample = Some(damage.into());
            assert!(!forged.is_consistent(&b, u64::MAX), "{damage:?}");
        }
        let mut forged = ls.clone();
        forged.pending.back_mut().unwrap().sample = Some([1.5].into());
        assert!(!forged.is_consistent(&b, u64::MAX));
    }

    /// Lineages whose one run, from `mode`, has converged there (by hand),
    /// counted as 100 trials of the large regime.
    fn converged_at(mode: Real, b: &Bounds) -> Lineages {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        let mut ls = Lineages::default();
        ls.told(&[mode], 0.0, b);
        let mut x = [0.0];
        ls.ask(&mut rng, &mut x, b, Boundary::Reflect, 1);
        ls.told(&x, -1.0, b);
        let done = ls.live.swap_remove(0);
        ls.done.push_back((done.tip, done.reward));
        (ls.retired, ls.pending) = (1, VecDeque::new());
        ls.rank();
        // The first run counts as small.
        assert!(ls.is_consistent(b, u64::MAX) && ls.spent == [0, 1]);
        ls.spent = [100, 0];
        ls
    }

    #[test]
    fn a_run_that_converged_away_from_its_tip_records_where_it_converged() {
        // The five-uneven-peak trap of CEC 2013 on [0, 30]: a run from a
        // founder at 29.87, beside the global optimum at 30, converged to the
        // local peak at 22.5, 160. Recorded at the tip, the mode would mark
        // the basin of 30 as found.
        let b = Bounds::new(&[(0.0, 30.0)]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut run = Lineages::default().start(&mut rng, &[29.87]);
        run.history = [170.0, 120.0, 160.0, 159.9].into();
        let lineage = |mean: Real| Lineage {
            id: 0,
            tip: alloc::vec![29.87],
            reward: 189.3,
            run: Some(Box::new(Run {
                mean: alloc::vec![mean],
                ..run.clone()
            })),
            probe: Probe::Untested(0),
        };
        assert_eq!(lineage(22.5).converged(&b), (alloc::vec![22.5], 160.0));
        // A mean outside the box is recorded on its bound.
        assert_eq!(lineage(31.0).converged(&b), (alloc::vec![30.0], 160.0));
        // Within DUPLICATE_SIGMA of the width of the tip, the run converged
        // where its tip is: the tip is the mode.
        let near = 29.87 - 0.9 * DUPLICATE_SIGMA * 30.0;
        assert_eq!(lineage(near).converged(&b), (alloc::vec![29.87], 189.3));
    }

    /// The reward of a landscape whose one peak is the mode of `converged_at(0.25, …)`.
    fn to_the_mode(x: Real) -> Real {
        -real::fabs(x - 0.25)
    }

    /// A founder told at `x` beside the converged mode at 0.25 of the box
    /// `b`, once the regimes have spent `spent` trials.
    fn founder_beside_the_mode(x: Real, spent: [u64; 2], b: &Bounds) -> Lineages {
        let mut ls = converged_at(0.25, b);
        ls.spent = spent;
        ls.told(&[x], to_the_mode(x), b);
        ls
    }

    #[test]
    fn a_founder_starts_across_a_valley_and_retires_in_a_found_basin() {
        // Two peaks, at 0.25 and 0.75, a valley between; the one at 0.25 is
        // a converged mode. A founder at 0.35 is in its basin: no point of
        // the segment to it is below both, and after the last point it
        // retires (the next run is a small one). A founder at 0.65 is across
        // the valley: its first probe, the midpoint 0.45, is below both.
        let b = Bounds::new(&[(0.0, 1.0)]).unwrap();
        let f = |x: Real| -real::fmin(real::fabs(x - 0.25), real::fabs(x - 0.75));
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        let mut ls = converged_at(0.25, &b);
        ls.told(&[0.35], f(0.35), &b);
        ls.told(&[0.65], f(0.65), &b);
        let (near, far) = (ls.live[0].id, ls.live[1].id);
        let mut x = [0.0];
        let mut asked = Vec::new();
        while ls.live.iter().any(|l| l.id == near) {
            let j = ls.live.iter().position(|l| l.id == near).unwrap();
            assert!(ls.probe(j, &mut x, &b) && ls.is_consistent(&b, u64::MAX));
            asked.push(x[0]);
            ls.told(&x, f(x[0]), &b);
        }
        let want: Vec<Real> = PROBES.iter().map(|a| 0.35 + a * (0.25 - 0.35)).collect();
        assert_eq!(asked, want);
        assert_eq!(ls.counts(), (3, 2));
        let j = ls.live.iter().position(|l| l.id == far).unwrap();
        assert!(ls.probe(j, &mut x, &b));
        assert!((x[0] - 0.45).abs() < tol(1e-12));
        ls.told(&x, f(x[0]), &b);
        // The valley is 0.2 from the founder: a small run from it starts
        // with σ0 at most a quarter of that.
        let Probe::Passed(cap) = ls.live[0].probe else {
            panic!("{:?}", ls.live[0].probe)
        };
        assert!((cap - VALLEY_SIGMA * 0.2).abs() < tol(1e-12));
        assert!(ls.is_consistent(&b, u64::MAX));
        for forged_cap in [0.0, -1.0, 2.0 * MAX_SIGMA, Real::NAN] {
            let mut forged = ls.clone();
            forged.live[0].probe = Probe::Passed(forged_cap);
            assert!(!forged.is_consistent(&b, u64::MAX), "{forged_cap}");
        }
        // A passed founder starts without another probe; probes found no lineage.
        assert!(!ls.probe(0, &mut x, &b));
        assert_eq!(ls.counts(), (3, 2));
        assert!(matches!(
            ls.ask(&mut rng, &mut x, &b, Boundary::Reflect, 1),
            Drawn::Sampled(_)
        ));
        let run = ls.live[0].run.as_ref().unwrap();
        assert!(!run.large && run.sigma <= cap);
    }

    /// A run of λ0 in 1-D whose window holds generations g0, g0 + 1, … of a
    /// geometric convergence to 1: best 1 − ρ^g, worst 1 − (1 + c)ρ^g.
    fn converging(rho: Real, c: Real, g0: i32) -> Run {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut run = Lineages::default().start(&mut rng, &[0.5]);
        let w = flat_generations(1, run.lambda) as i32;
        run.history = (g0..g0 + w)
            .flat_map(|g| {
                let gap = real::pow(rho, g as Real);
                [1.0 - gap, 1.0 - (1.0 + c) * gap]
            })
            .collect();
        run
    }

    #[test]
    fn the_ceiling_bounds_a_geometric_convergence() {
        // Fast or slow, with little or much spread in a generation, the
        // ceiling is at least the limit 1; it comes close to it once the
        // convergence is fast and under way.
        for rho in [0.1, 0.5, 0.8, 0.95, 0.99, 0.999] {
            for c in [0.0, 0.01, 1.0, 10.0] {
                for g0 in [0, 10, 50] {
                    // (None when the whole window rounds to 1: flat.)
                    let flat = real::pow(rho, g0 as Real) < tol(1e-15);
                    match converging(rho, c, g0).ceiling(1) {
                        Some(top) => assert!(top >= 1.0, "ρ {rho}, c {c}, from {g0}: {top}"),
                        None => assert!(flat, "ρ {rho}, c {c}, from {g0}"),
                    }
                }
            }
        }
        let top = converging(0.5, 1.0, 20).ceiling(1).unwrap();
        assert!(top < 1.0 + 1e-5, "{top}");
        // A window not yet full, or a range that does not shrink (a run on
        // its way, at any speed), has none.
        let mut run = converging(0.5, 1.0, 0);
        run.history.drain(..2);
        assert_eq!(run.ceiling(1), None);
        run.history = (0..2 * flat_generations(1, run.lambda))
            .map(|i| i as Real)
            .collect();
        assert_eq!(run.ceiling(1), None);
    }

    #[test]
    fn a_run_in_a_worse_basin_retires_before_it_converges() {
        // Peaks at 0.25 (0, a converged mode) and 0.75 (`low`), a valley
        // between. A founder at 0.8 passes its probe and runs; with `low`
        // = −0.5 it cannot catch up with the mode and retires while its step
        // is still far above TOL_X, as no converged mode, in a fraction of
        // the trials it takes to converge when `low` = 0, an optimum as good.
        let b = Bounds::new(&[(0.0, 1.0)]).unwrap();
        for seed in 5..9 {
            let mut spent = [0; 2];
            for (low, dominated) in [(-0.5, true), (0.0, false)] {
                let f = |x: Real| {
                    Real::max(
                        -20.0 * (x - 0.25) * (x - 0.25),
                        low - 20.0 * (x - 0.75) * (x - 0.75),
                    )
                };
                let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
                let mut ls = converged_at(0.25, &b);
                ls.told(&[0.8], f(0.8), &b);
                let id = ls.live[0].id;
                let (mut x, mut step, mut trials) = ([0.0], MAX_SIGMA, 0);
                while let Some(j) = ls.index(id) {
                    step = ls.live[j].run.as_ref().map_or(step, |r| r.step());
                    ls.ask(&mut rng, &mut x, &b, Boundary::Reflect, 1);
                    ls.told(&x, f(x[0]), &b);
                    trials += 1;
                    assert!(trials < 10_000 && ls.is_consistent(&b, u64::MAX));
                }
                assert_eq!(ls.done.len(), if dominated { 1 } else { 2 }, "low {low}");
                if dominated {
                    assert!(step > 5e-5, "step {step} after {trials} trials");
                } else {
                    assert!((ls.done[1].0[0] - 0.75).abs() < tol(1e-5));
                }
                spent[usize::from(dominated)] = trials;
            }
            // (f64 converges to its TOL_X in 289–337 trials, f32 in 124–157.)
            assert!(3 * spent[1] < 2 * spent[0], "seed {seed}: {spent:?}");
        }
    }

    #[test]
    #[cfg(feature = "serde")]
    fn a_diagonal_run_restores_and_a_forged_shape_is_refused() {
        // Every state of a diagonal run rederives its factor (the standard
        // deviations) exactly and is consistent; a run whose shape is not
        // its lineages' covariance, a C of the other shape's length, or a
        // variance that is not positive, is refused.
        let b = Bounds::new(&[(-5.0, 5.0); 3]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        let mut ls = Lineages::new(Covariance::Diagonal, SIGMA0, None);
        ls.told(&[1.0, 2.0, 3.0], -14.0, &b);
        let mut x = [0.0; 3];
        for i in 0..300 {
            ls.ask(&mut rng, &mut x, &b, Boundary::Reflect, 1);
            ls.told(&x, -x.iter().map(|v| v * v).sum::<Real>(), &b);
            let mut copy = ls.clone();
            assert!(copy.rederive() && copy == ls, "trial {i}");
            assert!(ls.is_consistent(&b, u64::MAX), "trial {i}");
        }
        let j = ls.live.iter().position(|l| l.run.is_some());
        let j = j.expect("a run");
        let run = ls.live[j].run.as_ref().unwrap();
        assert!(run.diagonal && run.c.len() == 3);
        assert!(run.a.iter().zip(&run.c).all(|(&a, &c)| a == real::sqrt(c)));
        let mut forged = ls.clone();
        forged.covariance = Covariance::Full;
        assert!(!forged.is_consistent(&b, u64::MAX));
        let mut forged = ls.clone();
        forged.live[j].run.as_mut().unwrap().c = alloc::vec![1.0; 9];
        assert!(!forged.is_consistent(&b, u64::MAX));
        for v in [0.0, -1.0] {
            let mut forged = ls.clone();
            forged.live[j].run.as_mut().unwrap().c[1] = v;
            assert!(!forged.rederive(), "{v}");
        }
    }

    #[test]
    #[cfg(feature = "serde")]
    fn a_step_beyond_its_cap_is_refused_on_restore() {
        // Every state valid calls leave keeps its steps within the cap (the
        // children from the tails of the distribution are clipped to it); a
        // forged step far beyond it is refused (found by fuzzing: the most
        // negative float overflowed the paths).
        let b = Bounds::new(&[(-5.0, 5.0); 3]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut ls = Lineages::default();
        ls.told(&[1.0, 2.0, 3.0], -14.0, &b);
        let mut x = [0.0; 3];
        let mut longest: Real = 0.0;
        for i in 0..400 {
            ls.ask(&mut rng, &mut x, &b, Boundary::Reflect, 1);
            ls.told(&x, -x.iter().map(|v| v * v).sum::<Real>(), &b);
            let mut copy = ls.clone();
            assert!(copy.rederive() && copy == ls, "trial {i}");
            for run in ls.live.iter().filter_map(|l| l.run.as_ref()) {
                for y in run.ys.chunks_exact(3) {
                    longest =
                        longest.max(real::sqrt(metric_norm2(&run.a, false, y, &mut Vec::new())));
                }
            }
        }
        assert!(longest > 0.999 * step_cap(3), "{longest}");
        let j = ls
            .live
            .iter()
            .position(|l| l.run.as_ref().is_some_and(|r| !r.rs.is_empty()));
        let j = j.expect("a generation under way");
        for (y0, ok) in [(Real::MIN, false), (0.0, true)] {
            let mut forged = ls.clone();
            forged.live[j].run.as_mut().unwrap().ys[..3].fill(y0);
            assert_eq!(forged.rederive(), ok, "{y0}");
        }
        let mut forged = ls.clone();
        let run = forged.live[j].run.as_mut().unwrap();
        let scale = 2.01 * step_cap(3)
            / real::sqrt(metric_norm2(&run.a, false, &run.ys[..3], &mut Vec::new()));
        run.ys[..3].iter_mut().for_each(|v| *v *= scale);
        assert!(!forged.rederive());
        // A stored length far below the step's own, which would make its
        // negative weight (w·d/‖A⁻¹y‖²) a thousand times a real one: refused,
        // as is a negative or NaN one; a length within the margin stands.
        for (factor, ok) in [
            (1e-3, false),
            (-1.0, false),
            (Real::NAN, false),
            (0.5, true),
        ] {
            let mut forged = ls.clone();
            let run = forged.live[j].run.as_mut().unwrap();
            run.norms[0] *= factor;
            assert_eq!(forged.rederive(), ok, "{factor}");
        }
    }

    #[test]
    fn a_founder_in_a_found_basin_still_starts_a_large_run() {
        // The same founder at 0.35 when the large regime goes next: it
        // passes after its last point, as a large run searches beyond its
        // founder's basin.
        let b = Bounds::new(&[(0.0, 1.0)]).unwrap();
        let mut ls = founder_beside_the_mode(0.35, [100, 100], &b);
        let mut x = [0.0];
        for _ in PROBES {
            assert!(ls.probe(0, &mut x, &b));
            ls.told(&x, to_the_mode(x[0]), &b);
        }
        assert_eq!(
            (ls.live[0].probe, ls.counts()),
            (Probe::Passed(MAX_SIGMA), (2, 1))
        );
        // Probes take at most a fifth of the runs' trials: with 10, two.
        let mut ls = founder_beside_the_mode(0.35, [10, 0], &b);
        for _ in 0..2 {
            assert!(ls.probe(0, &mut x, &b));
            ls.told(&x, to_the_mode(x[0]), &b);
        }
        assert!(!ls.probe(0, &mut x, &b) && ls.live[0].probe == Probe::Untested(2));
        let mut forged = ls.clone();
        forged.probes = 11; // more than five per founder
        assert!(ls.is_consistent(&b, u64::MAX) && !forged.is_consistent(&b, u64::MAX));
    }

    #[test]
    fn a_large_run_that_ends_at_a_found_mode_shifts_the_restarts_to_the_small_regime() {
        // A large run from a founder in the basin of the converged mode at
        // 0.25 is not cut short as its duplicate: it converges (a second
        // converged mode), back at 0.25, and so found nothing new.
        let b = Bounds::new(&[(0.0, 1.0)]).unwrap();
        let mut ls = founder_beside_the_mode(0.3, [100, 100], &b);
        assert!(ls.next_is_large());
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let mut x = [0.0];
        let mut large = false;
        while ls.can_exploit() {
            ls.ask(&mut rng, &mut x, &b, Boundary::Reflect, 1);
            large |= ls
                .live
                .first()
                .and_then(|l| l.run.as_ref())
                .is_some_and(|r| r.large);
            ls.told(&x, to_the_mode(x[0]), &b);
        }
        assert!(large);
        assert_eq!(
            (ls.counts(), ls.done.len(), ls.large_duplicates),
            ((2, 2), 2, 1)
        );
        // The small regime now goes next until it has spent twice the large
        // regime's trials.
        ls.spent = [100, 199];
        assert!(!ls.next_is_large());
        ls.spent = [100, 200];
        assert!(ls.next_is_large());
        // At most 1 + DUPLICATE_SHIFT times.
        let mut many = ls.clone();
        many.large_duplicates = 1000;
        many.spent = [100, 100 * (1 + DUPLICATE_SHIFT) - 1];
        assert!(!many.next_is_large());
        many.spent[1] += 1;
        assert!(many.next_is_large());
        // No more duplicates than retired lineages.
        let mut forged = ls.clone();
        forged.large_duplicates = forged.retired + 1;
        assert!(ls.is_consistent(&b, u64::MAX) && !forged.is_consistent(&b, u64::MAX));
    }

    #[test]
    fn a_large_run_is_a_duplicate_where_it_converged_not_at_its_tip() {
        // The mode at 0.25 has converged. A large run from a founder at 0.9
        // ends converged (its steps below TOL_X) with its mean at 0.25 and
        // its tip still at 0.9: it found the mode again, and counts so.
        let b = Bounds::new(&[(0.0, 1.0)]).unwrap();
        let mut ls = converged_at(0.25, &b);
        ls.spent = [0, 100];
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(6);
        let mut run = ls.start(&mut rng, &[0.9]);
        assert!(run.large);
        let lambda = run.lambda as usize;
        (run.mean, run.sigma) = (alloc::vec![0.25], 1e-15);
        (run.rs, run.ys, run.norms) = (
            alloc::vec![-1.0; lambda],
            alloc::vec![0.0; lambda],
            alloc::vec![0.0; lambda],
        );
        ls.live.push(Lineage {
            id: 7,
            tip: alloc::vec![0.9],
            reward: -0.5,
            run: Some(Box::new(run)),
            probe: Probe::Passed(MAX_SIGMA),
        });
        assert!(ls.conclude(0, &b));
        assert_eq!((ls.large_duplicates, ls.done.len()), (1, 2));
        assert_eq!(ls.done[1].0, [0.25]);
    }

    #[test]
    fn the_first_trial_starts_the_first_run_among_more_founders_than_are_kept() {
        // The first trial, the worst of 65 founders told before any run
        // starts, is kept when the 65th displaces the worst, and the first
        // run starts from it.
        let b = Bounds::new(&[(0.0, 1.0)]).unwrap();
        let mut ls = Lineages::new(Covariance::Full, SIGMA0, Some(alloc::vec![0.5]));
        ls.told(&[0.5], -10.0, &b);
        for i in 0..MAX_LIVE {
            ls.told(&[i as Real / 100.0], i as Real, &b);
        }
        assert_eq!(ls.live.len(), MAX_LIVE);
        assert!(ls.live.iter().any(|l| l.tip == [0.5]));
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        ls.ask(&mut rng, &mut [0.0], &b, Boundary::Reflect, 1);
        let started = ls.live.iter().find(|l| l.run.is_some()).unwrap();
        assert_eq!(started.tip, [0.5]);
        // Once it has started, the worst is displaced as before.
        assert_eq!(ls.sigma0(), SIGMA0);
    }

    #[test]
    fn a_probe_is_checked_on_restore() {
        let b = Bounds::new(&[(0.0, 1.0)]).unwrap();
        let mut ls = converged_at(0.25, &b);
        ls.told(&[0.35], -0.1, &b);
        let mut x = [0.0];
        assert!(ls.probe(0, &mut x, &b) && ls.is_consistent(&b, u64::MAX));
        // A probe without its founder waiting for it, a founder waiting for
        // none, a probe with a sample, an unreachable point or floor.
        let mut forged = ls.clone();
        forged.live[0].probe = Probe::Untested(1);
        assert!(!forged.is_consistent(&b, u64::MAX));
        let mut forged = ls.clone();
        forged.pending.clear();
        assert!(!forged.is_consistent(&b, u64::MAX));
        let mut forged = ls.clone();
        forged.pending[0].sample = Some([1.5].into());
        assert!(!forged.is_consistent(&b, u64::MAX));
        for probe in [Probe::Pending(-0.1, 5), Probe::Pending(Real::NAN, 0)] {
            let mut forged = ls.clone();
            forged.live[0].probe = probe;
            assert!(!forged.is_consistent(&b, u64::MAX), "{probe:?}");
        }
        let mut forged = ls.clone();
        forged.live[0].probe = Probe::Untested(5);
        forged.pending.clear();
        assert!(!forged.is_consistent(&b, u64::MAX));
        // The regimes' trials are told trials (found by fuzzing: a restored
        // count near 2⁶⁴ overflowed at the next child).
        assert!(ls.is_consistent(&b, 100) && !ls.is_consistent(&b, 99));
        let mut forged = ls.clone();
        forged.spent = [u64::MAX, 1];
        assert!(!forged.is_consistent(&b, u64::MAX));
        // Ids are the founding count, and foundings are told trials (found by
        // fuzzing: a restored next id of 2⁶⁴ − 1 overflowed at the next one).
        let mut forged = ls.clone();
        forged.next_id = u64::MAX;
        assert!(!forged.is_consistent(&b, u64::MAX));
        let mut forged = ls.clone();
        forged.spent = [0, 0];
        let founded = forged.founded;
        assert!(forged.is_consistent(&b, founded) && !forged.is_consistent(&b, founded - 1));
    }

    #[test]
    fn a_batch_larger_than_lambda_is_one_generation() {
        let b = Bounds::new(&[(-1.0, 1.0); 2]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut ls = Lineages::default();
        ls.told(&[0.5, 0.5], -0.5, &b);
        let mut xs = [0.0; 2 * 15];
        for x in xs.chunks_exact_mut(2) {
            ls.ask(&mut rng, x, &b, Boundary::Reflect, 1);
        }
        let run = ls.live[0].run.as_ref().unwrap();
        assert_eq!((run.lambda, run.open, run.generation), (6, 15, 0));
        for x in xs.chunks_exact(2) {
            ls.told(x, -(x[0] * x[0] + x[1] * x[1]), &b);
        }
        let run = ls.live[0].run.as_ref().unwrap();
        assert_eq!((run.open, run.generation, run.rs.len()), (0, 1, 0));
    }

    #[test]
    fn generations_round_to_whole_batches() {
        // λ = 6 in 2D. A batch of 5 told, then a batch of 5 more would make
        // a generation of 10: the generation of 5 ends first. A single ask
        // in its place goes on to 6, and batches of 3 make generations of 6.
        let b = Bounds::new(&[(-1.0, 1.0); 2]).unwrap();
        let f = |x: &[Real]| -(x[0] * x[0] + x[1] * x[1]);
        for (batch, next, want) in [(5, 5, (1, 0, 1)), (5, 1, (0, 5, 1)), (3, 3, (0, 3, 1))] {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
            let mut ls = Lineages::default();
            ls.told(&[0.5, 0.5], -0.5, &b);
            let mut xs = alloc::vec![0.0; 2 * batch];
            for (i, x) in xs.chunks_exact_mut(2).enumerate() {
                ls.ask(&mut rng, x, &b, Boundary::Reflect, (batch - i) as u64);
            }
            for x in xs.chunks_exact(2) {
                ls.told(x, f(x), &b);
            }
            let run = ls.live[0].run.as_ref().unwrap();
            assert_eq!((run.lambda, run.generation, run.rs.len()), (6, 0, batch));
            ls.ask(&mut rng, &mut [0.0; 2], &b, Boundary::Reflect, next);
            let run = ls.live[0].run.as_ref().unwrap();
            assert_eq!(
                (run.generation, run.rs.len(), run.open),
                want,
                "{batch} {next}"
            );
        }
    }

    #[test]
    fn restarts_alternate_the_regimes_and_double_the_large_population() {
        // Every child below its founder, on a flat reward, and every probe
        // below the children: every run stalls and retires, and every
        // founder passes its probe (a valley below the modes, which are the
        // runs' means with their children's reward); new lineages come from
        // θ told on their own, as exploration founds them.
        let b = Bounds::new(&[(0.0, 1.0); 3]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let mut ls = Lineages::default();
        let mut starts = Vec::new();
        let mut x = [0.0; 3];
        for i in 0..8 {
            ls.told(&[0.1 * i as Real, 0.5, 0.5], 1.0, &b);
            while ls.can_exploit() {
                let drawn = ls.ask(&mut rng, &mut x, &b, Boundary::Reflect, 1);
                let fresh = |r: &Run| r.generation == 0 && r.open == 1 && r.rs.is_empty();
                if ls.live.len() == 1 && ls.live[0].run.as_deref().is_some_and(fresh) {
                    let r = ls.live[0].run.as_ref().unwrap();
                    starts.push((r.large, r.lambda, r.sigma));
                }
                let probed = matches!(drawn, Drawn::Probed);
                ls.told(&x, if probed { -1.0 } else { 0.0 }, &b);
            }
        }
        assert_eq!(starts.len(), 8);
        assert_eq!(ls.counts(), (8, 8));
        let base = default_population(3);
        // The first run has λ0 and σ0 and counts as small; the large regime
        // doubles from there.
        assert_eq!(starts[0], (false, base, SIGMA0));
        assert!(starts[1].0);
        let large: Vec<u32> = starts.iter().filter(|s| s.0).map(|s| s.1).collect();
        assert_eq!(large[..2], [2 * base, 4 * base]);
        for &(is_large, lambda, sigma) in &starts {
            if is_large {
                assert_eq!(sigma, SIGMA0);
            } else {
                assert!(lambda <= base * 2 && sigma <= SIGMA0 && sigma >= SIGMA0 / 100.0);
            }
        }
        // The regime that has spent less goes next: both ran.
        assert!(starts.iter().any(|s| !s.0));
    }

    #[test]
    #[cfg(feature = "serde")]
    fn a_run_starts_once_per_founder() {
        // Three founders, one started: 1 ≤ started ≤ 3 − 2 waiting.
        let b = Bounds::new(&[(0.0, 1.0)]).unwrap();
        let mut ls = Lineages::default();
        for (t, r) in [(0.1, 1.0), (0.5, 3.0), (0.9, 2.0)] {
            ls.told(&[t], r, &b);
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        ls.ask(&mut rng, &mut [0.0], &b, Boundary::Reflect, 1);
        assert!(ls.is_consistent(&b, u64::MAX) && (ls.founded, ls.started) == (3, 1));
        // A state that could start more runs than founders (found by fuzzing:
        // its later checkpoints were refused) or count a run it has not started.
        for started in [0, 2] {
            let mut forged = ls.clone();
            forged.started = started;
            assert!(!forged.is_consistent(&b, u64::MAX), "started = {started}");
        }
        let mut forged = ls.clone();
        forged.doublings = 1; // a doubling needs a restart
        assert!(!forged.is_consistent(&b, u64::MAX));
        // The run's open asks are its generation's pending ones; a waiting
        // founder has none.
        let running = ls.best.unwrap();
        let mut forged = ls.clone();
        forged.live[running].run.as_mut().unwrap().open += 1;
        assert!(!forged.is_consistent(&b, u64::MAX));
        // An open ask of a generation to come.
        let mut forged = ls.clone();
        forged.pending.back_mut().unwrap().generation += 1;
        forged.live[running].run.as_mut().unwrap().open -= 1;
        assert!(!forged.is_consistent(&b, u64::MAX));
        let waiting = (0..3).find(|&i| i != running).unwrap();
        let mut forged = ls.clone();
        let id = forged.live[waiting].id;
        forged.pending.push_back(Open {
            key: 7,
            id,
            generation: 0,
            sample: None,
            z2: None,
        });
        assert!(!forged.is_consistent(&b, u64::MAX));
        // A child's squared length that is none (negative or NaN), and a
        // generation's lengths that are not one per child told.
        assert!(ls.pending.back().unwrap().z2.is_some());
        for z2 in [-1.0, Real::NAN, Real::INFINITY] {
            let mut forged = ls.clone();
            forged.pending.back_mut().unwrap().z2 = Some(z2);
            assert!(!forged.is_consistent(&b, u64::MAX), "{z2}");
        }
        let mut forged = ls.clone();
        forged.live[running].run.as_mut().unwrap().norms.push(1.0);
        assert!(!forged.is_consistent(&b, u64::MAX));
        // Two live lineages with one id (found by fuzzing: the children of one
        // were credited to the other, and a later checkpoint was refused).
        let other = (0..3).find(|&i| i != running && i != waiting).unwrap();
        let mut forged = ls.clone();
        forged.live[other].id = forged.live[waiting].id;
        assert!(!forged.is_consistent(&b, u64::MAX));
    }

    #[test]
    fn one_run_at_a_time_from_a_founder_drawn_by_rank() {
        let b = Bounds::new(&[(0.0, 1.0)]).unwrap();
        let mut ls = Lineages::default();
        for (t, r) in [(0.1, 1.0), (0.5, 3.0), (0.9, 2.0)] {
            ls.told(&[t], r, &b);
        }
        // None runs yet; the summary shows the best founder as it would start.
        assert_eq!(ls.best, None);
        let tip: &[Real] = &[0.5];
        assert_eq!(
            ls.summary(),
            Some((SIGMA0, default_population(1), 3.0, tip))
        );
        // Over many first asks, each founder starts in proportion to the
        // log-rank weight of its tip: ln 3.5 − ln i for ranks i = 1, 2, 3.
        let mut counts = [0u32; 3];
        for seed in 0..3000 {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut copy = ls.clone();
            let mut x = [0.0];
            copy.ask(&mut rng, &mut x, &b, Boundary::Reflect, 1);
            let started: Vec<usize> = (0..3).filter(|&i| copy.live[i].run.is_some()).collect();
            assert_eq!(started.len(), 1);
            assert_eq!(copy.best, Some(started[0]));
            counts[started[0]] += 1;
        }
        let w = |i: Real| real::log(3.5) - real::log(i);
        let total = w(1.0) + w(2.0) + w(3.0);
        // Founder 1 has the best tip, founder 2 the second, founder 0 the third.
        for (k, rank) in [(1, 1.0), (2, 2.0), (0, 3.0)] {
            let share = counts[k] as Real / 3000.0;
            assert!((share - w(rank) / total).abs() < 0.03, "{k}: {share}");
        }
    }
}
