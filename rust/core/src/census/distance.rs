//! Hamming distance minimised over one joint cyclic shift of all bit rows.
//!
//! Shift `s` compares column `c` of `a` with column `c + s` (mod cols) of `b`, in
//! every row at once: a turn of the robot on the spot moves every band by the same
//! angle, so rows are never shifted independently (unlike the hull code's layers).

use super::code::CensusCode;
use crate::error::Result;

/// Every shift of a code's rows, laid out `[word][shift]` so that the scan over
/// shifts for one stored word is one contiguous, vectorisable loop.
pub(crate) struct Rotations {
    pub shifts: usize,
    pub words: usize,
    pub data: Vec<u64>,
    /// Ones per word position summed over a row: the rank of each bit row.
    pub ranks: Vec<u32>,
}

impl Rotations {
    pub fn new(code: &CensusCode) -> Rotations {
        let spec = code.spec();
        let (shifts, words, wpr) = (spec.shifts(), spec.words(), spec.words_per_row());
        let mut data = vec![0u64; words * shifts];
        let mut row = vec![0u64; wpr];
        for (r, src) in code.words().chunks(wpr).enumerate() {
            for s in 0..shifts {
                rotate(src, spec.row_bits(), s, &mut row);
                for (j, &w) in row.iter().enumerate() {
                    data[(r * wpr + j) * shifts + s] = w;
                }
            }
        }
        Rotations { shifts, words, data, ranks: row_ranks(code.words(), wpr) }
    }
}

pub(crate) fn row_ranks(words: &[u64], wpr: usize) -> Vec<u32> {
    words.chunks(wpr).map(|r| r.iter().map(|w| w.count_ones()).sum()).collect()
}

/// `dst` = the `n`-bit row `src` read from bit `s` on, cyclically.
pub(crate) fn rotate(src: &[u64], n: usize, s: usize, dst: &mut [u64]) {
    if s == 0 {
        dst.copy_from_slice(src);
        return;
    }
    if n <= 64 {
        let w = src[0];
        let mask = if n == 64 { u64::MAX } else { (1u64 << n) - 1 };
        dst[0] = ((w >> s) | (w << (n - s))) & mask;
        return;
    }
    let bit = |i: usize| (src[i / 64] >> (i % 64)) & 1;
    for (j, d) in dst.iter_mut().enumerate() {
        let mut w = 0u64;
        for k in 0..64.min(n - 64 * j) {
            w |= bit((64 * j + k + s) % n) << k;
        }
        *d = w;
    }
}

/// Lower bound of the distance under any shift: each row's ones stay its ones.
#[inline]
pub(crate) fn rank_bound(a: &[u32], b: &[u32]) -> usize {
    a.iter().zip(b).map(|(x, y)| x.abs_diff(*y) as usize).sum()
}

/// `(distance, shift)`: the smallest shift `s` at which the Hamming distance between
/// `a` and `b` read from column `s` is minimal.
pub fn align(a: &CensusCode, b: &CensusCode) -> Result<(usize, usize)> {
    a.spec().check_same(b.spec())?;
    let rb = Rotations::new(b);
    let mut acc = vec![0u32; rb.shifts];
    Ok(best_shift_dispatch(&rb, a.words(), usize::MAX, &mut acc).expect("no cutoff"))
}

pub fn distance(a: &CensusCode, b: &CensusCode) -> Result<usize> {
    Ok(align(a, b)?.0)
}

/// `1 - distance / bits`: 1.0 for codes equal up to the allowed shift.
pub fn similarity(a: &CensusCode, b: &CensusCode) -> Result<f64> {
    let d = distance(a, b)?;
    Ok(1.0 - d as f64 / a.total_bits() as f64)
}

/// The best (distance, shift) of stored words `x` against every rotation of a
/// query, or None once every shift is known to reach `cutoff`.
#[inline(always)]
fn best_shift(q: &Rotations, x: &[u64], cutoff: usize, acc: &mut [u32]) -> Option<(usize, usize)> {
    let s_n = q.shifts;
    if s_n == 1 {
        let d: usize = q.data.iter().zip(x).map(|(a, b)| (a ^ b).count_ones() as usize).sum();
        return (d < cutoff).then_some((d, 0));
    }
    let acc = &mut acc[..s_n];
    acc.fill(0);
    // Check the cutoff a few times per code: a stored code far from the query is
    // dropped after a part of its words.
    let step = q.words.div_ceil(4).max(1);
    for (i, &xi) in x.iter().enumerate() {
        let qs = &q.data[i * s_n..(i + 1) * s_n];
        for (a, &w) in acc.iter_mut().zip(qs) {
            *a += (w ^ xi).count_ones();
        }
        if (i + 1) % step == 0 && i + 1 < q.words && *acc.iter().min().expect("shifts >= 2") as usize >= cutoff {
            return None;
        }
    }
    let (s, &d) = acc.iter().enumerate().min_by_key(|&(s, &d)| (d, s)).expect("shifts >= 2");
    (d as usize).lt(&cutoff).then_some((d as usize, s))
}

/// `best_shift` compiled for the running CPU (`acc` is scratch of `q.shifts` slots).
pub(crate) fn best_shift_dispatch(q: &Rotations, x: &[u64], cutoff: usize, acc: &mut [u32]) -> Option<(usize, usize)> {
    #[cfg(target_arch = "x86_64")]
    {
        if crate::cpu::has_avx2() {
            if q.shifts == 64 && q.words == x.len() && q.words <= 2 * simd::MAX_WORDS_PER_PASS {
                // SAFETY: the CPU supports AVX2; the shapes are checked above.
                return unsafe { simd::best_of_64_shifts(q, x, cutoff, acc) };
            }
            // SAFETY: the CPU supports the features the function is compiled for.
            return unsafe { best_shift_avx2(q, x, cutoff, acc) };
        }
    }
    best_shift(q, x, cutoff, acc)
}

/// The scan kernel for 64 shifts of one-word rows (64 sectors, the default): four
/// shifts per 256-bit lane group, popcounts by nibble lookup (AVX2 has no 64-bit
/// popcount), byte counters summed once per pass. Same answers as `best_shift`.
#[cfg(target_arch = "x86_64")]
mod simd {
    use super::Rotations;
    use std::arch::x86_64::*;

    /// Byte counters hold at most 8 per word: 31 words per pass cannot overflow.
    pub const MAX_WORDS_PER_PASS: usize = 31;

    #[target_feature(enable = "avx2")]
    pub unsafe fn best_of_64_shifts(q: &Rotations, x: &[u64], cutoff: usize, acc: &mut [u32]) -> Option<(usize, usize)> {
        let acc = &mut acc[..64];
        acc.fill(0);
        let n = x.len();
        // Two passes, so that a far code is dropped after half of its words.
        let half = n.div_ceil(2).min(MAX_WORDS_PER_PASS);
        for (pass, words) in [(0, 0..half), (1, half..n)] {
            if words.is_empty() {
                continue;
            }
            // SAFETY: `q.data` holds 64 shifts per word for `x.len()` words.
            unsafe { add_pass(&q.data, x, words, acc) };
            if pass == 0 && half < n && *acc.iter().min().expect("64 shifts") as usize >= cutoff {
                return None;
            }
        }
        let (s, &d) = acc.iter().enumerate().min_by_key(|&(s, &d)| (d, s)).expect("64 shifts");
        ((d as usize) < cutoff).then_some((d as usize, s))
    }

    #[target_feature(enable = "avx2")]
    unsafe fn add_pass(q: &[u64], x: &[u64], words: std::ops::Range<usize>, acc: &mut [u32]) {
        let lut = _mm256_setr_epi8(
            0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4,
        );
        let low = _mm256_set1_epi8(0x0f);
        let zero = _mm256_setzero_si256();
        for g in 0..16 {
            let mut bytes = zero;
            for i in words.clone() {
                // SAFETY: i < x.len() and q has 64 entries per word, 4 g + 3 < 64.
                let v = unsafe { _mm256_loadu_si256(q.as_ptr().add(i * 64 + 4 * g) as *const __m256i) };
                let v = _mm256_xor_si256(v, _mm256_set1_epi64x(x[i] as i64));
                let lo = _mm256_shuffle_epi8(lut, _mm256_and_si256(v, low));
                let hi = _mm256_shuffle_epi8(lut, _mm256_and_si256(_mm256_srli_epi16(v, 4), low));
                bytes = _mm256_add_epi8(bytes, _mm256_add_epi8(lo, hi));
            }
            let sums = _mm256_sad_epu8(bytes, zero);
            let mut out = [0u64; 4];
            // SAFETY: out holds 4 u64.
            unsafe { _mm256_storeu_si256(out.as_mut_ptr() as *mut __m256i, sums) };
            for (a, v) in acc[4 * g..4 * g + 4].iter_mut().zip(out) {
                *a += v as u32;
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
fn best_shift_avx2(q: &Rotations, x: &[u64], cutoff: usize, acc: &mut [u32]) -> Option<(usize, usize)> {
    best_shift(q, x, cutoff, acc)
}
