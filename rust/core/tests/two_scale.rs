//! The two-scale grid statistic and query weights (issue 16, round 4c): the smoothing
//! against its definition, the parts against the one-scale code, the invariances the
//! code claims, and the weighted search against brute force.

use hct_core::census::weights::{LEVELS, group_levels};
use hct_core::census::{CensusCode, CensusIndex, Kind, Layout, Plane, QueryWeights, Spec, Stat};

mod support;
use support::noise_bgr;

const V: Plane = Plane { dr: 1, dc: 0 };


/// A smooth image with noise, so that cells differ by more than near ties.
fn scene(w: usize, h: usize, seed: u64) -> Vec<u8> {
    let n = noise_bgr(w, h, seed);
    (0..w * h * 3)
        .map(|i| {
            let (x, y) = ((i / 3) % w, (i / 3) / w);
            let v = 120.0 + 80.0 * ((x as f64 / 7.0 + seed as f64).sin() * (y as f64 / 5.0).cos()) + (n[i] as f64 - 128.0) / 6.0;
            v.clamp(0.0, 255.0) as u8
        })
        .collect()
}

fn spec(rows: u16, cols: u16, stat: Stat) -> Spec {
    Spec::new(Kind::Grid, rows, cols, vec![V], stat).unwrap()
}

fn grid(w: usize, h: usize, rows: usize, cols: usize) -> Layout {
    Layout::grid(w, h, [0, 0, w, h], rows, cols).unwrap()
}

#[test]
fn smoothed_gradients_match_the_definition() {
    // mean |g| per cell of the 3 x 3 binomial-smoothed gray, straight from the definition
    let (w, h, rows, cols) = (24, 16, 4, 6);
    let img = noise_bgr(w, h, 5);
    let gray = |x: usize, y: usize| {
        let p = &img[(y * w + x) * 3..];
        (1868 * p[0] as i64 + 9617 * p[1] as i64 + 4899 * p[2] as i64) as f64
    };
    let k = [1.0, 2.0, 1.0];
    let s = |x: usize, y: usize| {
        let mut t = 0.0;
        for (i, ky) in k.iter().enumerate() {
            for (j, kx) in k.iter().enumerate() {
                let yy = (y + i).saturating_sub(1).min(h - 1);
                let xx = (x + j).saturating_sub(1).min(w - 1);
                t += ky * kx * gray(xx, yy);
            }
        }
        t / 16.0
    };
    let d = |a: usize, b: usize, f: &dyn Fn(usize) -> f64, n: usize| match a {
        0 => 2.0 * (f(1) - f(0)),
        _ if a == n - 1 => 2.0 * (f(n - 1) - f(n - 2)),
        _ => f(a + 1) - f(a - 1) + 0.0 * b as f64,
    };
    let mut want = vec![0.0; rows * cols];
    let mut n = vec![0.0; rows * cols];
    for y in 0..h {
        for x in 0..w {
            let gx = d(x, y, &|xx| s(xx, y), w);
            let gy = d(y, x, &|yy| s(x, yy), h);
            let c = (y * rows / h) * cols + x * cols / w;
            want[c] += (gx * gx + gy * gy).sqrt();
            n[c] += 1.0;
        }
    }
    let m = grid(w, h, rows, cols).means(&img, 3, 3 * w, Stat::TwoScale).unwrap();
    assert_eq!(m.len(), 6 * rows * cols);
    for c in 0..rows * cols {
        let want = want[c] / n[c] / (2.0 * 16384.0);
        assert!((m[rows * cols + c] - want).abs() <= 1e-9 * want.max(1.0), "cell {c}: {} vs {want}", m[rows * cols + c]);
    }
}

#[test]
fn two_scale_is_the_colour_code_with_smoothed_gradients_and_a_coarse_part() {
    let (w, h, rows, cols) = (96, 48, 12, 24);
    let l = grid(w, h, rows, cols);
    let two = spec(12, 24, Stat::TwoScale);
    assert_eq!(two.total_bits(), 1632 + 2 * (5 * 12 + 6 * 11));
    for seed in 0..4 {
        let img = scene(w, h, seed);
        let a = CensusCode::from_image(two.clone(), &l, &img, 3, 3 * w).unwrap().bools();
        let b = CensusCode::from_image(spec(12, 24, Stat::StructureColour), &l, &img, 3, 3 * w).unwrap().bools();
        let per = 11 * 24;
        // gray and colour bits are the raw image's; the gradient bits differ (smoothed)
        assert_eq!(a[..per], b[..per], "seed {seed}");
        assert_eq!(a[2 * per..4 * per], b[2 * per..4 * per], "seed {seed}");
        assert_ne!(a[per..2 * per], b[per..2 * per], "seed {seed}");
        // the cell means give the same code when cells are equal (4 x 4 pixels each)
        let m = l.means(&img, 3, 3 * w, Stat::TwoScale).unwrap();
        let from_cells = CensusCode::from_cells(two.clone(), &m).unwrap().bools();
        assert_eq!(from_cells, a, "seed {seed}");
        // bands of rows on threads give the same sums
        let one = l.structure_colour_in_bands(&img, 3, 3 * w, true, 1).unwrap();
        for bands in [2, 3, 5] {
            assert_eq!(l.structure_colour_in_bands(&img, 3, 3 * w, true, bands).unwrap(), one);
        }
    }
}

#[test]
fn two_scale_gain_bytes_and_refusals() {
    let (w, h) = (64, 40);
    let l = grid(w, h, 8, 16);
    let s = spec(8, 16, Stat::TwoScale);
    let img = scene(w, h, 9);
    let c = CensusCode::from_image(s.clone(), &l, &img, 3, 3 * w).unwrap();
    let (_, wq) = CensusCode::from_image_weighted(s.clone(), &l, &img, 3, 3 * w).unwrap();
    for gain in [3u16, 7, 250] {
        let g: Vec<u16> = img.iter().map(|&v| v as u16 * gain).collect();
        let (cg, wg) = CensusCode::from_image_weighted(s.clone(), &l, &g, 3, 3 * w).unwrap();
        assert_eq!(cg, c, "gain {gain}");
        assert_eq!(wg, wq, "gain {gain}");
    }
    let bytes = c.to_bytes();
    assert_eq!(bytes[5], 5);
    assert_eq!(CensusCode::from_bytes(&bytes).unwrap(), c);
    for (kind, rows, cols) in [(Kind::Grid, 7, 16), (Kind::Grid, 8, 15), (Kind::Grid, 2, 16), (Kind::Panorama, 8, 16)] {
        assert!(Spec::new(kind, rows, cols, vec![V], Stat::TwoScale).is_err(), "{kind:?} {rows} x {cols}");
    }
    assert!(Spec::new(Kind::Polar, 8, 16, vec![V], Stat::TwoScale).is_err());
}

#[test]
fn weights_are_fifteenths_with_each_groups_stronger_half_at_one() {
    let (w, h) = (96, 48);
    let l = grid(w, h, 12, 24);
    for stat in [Stat::StructureColour, Stat::TwoScale] {
        let s = spec(12, 24, stat);
        let (c, wq) = CensusCode::from_image_weighted(s.clone(), &l, &scene(w, h, 3), 3, 3 * w).unwrap();
        let lv = wq.levels();
        assert_eq!(lv.len(), c.total_bits());
        assert!(lv.iter().all(|&v| v <= LEVELS));
        // groups: 4 channels of 11 x 24, two orientation sets of 12 x 24, (coarse) 4 of 5 x 12 / 6 x 11
        let mut sizes = vec![264, 264, 264, 264, 288, 288];
        if stat == Stat::TwoScale {
            sizes.extend([60, 66, 60, 66]);
        }
        let mut at = 0;
        for n in sizes {
            let g = &lv[at..at + n];
            assert!(2 * g.iter().filter(|&&v| v == LEVELS).count() >= n, "{stat:?} group at {at}");
            at += n;
        }
        assert_eq!(at, lv.len());
        assert_eq!(wq.total(), lv.iter().map(|&v| v as u64).sum::<u64>());
        assert_eq!(wq.distance(c.words(), c.words()), 0);
        let flipped: Vec<u64> = c.words().iter().map(|x| !x).collect();
        assert_eq!(wq.distance(c.words(), &flipped), wq.total());
    }
    // other kinds and statistics have no query weights
    let m = spec(12, 24, Stat::Mean);
    assert!(CensusCode::from_image_weighted(m, &l, &scene(w, h, 3), 3, 3 * w).is_err());
    assert_eq!(group_levels(&[1.0, 1.0, 0.5, 4.0]), [15, 15, 8, 15]);
}

#[test]
fn weighted_search_equals_brute_force() {
    let (w, h) = (64, 32);
    let l = grid(w, h, 8, 16);
    let s = spec(8, 16, Stat::TwoScale);
    let distinct: Vec<CensusCode> =
        (0..40).map(|i| CensusCode::from_image(s.clone(), &l, &scene(w, h, i), 3, 3 * w).unwrap()).collect();
    let codes: Vec<CensusCode> = (0..300).map(|i| distinct[i % 40].clone()).collect();
    let mut index = CensusIndex::new();
    for c in &codes {
        index.push(c).unwrap();
    }
    let stored: Vec<Vec<bool>> = codes.iter().map(|c| c.bools()).collect();
    for q in 0..5 {
        let (qc, qw) = CensusCode::from_image_weighted(s.clone(), &l, &scene(w, h, 100 + q), 3, 3 * w).unwrap();
        let (levels, a) = (qw.levels(), qc.bools());
        let direct: Vec<u64> = stored
            .iter()
            .map(|b| (0..a.len()).filter(|&i| a[i] != b[i]).map(|i| levels[i] as u64).sum())
            .collect();
        assert_eq!(index.query_distances(&qc, &qw).unwrap(), direct);
        let mut want: Vec<(u64, usize)> = direct.iter().copied().zip(0..).collect();
        want.sort();
        for k in [1, 7, 300, 1000] {
            let got: Vec<(u64, usize)> =
                index.search_weighted(&qc, &qw, k).unwrap().iter().map(|h| (h.distance as u64, h.id)).collect();
            assert_eq!(got, want[..k.min(300)], "k {k}");
        }
    }
    let other = Spec::new(Kind::Grid, 8, 16, vec![V], Stat::StructureColour).unwrap();
    let (oc, ow) = CensusCode::from_image_weighted(other, &l, &scene(w, h, 1), 3, 3 * w).unwrap();
    assert!(index.query_distances(&oc, &ow).is_err());
    let _ = QueryWeights::from_levels(&s, &vec![0; s.total_bits()]).unwrap();
}
