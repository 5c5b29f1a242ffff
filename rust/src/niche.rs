//! Sharing: a particle's weight divided by how crowded its niche was.
//!
//! A particle filter allocates its effort in proportion to the weight mass of
//! a region, and every told particle adds to that mass. A mode that has been
//! sampled more therefore draws still more samples, and equally good modes
//! that were found later starve (the drift of a Pólya urn). Fitness sharing
//! (Goldberg & Richardson 1987) divides each weight by the number of
//! individuals in its niche. Here the count is taken once, when the particle
//! is told, so no old weight ever changes and tell stays O(1):
//!
//! w_i = g(R_i) / m_i,  m_i = 1 + (particles told before i in i's cell),
//!
//! where the cells tile Θ with a width of ε0 per dimension (the scale of the
//! exploitation noise). Sharing is on by default. A cell that has held N particles then weighs
//! g·(1 + ½ + … + 1/N) ≈ g·ln N instead of g·N, so equal optima share the
//! effort nearly equally, while g still prefers better rewards. In high
//! dimensions cells are rarely shared and the weights are unchanged.
//!
//! What it changes on the CEC 2013 niching functions and on the paper's 2D
//! task is measured in the README ("Every good policy") and in
//! `benches/results/multimodal.md`. The counts live in an
//! open-addressing hash table of the occupied cells. With the additive offset
//! of the shift transform, only the transformed part is divided; resampling
//! gives the copies the mean weight unshared, and keeps their cells' counts.

use crate::real::Real;
use alloc::vec;
use alloc::vec::Vec;

const EMPTY: u64 = 0;

/// What sharing keeps: the particles per cell, and each particle's m_i.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Sharing {
    pub(crate) niches: Niches,
    pub(crate) crowding: Vec<u32>,
}

impl Sharing {
    /// Room in the table for `m` more occupied cells, or an error and no
    /// change; it may rehash the table, so it comes after every other check
    /// of a tell.
    pub(crate) fn try_reserve(&mut self, m: usize) -> crate::Result<()> {
        self.niches.try_reserve(m)
    }

    /// Whether the table is well formed and every m_i counts at least the
    /// particle itself; used after decoding.
    #[cfg(feature = "serde")]
    pub(crate) fn is_consistent(&self) -> bool {
        self.niches.is_consistent() && !self.crowding.contains(&0)
    }
}

/// Counts of particles per occupied cell.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Niches {
    // (key, count) slots; key EMPTY marks a free slot. Length 0 or a power of two.
    slots: Vec<(u64, u32)>,
    occupied: usize,
}

impl Niches {
    /// The key of θ's cell: FNV-1a over the cell coordinates floor((θ_j − low_j)/width_j).
    /// θ lies inside the bounds, so the quotients are >= 0 and truncation is floor.
    pub(crate) fn key(theta: &[Real], low: &[Real], width: &[Real]) -> u64 {
        let cells = theta
            .iter()
            .zip(low)
            .zip(width)
            .map(|((&x, &lo), &w)| ((x - lo) / w) as u64);
        // Keys never equal EMPTY.
        crate::hash::fnv1a(cells) | 1
    }

    fn slot(&self, key: u64) -> usize {
        let mask = self.slots.len() - 1;
        // Fibonacci hashing spreads FNV's low bits.
        let mut i = (key.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 32) as usize & mask;
        while self.slots[i].0 != EMPTY && self.slots[i].0 != key {
            i = (i + 1) & mask;
        }
        i
    }

    /// Adds a particle to the cell `key` and returns m: the particles of the
    /// cell now, this one included.
    pub(crate) fn add(&mut self, key: u64) -> u32 {
        if 2 * (self.occupied + 1) > self.slots.len() {
            self.grow();
        }
        let i = self.slot(key);
        if self.slots[i].0 == EMPTY {
            self.slots[i] = (key, 0);
            self.occupied += 1;
        }
        self.slots[i].1 = self.slots[i].1.saturating_add(1);
        self.slots[i].1
    }

    /// The particles told so far in the cell `key`.
    pub(crate) fn count(&self, key: u64) -> u32 {
        if self.slots.is_empty() {
            return 0;
        }
        let i = self.slot(key);
        if self.slots[i].0 == key {
            self.slots[i].1
        } else {
            0
        }
    }

    /// The table's size in slots, for tests of when it grows.
    #[cfg(test)]
    pub(crate) fn slots(&self) -> usize {
        self.slots.len()
    }

    /// Forgets every count.
    pub(crate) fn clear(&mut self) {
        self.slots.iter_mut().for_each(|s| *s = (EMPTY, 0));
        self.occupied = 0;
    }

    /// Room for `m` more occupied cells without growing in `add`.
    fn try_reserve(&mut self, m: usize) -> crate::Result<()> {
        let full = || crate::Error::Memory {
            what: "niche table",
            elements: m,
        };
        let needed = self
            .occupied
            .checked_add(m)
            .and_then(|c| c.checked_mul(2))
            .ok_or_else(full)?;
        let mut size = self.slots.len().max(16);
        while size < needed {
            size = size.checked_mul(2).ok_or_else(full)?;
        }
        if needed > self.slots.len() && size > self.slots.len() {
            let mut slots = Vec::new();
            crate::error::reserve(&mut slots, size, "niche table")?;
            slots.resize(size, (EMPTY, 0));
            self.rehash_into(slots);
        }
        Ok(())
    }

    fn grow(&mut self) {
        let size = (2 * self.slots.len()).max(16);
        self.rehash_into(vec![(EMPTY, 0); size]);
    }

    fn rehash_into(&mut self, slots: Vec<(u64, u32)>) {
        let old = core::mem::replace(&mut self.slots, slots);
        for (key, count) in old {
            if key != EMPTY {
                let i = self.slot(key);
                self.slots[i] = (key, count);
            }
        }
    }

    /// Whether this table holds the same cells with the same counts as
    /// `other`, whatever the layout of either; used after decoding.
    #[cfg(feature = "serde")]
    pub(crate) fn same_counts(&self, other: &Niches) -> bool {
        self.occupied == other.occupied
            && self
                .slots
                .iter()
                .all(|&(key, count)| key == EMPTY || count > 0 && other.count(key) == count)
    }

    /// Sets the count of the cell `key` (which must be occupied), for tests
    /// that forge a checkpoint.
    #[cfg(all(test, feature = "serde"))]
    pub(crate) fn set_count(&mut self, key: u64, count: u32) {
        let i = self.slot(key);
        assert_eq!(self.slots[i].0, key);
        self.slots[i].1 = count;
    }

    /// Whether the table is well formed; used after decoding.
    #[cfg(any(test, feature = "serde"))]
    pub(crate) fn is_consistent(&self) -> bool {
        // At most half full, so every probe ends; and every key where a probe finds it.
        (self.slots.is_empty() || self.slots.len().is_power_of_two())
            && self.slots.iter().filter(|s| s.0 != EMPTY).count() == self.occupied
            && 2 * self.occupied <= self.slots.len()
            && self
                .slots
                .iter()
                .enumerate()
                .all(|(i, s)| s.0 == EMPTY || self.slot(s.0) == i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_per_cell() {
        let (low, width) = ([0.0, 0.0], [0.1, 0.1]);
        let mut n = Niches::default();
        let a = Niches::key(&[0.05, 0.05], &low, &width);
        let b = Niches::key(&[0.09, 0.01], &low, &width);
        let c = Niches::key(&[0.15, 0.05], &low, &width);
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(n.add(a), 1);
        assert_eq!(n.add(b), 2);
        assert_eq!(n.add(c), 1);
        assert_eq!((n.count(a), n.count(c), n.count(7)), (2, 1, 0));
        assert_eq!(n.add(a), 3);
        assert!(n.is_consistent());
    }

    #[test]
    fn many_cells_grow_the_table() {
        let mut n = Niches::default();
        for i in 0..10_000u64 {
            assert_eq!(n.add(2 * i + 1), 1);
        }
        for i in 0..10_000u64 {
            assert_eq!(n.add(2 * i + 1), 2);
        }
        assert_eq!(n.occupied, 10_000);
        assert!(n.is_consistent());
        n.clear();
        assert_eq!(n.add(1), 1);
    }
}
