//! Criterion benches of the core: encode, pairwise distance, and a 1M-code scan.
//! `cargo bench` at the repository root.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use hct_core::{Code, Depth, Index, Layer, distance, encode};
use std::hint::black_box;

/// Small deterministic generator, so every run measures the same inputs.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Keypoint-like input: positions over a 640x480 frame, response-like strengths.
fn keypoints(n: usize, seed: u64) -> (Vec<[f64; 2]>, Vec<f64>) {
    let mut r = Rng(seed);
    let pts = (0..n).map(|_| [r.unit() * 640.0, r.unit() * 480.0]).collect();
    let s = (0..n).map(|_| r.unit() * 0.05).collect();
    (pts, s)
}

/// Codes shaped like real 2-layer codes: outer layer 14-26 bits, inner 10-20.
fn realistic_code(r: &mut Rng) -> Code {
    let layer = |r: &mut Rng, lo: u64, hi: u64| {
        let len = (lo + r.next() % (hi - lo + 1)) as usize;
        let w = r.next();
        Layer::from_bools(&(0..len).map(|i| (w >> i) & 1 == 1).collect::<Vec<_>>())
    };
    Code::new(vec![layer(r, 14, 26), layer(r, 10, 20)]).expect("short layers")
}

fn fixed_code(r: &mut Rng, lens: &[usize]) -> Code {
    Code::new(
        lens.iter()
            .map(|&len| {
                let w = r.next();
                Layer::from_bools(&(0..len).map(|i| (w >> i) & 1 == 1).collect::<Vec<_>>())
            })
            .collect(),
    )
    .expect("short layers")
}

fn bench_encode(c: &mut Criterion) {
    let mut g = c.benchmark_group("encode");
    // 4 points: the fixed cost of a call, which the Python overhead is measured against.
    for n in [4, 100, 400, 2000] {
        let (pts, s) = keypoints(n, 7 + n as u64);
        for (name, depth) in [("2", Depth::Layers(2)), ("3", Depth::Layers(3)), ("all", Depth::All)] {
            g.bench_with_input(BenchmarkId::new(format!("layers={name}"), n), &n, |b, _| {
                b.iter(|| encode(black_box(&pts), black_box(&s), depth).unwrap())
            });
        }
    }
    g.finish();
}

fn bench_distance(c: &mut Criterion) {
    let mut g = c.benchmark_group("distance");
    let mut r = Rng(99);
    let pairs = [
        ("equal 20+14 bits", fixed_code(&mut r, &[20, 14]), fixed_code(&mut r, &[20, 14])),
        ("unequal 20+14 vs 23+12 bits", fixed_code(&mut r, &[20, 14]), fixed_code(&mut r, &[23, 12])),
        ("equal 22 bits (Table II)", fixed_code(&mut r, &[22]), fixed_code(&mut r, &[22])),
        ("long 200 vs 203 bits", fixed_code(&mut r, &[64, 64, 64, 8]), fixed_code(&mut r, &[200])),
    ];
    for (name, a, b) in &pairs {
        g.bench_function(*name, |bch| bch.iter(|| distance(black_box(a), black_box(b))));
    }
    g.finish();
}

fn bench_scan(c: &mut Criterion) {
    let mut g = c.benchmark_group("scan 1M codes");
    g.sample_size(10);
    g.throughput(Throughput::Elements(1_000_000));
    let mut r = Rng(2024);
    let stored: Vec<Code> = (0..1_000_000).map(|_| realistic_code(&mut r)).collect();
    let index = Index::from_codes(&stored);
    let queries: Vec<Code> = (0..8).map(|_| realistic_code(&mut r)).collect();
    let mut qi = 0;
    g.bench_function("one core, k=10, mixed lengths", |b| {
        b.iter(|| {
            qi = (qi + 1) % queries.len();
            index.search_serial(black_box(&queries[qi]), 10)
        })
    });
    g.bench_function("all cores, k=10, mixed lengths", |b| {
        b.iter(|| {
            qi = (qi + 1) % queries.len();
            index.search(black_box(&queries[qi]), 10)
        })
    });
    let same: Vec<Code> = (0..1_000_000).map(|_| fixed_code(&mut r, &[20, 14])).collect();
    let same_index = Index::from_codes(&same);
    let q = fixed_code(&mut r, &[20, 14]);
    g.bench_function("one core, k=10, equal lengths", |b| b.iter(|| same_index.search_serial(black_box(&q), 10)));
    g.finish();
}

criterion_group!(benches, bench_encode, bench_distance, bench_scan);
criterion_main!(benches);
