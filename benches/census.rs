//! Criterion benches of the census kinds: cell sums of a 640x480 frame, the code,
//! the structure pass in one or two bands of rows, a pairwise distance, an exact
//! k=10 scan of 1,000,000 polar codes, and a weighted grid scan.
//! `cargo bench --bench census` at the repository root.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hct_core::census::{self, CensusCode, CensusIndex, Kind, Layout, Plane, Spec, Stat};
use std::hint::black_box;

// The structure pass before the issue 16 speed work, for an A/B in the same run.
#[path = "../rust/core/tests/reference/layout_v1.rs"]
#[allow(unused)]
mod layout_v1;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
}

/// The default polar code: 64 sectors x 4 bands, azimuth + radial, gray + red-green.
fn polar_spec() -> Spec {
    Spec::new(Kind::Polar, 4, 64, vec![Plane { dr: 0, dc: 1 }, Plane { dr: 1, dc: 0 }], Stat::MeanRg).unwrap()
}

/// A smooth-ish random cell grid (a random walk along the sectors), so that codes
/// look like images rather than noise.
fn cells(r: &mut Rng, n: usize) -> Vec<f64> {
    let mut v = 0.0f64;
    (0..n)
        .map(|_| {
            v += (r.next() % 21) as f64 - 10.0;
            v
        })
        .collect()
}

fn bench_encode(c: &mut Criterion) {
    let (w, h) = (640usize, 480usize);
    let mut r = Rng(1);
    let bgr: Vec<u8> = (0..w * h * 3).map(|_| r.next() as u8).collect();
    let layout = Layout::polar(w, h, [320.0, 240.0], 60.0, 235.0, 4, 64).unwrap();
    let spec = polar_spec();
    let mut g = c.benchmark_group("census encode 640x480");
    g.bench_function("polar layout (once per geometry)", |b| {
        b.iter(|| Layout::polar(w, h, black_box([320.0, 240.0]), 60.0, 235.0, 4, 64).unwrap())
    });
    g.bench_function("polar 64x4 gray+rg, BGR frame", |b| {
        b.iter(|| {
            let sums = layout.sums(black_box(&bgr), 3, 3 * w, Stat::MeanRg).unwrap();
            CensusCode::from_sums(spec.clone(), &sums, layout.counts()).unwrap()
        })
    });
    let grid = Layout::grid(w, h, [0, 0, w, h], 12, 24).unwrap();
    let gspec = Spec::new(Kind::Grid, 12, 24, vec![Plane { dr: 1, dc: 0 }], Stat::Opponent).unwrap();
    g.bench_function("grid 24x12 opponent, BGR frame", |b| {
        b.iter(|| {
            let sums = grid.sums(black_box(&bgr), 3, 3 * w, Stat::Opponent).unwrap();
            CensusCode::from_sums(gspec.clone(), &sums, grid.counts()).unwrap()
        })
    });
    // the grid default since issue 16 round 4c, at its working scale (320 x 240), with
    // and without its query weights, against the structure+colour code before it
    let (sw, sh) = (320usize, 240usize);
    let small: Vec<u8> = bgr[..sw * sh * 3].to_vec();
    let sgrid = Layout::grid(sw, sh, [0, 0, sw, sh], 12, 24).unwrap();
    let v = vec![Plane { dr: 1, dc: 0 }];
    for (name, stat) in [("structure+colour", Stat::StructureColour), ("two-scale", Stat::TwoScale)] {
        let spec = Spec::new(Kind::Grid, 12, 24, v.clone(), stat).unwrap();
        g.bench_function(format!("grid 24x12 {name}, 320x240 BGR frame"), |b| {
            b.iter(|| CensusCode::from_image(spec.clone(), &sgrid, black_box(&small), 3, 3 * sw).unwrap())
        });
        g.bench_function(format!("grid 24x12 {name} with query weights, 320x240 BGR frame"), |b| {
            b.iter(|| CensusCode::from_image_weighted(spec.clone(), &sgrid, black_box(&small), 3, 3 * sw).unwrap())
        });
    }
    let sspec = Spec::new(Kind::Grid, 12, 24, vec![Plane { dr: 1, dc: 0 }], Stat::StructureColour).unwrap();
    g.bench_function("grid 24x12 structure+colour, BGR frame", |b| {
        b.iter(|| CensusCode::from_image(sspec.clone(), &grid, black_box(&bgr), 3, 3 * w).unwrap())
    });
    let v1 = layout_v1::Layout::grid(w, h, [0, 0, w, h], 12, 24).unwrap();
    g.bench_function("grid 24x12 structure+colour, BGR frame, first version (v1)", |b| {
        b.iter(|| {
            let s = v1.structure(black_box(&bgr), 3, 3 * w).unwrap();
            let colour = v1.sums(black_box(&bgr), 3, 3 * w, Stat::Opponent).unwrap().split_off(12 * 24);
            let s = census::StructureSums { gray: s.gray, grad: s.grad, orient: s.orient };
            CensusCode::from_structure(sspec.clone(), &s, &colour, v1.counts()).unwrap()
        })
    });
    g.finish();
}

/// The structure pass in one band against two bands on rayon's threads (the default
/// picks two only from 2^16 covered pixels per band: 640x480 and the TSUNAMI panorama
/// field here, not the smaller grids).
fn bench_bands(c: &mut Criterion) {
    let mut r = Rng(3);
    let mut g = c.benchmark_group("census structure bands");
    let sspec = Spec::new(Kind::Grid, 12, 24, vec![Plane { dr: 1, dc: 0 }], Stat::StructureColour).unwrap();
    for (w, h) in [(160usize, 120usize), (320, 240), (640, 480)] {
        let bgr: Vec<u8> = (0..w * h * 3).map(|_| r.next() as u8).collect();
        let grid = Layout::grid(w, h, [0, 0, w, h], 12, 24).unwrap();
        for bands in [1, 2] {
            g.bench_function(format!("grid {w}x{h} structure+colour, {bands} band(s)"), |b| {
                b.iter(|| grid.structure_colour_in_bands(black_box(&bgr), 3, 3 * w, false, bands).unwrap())
            });
        }
        g.bench_function(format!("grid {w}x{h} structure+colour code, default bands"), |b| {
            b.iter(|| CensusCode::from_image(sspec.clone(), &grid, black_box(&bgr), 3, 3 * w).unwrap())
        });
    }
    // the panorama default (32 x 8, rows 0.15..0.85) on a TSUNAMI-sized 1024x224 frame
    let (w, h) = (1024usize, 224usize);
    let bgr: Vec<u8> = (0..w * h * 3).map(|_| r.next() as u8).collect();
    let pano = Layout::panorama(w, h, 34, 190, 8, 32).unwrap();
    let planes = vec![Plane { dr: 0, dc: 1 }, Plane { dr: 1, dc: 0 }];
    let pspec = Spec::new(Kind::Panorama, 8, 32, planes, Stat::Structure).unwrap();
    for bands in [1, 2] {
        g.bench_function(format!("panorama 1024x224 32x8 structure+colour pass, {bands} band(s)"), |b| {
            b.iter(|| pano.structure_colour_in_bands(black_box(&bgr), 3, 3 * w, false, bands).unwrap())
        });
    }
    g.bench_function("panorama 1024x224 32x8 structure code, default bands", |b| {
        b.iter(|| CensusCode::from_image(pspec.clone(), &pano, black_box(&bgr), 3, 3 * w).unwrap())
    });
    g.finish();
}

fn bench_search(c: &mut Criterion) {
    let spec = polar_spec();
    let mut r = Rng(7);
    let n_cells = 2 * 4 * 64;
    let codes: Vec<CensusCode> =
        (0..1_000_000).map(|_| CensusCode::from_cells(spec.clone(), &cells(&mut r, n_cells)).unwrap()).collect();
    let mut index = CensusIndex::new();
    for code in &codes {
        index.push(code).unwrap();
    }
    let query = CensusCode::from_cells(spec.clone(), &cells(&mut r, n_cells)).unwrap();
    let mut g = c.benchmark_group("census distance");
    g.bench_function("polar 896 bits, one pair", |b| {
        b.iter(|| census::distance(black_box(&query), &codes[0]).unwrap())
    });
    g.finish();
    let mut g = c.benchmark_group("census search");
    g.sample_size(10);
    g.throughput(Throughput::Elements(codes.len() as u64));
    g.bench_function("polar 1M codes k=10, all threads", |b| b.iter(|| index.search(black_box(&query), 10).unwrap()));
    g.bench_function("polar 1M codes k=10, one thread", |b| {
        b.iter(|| index.search_serial(black_box(&query), 10).unwrap())
    });
    g.finish();
}

/// A k=10 scan of 100,000 grid codes (the two-scale default, 1,884 bits): a plain query
/// against a weighted one (four popcounts a word).
fn bench_weighted(c: &mut Criterion) {
    let (w, h) = (64usize, 32usize);
    let spec = Spec::new(Kind::Grid, 12, 24, vec![Plane { dr: 1, dc: 0 }], Stat::TwoScale).unwrap();
    let grid = Layout::grid(w, h, [0, 0, w, h], 12, 24).unwrap();
    let mut r = Rng(7);
    let mut image = || -> Vec<u8> { (0..w * h * 3).map(|_| r.next() as u8).collect() };
    let base: Vec<CensusCode> = (0..64).map(|_| CensusCode::from_image(spec.clone(), &grid, &image(), 3, 3 * w).unwrap()).collect();
    let mut index = CensusIndex::new();
    for i in 0..100_000 {
        index.push(&base[i % base.len()]).unwrap();
    }
    let (query, weights) = CensusCode::from_image_weighted(spec.clone(), &grid, &image(), 3, 3 * w).unwrap();
    let mut g = c.benchmark_group("census weighted search");
    g.throughput(Throughput::Elements(100_000));
    g.bench_function("grid two-scale 100k codes k=10, plain query, one thread", |b| {
        b.iter(|| index.search_serial(black_box(&query), 10).unwrap())
    });
    g.bench_function("grid two-scale 100k codes k=10, weighted query, one thread", |b| {
        b.iter(|| index.search_weighted(black_box(&query), &weights, 10).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench_encode, bench_bands, bench_search, bench_weighted);
criterion_main!(benches);
