//! Behaviour of the core: exact values, properties, degenerate and hostile input.

use hct_core::*;
use proptest::prelude::*;

fn code(layers: &[&str]) -> Code {
    Code::from_strs(layers).unwrap()
}

fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    robust::orient2d(
        robust::Coord { x: a[0], y: a[1] },
        robust::Coord { x: b[0], y: b[1] },
        robust::Coord { x: c[0], y: c[1] },
    )
}

/// Brute-force distance straight from the definition in docs/design.md.
fn naive_layer(a: &[bool], b: &[bool]) -> usize {
    let (x, y) = if a.len() <= b.len() { (a, b) } else { (b, a) };
    let (m, n) = (x.len(), y.len());
    if m == 0 {
        return n;
    }
    let mut best = usize::MAX;
    for s in 0..m {
        for r in 0..n {
            let h = (0..m).filter(|&i| x[(s + i) % m] != y[(r + i) % n]).count();
            best = best.min(h);
        }
    }
    best + n - m
}

fn naive(a: &Code, b: &Code) -> usize {
    let n = a.num_layers().max(b.num_layers());
    (0..n).map(|l| naive_layer(&a.layer_or_empty(l).to_bools(), &b.layer_or_empty(l).to_bools())).sum()
}

fn rotate_layer(c: &Code, l: usize, by: usize) -> Code {
    let layers = c
        .layers()
        .iter()
        .enumerate()
        .map(|(i, x)| if i == l && !x.is_empty() { x.rotated(by % x.len()) } else { x.clone() })
        .collect();
    Code::new(layers).unwrap()
}

// ---------------------------------------------------------------- exact values

#[test]
fn table_ii_row_k_vectors() {
    for (bits, rank, len) in
        [("0110000011010110100010", 9, 22), ("01101010110110010110", 11, 20), ("10101001110100011011", 11, 20)]
    {
        let c = code(&[bits]);
        assert_eq!(c.ranks(), vec![rank]);
        assert_eq!(c.lengths(), vec![len]);
        assert_eq!(c.layers()[0].to_string01(), bits);
        assert!((rank_product(&c) - rank as f64 / len as f64).abs() < 1e-15);
    }
    // Row (k) as printed: 0.41, 0.55, 0.55.
    assert_eq!((rank_product(&code(&["0110000011010110100010"])) * 100.0).round(), 41.0);
    assert_eq!((rank_product(&code(&["01101010110110010110"])) * 100.0).round(), 55.0);
}

#[test]
fn square_is_clockwise_on_screen_from_the_top_left() {
    let pts = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [5.0, 5.0]];
    let e = encode(&pts, &[1.0, 3.0, 2.0, 4.0, 0.0], Depth::Layers(2)).unwrap();
    // Screen-clockwise: top-left, top-right, bottom-right, bottom-left.
    assert_eq!(e.indices, vec![vec![0, 1, 2, 3]]);
    assert_eq!(e.code.layers()[0].to_string01(), "0101");
    // The centre point alone is degenerate: no second layer.
    assert_eq!(e.code.num_layers(), 1);
}

#[test]
fn ties_give_one() {
    assert_eq!(hull::encode::census_bits(&[2.0, 2.0, 2.0]), vec![true, true, true]);
    assert_eq!(hull::encode::census_bits(&[1.0, 2.0, 1.0]), vec![true, true, false]);
}

#[test]
fn grid_peels_into_rings_with_edge_points() {
    let pts: Vec<[f64; 2]> = (0..36).map(|i| [(i % 6) as f64, (i / 6) as f64]).collect();
    let p = peel(&pts, Depth::All).unwrap();
    let lens: Vec<usize> = p.layers.iter().map(Vec::len).collect();
    assert_eq!(lens, vec![20, 12, 4]);
    // 7x7: rings of 24, 16, 8, then the centre point alone (degenerate, no layer).
    let pts: Vec<[f64; 2]> = (0..49).map(|i| [(i % 7) as f64, (i / 7) as f64]).collect();
    let lens: Vec<usize> = peel(&pts, Depth::All).unwrap().layers.iter().map(Vec::len).collect();
    assert_eq!(lens, vec![24, 16, 8]);
}

#[test]
fn degenerate_inputs_give_no_layers() {
    let cases: Vec<Vec<[f64; 2]>> = vec![
        vec![],
        vec![[1.0, 2.0]],
        vec![[1.0, 2.0], [3.0, 4.0]],
        vec![[1.0, 1.0]; 50],
        (0..100).map(|i| [i as f64, 2.0 * i as f64 + 1.0]).collect(),
    ];
    for pts in cases {
        let s = vec![1.0; pts.len()];
        let e = encode(&pts, &s, Depth::All).unwrap();
        assert_eq!(e.code.num_layers(), 0, "{pts:?}");
        assert_eq!(distance(&e.code, &e.code), 0);
        assert_eq!(similarity(&e.code, &Code::default()), 1.0);
    }
}

#[test]
fn coincident_points_merge_and_the_strongest_represents() {
    let pts = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [4.0, 4.0], [4.0, 4.0], [0.0, 4.0]];
    let e = encode(&pts, &[1.0, 2.0, 0.5, 9.0, 9.0, 3.0], Depth::Layers(1)).unwrap();
    assert_eq!(e.indices, vec![vec![0, 1, 3, 5]]); // 3 and 4 tie at 9: lowest index
    assert_eq!(e.code.layers()[0].to_string01(), "0110");
    // -0.0 and 0.0 are one position.
    let p = peel(&[[-0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], Depth::All).unwrap();
    assert_eq!(p.num_sites(), 3);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let s = [1.0, 1.0, 1.0];
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let pts = [[0.0, 0.0], [1.0, bad], [0.0, 1.0]];
        assert_eq!(encode(&pts, &s, Depth::All).unwrap_err(), HctError::NonFinitePosition { index: 1 });
    }
    let pts = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    assert_eq!(encode(&pts, &[1.0, f64::NAN, 1.0], Depth::All).unwrap_err(), HctError::NanStrength { index: 1 });
    assert!(matches!(encode(&pts, &[1.0], Depth::All), Err(HctError::LengthMismatch { .. })));
    assert!(matches!(Code::from_strs(&["01x"]), Err(HctError::InvalidBit { position: 2, .. })));
    // Infinite strengths are ordered values and fine.
    assert!(encode(&pts, &[f64::INFINITY, 1.0, f64::NEG_INFINITY], Depth::All).is_ok());
}

#[test]
fn flat_strengths_are_reported() {
    let pts = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]];
    let e = encode(&pts, &[1.0, 1.0 + 1e-9, 1.0, 1.0], Depth::All).unwrap();
    assert_eq!(e.flat_layers, vec![0]);
    let e = encode(&pts, &[1.0, 1.1, 1.0, 1.0], Depth::All).unwrap();
    assert!(e.flat_layers.is_empty());
}

#[test]
fn extreme_magnitudes_peel_exactly() {
    for scale in [1e300, 1e-300, 1.0] {
        let pts: Vec<[f64; 2]> = (0..36).map(|i| [(i % 6) as f64 * scale, (i / 6) as f64 * scale]).collect();
        let lens: Vec<usize> = peel(&pts, Depth::All).unwrap().layers.iter().map(Vec::len).collect();
        assert_eq!(lens, vec![20, 12, 4], "scale {scale}");
    }
}

#[test]
fn nearly_collinear_points_are_decided_exactly() {
    // (0.5+eps, 0.5) is a hair below the diagonal from (0,0) to (1,1) in screen
    // terms; a float cross product with cancellation gets such cases wrong.
    let eps = f64::EPSILON;
    let pts = [[0.0, 0.0], [1.0, 1.0], [0.5 + eps, 0.5], [12.0, 12.0], [24.0, 24.0], [0.0, 24.0]];
    let p = peel(&pts, Depth::Layers(1)).unwrap();
    let on: Vec<[f64; 2]> = p.layers[0].iter().map(|&s| p.positions[s]).collect();
    // Below the diagonal (x > y) means outside the triangle (0,0),(24,24),(0,24).
    assert!(on.contains(&[0.5 + eps, 0.5]));
    assert!(!on.contains(&[1.0, 1.0]));
}

#[test]
fn binary_form_is_compact_and_checked() {
    let c = code(&["0110000011010110100010", "010110100101100110"]);
    let b = c.to_bytes();
    assert_eq!(b.len(), 2 + 1 + 2 + 5); // 40 bits
    assert_eq!(Code::from_bytes(&b).unwrap(), c);
    assert_eq!(Code::from_bytes(&Code::default().to_bytes()).unwrap(), Code::default());
    let err = |d: &[u8]| match Code::from_bytes(d) {
        Err(HctError::Decode(e)) => e,
        other => panic!("{other:?}"),
    };
    assert_eq!(err(&[]), DecodeError::Empty);
    assert_eq!(err(&[0x89, b'P']), DecodeError::BadMagic(0x89));
    assert_eq!(err(&[b'H', 2, 0]), DecodeError::UnsupportedVersion(2));
    assert!(matches!(err(&b[..b.len() - 1]), DecodeError::Truncated { .. }));
    let mut long = b.clone();
    long.push(0);
    assert_eq!(err(&long), DecodeError::TrailingBytes { extra: 1 });
    let mut pad = code(&["0110000011010110100010", "01011010010110011"]).to_bytes();
    *pad.last_mut().unwrap() |= 1;
    assert_eq!(err(&pad), DecodeError::NonZeroPadding);
    // A huge declared length must not allocate or panic: it is over the layer limit.
    assert!(matches!(err(&[b'H', 1, 1, 0xff, 0xff, 0xff, 0xff, 0x0f]), DecodeError::LayerTooLong { layer: 0, .. }));
    assert!(matches!(err(&[b'H', 1, 1, 0x80, 0x20]), DecodeError::Truncated { .. }));
    assert!(matches!(
        err(&[b'H', 1, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x7f]),
        DecodeError::VarintOverflow
    ));
}

#[test]
fn distance_of_unequal_lengths() {
    let a = code(&["0110100"]);
    let b = code(&["01101100"]); // one bit inserted
    assert_eq!(distance(&a, &b), 1);
    assert_eq!(distance(&b, &a), 1);
    assert_eq!(distance(&code(&[""]), &b), 8);
    assert_eq!(distance(&Code::default(), &code(&["0101", "11"])), 6);
    assert_eq!(similarity(&a, &a), 1.0);
    assert_eq!(similarity(&code(&["0000"]), &code(&["1111"])), 0.0);
    // Alignment is reported so that the compared bits match.
    let al = align(&code(&["0011"]), &code(&["1001"]));
    assert_eq!((al[0].distance, al[0].shift_a, al[0].shift_b), (0, 0, 1));
}

#[test]
fn psi_phi_omega_small_examples() {
    let a = code(&["0011"]);
    let b = code(&["0111"]);
    // Optimal alignments (distance 1) include 0011/0111 (|3-7| = 4), 0110/1110 (8) and
    // 1100/1101 (1): Psi takes the smallest.
    assert_eq!(psi(&a, &b).to_string(), "1");
    assert_eq!(psi(&a, &b), psi(&b, &a));
    assert!((phi(&a, &b) - 1.0 / 32.0).abs() < 1e-15);
    assert!((omega(&a, &b) - (0.75f64.powi(2) - 0.25).sqrt()).abs() < 1e-15);
    assert_eq!(omega(&a, &b), omega(&b, &a));
    assert_eq!(psi(&a, &a).to_string(), "0");
    assert!(!is_scene_change(&a, &a, 0.75, 0.25));
    assert!(is_scene_change(&code(&["0000"]), &code(&["1111"]), 0.75, 0.25));
    // A missing layer is an empty one: 0 against the smallest rotation 0011 = 3.
    assert_eq!(psi(&Code::default(), &a).to_string(), "3");
    assert_eq!(psi(&Code::default(), &Code::default()).to_string(), "0");
    assert_eq!(phi(&Code::default(), &Code::default()), 0.0);
    // Long layers: Psi is exact beyond 64 bits.
    let ones = "1".repeat(100);
    let zeros = "0".repeat(100);
    let big = psi(&code(&[&zeros]), &code(&[&ones]));
    assert_eq!(big, (num_bigint::BigUint::from(1u8) << 100usize) - 1u8);
}

#[test]
fn index_empty_and_zero_k() {
    let idx = Index::from_codes(&[code(&["0101"])]);
    assert!(idx.search(&code(&["01"]), 0).is_empty());
    assert!(Index::new().search(&code(&["01"]), 5).is_empty());
    assert_eq!(idx.get(0), Some(code(&["0101"])));
    assert_eq!(idx.get(1), None);
}

/// Comparing the bits at the reported shifts gives the reported distance.
fn alignment_reproduces_distance(a: &Code, b: &Code) -> bool {
    align(a, b).iter().enumerate().all(|(l, al)| {
        let (x, y) = (a.layer_or_empty(l), b.layer_or_empty(l));
        let m = x.len().min(y.len());
        let h = (0..m).filter(|&i| x.bit((al.shift_a + i) % x.len()) != y.bit((al.shift_b + i) % y.len())).count();
        al.distance == h + x.len().abs_diff(y.len())
    })
}

// ---------------------------------------------------------------- properties

fn layer_strategy(max: usize) -> impl Strategy<Value = String> {
    prop::collection::vec(any::<bool>(), 0..max).prop_map(|v| v.iter().map(|&b| if b { '1' } else { '0' }).collect())
}

fn code_strategy(max_layers: usize, max_bits: usize) -> impl Strategy<Value = Code> {
    prop::collection::vec(layer_strategy(max_bits), 0..=max_layers).prop_map(|l| Code::from_strs(&l).unwrap())
}

fn points_strategy(max: usize, coord: i32) -> impl Strategy<Value = Vec<[f64; 2]>> {
    prop::collection::vec((-coord..=coord, -coord..=coord), 0..max)
        .prop_map(|v| v.into_iter().map(|(x, y)| [x as f64, y as f64]).collect())
}

/// Boundary of a non-degenerate set by brute force: p is on it iff some line through
/// p and another point has every point on one closed side.
fn on_boundary(p: [f64; 2], set: &[[f64; 2]]) -> bool {
    set.iter()
        .filter(|&&q| q != p)
        .any(|&q| set.iter().all(|&r| orient(p, q, r) >= 0.0) || set.iter().all(|&r| orient(p, q, r) <= 0.0))
}

/// Every layer of `pts` is the brute-force boundary of what the layers before it left,
/// in clockwise order from the top, and what is left at the end is degenerate.
fn check_layers_by_brute_force(pts: &[[f64; 2]]) -> std::result::Result<(), TestCaseError> {
    let p = peel(pts, Depth::All).unwrap();
    let mut alive: Vec<[f64; 2]> = Vec::new();
    for &q in pts {
        if !alive.contains(&q) {
            alive.push(q);
        }
    }
    prop_assert_eq!(p.num_sites(), p.layers.iter().map(Vec::len).sum::<usize>());
    for layer in &p.layers {
        let on: Vec<[f64; 2]> = layer.iter().map(|&s| p.positions[s]).collect();
        for &q in &alive {
            prop_assert_eq!(on.contains(&q), on_boundary(q, &alive), "{:?}", q);
        }
        // Positive orientation in pixel coordinates (clockwise on screen), convex,
        // one full turn, starting at the topmost-leftmost site.
        let k = on.len();
        for i in 0..k {
            prop_assert!(orient(on[i], on[(i + 1) % k], on[(i + 2) % k]) >= 0.0);
        }
        let area2: f64 = (0..k).map(|i| on[i][0] * on[(i + 1) % k][1] - on[(i + 1) % k][0] * on[i][1]).sum();
        prop_assert!(area2 > 0.0);
        let top = on.iter().copied().fold(on[0], |a, b| if (b[1], b[0]) < (a[1], a[0]) { b } else { a });
        prop_assert_eq!(on[0], top);
        alive.retain(|q| !on.contains(q));
    }
    // What is left is degenerate.
    let collinear = alive.len() < 3 || alive.iter().all(|&r| orient(alive[0], alive[alive.len() - 1], r) == 0.0);
    prop_assert!(collinear);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn layers_match_brute_force(pts in points_strategy(40, 6)) {
        check_layers_by_brute_force(&pts)?;
    }

    // Enough points for the interior filter to act on many layers: an integer grid
    // (collinear and coincident points) and arbitrary floats.
    #[test]
    fn many_points_match_brute_force(
        grid in points_strategy(160, 20),
        floats in prop::collection::vec((-1e3f64..1e3, -1e3f64..1e3), 0..160),
    ) {
        check_layers_by_brute_force(&grid)?;
        check_layers_by_brute_force(&floats.iter().map(|&(x, y)| [x, y]).collect::<Vec<_>>())?;
    }

    #[test]
    fn shuffling_keypoints_keeps_the_code(pts in points_strategy(60, 8), seed in any::<u64>()) {
        let s: Vec<f64> = (0..pts.len()).map(|i| ((i * 7919) % 13) as f64).collect();
        let a = encode(&pts, &s, Depth::All).unwrap();
        let mut perm: Vec<usize> = (0..pts.len()).collect();
        let mut x = seed | 1;
        for i in (1..perm.len()).rev() {
            x ^= x << 13; x ^= x >> 7; x ^= x << 17;
            perm.swap(i, (x % (i as u64 + 1)) as usize);
        }
        let p2: Vec<[f64; 2]> = perm.iter().map(|&i| pts[i]).collect();
        let s2: Vec<f64> = perm.iter().map(|&i| s[i]).collect();
        let b = encode(&p2, &s2, Depth::All).unwrap();
        prop_assert_eq!(&a.code, &b.code);
        // Same sites, so the indices map back (ties of equal strength aside).
        for (la, lb) in a.indices.iter().zip(&b.indices) {
            for (&i, &j) in la.iter().zip(lb) {
                prop_assert_eq!(pts[i], pts[perm[j]]);
            }
        }
    }

    #[test]
    fn quarter_turns_about_the_centre_give_distance_zero(pts in points_strategy(60, 9), turns in 1usize..4) {
        let s: Vec<f64> = (0..pts.len()).map(|i| ((i * 31) % 17) as f64).collect();
        let (cx, cy) = (0.5, -1.5);
        let rot = |p: [f64; 2]| match turns {
            1 => [cx - (p[1] - cy), cy + (p[0] - cx)],
            2 => [2.0 * cx - p[0], 2.0 * cy - p[1]],
            _ => [cx + (p[1] - cy), cy - (p[0] - cx)],
        };
        let a = encode(&pts, &s, Depth::All).unwrap().code;
        let b = encode(&pts.iter().map(|&p| rot(p)).collect::<Vec<_>>(), &s, Depth::All).unwrap().code;
        prop_assert_eq!(a.lengths(), b.lengths());
        prop_assert_eq!(distance(&a, &b), 0);
    }

    #[test]
    fn gain_keeps_the_code(pts in points_strategy(50, 20), gain_exp in -20i32..20) {
        let s: Vec<f64> = (0..pts.len()).map(|i| ((i * 7) % 11) as f64 + 0.25).collect();
        let g = 2f64.powi(gain_exp) * 3.0;
        let a = encode(&pts, &s, Depth::All).unwrap().code;
        let b = encode(&pts, &s.iter().map(|v| v * g).collect::<Vec<_>>(), Depth::All).unwrap().code;
        prop_assert_eq!(a, b);
    }

    #[test]
    fn distance_matches_the_definition(a in code_strategy(3, 80), b in code_strategy(3, 80)) {
        prop_assert_eq!(distance(&a, &b), naive(&a, &b));
        prop_assert_eq!(distance(&a, &b), distance(&b, &a));
        let sim = similarity(&a, &b);
        prop_assert!((0.0..=1.0).contains(&sim));
        prop_assert!(alignment_reproduces_distance(&a, &b));
        for (l, al) in align(&a, &b).iter().enumerate() {
            let (x, y) = (a.layer_or_empty(l), b.layer_or_empty(l));
            prop_assert!(al.distance >= lower_bound(x.len(), x.rank(), y.len(), y.rank()));
        }
    }

    #[test]
    fn long_layer_distance_matches_the_definition(a in code_strategy(1, 220), b in code_strategy(1, 220), r in 0usize..300) {
        // Covers the 65-128-bit path and the general path beyond it.
        prop_assert_eq!(distance(&a, &b), naive(&a, &b));
        prop_assert_eq!(distance(&rotate_layer(&a, 0, r), &b), distance(&a, &b));
        prop_assert!(alignment_reproduces_distance(&a, &b));
    }

    #[test]
    fn distance_ignores_rotation(a in code_strategy(3, 70), b in code_strategy(3, 70), r in 0usize..100, l in 0usize..3) {
        let d = distance(&a, &b);
        prop_assert_eq!(distance(&rotate_layer(&a, l, r), &b), d);
        prop_assert_eq!(distance(&a, &rotate_layer(&b, l, r + 1)), d);
        prop_assert_eq!(psi(&rotate_layer(&a, l, r), &b), psi(&a, &b));
        prop_assert_eq!(psi(&a, &b), psi(&b, &a));
    }

    #[test]
    fn inserting_one_bit_costs_one(bits in prop::collection::vec(any::<bool>(), 1..90), at in 0usize..90, v in any::<bool>()) {
        let mut longer = bits.clone();
        longer.insert(at % (bits.len() + 1), v);
        let a = Code::new(vec![Layer::from_bools(&bits)]).unwrap();
        let b = Code::new(vec![Layer::from_bools(&longer)]).unwrap();
        prop_assert_eq!(distance(&a, &b), 1);
    }

    #[test]
    fn triangle_inequality_for_equal_lengths(len in 1usize..70, seeds in prop::array::uniform3(any::<u128>())) {
        let mk = |s: u128| Code::new(vec![Layer::from_bools(&(0..len).map(|i| (s >> (i % 128)) & 1 == 1).collect::<Vec<_>>())]).unwrap();
        let (a, b, c) = (mk(seeds[0]), mk(seeds[1]), mk(seeds[2]));
        prop_assert!(distance(&a, &c) <= distance(&a, &b) + distance(&b, &c));
    }

    #[test]
    fn bytes_round_trip(c in code_strategy(4, 150)) {
        prop_assert_eq!(Code::from_bytes(&c.to_bytes()).unwrap(), c);
    }

    #[test]
    fn decoding_garbage_never_panics(data in prop::collection::vec(any::<u8>(), 0..40)) {
        let mut d = data;
        if d.len() > 2 { d[0] = b'H'; d[1] = 1; }
        let _ = Code::from_bytes(&d);
    }

    #[test]
    fn index_search_is_exact(codes in prop::collection::vec(code_strategy(3, 40), 0..60), q in code_strategy(3, 40), k in 1usize..70) {
        let idx = Index::from_codes(&codes);
        let mut brute: Vec<Hit> = codes.iter().enumerate().map(|(id, c)| Hit { distance: distance(&q, c), id }).collect();
        brute.sort();
        brute.truncate(k);
        prop_assert_eq!(idx.search(&q, k), brute.clone());
        prop_assert_eq!(idx.search_serial(&q, k), brute.clone());
        prop_assert_eq!(idx.search_batch(std::slice::from_ref(&q), k), vec![brute]);
    }
}

// ------------------------------------------------ parry as an independent check

#[test]
fn corners_of_the_first_layer_match_parry() {
    use parry2d_f64::math::Vector2;
    let mut x = 0x9e3779b97f4a7c15u64;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    for trial in 0..200 {
        let n = 3 + trial % 200;
        let pts: Vec<[f64; 2]> = (0..n).map(|_| [next() * 640.0, next() * 480.0]).collect();
        let p = peel(&pts, Depth::Layers(1)).unwrap();
        let layer = &p.layers[0];
        let k = layer.len();
        let mut ours: Vec<usize> = (0..k)
            .filter(|&i| {
                let (a, b, c) =
                    (p.positions[layer[(i + k - 1) % k]], p.positions[layer[i]], p.positions[layer[(i + 1) % k]]);
                orient(a, b, c) != 0.0
            })
            .map(|i| p.members(layer[i])[0])
            .collect();
        let vs: Vec<Vector2> = pts.iter().map(|q| Vector2::new(q[0], q[1])).collect();
        let mut theirs = parry2d_f64::transformation::convex_hull_idx(&vs);
        ours.sort_unstable();
        theirs.sort_unstable();
        assert_eq!(ours, theirs, "trial {trial}");
    }
}

#[test]
fn hundred_thousand_points_all_layers() {
    let mut x = 12345u64;
    let pts: Vec<[f64; 2]> = (0..100_000)
        .map(|_| {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            [((x >> 33) % 4000) as f64 * 0.25, ((x >> 13) % 3000) as f64 * 0.25]
        })
        .collect();
    let s: Vec<f64> = (0..pts.len()).map(|i| (i % 97) as f64).collect();
    let e = encode(&pts, &s, Depth::All).unwrap();
    let covered: usize = e.indices.iter().map(Vec::len).sum();
    assert!(e.code.num_layers() > 100);
    assert!(covered > 99_000, "{covered}");
}

#[test]
fn mixed_magnitudes_and_subnormals_peel_exactly() {
    let tiny = 2f64.powi(-600);
    let cases: [(Vec<[f64; 2]>, &str); 3] = [
        (vec![[0.0, 0.0], [tiny, 0.0], [0.0, tiny], [1.0, 1.0], [1.0, 0.0]], "01100"),
        (vec![[0.0, 0.0], [1e-300, 0.0], [0.0, 1e-300], [1e300, 1e300], [1e300, 0.0]], "01100"),
        (vec![[0.0, 0.0], [5e-324, 0.0], [0.0, 5e-324]], "011"),
    ];
    for (pts, bits) in cases {
        let s: Vec<f64> = (0..pts.len()).map(|i| i as f64).collect();
        let e = encode(&pts, &s, Depth::All).unwrap();
        assert_eq!(e.code.layers()[0].to_string01(), bits, "{pts:?}");
        let mut all: Vec<usize> = e.indices.iter().flatten().copied().collect();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), e.indices.iter().map(Vec::len).sum::<usize>(), "a point on two layers: {pts:?}");
    }
}

#[test]
fn parallel_search_over_many_chunks_equals_brute_force() {
    // More codes than one scan chunk (16384), with many ties, so that the cutoff
    // shared between threads and the tie-break by id are both exercised.
    let mut x = 0x2545f4914f6cdd1du64;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let mut mk = |lens: [u64; 2]| {
        let layers = lens
            .iter()
            .map(|&lo| {
                let len = (lo + next() % 4) as usize;
                let w = next();
                Layer::from_bools(&(0..len).map(|i| (w >> i) & 1 == 1).collect::<Vec<_>>())
            })
            .collect();
        Code::new(layers).unwrap()
    };
    let codes: Vec<Code> = (0..50_000).map(|_| mk([6, 4])).collect();
    let idx = Index::from_codes(&codes);
    for _ in 0..6 {
        let q = mk([6, 4]);
        for k in [1, 10, 200] {
            let mut brute: Vec<Hit> =
                codes.iter().enumerate().map(|(id, c)| Hit { distance: distance(&q, c), id }).collect();
            brute.sort();
            brute.truncate(k);
            assert_eq!(idx.search(&q, k), brute);
            assert_eq!(idx.search_serial(&q, k), brute);
        }
    }
}
