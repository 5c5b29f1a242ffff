//! FNV-1a, the one hash of the crate: niche cells, the θ of open asks and
//! the checkpoint checksum. Fast, portable and stable across builds, so a
//! checkpoint's keys mean the same everywhere; none of its uses is exposed
//! to an adversary that could aim at collisions (a collision only merges
//! two cells or two open asks).

use crate::real::Real;

const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const PRIME: u64 = 0x0000_0100_0000_01b3;

/// FNV-1a over a sequence of words, one xor-and-multiply per word.
#[inline]
pub(crate) fn fnv1a(words: impl IntoIterator<Item = u64>) -> u64 {
    words
        .into_iter()
        .fold(OFFSET, |h, w| (h ^ w).wrapping_mul(PRIME))
}

/// The key of an ask: FNV-1a over the bits of θ, so that an ask and the tell
/// of the same θ hash alike.
#[inline]
#[allow(clippy::useless_conversion)] // from u32 for f32
pub(crate) fn theta_key(theta: &[Real]) -> u64 {
    fnv1a(theta.iter().map(|x| u64::from(x.to_bits())))
}

/// The position of the open ask `is` matches: the newest first (a single
/// ask/tell loop tells it), then from the oldest (a batch told in order), so
/// both cases cost O(1) whatever asks were never told.
pub(crate) fn find_open<T>(
    pending: &alloc::collections::VecDeque<T>,
    is: impl Fn(&T) -> bool,
) -> Option<usize> {
    match pending.back() {
        Some(p) if is(p) => Some(pending.len() - 1),
        _ => pending.iter().position(is),
    }
}

/// FNV-1a over bytes, the standard 64-bit form.
#[cfg(feature = "serde")]
pub(crate) fn fnv1a_bytes(bytes: &[u8]) -> u64 {
    fnv1a(bytes.iter().map(|&b| b as u64))
}

#[cfg(test)]
mod tests {
    #[cfg(feature = "serde")]
    #[test]
    fn bytes_match_the_published_test_vectors() {
        // From the FNV reference (Fowler, Noll, Vo): "" and "a".
        assert_eq!(super::fnv1a_bytes(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(super::fnv1a_bytes(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(super::fnv1a_bytes(b"foobar"), 0x8594_4171_f739_67e8);
    }
}
