//! Bit sets as words of 64 bits (the cover samples of [`crate::reach`], the marked cells of
//! [`crate::meshcheck`]).

/// Whether bit `k` is set.
#[inline]
pub(crate) fn bit(b: &[u64], k: usize) -> bool {
    b[k / 64] >> (k % 64) & 1 == 1
}

/// Sets bit `k`.
#[inline]
pub(crate) fn set(b: &mut [u64], k: usize) {
    b[k / 64] |= 1 << (k % 64);
}

/// `a |= b`, word by word.
pub(crate) fn or(a: &mut [u64], b: &[u64]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x |= y;
    }
}

/// How many bits are set.
pub(crate) fn count(b: &[u64]) -> u32 {
    b.iter().map(|w| w.count_ones()).sum()
}
