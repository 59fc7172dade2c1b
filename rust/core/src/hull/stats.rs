//! The paper's statistics (Eq. 5-10), kept literal where they are well defined and
//! made well defined where they are not (docs/design.md).

use crate::hull::code::{Code, Layer};
use crate::hull::distance::{align_layers, doubled, each_alignment_row, repeated_bytes, window};
use num_bigint::BigUint;
use num_integer::Integer;
use num_traits::{ToPrimitive, Zero};

/// Eq. 6: product over the code's layers of rank / length; 0 for a code with no layers.
pub fn rank_product(code: &Code) -> f64 {
    if code.num_layers() == 0 {
        return 0.0;
    }
    code.layers().iter().map(|l| if l.is_empty() { 0.0 } else { l.rank() as f64 / l.len() as f64 }).product()
}

/// Eq. 7 with an absolute value: `sqrt(|phi_cur^2 - phi_prev^2|)`.
pub fn omega(prev: &Code, cur: &Code) -> f64 {
    let (p, c) = (rank_product(prev), rank_product(cur));
    (c * c - p * p).abs().sqrt()
}

/// Eq. 8: product over the layers of |value_a - value_b|, the layers read as binary
/// numbers (first bit most significant) after rotation alignment. A layer missing
/// from one code counts as an empty layer (value 0 against the other layer's smallest
/// rotation), as in the distance. Every joint rotation (s, r) that reaches the minimum
/// distance is an alignment (for equal lengths too: rotating both codes moves the bits
/// between high and low weights); the smallest difference among them is taken, so Psi
/// is symmetric and invariant to rotating either code. 0 for two codes without layers.
pub fn psi(a: &Code, b: &Code) -> BigUint {
    let n = a.num_layers().max(b.num_layers());
    if n == 0 {
        return BigUint::zero();
    }
    let mut factors = Vec::with_capacity(n);
    for l in 0..n {
        let f = psi_layer(a.layer_or_empty(l), b.layer_or_empty(l));
        if f.is_zero() {
            return f;
        }
        factors.push(f);
    }
    // Pairwise, so that the big multiplications stay balanced (sub-quadratic in the
    // total bits) instead of growing one long product.
    while factors.len() > 1 {
        factors = factors.chunks(2).map(|c| c.iter().product()).collect();
    }
    factors.pop().expect("at least one layer")
}

/// Eq. 9: `Psi / sum_l (2^len_a + 2^len_b)`, from exact integers.
pub fn phi(a: &Code, b: &Code) -> f64 {
    let n = a.num_layers().max(b.num_layers());
    let mut den = BigUint::zero();
    for l in 0..n {
        den += BigUint::from(1u8) << a.layer_or_empty(l).len();
        den += BigUint::from(1u8) << b.layer_or_empty(l).len();
    }
    if n == 0 {
        return 0.0;
    }
    ratio(&psi(a, b), &den)
}

/// Eq. 10: both conditions must hold.
pub fn is_scene_change(prev: &Code, cur: &Code, eta1: f64, eta2: f64) -> bool {
    omega(prev, cur) >= eta1 && phi(prev, cur) >= eta2
}

/// num / den as the nearest f64 (ties to even), from exact big integers.
pub(crate) fn ratio(num: &BigUint, den: &BigUint) -> f64 {
    if num.is_zero() {
        return 0.0;
    }
    // A quotient of 64-65 bits, with a sticky bit for a nonzero remainder, rounds
    // correctly in one conversion; the power of two is applied exactly afterwards.
    let shift = 64 + den.bits() as i64 - num.bits() as i64;
    let (q, r) = if shift >= 0 { (num << shift as u64).div_rem(den) } else { num.div_rem(&(den << (-shift) as u64)) };
    let q = q.to_u128().expect("quotient has at most 65 bits") | (!r.is_zero()) as u128;
    let mut v = q as f64;
    let mut e = -shift;
    while e > 1000 {
        v *= 2f64.powi(1000);
        e -= 1000;
    }
    while e < -1000 {
        v *= 2f64.powi(-1000);
        e += 1000;
    }
    v * 2f64.powi(e as i32)
}

/// The number whose binary digits, most significant first, are `bits` (0 or 1 each).
fn value(bits: &[u8]) -> BigUint {
    BigUint::from_radix_be(bits, 2).expect("binary digits")
}

fn psi_layer(a: &Layer, b: &Layer) -> BigUint {
    let (x, y) = if a.len() <= b.len() { (a, b) } else { (b, a) };
    let (m, n) = (x.len(), y.len());
    let yy = repeated_bytes(y, 2);
    if m == 0 {
        // Every rotation of y is an optimal alignment against nothing.
        return (0..n).map(|r| &yy[r..r + n]).min().map(value).unwrap_or_default();
    }
    let best = align_layers(x, y).distance - (n - m);
    if let (Some(xw), Some(yw)) = (x.word(), y.word()) {
        let (xx, yy) = (doubled(xw, m), doubled(yw, n));
        let rev = |w: u64, len: usize| w.reverse_bits() >> (64 - len);
        let mut min_diff = u64::MAX;
        for s in 0..m {
            let xs = window(xx, s, m);
            for r in 0..n {
                if ((xs ^ window(yy, r, m)).count_ones() as usize) == best {
                    min_diff = min_diff.min(rev(xs, m).abs_diff(rev(window(yy, r, n), n)));
                }
            }
        }
        return BigUint::from(min_diff);
    }
    // The closest value to y's rotation r among x's optimal partners is next to it in
    // the sorted order of x's rotations: sort once, then keep per r only the nearest
    // partner below and above. O(m * n) plus O(n^2) for the final differences,
    // instead of one big-number difference per optimal pair.
    let xx = repeated_bytes(x, 2);
    let xs = |s: usize| &xx[s..s + m];
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_unstable_by(|&s, &t| xs(s).cmp(xs(t)));
    let mut rank = vec![0usize; m];
    for (i, &s) in order.iter().enumerate() {
        rank[s] = i;
    }
    // Rotation r of y as a number is >= 2^m (so above every x) when its first n - m
    // bits hold a one; otherwise its last m bits decide, digit by digit.
    let split: Vec<usize> = (0..n)
        .map(|r| {
            let (high, low) = yy[r..r + n].split_at(n - m);
            if high.contains(&1) { m } else { order.partition_point(|&s| xs(s) <= low) }
        })
        .collect();
    let (mut below, mut above) = (vec![None::<usize>; n], vec![None::<usize>; n]);
    each_alignment_row(x, y, |t, h| {
        for s in (0..m).filter(|&s| h[s] as usize == best) {
            let (r, q) = ((t + s) % n, rank[s]);
            if q < split[r] {
                below[r] = Some(below[r].map_or(q, |p| p.max(q)));
            } else {
                above[r] = Some(above[r].map_or(q, |p| p.min(q)));
            }
        }
        true
    });
    let mut min_diff: Option<BigUint> = None;
    for r in 0..n {
        let vy = value(&yy[r..r + n]);
        let diffs = below[r].map(|q| &vy - value(xs(order[q]))).into_iter().chain(above[r].map(|q| value(xs(order[q])) - &vy));
        for d in diffs {
            if min_diff.as_ref().is_none_or(|cur| d < *cur) {
                min_diff = Some(d);
            }
        }
    }
    min_diff.expect("the minimum is reached by some alignment")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ratio_is_correctly_rounded() {
        // Exact doubles: IEEE division is correctly rounded, so it is the reference.
        let cases = [(34264262688675u64, (1u64 << 46) + (1u64 << 33)), (1, 3), (2, 3), (u64::MAX, 7), (5, 1 << 60)];
        for (n, d) in cases {
            let want = n as f64 / d as f64;
            if (n as f64) as u64 == n && (d as f64) as u64 == d {
                assert_eq!(ratio(&BigUint::from(n), &BigUint::from(d)), want, "{n}/{d}");
            }
        }
        // 1/3 * 2^-2000 style magnitudes do not overflow the intermediate steps.
        let big = BigUint::from(1u8) << 3000usize;
        assert_eq!(ratio(&big, &(BigUint::from(1u8) << 2999usize)), 2.0);
        assert_eq!(ratio(&big, &BigUint::from(1u8)), f64::INFINITY);
    }
}
