//! Lineages: a (1+1)-CMA-ES on every mode the search is refining.
//!
//! With [`Search::Lineages`] the exploitation step of Algorithm 1 (lines
//! 14–19: pick a parent through the inverted CDF, perturb it) picks a
//! *lineage* and perturbs its tip. Every particle that no open ask claims as
//! a child (each uniform draw of exploration, and any θ the caller tells on
//! its own) founds a lineage: its tip is that particle, its step size
//! σ0 = [`SIGMA0`] of each dimension's width, its shape the identity. A child
//! at least as good as the tip replaces it, as in a (1+1)-ES; every child
//! stays in the particle set, so `modes()`, the archive and the paper's
//! counts see every trial.
//!
//! - **Selection.** The [`MU`] best live tips carry the CMA-ES
//!   log-rank weights ln(μ + ½) − ln i (64%, 28% and 8% for μ = 3), the
//!   others weigh 0: pressure that is invariant to every monotone transform
//!   of the reward and that grows as the best tips close in, where weights
//!   over every particle let thousands of near-equal particles and the trail
//!   of each lineage dilute it.
//! - **Step size and shape** (Igel, Suttorp & Hansen 2006, "A computational
//!   efficient covariance matrix update and a (1+1)-CMA for evolution
//!   strategies"): the smoothed success rate p ← (1 − c_p)p + c_p·[success]
//!   with c_p = 1/12 sets σ ← σ·exp((p − 2/11)/(d_σ(1 − 2/11))),
//!   d_σ = 1 + d/2; a success while p < 0.44 updates the Cholesky factor
//!   A ← √(1−c⁺)A + √(1−c⁺)/‖z‖²·(√(1 + c⁺‖z‖²/(1−c⁺)) − 1)·(Az)zᵀ with
//!   c⁺ = 2/(d² + 6), so C = AAᵀ learns the local shape in O(d²) a trial.
//!   A failure worse than the tip's fifth ancestor applies the active
//!   (negative) update of Arnold & Hansen (2010), c⁻ = 0.4/(d^1.6 + 1),
//!   clamped to 0.5/(‖z‖² − 1) so that C stays positive definite. A is
//!   allocated at the first update: most lineages never succeed.
//! - **Retirement.** A lineage whose step has collapsed (σ times the longest
//!   axis of A below [`TOL_X`] of the width), or whose tip has not improved
//!   by more than [`TOL_F`] of its own magnitude for [`PATIENCE`] +
//!   [`PATIENCE_PER_DIM`]·d of its
//!   children (ties do not count: a plateau retires too), is retired: its tip stays a particle, and its share of the
//!   effort passes to the next best lineage and to exploration. This is what
//!   moves the search on from a mode that is done (the role of restarts in
//!   IPOP-CMA-ES, Auger & Hansen 2005). At most [`MAX_LIVE`] lineages are
//!   live; a new one beyond that displaces the worst.
//!
//!   A lineage whose tip comes within [`DUPLICATE_STEPS`] of its steps of a
//!   better tip, live or retired as converged, is a duplicate of that mode
//!   and retires too, so that each mode is refined once.
//!
//! The step actually taken is what the updates learn from: a child that the
//! bounds reflected updates σ but not A. A child is matched to its lineage
//! through the θ it was asked with, as in [`crate::local_scale`].
//!
//! Cost: O(d) per ask and tell, O(d²) where A exists; O(MAX_LIVE) when a tip
//! changes (the ranking); memory O(d) per live lineage, O(d²) for one with
//! a shape, and O(d) per open ask.

use crate::real::{self, Real};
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
    #[default]
    Particles,
    /// A lineage drawn by the rank of its tip, perturbed by its own
    /// (1+1)-CMA-ES step (this module).
    Lineages,
}

/// Live tips that carry a selection weight.
pub const MU: usize = 3;
/// The most live lineages at once.
pub const MAX_LIVE: usize = 64;
/// The initial step size, as a fraction of each dimension's width.
pub const SIGMA0: Real = 0.2;
/// A step below this fraction of the width retires the lineage.
pub const TOL_X: Real = 1e-12;
/// An improvement below this fraction of the tip's reward is none.
pub const TOL_F: Real = 1e-12;
/// Children without an improvement after which a lineage retires, plus
/// [`PATIENCE_PER_DIM`] per dimension: long enough for σ to shrink from
/// [`SIGMA0`] by a factor 10³ on failures alone.
pub const PATIENCE: u64 = 100;
/// See [`PATIENCE`].
pub const PATIENCE_PER_DIM: u64 = 20;
/// A lineage within this many of its steps of a better tip is a duplicate.
pub const DUPLICATE_STEPS: Real = 3.0;
/// The most open asks remembered, as in [`crate::local_scale::MAX_PENDING`].
pub const MAX_PENDING: usize = 1 << 12;

const P_TARGET: Real = 2.0 / 11.0;
const C_P: Real = 1.0 / 12.0;
const P_THRESH: Real = 0.44;
const ANCESTORS: usize = 5;
const MAX_SIGMA: Real = 1.0;

/// One (1+1)-CMA-ES: its tip, step size, success rate and shape.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Lineage {
    id: u64,
    tip: Vec<Real>,
    // In the internal, maximised sense.
    reward: Real,
    sigma: Real,
    p_succ: Real,
    // A factor of C = AAᵀ and its inverse, row-major d×d, and the evolution
    // path; all three empty while C is the identity.
    a: Vec<Real>,
    a_inv: Vec<Real>,
    path: Vec<Real>,
    // The rewards of the last tips it replaced, oldest first.
    ancestors: Vec<Real>,
    // Children told since the tip last improved by more than TOL_F.
    stalled: u64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Pending {
    key: u64,
    lineage: u64,
    // σ at the ask: the step in units of σ is what the shape learns from.
    sigma: Real,
    // The tip's reward at the ask: a child succeeds against the parent it
    // was drawn from, even when a sibling of its batch has moved the tip.
    parent: Real,
    // Whether the bounds changed the step (then only σ learns from it).
    folded: bool,
}

/// The live lineages, their ranking and the open asks.
#[derive(Debug, Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Lineages {
    live: Vec<Lineage>,
    // Indices into `live` of the MU best tips, best first.
    top: Vec<usize>,
    next_id: u64,
    pending: VecDeque<Pending>,
    // The step A·z of each open ask in units of σ and of the width, d per
    // entry, in the order of `pending`.
    zs: VecDeque<Real>,
    founded: u64,
    retired: u64,
    // The tips of the last lineages retired as converged (at most MAX_LIVE),
    // for the duplicate test.
    done: VecDeque<(Vec<Real>, Real)>,
    // The step of the ask or tell in progress, and a work vector.
    #[cfg_attr(feature = "serde", serde(skip))]
    scratch: Vec<Real>,
    #[cfg_attr(feature = "serde", serde(skip))]
    work: Vec<Real>,
}

use crate::hash::theta_key as key;

// The scratch buffers are work space, not state.
impl PartialEq for Lineages {
    fn eq(&self, o: &Self) -> bool {
        self.live == o.live
            && self.top == o.top
            && self.next_id == o.next_id
            && self.pending == o.pending
            && self.zs == o.zs
            && self.founded == o.founded
            && self.retired == o.retired
            && self.done == o.done
    }
}

/// The normalised prefix sums of the CMA-ES log-rank weights
/// ln(n + ½) − ln i over n = 1, 2, 3 ranked tips (tested against that
/// formula): a constant table, so an ask computes no logarithm.
const RANK_CDF: [[Real; MU]; MU] = [
    [1.0, 1.0, 1.0],
    [0.804_162_859_932_729_5, 1.0, 1.0],
    [0.637_042_571_241_216_8, 0.921_612_828_679_249_7, 1.0],
];

impl Lineages {
    /// Lineages founded and retired so far.
    pub(crate) fn counts(&self) -> (u64, u64) {
        (self.founded, self.retired)
    }

    /// Each live lineage's step size σ (fraction of the width) and tip reward
    /// (internal sense), best first.
    pub(crate) fn summary(&self) -> impl Iterator<Item = (Real, Real)> + '_ {
        self.top
            .iter()
            .map(|&i| (self.live[i].sigma, self.live[i].reward))
    }

    /// Whether exploitation has a lineage to draw.
    pub(crate) fn can_exploit(&self) -> bool {
        !self.top.is_empty()
    }

    /// Lines 14–19 with lineages: draws a lineage by rank and writes its
    /// tip plus σ·A·z (per dimension scaled by the width) into `out`.
    pub(crate) fn ask<R: Rng + ?Sized>(
        &mut self,
        rng: &mut R,
        out: &mut [Real],
        bounds: &Bounds,
        boundary: Boundary,
    ) {
        let n = self.top.len();
        // Lines 14–17 over the ranked tips: invert their cumulative weights.
        let u: Real = rng.random();
        let cumulative = &RANK_CDF[n - 1][..n];
        let pick = self.top[cumulative.iter().position(|&h| u < h).unwrap_or(n - 1)];
        let d = out.len();
        let lin = &self.live[pick];
        self.work.clear();
        for _ in 0..d {
            let v: Real = rng.sample(StandardNormal);
            self.work.push(v);
        }
        self.scratch.clear();
        if lin.a.is_empty() {
            self.scratch.extend_from_slice(&self.work);
        } else {
            let z = &self.work;
            self.scratch
                .extend((0..d).map(|j| (0..d).map(|k| lin.a[j * d + k] * z[k]).sum::<Real>()));
        }
        let mut folded = false;
        for j in 0..d {
            let y = self.scratch[j];
            let (lo, hi) = (bounds.low()[j], bounds.high()[j]);
            let mut x = lin.tip[j] + lin.sigma * bounds.width(j) * y;
            if !(x >= lo && x <= hi) {
                folded = true;
                x = match boundary {
                    Boundary::Clip => x.clamp(lo, hi),
                    _ if x.is_finite() => reflect(x, lo, hi),
                    _ => x.clamp(lo, hi),
                };
            }
            out[j] = if x.is_nan() {
                lin.tip[j]
            } else {
                x.clamp(lo, hi)
            };
        }
        if self.pending.len() == MAX_PENDING {
            self.pending.pop_front();
            self.zs.drain(..d);
        }
        self.pending.push_back(Pending {
            key: key(out),
            lineage: lin.id,
            sigma: lin.sigma,
            parent: lin.reward,
            folded,
        });
        self.zs.extend(self.scratch.iter().copied());
    }

    /// A told particle (θ, internal reward r): a child updates its lineage,
    /// any other θ founds one.
    pub(crate) fn told(&mut self, theta: &[Real], r: Real, bounds: &Bounds) {
        let d = theta.len();
        let k = key(theta);
        let found = crate::hash::find_open(&self.pending, |p| p.key == k);
        let child = found.and_then(|i| {
            let p = self.pending.remove(i)?;
            self.scratch.clear();
            self.scratch.extend(self.zs.drain(i * d..(i + 1) * d));
            self.live
                .iter()
                .position(|l| l.id == p.lineage)
                .map(|j| (j, p))
        });
        match child {
            Some((j, p)) => self.update(j, theta, r, p, bounds),
            None => self.found(theta, r),
        }
    }

    fn found(&mut self, theta: &[Real], r: Real) {
        let lineage = Lineage {
            id: self.next_id,
            tip: theta.to_vec(),
            reward: r,
            sigma: SIGMA0,
            p_succ: P_TARGET,
            a: Vec::new(),
            a_inv: Vec::new(),
            path: Vec::new(),
            ancestors: Vec::new(),
            stalled: 0,
        };
        self.next_id += 1;
        self.founded += 1;
        if self.live.len() == MAX_LIVE {
            // Keep the best MAX_LIVE: the new one displaces the worst, or is dropped.
            let (worst, w) = self
                .live
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.reward.total_cmp(&b.1.reward))
                .map(|(i, l)| (i, l.reward))
                .unwrap_or((0, Real::INFINITY));
            self.retired += 1;
            if r <= w {
                return;
            }
            self.live.swap_remove(worst);
        }
        self.live.push(lineage);
        self.rank();
    }

    /// A child of lineage `j` told: the success rule, the shape, the tip.
    /// `scratch` holds the child's step y = A·z (in units of σ and width).
    fn update(&mut self, j: usize, theta: &[Real], r: Real, asked: Pending, bounds: &Bounds) {
        let d = theta.len() as Real;
        let (y, work) = (&self.scratch, &mut self.work);
        let lin = &mut self.live[j];
        let success = r >= asked.parent;
        lin.p_succ = (1.0 - C_P) * lin.p_succ + if success { C_P } else { 0.0 };
        let damp = 1.0 + d / 2.0;
        lin.sigma = (lin.sigma * real::exp((lin.p_succ - P_TARGET) / (damp * (1.0 - P_TARGET))))
            .min(MAX_SIGMA);
        // The shape learns only from steps the bounds left alone, taken at
        // the σ the tip still has (a batch may have moved it since the ask).
        let learn = !asked.folded && asked.sigma > 0.0;
        if success && learn {
            lin.learn_success(y, work);
        }
        if success && r >= lin.reward {
            if r - lin.reward > TOL_F * real::fabs(lin.reward) {
                lin.stalled = 0;
            } else {
                lin.stalled += 1;
            }
            if lin.ancestors.len() == ANCESTORS {
                lin.ancestors.remove(0);
            }
            lin.ancestors.push(lin.reward);
            lin.tip.clear();
            lin.tip.extend_from_slice(theta);
            lin.reward = r;
        } else {
            lin.stalled += 1;
            if !success && learn && lin.ancestors.len() == ANCESTORS && r < lin.ancestors[0] {
                lin.learn_failure(y, work);
            }
        }
        let patience = PATIENCE + PATIENCE_PER_DIM * theta.len() as u64;
        let step = lin.sigma * lin.longest_axis();
        if step < TOL_X || lin.stalled >= patience {
            let done = self.live.swap_remove(j);
            if self.done.len() == MAX_LIVE {
                self.done.pop_front();
            }
            self.done.push_back((done.tip, done.reward));
            self.retired += 1;
        } else if success && r >= self.live[j].reward && self.duplicate(j, step, bounds) {
            self.live.swap_remove(j);
            self.retired += 1;
        }
        self.rank();
    }

    /// Whether lineage `j`, after a success with step length `step`, has come
    /// within [`DUPLICATE_STEPS`] steps of a tip at least as good (live, or
    /// retired as converged): it is refining a mode another lineage has, so
    /// its effort goes elsewhere. Distances are in units of each width.
    fn duplicate(&self, j: usize, step: Real, bounds: &Bounds) -> bool {
        let lin = &self.live[j];
        let reach = DUPLICATE_STEPS * step;
        let near = |tip: &[Real]| {
            let d2: Real = tip
                .iter()
                .zip(&lin.tip)
                .enumerate()
                .map(|(k, (a, b))| {
                    let u = (a - b) / bounds.width(k);
                    u * u
                })
                .sum();
            d2 < reach * reach
        };
        let live = self.live.iter().enumerate().any(|(i, o)| {
            i != j
                && (o.reward > lin.reward || o.reward == lin.reward && o.id < lin.id)
                && near(&o.tip)
        });
        live || self
            .done
            .iter()
            .any(|(tip, r)| *r >= lin.reward && near(tip))
    }

    /// The MU best live tips, best first (ties: the older lineage first).
    fn rank(&mut self) {
        self.top.clear();
        for i in 0..self.live.len() {
            let better = |a: usize, b: usize| {
                let (x, y) = (&self.live[a], &self.live[b]);
                x.reward > y.reward || x.reward == y.reward && x.id < y.id
            };
            let at = self
                .top
                .iter()
                .position(|&t| better(i, t))
                .unwrap_or(self.top.len());
            if at < MU {
                self.top.insert(at, i);
                self.top.truncate(MU);
            }
        }
    }

    /// Whether the state is one valid calls make, for particles in `bounds`
    /// with dimension `d`; used after decoding.
    #[cfg(feature = "serde")]
    pub(crate) fn is_consistent(&self, bounds: &Bounds) -> bool {
        let d = bounds.dim();
        let mut copy = self.clone();
        copy.rank();
        copy.top == self.top
            && self.live.len() <= MAX_LIVE
            && self.pending.len() <= MAX_PENDING
            && self.zs.len() == self.pending.len() * d
            && self.zs.iter().all(|z| z.is_finite())
            && self.pending.iter().all(|p| p.lineage < self.next_id)
            && self.retired <= self.founded
            && self.live.len() as u64 <= self.founded - self.retired
            && self.live.iter().all(|l| {
                l.id < self.next_id
                    && bounds.contains(&l.tip)
                    && l.reward.is_finite()
                    && l.sigma > 0.0
                    && l.sigma <= MAX_SIGMA
                    && (0.0..=1.0).contains(&l.p_succ)
                    && (l.a.is_empty() && l.a_inv.is_empty() && l.path.is_empty()
                        || l.a.len() == d * d && l.a_inv.len() == d * d && l.path.len() == d)
                    && l.a
                        .iter()
                        .chain(&l.a_inv)
                        .chain(&l.path)
                        .all(|v| v.is_finite())
                    && l.tip.len() == d
                    && l.ancestors.len() <= ANCESTORS
                    && l.ancestors.iter().all(|v| v.is_finite())
            })
            && self.done.len() <= MAX_LIVE
            && self
                .done
                .iter()
                .all(|(tip, r)| bounds.contains(tip) && r.is_finite())
    }
}

impl Lineage {
    /// A = A⁻¹ = I and a zero path, at the first update of the shape.
    fn ensure_shape(&mut self, d: usize) {
        if self.a.is_empty() {
            self.a.resize(d * d, 0.0);
            self.a_inv.resize(d * d, 0.0);
            for i in 0..d {
                self.a[i * d + i] = 1.0;
                self.a_inv[i * d + i] = 1.0;
            }
            self.path.resize(d, 0.0);
        }
    }

    /// A success (Igel et al. 2006): the evolution path p ← (1 − c_c)p +
    /// √(c_c(2 − c_c))·y, then C ← (1 − c⁺)C + c⁺·ppᵀ as a rank-one update
    /// of A along w = A⁻¹p; while the success rate is above the threshold
    /// the path only fades.
    fn learn_success(&mut self, y: &[Real], work: &mut Vec<Real>) {
        let d = y.len();
        let cc = 2.0 / (d as Real + 2.0);
        if self.p_succ >= P_THRESH {
            self.path.iter_mut().for_each(|p| *p *= 1.0 - cc);
            return;
        }
        self.ensure_shape(d);
        let gain = real::sqrt(cc * (2.0 - cc));
        for (p, &v) in self.path.iter_mut().zip(y) {
            *p = (1.0 - cc) * *p + gain * v;
        }
        work.clear();
        work.extend((0..d).map(|i| {
            (0..d)
                .map(|k| self.a_inv[i * d + k] * self.path[k])
                .sum::<Real>()
        }));
        let ww: Real = work.iter().map(|v| v * v).sum();
        if !(ww > 0.0 && ww.is_finite()) {
            return;
        }
        let c = 2.0 / ((d * d) as Real + 6.0);
        let alpha = real::sqrt(1.0 - c);
        let beta = alpha / ww * (real::sqrt(1.0 + c * ww / (1.0 - c)) - 1.0);
        rank_one(&mut self.a, &mut self.a_inv, work, alpha, beta);
    }

    /// A failure worse than the fifth ancestor (Arnold & Hansen 2010):
    /// C ← (1 + c⁻)C − c⁻·(Az)(Az)ᵀ, with z = A⁻¹y and c⁻ clamped so that C
    /// stays positive definite.
    fn learn_failure(&mut self, y: &[Real], work: &mut Vec<Real>) {
        let d = y.len();
        self.ensure_shape(d);
        work.clear();
        work.extend((0..d).map(|i| (0..d).map(|k| self.a_inv[i * d + k] * y[k]).sum::<Real>()));
        let zz: Real = work.iter().map(|v| v * v).sum();
        if !(zz > 0.0 && zz.is_finite()) {
            return;
        }
        let mut c = 0.4 / (real::pow(d as Real, 1.6) + 1.0);
        if zz > 1.0 {
            c = c.min(0.5 / (zz - 1.0));
        }
        let alpha = real::sqrt(1.0 + c);
        let beta = alpha / zz * (real::sqrt(1.0 - c * zz / (1.0 + c)) - 1.0);
        rank_one(&mut self.a, &mut self.a_inv, work, alpha, beta);
    }

    /// The longest row of A: the largest standard deviation of C along an
    /// axis, in units of σ.
    fn longest_axis(&self) -> Real {
        let d = self.tip.len();
        if self.a.is_empty() {
            return 1.0;
        }
        (0..d)
            .map(|i| real::sqrt(self.a[i * d..(i + 1) * d].iter().map(|v| v * v).sum()))
            .fold(0.0, Real::max)
    }
}

/// A ← A(αI + βvvᵀ) = αA + β(Av)vᵀ, and by Sherman–Morrison
/// A⁻¹ ← (A⁻¹ − γ·v(vᵀA⁻¹))/α with γ = β/(α + β‖v‖²): the O(d²) rank-one
/// update of a factor of C and of its inverse. `work` holds v on entry; it
/// is used for Av and vᵀA⁻¹ too.
fn rank_one(a: &mut [Real], a_inv: &mut [Real], work: &mut Vec<Real>, alpha: Real, beta: Real) {
    let d = work.len();
    let vv: Real = work.iter().map(|x| x * x).sum();
    let gamma = beta / (alpha + beta * vv);
    for i in 0..d {
        let av: Real = (0..d).map(|k| a[i * d + k] * work[k]).sum();
        work.push(av);
    }
    for k in 0..d {
        let va: Real = (0..d).map(|i| work[i] * a_inv[i * d + k]).sum();
        work.push(va);
    }
    let (v, rest) = work.split_at(d);
    let (av, va) = rest.split_at(d);
    for i in 0..d {
        for k in 0..d {
            a[i * d + k] = alpha * a[i * d + k] + beta * av[i] * v[k];
            a_inv[i * d + k] = (a_inv[i * d + k] - gamma * v[i] * va[k]) / alpha;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::real::tol;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// The log-rank weight of rank i (0-based) among `n` ranked tips.
    fn rank_weight(i: usize, n: usize) -> Real {
        real::log(n as Real + 0.5) - real::log(i as Real + 1.0)
    }

    #[test]
    fn the_rank_table_is_the_cma_log_weights() {
        for n in 1..=MU {
            let total: Real = (0..n).map(|i| rank_weight(i, n)).sum();
            let mut h = 0.0;
            for i in 0..n {
                h += rank_weight(i, n) / total;
                assert!((RANK_CDF[n - 1][i] - h).abs() < tol(1e-15), "{n} {i}");
            }
        }
    }

    #[test]
    fn rank_weights_are_the_cma_log_weights() {
        let w: Vec<Real> = (0..3).map(|i| rank_weight(i, 3)).collect();
        let s: Real = w.iter().sum();
        let p: Vec<Real> = w.iter().map(|x| (x / s * 100.0).round()).collect();
        assert_eq!(p, [64.0, 28.0, 8.0]);
    }

    #[test]
    fn the_updates_keep_a_inverse_the_inverse_of_a() {
        let d = 3;
        let mut lin = Lineage {
            id: 0,
            tip: alloc::vec![0.0; d],
            reward: 0.0,
            sigma: 0.1,
            p_succ: 0.1,
            a: Vec::new(),
            a_inv: Vec::new(),
            path: Vec::new(),
            ancestors: Vec::new(),
            stalled: 0,
        };
        let mut work = Vec::new();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        for i in 0..300 {
            let y: Vec<Real> = (0..d)
                .map(|_| 3.0 * rng.sample::<Real, _>(StandardNormal))
                .collect();
            if i % 3 == 0 {
                lin.learn_failure(&y, &mut work);
            } else {
                lin.learn_success(&y, &mut work);
            }
        }
        for i in 0..d {
            for k in 0..d {
                let p: Real = (0..d)
                    .map(|m| lin.a[i * d + m] * lin.a_inv[m * d + k])
                    .sum();
                let want = if i == k { 1.0 } else { 0.0 };
                assert!(
                    (p - want).abs() < if cfg!(feature = "f32") { 1e-4 } else { 1e-9 },
                    "{i} {k}: {p}"
                );
            }
        }
        let det = |a: &[Real]| {
            a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6])
                + a[2] * (a[3] * a[7] - a[4] * a[6])
        };
        assert!(det(&lin.a).abs() > 1e-12);
    }

    #[test]
    fn a_lineage_learns_the_shape_of_an_ellipsoid() {
        // Maximise −(x² + 1e4·y²) from a corner: A stretches along x, and the
        // tip reaches the optimum before the lineage retires.
        let b = Bounds::new(&[(-5.0, 5.0), (-5.0, 5.0)]).unwrap();
        let f = |t: &[Real]| -(t[0] * t[0] + 1e4 * t[1] * t[1]);
        for seed in 0..5 {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut ls = Lineages::default();
            ls.told(&[4.0, 4.0], f(&[4.0, 4.0]), &b);
            let (mut best, mut ratio) = (Real::NEG_INFINITY, 0.0 as Real);
            let mut x = [0.0; 2];
            while ls.can_exploit() {
                ls.ask(&mut rng, &mut x, &b, Boundary::Reflect);
                let r = f(&x);
                best = best.max(r);
                ls.told(&x, r, &b);
                if let Some(l) = ls.live.first().filter(|l| !l.a.is_empty()) {
                    let row = |i: usize| real::sqrt(l.a[2 * i].powi(2) + l.a[2 * i + 1].powi(2));
                    ratio = ratio.max(row(0) / row(1));
                }
            }
            assert!(best > -1e-12, "seed {seed}: best {best}");
            assert!(ratio > 30.0, "seed {seed}: axis ratio {ratio}");
        }
    }

    #[test]
    fn stalled_lineages_retire_and_the_ranking_follows() {
        let b = Bounds::new(&[(0.0, 1.0)]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut ls = Lineages::default();
        for (t, r) in [(0.1, 1.0), (0.5, 3.0), (0.9, 2.0), (0.3, 0.5)] {
            ls.told(&[t], r, &b);
        }
        let ids: Vec<u64> = ls.top.iter().map(|&i| ls.live[i].id).collect();
        assert_eq!(ids, [1, 2, 0]);
        // A flat reward: no child improves, every lineage retires in the end.
        let mut x = [0.0];
        for _ in 0..10_000 {
            if !ls.can_exploit() {
                break;
            }
            ls.ask(&mut rng, &mut x, &b, Boundary::Reflect);
            ls.told(&x, 0.0, &b);
        }
        assert!(!ls.can_exploit());
        assert_eq!(ls.counts(), (4, 4));
    }
}
