//! Rotation-minimised Hamming distance between cyclic layers, also for layers of
//! unequal length (definition and properties in docs/design.md).

use crate::hull::code::{Code, Layer};

/// The best alignment of two layers: `rotate(a, shift_a)[i]` is compared with
/// `rotate(b, shift_b)[i]` for `i < min(len_a, len_b)`; the surplus bits of the
/// longer layer count as mismatches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LayerAlignment {
    pub distance: usize,
    pub shift_a: usize,
    pub shift_b: usize,
}

/// `d(a, b) >= lower_bound`: the length difference, and the rank difference.
#[inline]
pub fn lower_bound(len_a: usize, rank_a: usize, len_b: usize, rank_b: usize) -> usize {
    len_a.abs_diff(len_b).max(rank_a.abs_diff(rank_b))
}

#[inline(always)]
pub(crate) fn mask(len: usize) -> u64 {
    if len >= 64 { u64::MAX } else { (1u64 << len) - 1 }
}

/// `len` bits of the cyclic word `w` (of `n` bits) starting at `start`.
#[inline(always)]
pub(crate) fn window(doubled: u128, start: usize, len: usize) -> u64 {
    (doubled >> start) as u64 & mask(len)
}

#[inline(always)]
pub(crate) fn doubled(w: u64, n: usize) -> u128 {
    if n == 0 { 0 } else { (w as u128) | ((w as u128) << n) }
}

/// Windows of `len` bits of the cyclic word `y` (of `n` bits), one per start.
#[inline(always)]
pub(crate) fn windows(y: u64, n: usize, len: usize, out: &mut [u64; 64]) {
    let yy = doubled(y, n);
    let mk = mask(len);
    for (r, w) in out.iter_mut().enumerate().take(n) {
        *w = (yy >> r) as u64 & mk;
    }
}

/// Branch-free so that it vectorises where AVX2 is enabled.
#[inline(always)]
pub(crate) fn min_popcount(x: u64, wins: &[u64]) -> usize {
    wins.iter().map(|&w| (x ^ w).count_ones()).min().unwrap_or(0) as usize
}

/// Distance of two layers of at most 64 bits each, `x` no longer than `y`.
#[inline(always)]
pub(crate) fn distance_words(x: u64, m: usize, y: u64, n: usize) -> usize {
    debug_assert!(m <= n && n <= 64);
    if m == 0 {
        return n;
    }
    let gap = n - m;
    let mut wins = [0u64; 64];
    windows(y, n, m, &mut wins);
    let wins = &wins[..n];
    if m == n {
        return min_popcount(x, wins);
    }
    let floor = (x.count_ones() as usize).abs_diff(y.count_ones() as usize).saturating_sub(gap);
    let xx = doubled(x, m);
    let mut best = usize::MAX;
    for s in 0..m {
        best = best.min(min_popcount(window(xx, s, m), wins));
        if best <= floor {
            break;
        }
    }
    best + gap
}

/// `distance_words` compiled for the running CPU: a generic x86-64 build has no
/// POPCNT instruction, and popcounts are the whole cost here.
pub(crate) fn distance_words_dispatch(x: u64, m: usize, y: u64, n: usize) -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        if cpu::has_avx2() {
            // SAFETY: the CPU supports the features the function is compiled for.
            return unsafe { cpu::distance_words_avx2(x, m, y, n) };
        }
    }
    distance_words(x, m, y, n)
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod cpu {
    pub use crate::cpu::has_avx2;

    #[target_feature(enable = "avx2,popcnt")]
    pub fn distance_words_avx2(x: u64, m: usize, y: u64, n: usize) -> usize {
        super::distance_words(x, m, y, n)
    }
}

/// Alignment of two layers of at most 64 bits each, `x` no longer than `y`.
/// Returns (distance, shift of x, shift of y).
pub(crate) fn align_words(x: u64, m: usize, y: u64, n: usize) -> (usize, usize, usize) {
    debug_assert!(m <= n && n <= 64);
    let gap = n - m;
    if m == 0 {
        return (n, 0, 0);
    }
    let floor = (x.count_ones() as usize).abs_diff(y.count_ones() as usize).saturating_sub(gap);
    let yy = doubled(y, n);
    let xx = doubled(x, m);
    let mut best = (usize::MAX, 0, 0);
    // Equal lengths: rotating both is one relative rotation, so x stays put.
    let shifts = if m == n { 1 } else { m };
    'outer: for s in 0..shifts {
        let xs = window(xx, s, m);
        for r in 0..n {
            let h = (xs ^ window(yy, r, m)).count_ones() as usize;
            if h < best.0 {
                best = (h, s, r);
                if h <= floor {
                    break 'outer;
                }
            }
        }
    }
    (best.0 + gap, best.1, best.2)
}

/// `len` bits of the cyclic `n`-bit word `y` from position `start`, for n <= 128.
#[inline(always)]
fn window_wide(y: u128, n: usize, start: usize, len: usize) -> u128 {
    let rotated = if start == 0 { y } else { (y >> start) | (y << (n - start)) };
    let mask = if len >= 128 { u128::MAX } else { (1u128 << len) - 1 };
    rotated & mask
}

/// Alignment of two layers of at most 128 bits each, `x` no longer than `y`.
/// Returns (distance, shift of x, shift of y).
fn align_wide(x: u128, m: usize, y: u128, n: usize) -> (usize, usize, usize) {
    debug_assert!(m <= n && n <= 128);
    let gap = n - m;
    if m == 0 {
        return (n, 0, 0);
    }
    let floor = (x.count_ones() as usize).abs_diff(y.count_ones() as usize).saturating_sub(gap);
    let wins: Vec<u128> = (0..n).map(|r| window_wide(y, n, r, m)).collect();
    let mut best = (usize::MAX, 0, 0);
    let shifts = if m == n { 1 } else { m };
    'outer: for s in 0..shifts {
        let xs = window_wide(x, m, s, m);
        for (r, &w) in wins.iter().enumerate() {
            let h = (xs ^ w).count_ones() as usize;
            if h < best.0 {
                best = (h, s, r);
                if h <= floor {
                    break 'outer;
                }
            }
        }
    }
    (best.0 + gap, best.1, best.2)
}

/// Bits as bytes 0/1, repeated `times` over, so that cyclic reads need no modulo.
pub(crate) fn repeated_bytes(layer: &Layer, times: usize) -> Vec<u8> {
    let one: Vec<u8> = (0..layer.len()).map(|i| layer.bit(i) as u8).collect();
    one.repeat(times)
}

/// For every relative offset `t` of `y` against `x` (`0 < m <= n`), the mismatch
/// counts `h[s]` of every rotation `s` of `x`, where rotation `s` of `x` meets `y`
/// from position `(t + s) mod n`: `row(t, h)` for each `t` in `[0, n)`, until it
/// returns false. O(m * n), in tight loops over bytes (no modulo, no big numbers).
pub(crate) fn each_alignment_row(x: &Layer, y: &Layer, mut row: impl FnMut(usize, &[u32]) -> bool) {
    let (m, n) = (x.len(), y.len());
    debug_assert!(0 < m && m <= n);
    let xb = repeated_bytes(x, 1);
    let yy = repeated_bytes(y, 2);
    let mut h = vec![0u32; m];
    // With x[k] facing y[k + t] for k in [s, m) and y[k + t + m] for k in [0, s),
    // h[s] = h[0] + sum_{k < s} (e2[k] - e1[k]): one running sum gives every s.
    for t in 0..n {
        let t2 = (t + m) % n;
        let (y1, y2) = (&yy[t..t + m], &yy[t2..t2 + m]);
        let mut run: u32 = xb.iter().zip(y1).map(|(a, b)| (a ^ b) as u32).sum();
        for (((hk, a), b1), b2) in h.iter_mut().zip(&xb).zip(y1).zip(y2) {
            *hk = run;
            run = run + (a ^ b2) as u32 - (a ^ b1) as u32;
        }
        if !row(t, &h) {
            return;
        }
    }
}

/// General alignment for layers of any length, `x` no longer than `y`.
fn align_bits(x: &Layer, y: &Layer) -> (usize, usize, usize) {
    let (m, n) = (x.len(), y.len());
    debug_assert!(m <= n);
    let gap = n - m;
    if m == 0 {
        return (n, 0, 0);
    }
    let floor = x.rank().abs_diff(y.rank()).saturating_sub(gap);
    let mut best = (usize::MAX, 0, 0);
    each_alignment_row(x, y, |t, h| {
        let (s, &v) = h.iter().enumerate().min_by_key(|&(_, v)| *v).expect("m > 0");
        if (v as usize) < best.0 {
            best = (v as usize, s, (t + s) % n);
        }
        best.0 > floor
    });
    if m == n {
        // Rotating both layers by s keeps h: report it as a rotation of y only.
        return (best.0, 0, (best.2 + n - best.1) % n);
    }
    (best.0 + gap, best.1, best.2)
}

/// Best alignment of two layers.
pub fn align_layers(a: &Layer, b: &Layer) -> LayerAlignment {
    let swap = a.len() > b.len();
    let (x, y) = if swap { (b, a) } else { (a, b) };
    let (distance, sx, sy) = match (x.word(), y.word(), x.wide(), y.wide()) {
        (Some(xw), Some(yw), _, _) => align_words(xw, x.len(), yw, y.len()),
        (_, _, Some(xw), Some(yw)) => align_wide(xw, x.len(), yw, y.len()),
        _ => align_bits(x, y),
    };
    let (shift_a, shift_b) = if swap { (sy, sx) } else { (sx, sy) };
    LayerAlignment { distance, shift_a, shift_b }
}

/// Per-layer alignments, for as many layers as the longer code has.
pub fn align(a: &Code, b: &Code) -> Vec<LayerAlignment> {
    let n = a.num_layers().max(b.num_layers());
    (0..n).map(|l| align_layers(a.layer_or_empty(l), b.layer_or_empty(l))).collect()
}

/// Distance of two layers (no alignment bookkeeping).
pub fn layer_distance(a: &Layer, b: &Layer) -> usize {
    let (x, y) = if a.len() <= b.len() { (a, b) } else { (b, a) };
    match (x.word(), y.word(), x.wide(), y.wide()) {
        (Some(xw), Some(yw), _, _) => distance_words_dispatch(xw, x.len(), yw, y.len()),
        (_, _, Some(xw), Some(yw)) => align_wide(xw, x.len(), yw, y.len()).0,
        _ => align_bits(x, y).0,
    }
}

/// Rotation-minimised Hamming distance, summed over layers.
pub fn distance(a: &Code, b: &Code) -> usize {
    let n = a.num_layers().max(b.num_layers());
    (0..n).map(|l| layer_distance(a.layer_or_empty(l), b.layer_or_empty(l))).sum()
}

/// `1 - distance / sum_l max(len)`, in [0, 1]; 1 for two empty codes.
pub fn similarity(a: &Code, b: &Code) -> f64 {
    let n = a.num_layers().max(b.num_layers());
    let total: usize = (0..n).map(|l| a.layer_or_empty(l).len().max(b.layer_or_empty(l).len())).sum();
    if total == 0 {
        return 1.0;
    }
    1.0 - distance(a, b) as f64 / total as f64
}
