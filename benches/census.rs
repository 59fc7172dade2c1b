//! Criterion benches of the census kinds: cell sums of a 640x480 frame, the code,
//! a pairwise distance, and an exact k=10 scan of 1,000,000 polar codes.
//! `cargo bench --bench census` at the repository root.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hct_core::census::{self, CensusCode, CensusIndex, Kind, Layout, Plane, Spec, Stat};
use std::hint::black_box;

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
    // the grid default since issue 16
    let sspec = Spec::new(Kind::Grid, 12, 24, vec![Plane { dr: 1, dc: 0 }], Stat::StructureColour).unwrap();
    g.bench_function("grid 24x12 structure+colour, BGR frame", |b| {
        b.iter(|| CensusCode::from_image(sspec.clone(), &grid, black_box(&bgr), 3, 3 * w).unwrap())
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

criterion_group!(benches, bench_encode, bench_search);
criterion_main!(benches);
