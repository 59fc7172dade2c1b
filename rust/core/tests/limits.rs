//! Hostile sizes (issue 12): user numbers never size a buffer, layers are bounded,
//! the binary form is canonical, and the long-layer paths agree with brute force.

use hct_core::hull::code::MAX_LAYER_BITS;
use hct_core::*;
use num_bigint::BigUint;
use proptest::prelude::*;
use std::time::{Duration, Instant};

fn bits(seed: u64, len: usize) -> String {
    let mut x = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    (0..len)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            if x & 1 == 1 { '1' } else { '0' }
        })
        .collect()
}

fn code(layers: &[&str]) -> Code {
    Code::from_strs(layers).unwrap()
}

#[test]
fn huge_k_returns_every_code_without_allocating_for_k() {
    let c = code(&["01"]);
    let idx = Index::from_codes([&c, &code(&["0"])]);
    for k in [3, 1 << 40, usize::MAX] {
        assert_eq!(idx.search(&c, k).len(), 2);
        assert_eq!(idx.search_serial(&c, k).len(), 2);
        assert!(idx.search_batch(&[c.clone(), c.clone()], k).iter().all(|h| h.len() == 2));
    }
    assert!(Index::new().search(&c, usize::MAX).is_empty());
}

#[test]
fn layers_over_the_limit_are_refused_everywhere() {
    let at = "1".repeat(MAX_LAYER_BITS);
    let over = "1".repeat(MAX_LAYER_BITS + 1);
    assert_eq!(code(&[&at]).lengths(), vec![MAX_LAYER_BITS]);
    let err = Code::from_strs(&["0", &over]).unwrap_err();
    assert_eq!(err, HctError::LayerTooLong { layer: 1, len: MAX_LAYER_BITS + 1 });
    assert!(err.to_string().contains(&MAX_LAYER_BITS.to_string()));
    // A bad character is named as such even in an over-long layer.
    let bad = format!("{}x", "1".repeat(10));
    assert!(matches!(Code::from_strs(&[bad]), Err(HctError::InvalidBit { position: 10, .. })));
    assert!(matches!(
        Code::new(vec![Layer::from_bools(&vec![true; MAX_LAYER_BITS + 1])]),
        Err(HctError::LayerTooLong { layer: 0, .. })
    ));
    // from_bytes: the declared length is refused before the payload is looked at.
    let mut data = vec![b'H', 1, 1];
    let mut n = MAX_LAYER_BITS as u64 + 1;
    while n >= 0x80 {
        data.push((n as u8 & 0x7f) | 0x80);
        n >>= 7;
    }
    data.push(n as u8);
    data.extend(vec![0u8; MAX_LAYER_BITS / 8 + 1]);
    assert!(matches!(Code::from_bytes(&data), Err(HctError::Decode(DecodeError::LayerTooLong { layer: 0, .. }))));
    let ok = code(&[&at]);
    assert_eq!(Code::from_bytes(&ok.to_bytes()).unwrap(), ok);
    // encode: points on a circle put every point on the first layer.
    let n = MAX_LAYER_BITS + 1;
    let pts: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / n as f64;
            [a.cos() * 1e6, a.sin() * 1e6]
        })
        .collect();
    let p = peel(&pts, Depth::Layers(1)).unwrap();
    if p.layers[0].len() > MAX_LAYER_BITS {
        let s = vec![1.0; n];
        assert!(matches!(encode(&pts, &s, Depth::Layers(1)), Err(HctError::LayerTooLong { layer: 0, .. })));
    }
}

#[test]
fn redundant_length_fields_are_refused() {
    // Issue 12: b'H\x01\x81\x00\x81\x00\x80' used to decode to ['1'].
    let data = [b'H', 1, 0x81, 0x00, 0x81, 0x00, 0x80];
    assert_eq!(Code::from_bytes(&data), Err(HctError::Decode(DecodeError::NonCanonical)));
    assert_eq!(Code::from_bytes(&[b'H', 1, 0x80, 0x00]), Err(HctError::Decode(DecodeError::NonCanonical)));
    let one = code(&["1"]);
    assert_eq!(one.to_bytes(), vec![b'H', 1, 1, 1, 0x80]);
    // 128 bits: a genuine two-byte length still reads.
    let c = code(&[&"10".repeat(64)]);
    assert_eq!(Code::from_bytes(&c.to_bytes()).unwrap(), c);
}

/// Psi of one layer pair straight from the definition (design.md), with big numbers.
fn psi_naive(a: &Layer, b: &Layer) -> BigUint {
    let (x, y) = if a.len() <= b.len() { (a, b) } else { (b, a) };
    let (m, n) = (x.len(), y.len());
    let val = |l: &Layer, s: usize| {
        let digits: Vec<u8> = (0..l.len()).map(|i| l.bit((s + i) % l.len()) as u8).collect();
        BigUint::from_radix_be(&digits, 2).unwrap()
    };
    if m == 0 {
        return (0..n).map(|r| val(y, r)).min().unwrap_or_default();
    }
    let mut pairs = Vec::new();
    for s in 0..m {
        for r in 0..n {
            let h = (0..m).filter(|&i| x.bit((s + i) % m) != y.bit((r + i) % n)).count();
            pairs.push((h, s, r));
        }
    }
    let best = pairs.iter().map(|p| p.0).min().unwrap();
    pairs
        .iter()
        .filter(|p| p.0 == best)
        .map(|&(_, s, r)| {
            let (vx, vy) = (val(x, s), val(y, r));
            if vx > vy { vx - vy } else { vy - vx }
        })
        .min()
        .unwrap()
}

fn long_layer() -> impl Strategy<Value = String> {
    // Over 128 bits, to take the general paths; few ones or periodic runs give many
    // optimal alignments and equal rotations.
    (129usize..190, any::<u64>(), 0u8..3).prop_map(|(len, seed, kind)| match kind {
        0 => bits(seed, len),
        1 => (0..len).map(|i| if (seed >> (i % 7)) & 1 == 1 && i % 5 == 0 { '1' } else { '0' }).collect(),
        _ => "0110".repeat(len / 4 + 1)[..len].to_string(),
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, ..ProptestConfig::default() })]

    #[test]
    fn long_layer_psi_and_distance_match_brute_force(a in long_layer(), b in long_layer(), cut in 0usize..60) {
        let short = &b[..b.len() - cut];
        for (x, y) in [(a.as_str(), short), (short, a.as_str()), (a.as_str(), a.as_str()), (a.as_str(), "")] {
            let (cx, cy) = (code(&[x]), code(&[y]));
            let (lx, ly) = (&cx.layers()[0], &cy.layers()[0]);
            prop_assert_eq!(psi(&cx, &cy), psi_naive(lx, ly));
            let al = align_layers(lx, ly);
            let (m, n) = (lx.len().min(ly.len()), lx.len().max(ly.len()));
            let h = (0..m).filter(|&i| lx.bit((al.shift_a + i) % lx.len().max(1)) != ly.bit((al.shift_b + i) % ly.len().max(1))).count();
            prop_assert_eq!(al.distance, h + (n - m));
            prop_assert_eq!(distance(&cx, &cy), al.distance);
        }
    }
}

#[test]
fn the_longest_layers_cost_milliseconds_not_minutes() {
    // Issue 12: psi on two random 1,600-bit codes took 41 s, distance on 100,000
    // bits a minute. At the limit both are quadratic now.
    let a = code(&[&bits(1, MAX_LAYER_BITS), &bits(2, MAX_LAYER_BITS - 1)]);
    let b = code(&[&bits(3, MAX_LAYER_BITS - 7), &bits(4, MAX_LAYER_BITS)]);
    let t = Instant::now();
    let d = distance(&a, &b);
    let td = t.elapsed();
    let p = psi(&a, &b);
    let tp = t.elapsed() - td;
    // Psi of two long layers is near 2^8192, beyond any f64: Phi is infinite.
    assert!(d > 0 && p > BigUint::from(0u8) && phi(&a, &b) == f64::INFINITY);
    eprintln!("distance {td:?}, psi {tp:?}");
    assert!(t.elapsed() < Duration::from_secs(20), "took {:?}", t.elapsed());
}
