//! Census code kinds: exact values, the invariances they claim, the index against
//! brute force, and hostile bytes.

use hct_core::census::{self, CensusCode, CensusIndex, Kind, Layout, Plane, Spec, Stat};
use hct_core::{DecodeError, HctError};
use proptest::prelude::*;

mod support;
use support::noise_bgr;

const AZ: Plane = Plane { dr: 0, dc: 1 };
const RAD: Plane = Plane { dr: 1, dc: 0 };

fn spec(kind: Kind, rows: u16, cols: u16) -> Spec {
    Spec::new(kind, rows, cols, vec![AZ, RAD], Stat::Mean).unwrap()
}

/// Distance straight from the definition: min over shifts s of the bit mismatches
/// between a's column c and b's column c + s, all rows at once.
fn naive(a: &CensusCode, b: &CensusCode) -> usize {
    let (ra, rb) = (a.bit_rows(), b.bit_rows());
    let n = ra[0].len();
    let shifts = if a.spec().kind.cyclic() { n } else { 1 };
    (0..shifts)
        .map(|s| {
            ra.iter()
                .zip(&rb)
                .map(|(x, y)| {
                    let (x, y) = (x.as_bytes(), y.as_bytes());
                    (0..n).filter(|&c| x[c] != y[(c + s) % n]).count()
                })
                .sum::<usize>()
        })
        .min()
        .unwrap()
}

/// Cells shifted by `s` columns: cell c of the result is cell c + s of the input.
fn shift_cells(cells: &[f64], rows: usize, cols: usize, s: usize) -> Vec<f64> {
    (0..rows * cols).map(|i| cells[(i / cols) * cols + (i % cols + s) % cols]).collect()
}

#[test]
fn bits_of_a_small_ring() {
    // One band of four sectors: 3 >= 1, 1 < 2, 2 >= 2 (a tie gives 1), 2 < 3 (wraps).
    let s = Spec::new(Kind::Polar, 1, 4, vec![AZ], Stat::Mean).unwrap();
    let c = CensusCode::from_cells(s, &[3.0, 1.0, 2.0, 2.0]).unwrap();
    assert_eq!(c.bit_rows(), vec!["1010"]);
    // The grid kind does not wrap: three bits per row.
    let g = Spec::new(Kind::Grid, 1, 4, vec![AZ], Stat::Mean).unwrap();
    assert_eq!(CensusCode::from_cells(g, &[3.0, 1.0, 2.0, 2.0]).unwrap().bit_rows(), vec!["101"]);
}

#[test]
fn binary_form_is_exact_and_canonical() {
    let s = Spec::new(Kind::Polar, 1, 4, vec![AZ], Stat::Mean).unwrap();
    let c = CensusCode::from_cells(s, &[3.0, 1.0, 2.0, 2.0]).unwrap();
    // C, version 1, polar, 1 row, 4 cols, mean, 1 plane (0, 1), bits 1010 padded.
    assert_eq!(c.to_bytes(), vec![b'C', 1, 1, 1, 4, 0, 1, 0, 1, 0b1010_0000]);
    assert_eq!(CensusCode::from_bytes(&c.to_bytes()).unwrap(), c);
    // A redundant varint continuation (4 written as 0x84 0x00) is refused.
    let long = [b'C', 1, 1, 1, 0x84, 0x00, 0, 1, 0, 1, 0b1010_0000];
    assert!(CensusCode::from_bytes(&long).is_err());
    let mut padded = c.to_bytes();
    *padded.last_mut().unwrap() |= 1;
    assert_eq!(CensusCode::from_bytes(&padded), Err(HctError::Decode(DecodeError::NonZeroPadding)));
}

#[test]
fn codes_of_other_specs_are_refused() {
    let a = CensusCode::from_cells(spec(Kind::Polar, 2, 4), &[1.0; 8]).unwrap();
    let b = CensusCode::from_cells(spec(Kind::Polar, 2, 8), &[1.0; 16]).unwrap();
    let err = census::distance(&a, &b).unwrap_err();
    assert!(matches!(err, HctError::Incompatible { .. }), "{err}");
    let mut index = CensusIndex::new();
    index.push(&a).unwrap();
    assert!(index.push(&b).is_err());
    assert!(index.search(&b, 1).is_err());
}

#[test]
fn invalid_specs_are_errors() {
    for (rows, cols, planes) in [
        (0, 4, vec![AZ]),
        (2, 4, vec![]),
        (2, 4, vec![Plane { dr: 0, dc: 0 }]),
        (2, 4, vec![Plane { dr: 2, dc: 0 }]),
        (2, 4, vec![AZ, AZ]),
        (1, 1, vec![AZ]),
        (300, 300, vec![AZ]),
    ] {
        assert!(Spec::new(Kind::Polar, rows, cols, planes, Stat::Mean).is_err(), "{rows}x{cols}");
    }
}

#[test]
fn polar_layout_covers_the_annulus_exactly() {
    let (w, h) = (120, 90);
    let l = Layout::polar(w, h, [60.0, 45.0], 10.0, 40.0, 3, 16).unwrap();
    let inside = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x as f64 - 60.0, y as f64 - 45.0)))
        .filter(|(dx, dy)| {
            let r2 = dx * dx + dy * dy;
            (100.0..1600.0).contains(&r2)
        })
        .count() as u64;
    assert_eq!(l.counts().iter().sum::<u64>(), inside);
    // Means of a constant image are the constant; of BGR, OpenCV's fixed-point gray
    // weights (1868, 9617, 4899) / 2^14.
    let gray = vec![7u8; w * h];
    assert!(l.means(&gray, 1, w, Stat::Mean).unwrap().iter().all(|&m| m == 7.0));
    let bgr: Vec<u16> = (0..w * h).flat_map(|_| [100u16, 200, 50]).collect();
    let m = l.means(&bgr, 3, 3 * w, Stat::Mean).unwrap();
    let want = (1868.0 * 100.0 + 9617.0 * 200.0 + 4899.0 * 50.0) / 16384.0;
    assert!(m.iter().all(|&v| (v - want).abs() < 1e-9), "{} vs {want}", m[0]);
    // The opponent channel: red minus green.
    let rg = l.means(&bgr, 3, 3 * w, Stat::MeanRg).unwrap();
    assert_eq!(rg.len(), 2 * 48);
    assert!(rg[48..].iter().all(|&v| v == -150.0));
}

#[test]
fn bad_geometry_is_an_error() {
    assert!(Layout::polar(100, 100, [50.0, 50.0], 30.0, 20.0, 2, 8).is_err());
    assert!(Layout::polar(100, 100, [500.0, 500.0], 10.0, 20.0, 2, 8).is_err());
    assert!(Layout::polar(100, 100, [f64::NAN, 50.0], 10.0, 20.0, 2, 8).is_err());
    assert!(Layout::polar(3, 3, [1.0, 1.0], 0.0, 2.0, 6, 64).is_err());
    assert!(Layout::grid(3, 3, [0, 0, 3, 3], 8, 8).is_err());
    assert!(Layout::grid(10, 10, [0, 0, 11, 10], 2, 2).is_err());
    let l = Layout::grid(10, 10, [0, 0, 10, 10], 2, 2).unwrap();
    assert!(l.means(&[0u8; 10], 1, 10, Stat::Mean).is_err());
    assert!(l.means(&[0u8; 200], 2, 20, Stat::Mean).is_err());
}

#[test]
fn grid_cells_are_exact_area_means() {
    let (w, h) = (6, 4);
    let img: Vec<u8> = (0..w * h).map(|i| i as u8).collect();
    let l = Layout::grid(w, h, [0, 0, w, h], 2, 3).unwrap();
    let m = l.means(&img, 1, w, Stat::Mean).unwrap();
    // Cell (0, 0) = pixels (0,0),(1,0),(0,1),(1,1) = 0, 1, 6, 7.
    assert_eq!(m[0], 3.5);
    assert_eq!(l.counts(), &[4, 4, 4, 4, 4, 4]);
}

fn cells_strategy(rows: usize, cols: usize) -> impl Strategy<Value = Vec<f64>> {
    // Few levels, so that ties are common.
    proptest::collection::vec(0u8..6, rows * cols).prop_map(|v| v.into_iter().map(f64::from).collect())
}

fn kind_strategy() -> impl Strategy<Value = Kind> {
    prop_oneof![Just(Kind::Polar), Just(Kind::Panorama), Just(Kind::Grid)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn distance_matches_the_definition(
        kind in kind_strategy(), rows in 1u16..5, cols in 2u16..140, seed in any::<u64>()
    ) {
        let planes = if rows > 1 { vec![AZ, RAD] } else { vec![AZ] };
        let s = Spec::new(kind, rows, cols, planes, Stat::Mean).unwrap();
        let n = rows as usize * cols as usize;
        let mut x = seed | 1;
        let mut cells = || (0..n).map(|_| { x ^= x << 13; x ^= x >> 7; x ^= x << 17; (x % 5) as f64 }).collect::<Vec<_>>();
        let a = CensusCode::from_cells(s.clone(), &cells()).unwrap();
        let b = CensusCode::from_cells(s, &cells()).unwrap();
        let d = census::distance(&a, &b).unwrap();
        prop_assert_eq!(d, naive(&a, &b));
        prop_assert_eq!(d, census::distance(&b, &a).unwrap());
        let (d2, shift) = census::align(&a, &b).unwrap();
        prop_assert_eq!(d2, d);
        prop_assert!(shift < s_shifts(&a));
        prop_assert_eq!(CensusCode::from_bytes(&a.to_bytes()).unwrap(), a);
    }

    #[test]
    fn a_turn_by_whole_sectors_and_a_gain_change_the_nothing(
        cells in cells_strategy(4, 24), turn in 0usize..24, gain in 0.01f64..100.0
    ) {
        for kind in [Kind::Polar, Kind::Panorama] {
            let s = spec(kind, 4, 24);
            let a = CensusCode::from_cells(s.clone(), &cells).unwrap();
            let turned: Vec<f64> = shift_cells(&cells, 4, 24, turn).iter().map(|v| v * gain).collect();
            let b = CensusCode::from_cells(s, &turned).unwrap();
            prop_assert_eq!(census::distance(&a, &b).unwrap(), 0);
            prop_assert_eq!(census::align(&a, &b).unwrap().0, 0);
        }
    }

    #[test]
    fn decoding_garbage_never_panics(data in proptest::collection::vec(any::<u8>(), 0..64), keep in 0usize..4) {
        let mut d = data;
        if keep > 0 && !d.is_empty() {
            d[0] = b'C';
            if d.len() > 1 { d[1] = 1; }
        }
        if let Ok(c) = CensusCode::from_bytes(&d) {
            prop_assert_eq!(c.to_bytes(), d);
        }
    }

    #[test]
    fn index_equals_brute_force(
        codes in proptest::collection::vec(cells_strategy(2, 9), 1..60), q in cells_strategy(2, 9), k in 0usize..70
    ) {
        let s = spec(Kind::Polar, 2, 9);
        let stored: Vec<CensusCode> = codes.iter().map(|c| CensusCode::from_cells(s.clone(), c).unwrap()).collect();
        let q = CensusCode::from_cells(s, &q).unwrap();
        let mut index = CensusIndex::new();
        for c in &stored { index.push(c).unwrap(); }
        let mut want: Vec<(usize, usize)> = stored.iter().enumerate().map(|(i, c)| (naive(&q, c), i)).collect();
        want.sort();
        want.truncate(k);
        let got: Vec<(usize, usize)> = index.search(&q, k).unwrap().iter().map(|h| (h.distance, h.id)).collect();
        prop_assert_eq!(&got, &want);
        let serial: Vec<(usize, usize)> = index.search_serial(&q, k).unwrap().iter().map(|h| (h.distance, h.id)).collect();
        prop_assert_eq!(&serial, &want);
        for (id, c) in stored.iter().enumerate() { prop_assert_eq!(&index.get(id).unwrap(), c); }
    }
}

fn s_shifts(c: &CensusCode) -> usize {
    c.spec().shifts()
}

#[test]
fn parallel_search_over_many_chunks_with_ties_equals_brute_force() {
    let s = spec(Kind::Polar, 3, 16);
    let mut x = 0x9e3779b97f4a7c15u64;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x % 3) as f64
    };
    // Few distinct values, so many codes tie at every distance.
    let codes: Vec<CensusCode> = (0..40_000)
        .map(|_| CensusCode::from_cells(s.clone(), &(0..48).map(|_| next()).collect::<Vec<_>>()).unwrap())
        .collect();
    let mut index = CensusIndex::new();
    for c in &codes {
        index.push(c).unwrap();
    }
    for qi in [0, 17, 39_999] {
        let q = &codes[qi];
        let mut want: Vec<(usize, usize)> =
            codes.iter().enumerate().map(|(i, c)| (census::distance(q, c).unwrap(), i)).collect();
        want.sort();
        want.truncate(25);
        let got: Vec<(usize, usize)> = index.search(q, 25).unwrap().iter().map(|h| (h.distance, h.id)).collect();
        assert_eq!(got, want);
        let batch = index.search_batch(std::slice::from_ref(q), 25).unwrap();
        assert_eq!(batch[0].iter().map(|h| (h.distance, h.id)).collect::<Vec<_>>(), want);
    }
    // k beyond the index is every code, never a huge allocation.
    assert_eq!(index.search(&codes[0], usize::MAX).unwrap().len(), codes.len());
}

// ------------------------------------------------------------------ structure statistic (issue 10)

fn structure_spec(kind: Kind, rows: u16, cols: u16) -> Spec {
    Spec::new(kind, rows, cols, vec![AZ, RAD], Stat::Structure).unwrap()
}


/// The structure code of a BGR panorama straight from the definition, in f64 and
/// rationals: gray with OpenCV's weights, gradients as neighbour differences (wrapping
/// columns, one-sided at the image's top and bottom rows), cells by equal division.
fn structure_direct(img: &[u8], w: usize, h: usize, y0: usize, y1: usize, rows: usize, cols: usize) -> Vec<String> {
    let gray = |x: usize, y: usize| {
        let p = &img[(y * w + x) * 3..];
        (1868 * p[0] as i64 + 9617 * p[1] as i64 + 4899 * p[2] as i64) as f64
    };
    let gx = |x: usize, y: usize| gray((x + 1) % w, y) - gray((x + w - 1) % w, y);
    let gy = |x: usize, y: usize| {
        if y == 0 {
            2.0 * (gray(x, 1) - gray(x, 0))
        } else if y == h - 1 {
            2.0 * (gray(x, h - 1) - gray(x, h - 2))
        } else {
            gray(x, y + 1) - gray(x, y - 1)
        }
    };
    let plane = |f: &dyn Fn(f64, f64, f64) -> f64| -> Vec<Vec<f64>> {
        let mut t = vec![vec![0.0; cols]; rows];
        for y in y0..y1 {
            for x in 0..w {
                t[(y - y0) * rows / (y1 - y0)][x * cols / w] += f(gray(x, y), gx(x, y), gy(x, y));
            }
        }
        t
    };
    let g = plane(&|v, _, _| v);
    let m = plane(&|_, a, b| (a * a + b * b).sqrt());
    let oc = plane(&|_, a, b| {
        let m = (a * a + b * b).sqrt();
        if m > 0.0 { (a * a - b * b) / m } else { 0.0 }
    });
    let os = plane(&|_, a, b| {
        let m = (a * a + b * b).sqrt();
        if m > 0.0 { 2.0 * a * b / m } else { 0.0 }
    });
    let s = |v: Vec<bool>| v.iter().map(|&b| if b { '1' } else { '0' }).collect::<String>();
    let mut out = Vec::new();
    for t in [&g, &m] {
        for r in 0..rows {
            out.push(s((0..cols).map(|c| t[r][c] >= t[r][(c + 1) % cols]).collect()));
        }
        let mean: Vec<f64> = t.iter().map(|row| row.iter().sum::<f64>() / cols as f64).collect();
        for r in 0..rows - 1 {
            out.push(s((0..cols).map(|c| t[r][c] / mean[r] >= t[r + 1][c] / mean[r + 1]).collect()));
        }
    }
    for t in [&oc, &os] {
        for r in 0..rows {
            out.push(s((0..cols).map(|c| t[r][c] >= 0.0).collect()));
        }
    }
    out
}

#[test]
fn structure_bits_match_the_definition() {
    // Equal cells (32 / 8 columns, 8 / 4 rows), the field away from and at the image edges.
    let (w, h) = (32, 12);
    for (seed, (y0, y1)) in [(1u64, (2usize, 10usize)), (2, (0, 12)), (3, (4, 12))] {
        let img = noise_bgr(w, h, seed);
        let l = Layout::panorama(w, h, y0, y1, 4, 8).unwrap();
        let c = CensusCode::from_image(structure_spec(Kind::Panorama, 4, 8), &l, &img, 3, 3 * w).unwrap();
        assert_eq!(c.bit_rows().len(), 2 * (4 + 3) + 2 * 4);
        assert_eq!(c.bit_rows(), structure_direct(&img, w, h, y0, y1, 4, 8), "seed {seed}");
    }
}

#[test]
fn structure_roll_by_whole_sectors_and_gain_are_exact() {
    let (w, h, cols) = (64, 20, 16);
    let step = w / cols;
    let spec = structure_spec(Kind::Panorama, 5, cols as u16);
    let l = Layout::panorama(w, h, 3, 20, 5, cols).unwrap();
    for seed in 1..6u64 {
        let img = noise_bgr(w, h, seed);
        let a = CensusCode::from_image(spec.clone(), &l, &img, 3, 3 * w).unwrap();
        for k in [1, 3, cols / 2 + 1, cols - 1] {
            let mut rolled = vec![0u8; img.len()];
            for y in 0..h {
                for x in 0..w {
                    let to = (y * w + (x + k * step) % w) * 3;
                    rolled[to..to + 3].copy_from_slice(&img[(y * w + x) * 3..][..3]);
                }
            }
            let b = CensusCode::from_image(spec.clone(), &l, &rolled, 3, 3 * w).unwrap();
            assert_eq!(census::distance(&a, &b).unwrap(), 0, "seed {seed} roll {k}");
            assert_eq!(census::align(&a, &b).unwrap().0, 0);
        }
        for gain in [2u16, 3, 7, 250] {
            let g: Vec<u16> = img.iter().map(|&v| v as u16 * gain).collect();
            assert_eq!(CensusCode::from_image(spec.clone(), &l, &g, 3, 3 * w).unwrap(), a, "seed {seed} gain {gain}");
        }
        // Gray input: the same image as gray has the same code whatever its gain.
        let gray: Vec<u8> = img.chunks(3).map(|p| p[1]).collect();
        let g1 = CensusCode::from_image(spec.clone(), &l, &gray, 1, w).unwrap();
        let g3: Vec<u16> = gray.iter().map(|&v| v as u16 * 3).collect();
        assert_eq!(CensusCode::from_image(spec.clone(), &l, &g3, 1, w).unwrap(), g1);
        // Bytes round-trip with the statistic byte 3.
        let bytes = a.to_bytes();
        assert_eq!(bytes[5], 3);
        assert_eq!(CensusCode::from_bytes(&bytes).unwrap(), a);
    }
}

#[test]
fn structure_is_refused_where_it_does_not_hold() {
    assert!(Spec::new(Kind::Polar, 4, 8, vec![AZ, RAD], Stat::Structure).is_err());
    // A panorama structure code needs columns that wrap.
    let (w, h) = (32, 8);
    let img = noise_bgr(w, h, 9);
    let plain = Layout::grid(w, h, [0, 0, w, h], 2, 8).unwrap();
    assert!(CensusCode::from_image(structure_spec(Kind::Panorama, 2, 8), &plain, &img, 3, 3 * w).is_err());
    // The grid kind takes it, one-sided at the image's side columns.
    let g = CensusCode::from_image(structure_spec(Kind::Grid, 2, 8), &plain, &img, 3, 3 * w).unwrap();
    assert_eq!(g.total_bits(), 2 * (2 * 7 + 8) + 2 * 16);
    // Cells as values (means) give the same code as the image when the cells are equal.
    let l = Layout::panorama(w, h, 0, h, 2, 8).unwrap();
    let spec = structure_spec(Kind::Panorama, 2, 8);
    let m = l.means(&img, 3, 3 * w, Stat::Structure).unwrap();
    assert_eq!(m.len(), 4 * 16);
    assert_eq!(
        CensusCode::from_cells(spec.clone(), &m).unwrap(),
        CensusCode::from_image(spec, &l, &img, 3, 3 * w).unwrap()
    );
}

// ------------------------------------------------------- structure + colour statistic (issue 16)

/// The bits of `stat` on a panorama of random colour, row by row.
fn pano_rows(stat: Stat, img: &[u8], w: usize, h: usize, rows: u16, cols: u16) -> Vec<String> {
    let l = Layout::panorama(w, h, 0, h, rows as usize, cols as usize).unwrap();
    let spec = Spec::new(Kind::Panorama, rows, cols, vec![AZ, RAD], stat).unwrap();
    CensusCode::from_image(spec, &l, img, 3, 3 * w).unwrap().bit_rows()
}

#[test]
fn structure_colour_is_structure_with_the_opponent_colour_bits() {
    let (w, h, rows, cols) = (64, 12, 4, 16);
    for seed in 0..4 {
        let img = noise_bgr(w, h, 40 + seed);
        let s = pano_rows(Stat::Structure, &img, w, h, rows, cols);
        let o = pano_rows(Stat::Opponent, &img, w, h, rows, cols);
        let sc = pano_rows(Stat::StructureColour, &img, w, h, rows, cols);
        // rows per channel: 4 azimuth + 3 radial; structure = gray, grad, then 2 x 4 orientation rows
        let per = 7;
        let mut want: Vec<String> = s[..2 * per].to_vec();
        want.extend_from_slice(&o[per..]);
        want.extend_from_slice(&s[2 * per..]);
        assert_eq!(sc, want, "seed {seed}");
    }
}

#[test]
fn structure_colour_cells_gain_roll_and_bytes() {
    let (w, h, rows, cols) = (64, 12, 3, 16);
    let img = noise_bgr(w, h, 77);
    let l = Layout::panorama(w, h, 0, h, rows, cols).unwrap();
    let spec = Spec::new(Kind::Panorama, rows as u16, cols as u16, vec![AZ, RAD], Stat::StructureColour).unwrap();
    let c = CensusCode::from_image(spec.clone(), &l, &img, 3, 3 * w).unwrap();
    // the cell means (4 px per sector, equal cells) give the same code
    let m = l.means(&img, 3, 3 * w, Stat::StructureColour).unwrap();
    assert_eq!(m.len(), 6 * rows * cols);
    assert_eq!(CensusCode::from_cells(spec.clone(), &m).unwrap(), c);
    // a gain that maps pixels exactly keeps every bit; a roll by whole sectors is distance 0
    let img16: Vec<u16> = img.iter().map(|&v| v as u16 * 3).collect();
    assert_eq!(CensusCode::from_image(spec.clone(), &l, &img16, 3, 3 * w).unwrap(), c);
    let mut rolled = img.clone();
    for y in 0..h {
        for x in 0..w {
            for k in 0..3 {
                rolled[(y * w + (x + 8) % w) * 3 + k] = img[(y * w + x) * 3 + k];
            }
        }
    }
    let r = CensusCode::from_image(spec, &l, &rolled, 3, 3 * w).unwrap();
    assert_eq!(census::distance(&c, &r).unwrap(), 0);
    assert_eq!(CensusCode::from_bytes(&c.to_bytes()).unwrap(), c);
    assert!(Spec::new(Kind::Polar, 4, 8, vec![AZ, RAD], Stat::StructureColour).is_err());
}
