//! The distinct optima found so far: nearest-better clustering of the
//! particles.
//!
//! The particle set is a sample of the whole search, and its best particles
//! sit on every peak RLPF has found. [`Rlpf::modes`] splits the set into
//! basins by nearest-better clustering (NBC; Preuss, Schönemann & Emmerich
//! 2005; Preuss 2010, "Niching the CMA-ES via nearest-better clustering"):
//!
//! 1. every particle points to its nearest better particle (distances in Θ
//!    scaled to the unit box, so no dimension dominates);
//! 2. an edge is cut when it is longer than φ = 2 times the mean edge length
//!    (Preuss's rule) *and* longer than φ times the particle's distance to
//!    its nearest neighbour. The second test makes the cut local: RLPF's
//!    sets mix dense clouds around refined peaks with sparse exploration
//!    particles, so the mean edge alone would cut every sparse particle off;
//!    a peak, by contrast, has close neighbours and a far better particle;
//! 3. the best particle and every particle whose edge was cut root a tree:
//!    a mode, the best particle of its basin.
//!
//! Modes below `min_reward` are dropped, and a mode closer than `radius` to
//! a better one is merged into it. No new trial is evaluated: the test uses
//! only the particles already told.
//!
//! # Cost, and the approximation in high dimension
//! In up to [`EXACT_DIM`] dimensions, or below [`EXACT_LEN`] particles,
//! nearest-better and nearest-neighbour queries are exact, through a k-d
//! tree whose nodes keep the best rank below them: O(n log n) for the usual
//! sets. A k-d tree degrades to a linear scan per query in high dimension
//! (O(n²) in all), so there the queries are approximate: each particle's
//! nearest better is the nearest among the [`CANDIDATES`] better particles
//! closest to it along each of [`PROJECTIONS`] fixed random directions
//! (random projections, as in locality-sensitive hashing), and likewise its
//! nearest neighbour. That is O(n·(log n + d·PROJECTIONS·CANDIDATES)). A
//! found neighbour is never nearer than the true one, only sometimes
//! farther; the measured effect on the edges and the modes is in the README
//! ("Reliability") and in the tests here. The directions are fixed, so the
//! answer is deterministic.
//!
//! [`Rlpf::modes_until`] checks a caller's `stop` every few hundred
//! particles, so a long call can be interrupted.
//!
//! # Example
//! ```
//! use rlpf::{Config, MinReward, Real, Rlpf};
//! // Two equal peaks, at θ = 1 and θ = 4.
//! let f = |x: Real| -Real::min((x - 1.0).powi(2), (x - 4.0).powi(2));
//! let mut opt = Rlpf::new(Config::new(&[(0.0, 5.0)])?.seed(3))?;
//! let mut theta = [0.0];
//! for _ in 0..2000 {
//!     opt.ask_into(&mut theta)?;
//!     opt.tell(&theta, f(theta[0]))?;
//! }
//! let modes = opt.modes(Some(MinReward::Absolute(-1e-4)), Some(0.5))?;
//! assert_eq!(modes.len(), 2);
//! assert!(modes.iter().any(|m| (m.theta[0] - 1.0).abs() < 1e-2));
//! assert!(modes.iter().any(|m| (m.theta[0] - 4.0).abs() < 1e-2));
//! # Ok::<(), rlpf::Error>(())
//! ```

use crate::real::{self, Real};
use alloc::vec;
use alloc::vec::Vec;

use crate::error::{Error, Result};
use crate::rlpf::Rlpf;

/// φ of nearest-better clustering (Preuss 2010).
pub const PHI: Real = 2.0;

/// The lowest reward a mode may have.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MinReward {
    /// A reward, in the caller's sense.
    Absolute(Real),
    /// A fraction f in (0, 1] of the best reward: rewards within (1 − f)·|best|
    /// of the best (costs likewise, with `minimize`).
    Fraction(Real),
}

/// One distinct optimum.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// θ of the best particle of the basin.
    pub theta: Vec<Real>,
    /// Its reward, in the caller's sense.
    pub reward: Real,
    /// Particles in the basin (merged basins included).
    pub count: usize,
    /// Root mean square distance of the basin's particles to `theta`, in
    /// parameter units.
    pub spread: Real,
    /// The index of the particle (as in [`Rlpf::theta`]).
    pub index: usize,
}

const LEAF: usize = 8;
const NONE: u32 = u32::MAX;

/// Up to this dimension the queries are exact (a k-d tree).
pub const EXACT_DIM: usize = 8;
/// Below this many particles the queries are exact in any dimension.
pub const EXACT_LEN: usize = 4096;
/// Random directions of the approximate search.
pub const PROJECTIONS: usize = 16;
/// Candidates taken on each side of a particle along each direction.
pub const CANDIDATES: usize = 6;
// Hops along the found candidate's own nearest-better chain.
const CHAIN: usize = 4;
// `stop` is asked after every this many particles.
const STOP_EVERY: usize = 256;

/// How the nearest-better and nearest-neighbour queries are answered.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Search {
    Exact,
    Projected,
}

/// Inserted positions 0..n, with the nearest inserted one on either side of
/// a position in O(n/4096 + 64) at worst: a bitset and a bitset of its
/// non-empty words.
struct Marks {
    bits: Vec<u64>,
    words: Vec<u64>,
}

impl Marks {
    fn new(n: usize) -> Self {
        let w = n.div_ceil(64);
        Marks {
            bits: vec![0; w],
            words: vec![0; w.div_ceil(64)],
        }
    }

    fn insert(&mut self, pos: usize) {
        self.bits[pos / 64] |= 1 << (pos % 64);
        self.words[pos / 4096] |= 1 << ((pos / 64) % 64);
    }

    /// The largest marked position below `pos`.
    fn prev(&self, pos: usize) -> Option<usize> {
        let (w, b) = (pos / 64, pos % 64);
        let below = self.bits[w] & ((1u64 << b) - 1);
        if below != 0 {
            return Some(w * 64 + 63 - below.leading_zeros() as usize);
        }
        // The last non-empty word before w.
        let (s, t) = (w / 64, w % 64);
        let mut word = self.words[s] & ((1u64 << t) - 1);
        let mut s = s;
        while word == 0 {
            if s == 0 {
                return None;
            }
            s -= 1;
            word = self.words[s];
        }
        let w = s * 64 + 63 - word.leading_zeros() as usize;
        Some(w * 64 + 63 - self.bits[w].leading_zeros() as usize)
    }

    /// The smallest marked position above `pos`.
    fn next(&self, pos: usize) -> Option<usize> {
        let (w, b) = (pos / 64, pos % 64);
        let above = if b == 63 {
            0
        } else {
            self.bits[w] & (!0u64 << (b + 1))
        };
        if above != 0 {
            return Some(w * 64 + above.trailing_zeros() as usize);
        }
        let (s, t) = (w / 64, w % 64);
        let mut word = if t == 63 {
            0
        } else {
            self.words[s] & (!0u64 << (t + 1))
        };
        let mut s = s;
        while word == 0 {
            s += 1;
            if s >= self.words.len() {
                return None;
            }
            word = self.words[s];
        }
        let w = s * 64 + word.trailing_zeros() as usize;
        Some(w * 64 + self.bits[w].trailing_zeros() as usize)
    }
}

/// The approximate search of high dimensions: the particles sorted along
/// each of [`PROJECTIONS`] random directions; the better particles are
/// marked in rank order, so the marked neighbours of a particle along a
/// direction are its better particles nearest along it.
struct Projected<'a> {
    x: &'a [Real],
    d: usize,
    // For each direction: the particles in order along it, and each one's position.
    sorted: Vec<Vec<u32>>,
    pos: Vec<Vec<u32>>,
    marks: Vec<Marks>,
    // Candidates already measured for the query in progress.
    seen: Vec<u32>,
}

impl<'a> Projected<'a> {
    fn new(x: &'a [Real], d: usize) -> Self {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let n = x.len() / d;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0x6e62_635f_7270);
        let mut sorted = Vec::with_capacity(PROJECTIONS);
        let mut pos = Vec::with_capacity(PROJECTIONS);
        let mut along = vec![0.0 as Real; n];
        for _ in 0..PROJECTIONS {
            let dir: Vec<Real> = (0..d).map(|_| StandardNormal.sample(&mut rng)).collect();
            for (i, a) in along.iter_mut().enumerate() {
                *a = x[i * d..(i + 1) * d]
                    .iter()
                    .zip(&dir)
                    .map(|(u, v)| u * v)
                    .sum();
            }
            let (order, at) = sorted_with_rank(n, |a, b| along[a].total_cmp(&along[b]));
            sorted.push(order);
            pos.push(at);
        }
        Projected {
            x,
            d,
            sorted,
            pos,
            marks: (0..PROJECTIONS).map(|_| Marks::new(n)).collect(),
            seen: Vec::with_capacity(2 * PROJECTIONS * CANDIDATES),
        }
    }

    #[inline]
    fn point(&self, i: u32) -> &[Real] {
        let i = i as usize;
        &self.x[i * self.d..(i + 1) * self.d]
    }

    /// Marks particle `i` as better than every later query.
    fn mark(&mut self, i: u32) {
        for (m, at) in self.marks.iter_mut().zip(&self.pos) {
            m.insert(at[i as usize] as usize);
        }
    }

    /// The nearest of `i`'s candidates (index, squared distance): its
    /// marked (better) neighbours along each direction, or all neighbours.
    fn nearest(&mut self, i: u32, better: bool, distinct: bool) -> Option<(u32, Real)> {
        self.seen.clear();
        let mut best = (NONE, Real::INFINITY);
        let q = i as usize;
        for p in 0..PROJECTIONS {
            let at = self.pos[p][q] as usize;
            for forward in [false, true] {
                let (mut cur, mut found, mut steps) = (at, 0, 0);
                // Copies at distance 0 do not count towards a distinct search.
                while found < CANDIDATES && steps < 8 * CANDIDATES {
                    let step = match (better, forward) {
                        (true, false) => self.marks[p].prev(cur),
                        (true, true) => self.marks[p].next(cur),
                        (false, false) => cur.checked_sub(1),
                        (false, true) => Some(cur + 1).filter(|&c| c < self.sorted[p].len()),
                    };
                    let Some(next) = step else { break };
                    cur = next;
                    steps += 1;
                    let j = self.sorted[p][cur];
                    // Candidates met along an earlier direction: a short
                    // list in cache rather than a mark in an n-long array.
                    if self.seen.contains(&j) {
                        found += 1;
                        continue;
                    }
                    self.seen.push(j);
                    // Most candidates are farther than the best so far: stop
                    // summing (and reading their θ) once they are.
                    let Some(d2) = dist2_below(self.point(i), self.point(j), best.1) else {
                        found += 1;
                        continue;
                    };
                    if distinct && d2 == 0.0 {
                        continue;
                    }
                    found += 1;
                    best = (j, d2);
                }
            }
        }
        (best.0 != NONE).then_some(best)
    }
}

struct Node {
    lo: u32,
    hi: u32,
    // Children, or NONE for a leaf.
    left: u32,
    right: u32,
    axis: u32,
    split: Real,
    // The best (smallest) rank in the subtree.
    min_rank: u32,
}

/// A k-d tree over unit-box coordinates, with the best rank of each subtree.
struct Tree<'a> {
    x: &'a [Real],
    d: usize,
    rank: &'a [u32],
    idx: Vec<u32>,
    nodes: Vec<Node>,
}

impl<'a> Tree<'a> {
    fn new(x: &'a [Real], d: usize, rank: &'a [u32]) -> Self {
        let n = rank.len();
        let mut t = Tree {
            x,
            d,
            rank,
            idx: (0..n as u32).collect(),
            nodes: Vec::with_capacity(2 * n / LEAF + 1),
        };
        if n > 0 {
            t.build(0, n);
        }
        t
    }

    #[inline]
    fn point(&self, i: u32) -> &[Real] {
        let i = i as usize;
        &self.x[i * self.d..(i + 1) * self.d]
    }

    fn build(&mut self, lo: usize, hi: usize) -> u32 {
        let id = self.nodes.len() as u32;
        let min_rank = self.idx[lo..hi]
            .iter()
            .map(|&i| self.rank[i as usize])
            .min()
            .unwrap_or(NONE);
        self.nodes.push(Node {
            lo: lo as u32,
            hi: hi as u32,
            left: NONE,
            right: NONE,
            axis: 0,
            split: 0.0,
            min_rank,
        });
        if hi - lo <= LEAF {
            return id;
        }
        // Split the widest dimension at its median: clustered sets stay balanced.
        let (mut axis, mut widest) = (0, -1.0);
        for j in 0..self.d {
            let (mut a, mut b) = (Real::INFINITY, Real::NEG_INFINITY);
            for &i in &self.idx[lo..hi] {
                let v = self.x[i as usize * self.d + j];
                a = a.min(v);
                b = b.max(v);
            }
            if b - a > widest {
                (axis, widest) = (j, b - a);
            }
        }
        let mid = (lo + hi) / 2;
        let (x, d) = (self.x, self.d);
        self.idx[lo..hi].select_nth_unstable_by(mid - lo, |&a, &b| {
            x[a as usize * d + axis].total_cmp(&x[b as usize * d + axis])
        });
        let split = x[self.idx[mid] as usize * d + axis];
        let left = self.build(lo, mid);
        let right = self.build(mid, hi);
        let node = &mut self.nodes[id as usize];
        (node.left, node.right, node.axis, node.split) = (left, right, axis as u32, split);
        id
    }

    /// The nearest particle to `q` other than `me` with rank below `limit`
    /// and, if `distinct`, at a distance > 0: (index, squared distance).
    fn nearest(&self, q: &[Real], me: u32, limit: u32, distinct: bool) -> Option<(u32, Real)> {
        let mut best = (NONE, Real::INFINITY);
        if !self.nodes.is_empty() {
            self.search(0, q, me, limit, distinct, &mut best);
        }
        (best.0 != NONE).then_some(best)
    }

    fn search(
        &self,
        id: u32,
        q: &[Real],
        me: u32,
        limit: u32,
        distinct: bool,
        best: &mut (u32, Real),
    ) {
        let node = &self.nodes[id as usize];
        // Nothing is nearer than a copy of `q` already found: without this,
        // k particles told at one θ would cost O(k) a query (every split
        // plane through them is at distance 0), so O(k²) in all.
        if node.min_rank >= limit || best.1 == 0.0 {
            return;
        }
        if node.left == NONE {
            for &j in &self.idx[node.lo as usize..node.hi as usize] {
                if j == me || self.rank[j as usize] >= limit {
                    continue;
                }
                let d2 = dist2(q, self.point(j));
                if d2 < best.1 && !(distinct && d2 == 0.0) {
                    *best = (j, d2);
                }
            }
            return;
        }
        let diff = q[node.axis as usize] - node.split;
        let (near, far) = if diff < 0.0 {
            (node.left, node.right)
        } else {
            (node.right, node.left)
        };
        self.search(near, q, me, limit, distinct, best);
        if diff * diff <= best.1 {
            self.search(far, q, me, limit, distinct, best);
        }
    }
}

/// Step 1 of the clustering: each particle's nearest better (`NONE` for the
/// best) and the edge's length, by the exact `tree` or the `projected`
/// search; `None` when `stop` said true.
fn nearest_better(
    x: &[Real],
    d: usize,
    order: &[u32],
    rank: &[u32],
    tree: Option<&Tree<'_>>,
    mut projected: Option<&mut Projected<'_>>,
    stop: &mut dyn FnMut() -> bool,
) -> Option<(Vec<u32>, Vec<Real>)> {
    let n = order.len();
    let point = |i: usize| &x[i * d..(i + 1) * d];
    let mut parent = vec![NONE; n];
    let mut length = vec![0.0; n];
    if let Some(p) = projected.as_deref_mut() {
        p.mark(order[0]);
    }
    for (k, &i) in order.iter().enumerate().skip(1) {
        if k % STOP_EVERY == 0 && stop() {
            return None;
        }
        let found = match (tree, projected.as_deref_mut()) {
            (Some(t), _) => t.nearest(point(i as usize), i, rank[i as usize], false),
            (_, Some(p)) => {
                let found = p.nearest(i, true, false);
                p.mark(i);
                found
            }
            _ => None,
        };
        // A better particle exists below rank 0 (the best is marked first).
        let Some((mut j, mut d2)) = found else {
            continue;
        };
        if tree.is_none() {
            // The nearest-better chain of the candidate found is better
            // still, and often nearer: a few hops of it are candidates too.
            let mut c = parent[j as usize];
            for _ in 0..CHAIN {
                if c == NONE {
                    break;
                }
                let e = dist2(point(i as usize), point(c as usize));
                if e < d2 {
                    (j, d2) = (c, e);
                }
                c = parent[c as usize];
            }
        }
        parent[i as usize] = j;
        length[i as usize] = real::sqrt(d2);
    }
    Some((parent, length))
}

/// |a − b| from [`halved`] (the tests' reference; `modes()` keeps the
/// halved form, which cannot overflow).
#[cfg(test)]
fn distance(a: &[Real], b: &[Real]) -> Real {
    let (big, rms) = halved(a, b);
    2.0 * big * real::sqrt(rms * a.len() as Real)
}

/// The distance between `a` and `b` as (h, q): the largest halved
/// difference |a_k/2 − b_k/2| and the mean square of the differences in
/// units of it, so that the distance is 2h·√(q·d) and h·√q (a twice the
/// RMS difference per coordinate) never overflows, however far apart.
fn halved(a: &[Real], b: &[Real]) -> (Real, Real) {
    let big = a
        .iter()
        .zip(b)
        .map(|(x, y)| real::fabs(x / 2.0 - y / 2.0))
        .fold(0.0, Real::max);
    if big == 0.0 {
        return (0.0, 0.0);
    }
    let sum: Real = a
        .iter()
        .zip(b)
        .map(|(x, y)| {
            let q = (x / 2.0 - y / 2.0) / big;
            q * q
        })
        .sum();
    (big, sum / a.len() as Real)
}

/// The squared distance if it is below `bound`, else `None`, summed in
/// blocks so that a far point is given up early. Below the bound it is
/// exactly [`dist2`]'s sum (the same additions in the same order).
#[inline]
fn dist2_below(a: &[Real], b: &[Real], bound: Real) -> Option<Real> {
    let mut sum = 0.0;
    for (x, y) in a.chunks(8).zip(b.chunks(8)) {
        for (u, v) in x.iter().zip(y) {
            sum += (u - v) * (u - v);
        }
        if sum >= bound {
            return None;
        }
    }
    Some(sum)
}

#[inline]
fn dist2(a: &[Real], b: &[Real]) -> Real {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

impl Rlpf {
    /// The distinct optima found so far, best first: nearest-better
    /// clustering of the particles ([`crate::modes`]). `min_reward` drops
    /// worse modes; `radius` (parameter units) merges a mode into a better
    /// one closer than it. O(n log n) for the usual sets.
    pub fn modes(&self, min_reward: Option<MinReward>, radius: Option<Real>) -> Result<Vec<Mode>> {
        self.modes_until(min_reward, radius, &mut || false)
            .map(|m| m.unwrap_or_default())
    }

    /// As [`Rlpf::modes`], asking `stop` every few hundred particles and
    /// returning `Ok(None)` as soon as it says true (a caller's interrupt,
    /// such as a pending Ctrl-C).
    pub fn modes_until(
        &self,
        min_reward: Option<MinReward>,
        radius: Option<Real>,
        stop: &mut dyn FnMut() -> bool,
    ) -> Result<Option<Vec<Mode>>> {
        let search = if self.dim() <= EXACT_DIM || self.len() < EXACT_LEN {
            Search::Exact
        } else {
            Search::Projected
        };
        let Some((kept, basin)) = self.basins_with(min_reward, radius, search, stop)? else {
            return Ok(None);
        };
        let n = self.len();
        // The RMS distance, scaled by each basin's farthest member so that
        // boxes wider than 1e154 do not overflow the squares, and computed
        // in units of 2√d (the distance over 2√d is at most the largest
        // float) so that neither does a distance across a box near the
        // largest float (found by fuzzing: a NaN spread). The spread itself
        // saturates at the largest float.
        let mut count = vec![0usize; n];
        let mut far = vec![0.0 as Real; n];
        let members = || {
            basin
                .iter()
                .enumerate()
                .filter(|&(_, &m)| m != NONE)
                .map(|(i, &m)| {
                    let (big, rms) = halved(self.theta(i), self.theta(m as usize));
                    (m as usize, big * real::sqrt(rms))
                })
        };
        for (m, d) in members() {
            count[m] += 1;
            far[m] = far[m].max(d);
        }
        let mut sum_sq = vec![0.0; n];
        for (m, d) in members() {
            if far[m] > 0.0 {
                sum_sq[m] += (d / far[m]) * (d / far[m]);
            }
        }
        Ok(Some(
            kept.iter()
                .map(|&m| {
                    let m = m as usize;
                    Mode {
                        theta: self.theta(m).to_vec(),
                        reward: self.reward(m),
                        count: count[m],
                        spread: real::fmin(
                            2.0 * real::sqrt(self.dim() as Real)
                                * (far[m] * real::sqrt(sum_sq[m] / count[m] as Real)),
                            Real::MAX,
                        ),
                        index: m,
                    }
                })
                .collect(),
        ))
    }

    /// The modes, best first, and the mode of each particle (`NONE`: its
    /// basin was dropped by `min_reward`), with the exact search.
    #[cfg(test)]
    fn basins(
        &self,
        min_reward: Option<MinReward>,
        radius: Option<Real>,
    ) -> Result<(Vec<u32>, Vec<u32>)> {
        self.basins_with(min_reward, radius, Search::Exact, &mut || false)
            .map(|b| b.unwrap_or_default())
    }

    /// As `basins` with the given search; `None` when `stop` said true.
    #[allow(clippy::type_complexity)]
    fn basins_with(
        &self,
        min_reward: Option<MinReward>,
        radius: Option<Real>,
        search: Search,
        stop: &mut dyn FnMut() -> bool,
    ) -> Result<Option<(Vec<u32>, Vec<u32>)>> {
        let threshold = self.mode_threshold(min_reward)?;
        if let Some(r) = radius {
            if !(r.is_finite() && r >= 0.0) {
                return Err(Error::InvalidOption {
                    name: "radius",
                    value: r,
                    expected: "finite and >= 0",
                });
            }
        }
        let (n, d) = (self.len(), self.dim());
        if n == 0 {
            return Ok(Some((Vec::new(), Vec::new())));
        }
        // Rewards in the maximised sense; ties go to the earlier particle.
        let rewards = self.particles().rewards();
        let (order, rank) = by_reward(rewards);
        let bounds = self.config().bounds();
        let mut x = Vec::with_capacity(n * d);
        for i in 0..n {
            for (j, &v) in self.theta(i).iter().enumerate() {
                x.push((v - bounds.low()[j]) / bounds.width(j));
            }
        }
        let (tree, mut projected) = match search {
            Search::Exact => (Some(Tree::new(&x, d, &rank)), None),
            Search::Projected => (None, Some(Projected::new(&x, d))),
        };
        let point = |i: usize| &x[i * d..(i + 1) * d];

        // Step 1: the nearest-better edges and their lengths.
        let Some((parent, length)) = nearest_better(
            &x,
            d,
            &order,
            &rank,
            tree.as_ref(),
            projected.as_mut(),
            stop,
        ) else {
            return Ok(None);
        };
        let total: Real = length.iter().sum();
        let mean = if n > 1 { total / (n - 1) as Real } else { 0.0 };

        let mut closest_child = vec![Real::INFINITY; n];
        if search == Search::Projected {
            for (j, &p) in parent.iter().enumerate() {
                if p != NONE && length[j] > 0.0 {
                    let c = &mut closest_child[p as usize];
                    *c = c.min(length[j]);
                }
            }
        }

        // Steps 2–3: cut long edges; each particle joins the root of its parent.
        let mut root = vec![NONE; n];
        for (k, &i) in order.iter().enumerate() {
            if k % STOP_EVERY == STOP_EVERY - 1 && stop() {
                return Ok(None);
            }
            let i = i as usize;
            let p = parent[i];
            let cut = p == NONE
                || (length[i] > PHI * mean && {
                    let nn = match (&tree, &mut projected) {
                        (Some(t), _) => t.nearest(point(i), i as u32, NONE, true),
                        (_, Some(p)) => p.nearest(i as u32, false, true),
                        _ => None,
                    }
                    .map_or(Real::INFINITY, |(_, d2)| d2);
                    // The approximate search also knows the particles whose
                    // nearest better i is: often i's nearest neighbour.
                    let nn = nn.min(closest_child[i] * closest_child[i]);
                    length[i] * length[i] > PHI * PHI * nn
                });
            root[i] = if cut { i as u32 } else { root[p as usize] };
        }

        // Filter by reward, then merge modes closer than `radius` into better ones.
        let mut kept: Vec<u32> = Vec::new();
        let mut target = vec![NONE; n];
        for &i in &order {
            if root[i as usize] != i {
                continue;
            }
            if rewards[i as usize] < threshold {
                break; // `order` is sorted: every later root is worse
            }
            let near = radius.and_then(|r| {
                kept.iter()
                    .map(|&k| (k, dist2(self.theta(k as usize), self.theta(i as usize))))
                    .filter(|&(_, d2)| d2 < r * r)
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(k, _)| k)
            });
            target[i as usize] = match near {
                Some(k) => k,
                None => {
                    kept.push(i);
                    i
                }
            };
        }
        let basin = root.iter().map(|&r| target[r as usize]).collect();
        Ok(Some((kept, basin)))
    }

    /// The lowest reward of a mode, in the maximised sense.
    fn mode_threshold(&self, min_reward: Option<MinReward>) -> Result<Real> {
        let sign = if self.config().maximizes() { 1.0 } else { -1.0 };
        match min_reward {
            None => Ok(Real::NEG_INFINITY),
            Some(MinReward::Absolute(r)) if r.is_finite() => Ok(sign * r),
            Some(MinReward::Absolute(r)) => Err(Error::InvalidOption {
                name: "min_reward",
                value: r,
                expected: "finite",
            }),
            Some(MinReward::Fraction(f)) if f > 0.0 && f <= 1.0 => {
                let best = self
                    .particles()
                    .rewards()
                    .iter()
                    .copied()
                    .fold(Real::NEG_INFINITY, Real::max);
                Ok(best - (1.0 - f) * real::fabs(best))
            }
            Some(MinReward::Fraction(f)) => Err(Error::InvalidOption {
                name: "min_reward",
                value: f,
                expected: "a fraction in (0, 1]",
            }),
        }
    }
}

/// The particles best first (rewards in the maximised sense; ties go to the
/// earlier particle), and each particle's rank in that order.
fn by_reward(rewards: &[Real]) -> (Vec<u32>, Vec<u32>) {
    sorted_with_rank(rewards.len(), |a, b| rewards[b].total_cmp(&rewards[a]))
}

/// The indices 0..n in the order `cmp` gives (ties to the lower index, so
/// the order is total and needs no stable sort), and each index's place in it.
fn sorted_with_rank(
    n: usize,
    cmp: impl Fn(usize, usize) -> core::cmp::Ordering,
) -> (Vec<u32>, Vec<u32>) {
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_unstable_by(|&a, &b| cmp(a as usize, b as usize).then(a.cmp(&b)));
    let mut rank = vec![0u32; n];
    for (r, &i) in order.iter().enumerate() {
        rank[i as usize] = r as u32;
    }
    (order, rank)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rlpf::Config;

    fn brute_nearest(
        x: &[Real],
        d: usize,
        rank: &[u32],
        me: usize,
        limit: u32,
        distinct: bool,
    ) -> Option<Real> {
        (0..rank.len())
            .filter(|&j| j != me && rank[j] < limit)
            .map(|j| dist2(&x[me * d..(me + 1) * d], &x[j * d..(j + 1) * d]))
            .filter(|&d2| !(distinct && d2 == 0.0))
            .min_by(|a, b| a.total_cmp(b))
    }

    #[test]
    fn tree_queries_match_brute_force() {
        // A clustered 2D set with duplicates, as SIR leaves them.
        let mut x = Vec::new();
        let mut s: u64 = 1;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as Real / (1u64 << 53) as Real
        };
        for i in 0..700 {
            let c = if i % 3 == 0 { 0.2 } else { 0.7 };
            x.push(c + 0.05 * next());
            x.push(next());
        }
        x.extend_from_slice(&[0.5, 0.5, 0.5, 0.5]);
        // Many copies of one point and of one coordinate, as repeated trials
        // of one θ and clipped samples leave them: a copy found ends a search.
        for i in 0..300 {
            x.extend_from_slice(&[0.3, if i % 2 == 0 { 0.3 } else { next() }]);
        }
        let n = x.len() / 2;
        let rank: Vec<u32> = (0..n as u32).map(|i| (i * 7919) % n as u32).collect();
        let tree = Tree::new(&x, 2, &rank);
        for i in 0..n {
            for (limit, distinct) in [(rank[i], false), (NONE, true), (NONE, false)] {
                let got = tree
                    .nearest(&x[2 * i..2 * i + 2], i as u32, limit, distinct)
                    .map(|r| r.1);
                assert_eq!(
                    got,
                    brute_nearest(&x, 2, &rank, i, limit, distinct),
                    "{i} {limit}"
                );
            }
        }
    }

    #[test]
    fn marks_find_the_nearest_marked_positions() {
        let n = 10_000;
        let mut m = Marks::new(n);
        let mut set = vec![false; n];
        let mut s: u64 = 7;
        for round in 0..200 {
            for _ in 0..(1 + round % 7) {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let p = (s >> 33) as usize % n;
                m.insert(p);
                set[p] = true;
            }
            for q in (0..n).step_by(97).chain([0, 63, 64, 4095, 4096, n - 1]) {
                assert_eq!(m.prev(q), (0..q).rev().find(|&p| set[p]), "{q}");
                assert_eq!(m.next(q), (q + 1..n).find(|&p| set[p]), "{q}");
            }
        }
    }

    /// A run in `d` dimensions on four peaks, with many exploration particles.
    fn high_dim_run(d: usize, n: usize, seed: u64) -> Rlpf {
        let peaks = [0.25, -0.5, 0.6, -0.1];
        let f = |t: &[Real]| {
            peaks
                .iter()
                .enumerate()
                .map(|(k, &c)| {
                    let s: Real = t
                        .iter()
                        .enumerate()
                        .map(|(j, &x)| (x - if j % 4 == k { c } else { -c / 2.0 }).powi(2))
                        .sum();
                    -s - k as Real * 0.1
                })
                .fold(Real::NEG_INFINITY, Real::max)
        };
        // The particle search: its cloud around every peak is the harder
        // case for the approximation (the lineages' is a few tight clusters).
        let cfg = Config::new(&vec![(-1.0, 1.0); d])
            .unwrap()
            .seed(seed)
            .search(crate::Search::Particles)
            .n_explore(n as u64 / 4);
        let mut opt = Rlpf::new(cfg).unwrap();
        let mut t = vec![0.0; d];
        for _ in 0..n {
            opt.ask_into(&mut t).unwrap();
            opt.tell(&t, f(&t)).unwrap();
        }
        opt
    }

    /// The approximate search against the exact one in high dimension:
    /// every edge it finds is at least the exact one, most are the same,
    /// and the modes agree on the best ones.
    #[test]
    fn projected_search_is_close_to_the_exact_one() {
        for (d, seed) in [(20, 1), (50, 2), (50, 3)] {
            let opt = high_dim_run(d, 3000, seed);
            let (n, x) = (opt.len(), unit(&opt));
            let rewards = opt.particles().rewards();
            let (order, rank) = by_reward(rewards);
            let tree = Tree::new(&x, d, &rank);
            let mut p = Projected::new(&x, d);
            let (pe, le) =
                nearest_better(&x, d, &order, &rank, Some(&tree), None, &mut || false).unwrap();
            let (pa, la) =
                nearest_better(&x, d, &order, &rank, None, Some(&mut p), &mut || false).unwrap();
            let (mut same, mut ratio) = (0, 0.0);
            for &i in &order[1..] {
                let i = i as usize;
                assert!(rank[pa[i] as usize] < rank[i] && rank[pe[i] as usize] < rank[i]);
                assert!(la[i] >= le[i]);
                same += usize::from(la[i] == le[i]);
                ratio += if le[i] > 0.0 { la[i] / le[i] } else { 1.0 };
            }
            let (same, ratio) = (same as Real / (n - 1) as Real, ratio / (n - 1) as Real);
            assert!(
                same > 0.55 && ratio < 1.1,
                "d = {d}: {same} exact, mean ratio {ratio}"
            );
            let exact = opt
                .basins_with(None, None, Search::Exact, &mut || false)
                .unwrap()
                .unwrap();
            let approx = opt
                .basins_with(None, None, Search::Projected, &mut || false)
                .unwrap()
                .unwrap();
            // The same modes, and nearly every particle in the same basin.
            assert_eq!(exact.0, approx.0, "d = {d}");
            let agree = exact
                .1
                .iter()
                .zip(&approx.1)
                .filter(|(a, b)| a == b)
                .count();
            let agree = agree as Real / n as Real;
            std::eprintln!(
                "d = {d}: edges {same:.3} exact, mean ratio {ratio:.4}, basins {agree:.4}"
            );
            assert!(agree > 0.9, "d = {d}: {agree}");
        }
    }

    fn unit(opt: &Rlpf) -> Vec<Real> {
        let b = opt.config().bounds();
        (0..opt.len())
            .flat_map(|i| {
                opt.theta(i)
                    .iter()
                    .enumerate()
                    .map(move |(j, &v)| (v - b.low()[j]) / b.width(j))
            })
            .collect()
    }

    #[test]
    fn a_long_call_stops_when_asked() {
        let opt = high_dim_run(50, EXACT_LEN + 100, 4);
        let mut asked = 0;
        let r = opt.modes_until(None, None, &mut || {
            asked += 1;
            asked == 3
        });
        assert_eq!(r, Ok(None));
        assert_eq!(asked, 3);
        let all = opt.modes_until(None, None, &mut || false).unwrap().unwrap();
        assert_eq!(all, opt.modes(None, None).unwrap());
        assert!(!all.is_empty() && all[0].reward == opt.best().unwrap().1);
    }

    #[test]
    fn each_mode_is_the_best_particle_of_its_basin() {
        for (seed, radius) in [(1, None), (2, Some(0.3)), (3, Some(2.0))] {
            let mut opt =
                Rlpf::new(Config::new(&[(-6.0, 6.0), (-6.0, 6.0)]).unwrap().seed(seed)).unwrap();
            let mut t = [0.0; 2];
            for _ in 0..3000 {
                opt.ask_into(&mut t).unwrap();
                let r = 200.0
                    - (t[0] * t[0] + t[1] - 11.0).powi(2)
                    - (t[0] + t[1] * t[1] - 7.0).powi(2);
                opt.tell(&t, r).unwrap();
            }
            let (kept, basin) = opt.basins(None, radius).unwrap();
            assert!(kept.len() >= 4);
            for (i, &m) in basin.iter().enumerate() {
                assert!(kept.contains(&m), "every particle is in a kept basin");
                assert!(opt.reward(i) <= opt.reward(m as usize));
            }
            // A mode is its own basin's.
            assert!(kept.iter().all(|&m| basin[m as usize] == m));
        }
    }

    #[test]
    fn spread_stays_finite_in_a_huge_box() {
        // 1.8e300 for f64, 3.4e30 for f32: squares of the differences overflow.
        let huge = Real::MAX / 1e8;
        let mut opt = Rlpf::new(Config::new(&[(-huge, huge)]).unwrap().seed(1)).unwrap();
        for (x, r) in [(-0.9 * huge, 1.0), (0.9 * huge, 0.5), (0.0, 0.0)] {
            opt.tell(&[x], r).unwrap();
        }
        let modes = opt.modes(None, None).unwrap();
        assert!(modes.iter().all(|m| m.spread.is_finite()), "{modes:?}");
        assert!(modes[0].spread > 0.1 * huge);
        // Across a box as wide as the largest float, in 64 dimensions, the
        // distances themselves would overflow (found by fuzzing: a NaN).
        let d = 64;
        let max = Real::MAX / 2.0;
        let mut opt = Rlpf::new(Config::new(&vec![(-max, max); d]).unwrap().seed(1)).unwrap();
        for (x, r) in [(-max, 1.0), (max, 0.5), (0.0, 0.0)] {
            opt.tell(&vec![x; d], r).unwrap();
        }
        let modes = opt.modes(None, None).unwrap();
        assert!(
            modes.iter().all(|m| m.spread.is_finite() && m.spread > 0.0),
            "{modes:?}"
        );
        assert_eq!(distance(&[3.0, 0.0], &[0.0, 4.0]), 5.0);
    }

    #[test]
    fn options_are_validated() {
        let opt = Rlpf::new(Config::new(&[(0.0, 1.0)]).unwrap()).unwrap();
        assert!(opt.modes(Some(MinReward::Fraction(0.0)), None).is_err());
        assert!(opt.modes(Some(MinReward::Fraction(1.5)), None).is_err());
        assert!(opt
            .modes(Some(MinReward::Absolute(Real::NAN)), None)
            .is_err());
        assert!(opt.modes(None, Some(-1.0)).is_err());
        assert!(opt.modes(None, Some(Real::INFINITY)).is_err());
        assert_eq!(opt.modes(None, None).unwrap(), Vec::new());
    }

    #[test]
    fn a_fraction_of_the_best_works_for_costs_too() {
        let mut opt = Rlpf::new(Config::new(&[(0.0, 1.0)]).unwrap().minimize()).unwrap();
        // Two valleys of costs, at 0.1 and 0.9, a ridge between.
        for (x, c) in [
            (0.1, 10.0),
            (0.12, 11.0),
            (0.9, 10.5),
            (0.88, 11.5),
            (0.5, 20.0),
        ] {
            opt.tell(&[x], c).unwrap();
        }
        let costs = |f| {
            let m = opt.modes(Some(MinReward::Fraction(f)), None).unwrap();
            m.iter().map(|m| (m.reward, m.count)).collect::<Vec<_>>()
        };
        // Within 10% of the best cost (10): both minima; within 4%: one.
        assert_eq!(costs(0.9), vec![(10.0, 3), (10.5, 2)]);
        assert_eq!(costs(0.96), vec![(10.0, 3)]);
    }
}
