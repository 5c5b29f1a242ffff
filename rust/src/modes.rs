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
//! only the particles already told. Nearest-better and nearest-neighbour
//! queries go through a k-d tree whose nodes keep the best rank below them,
//! so the whole clustering is O(n log n) for the usual sets.
//!
//! # Example
//! ```
//! use rlpf::{Config, MinReward, Rlpf};
//! // Two equal peaks, at θ = 1 and θ = 4.
//! let f = |x: f64| -f64::min((x - 1.0).powi(2), (x - 4.0).powi(2));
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

use alloc::vec;
use alloc::vec::Vec;

use crate::error::{Error, Result};
use crate::rlpf::Rlpf;

/// φ of nearest-better clustering (Preuss 2010).
pub const PHI: f64 = 2.0;

/// The lowest reward a mode may have.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MinReward {
    /// A reward, in the caller's sense.
    Absolute(f64),
    /// A fraction f in (0, 1] of the best reward: rewards within (1 − f)·|best|
    /// of the best (costs likewise, with `minimize`).
    Fraction(f64),
}

/// One distinct optimum.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// θ of the best particle of the basin.
    pub theta: Vec<f64>,
    /// Its reward, in the caller's sense.
    pub reward: f64,
    /// Particles in the basin (merged basins included).
    pub count: usize,
    /// Root mean square distance of the basin's particles to `theta`, in
    /// parameter units.
    pub spread: f64,
    /// The index of the particle (as in [`Rlpf::theta`]).
    pub index: usize,
}

const LEAF: usize = 8;
const NONE: u32 = u32::MAX;

struct Node {
    lo: u32,
    hi: u32,
    // Children, or NONE for a leaf.
    left: u32,
    right: u32,
    axis: u32,
    split: f64,
    // The best (smallest) rank in the subtree.
    min_rank: u32,
}

/// A k-d tree over unit-box coordinates, with the best rank of each subtree.
struct Tree<'a> {
    x: &'a [f64],
    d: usize,
    rank: &'a [u32],
    idx: Vec<u32>,
    nodes: Vec<Node>,
}

impl<'a> Tree<'a> {
    fn new(x: &'a [f64], d: usize, rank: &'a [u32]) -> Self {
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
    fn point(&self, i: u32) -> &[f64] {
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
            let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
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
    fn nearest(&self, q: &[f64], me: u32, limit: u32, distinct: bool) -> Option<(u32, f64)> {
        let mut best = (NONE, f64::INFINITY);
        if !self.nodes.is_empty() {
            self.search(0, q, me, limit, distinct, &mut best);
        }
        (best.0 != NONE).then_some(best)
    }

    fn search(
        &self,
        id: u32,
        q: &[f64],
        me: u32,
        limit: u32,
        distinct: bool,
        best: &mut (u32, f64),
    ) {
        let node = &self.nodes[id as usize];
        if node.min_rank >= limit {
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

/// |a − b| without overflow in the squares (halved first, so that a
/// difference across ±f64::MAX bounds stays finite until the last product).
fn distance(a: &[f64], b: &[f64]) -> f64 {
    let big = a
        .iter()
        .zip(b)
        .map(|(x, y)| libm::fabs(x / 2.0 - y / 2.0))
        .fold(0.0, f64::max);
    if big == 0.0 {
        return 0.0;
    }
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| {
            let q = (x / 2.0 - y / 2.0) / big;
            q * q
        })
        .sum();
    2.0 * big * libm::sqrt(sum)
}

#[inline]
fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

impl Rlpf {
    /// The distinct optima found so far, best first: nearest-better
    /// clustering of the particles ([`crate::modes`]). `min_reward` drops
    /// worse modes; `radius` (parameter units) merges a mode into a better
    /// one closer than it. O(n log n) for the usual sets.
    pub fn modes(&self, min_reward: Option<MinReward>, radius: Option<f64>) -> Result<Vec<Mode>> {
        let (kept, basin) = self.basins(min_reward, radius)?;
        let n = self.len();
        // The RMS distance, scaled by each basin's farthest member so that
        // boxes wider than 1e154 do not overflow the squares.
        let mut count = vec![0usize; n];
        let mut far = vec![0.0f64; n];
        let members = || {
            basin
                .iter()
                .enumerate()
                .filter(|&(_, &m)| m != NONE)
                .map(|(i, &m)| (m as usize, distance(self.theta(i), self.theta(m as usize))))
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
        Ok(kept
            .iter()
            .map(|&m| {
                let m = m as usize;
                Mode {
                    theta: self.theta(m).to_vec(),
                    reward: self.reward(m),
                    count: count[m],
                    spread: far[m] * libm::sqrt(sum_sq[m] / count[m] as f64),
                    index: m,
                }
            })
            .collect())
    }

    /// The modes, best first, and the mode of each particle (`NONE`: its
    /// basin was dropped by `min_reward`).
    fn basins(
        &self,
        min_reward: Option<MinReward>,
        radius: Option<f64>,
    ) -> Result<(Vec<u32>, Vec<u32>)> {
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
            return Ok((Vec::new(), Vec::new()));
        }
        // Rewards in the maximised sense; ties go to the earlier particle.
        let rewards = self.particles().rewards();
        let mut order: Vec<u32> = (0..n as u32).collect();
        order.sort_by(|&a, &b| {
            rewards[b as usize]
                .total_cmp(&rewards[a as usize])
                .then(a.cmp(&b))
        });
        let mut rank = vec![0u32; n];
        for (r, &i) in order.iter().enumerate() {
            rank[i as usize] = r as u32;
        }
        let bounds = self.config().bounds();
        let mut x = Vec::with_capacity(n * d);
        for i in 0..n {
            for (j, &v) in self.theta(i).iter().enumerate() {
                x.push((v - bounds.low()[j]) / bounds.width(j));
            }
        }
        let tree = Tree::new(&x, d, &rank);

        // Step 1: the nearest-better edges and their lengths.
        let mut parent = vec![NONE; n];
        let mut length = vec![0.0; n];
        let mut total = 0.0;
        for &i in &order[1..] {
            let q = &x[i as usize * d..(i as usize + 1) * d];
            let (j, d2) = tree
                .nearest(q, i, rank[i as usize], false)
                .expect("a better particle exists below rank 0");
            parent[i as usize] = j;
            length[i as usize] = libm::sqrt(d2);
            total += length[i as usize];
        }
        let mean = if n > 1 { total / (n - 1) as f64 } else { 0.0 };

        // Steps 2–3: cut long edges; each particle joins the root of its parent.
        let mut root = vec![NONE; n];
        for &i in &order {
            let i = i as usize;
            let p = parent[i];
            let cut = p == NONE
                || (length[i] > PHI * mean && {
                    let q = &x[i * d..(i + 1) * d];
                    let nn = tree
                        .nearest(q, i as u32, NONE, true)
                        .map_or(f64::INFINITY, |(_, d2)| d2);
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
        Ok((kept, basin))
    }

    /// The lowest reward of a mode, in the maximised sense.
    fn mode_threshold(&self, min_reward: Option<MinReward>) -> Result<f64> {
        let sign = if self.config().maximizes() { 1.0 } else { -1.0 };
        match min_reward {
            None => Ok(f64::NEG_INFINITY),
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
                    .fold(f64::NEG_INFINITY, f64::max);
                Ok(best - (1.0 - f) * libm::fabs(best))
            }
            Some(MinReward::Fraction(f)) => Err(Error::InvalidOption {
                name: "min_reward",
                value: f,
                expected: "a fraction in (0, 1]",
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rlpf::Config;

    fn brute_nearest(
        x: &[f64],
        d: usize,
        rank: &[u32],
        me: usize,
        limit: u32,
        distinct: bool,
    ) -> Option<f64> {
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
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for i in 0..700 {
            let c = if i % 3 == 0 { 0.2 } else { 0.7 };
            x.push(c + 0.05 * next());
            x.push(next());
        }
        x.extend_from_slice(&[0.5, 0.5, 0.5, 0.5]);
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
        let mut opt = Rlpf::new(Config::new(&[(-1e300, 1e300)]).unwrap().seed(1)).unwrap();
        for (x, r) in [(-9e299, 1.0), (9e299, 0.5), (0.0, 0.0)] {
            opt.tell(&[x], r).unwrap();
        }
        let modes = opt.modes(None, None).unwrap();
        assert!(modes.iter().all(|m| m.spread.is_finite()), "{modes:?}");
        assert!(modes[0].spread > 1e299);
        assert_eq!(distance(&[3.0, 0.0], &[0.0, 4.0]), 5.0);
    }

    #[test]
    fn options_are_validated() {
        let opt = Rlpf::new(Config::new(&[(0.0, 1.0)]).unwrap()).unwrap();
        assert!(opt.modes(Some(MinReward::Fraction(0.0)), None).is_err());
        assert!(opt.modes(Some(MinReward::Fraction(1.5)), None).is_err());
        assert!(opt
            .modes(Some(MinReward::Absolute(f64::NAN)), None)
            .is_err());
        assert!(opt.modes(None, Some(-1.0)).is_err());
        assert!(opt.modes(None, Some(f64::INFINITY)).is_err());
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
