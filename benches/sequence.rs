//! Criterion bench of the sequence accumulation: one query frame pushed into a
//! 10,000-frame map (nodes of 10 frames, one session; and two sessions whose frames
//! share nodes, so that every pass has a junction), for sequence lengths 10 and 20;
//! and a steady run on which the speed prior answers (the DP plus the lines).
//! Target (issue 17): at least 200 frames/s on one core, i.e. under 5 ms a frame.
//! `cargo bench --bench sequence` at the repository root.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hct_core::sequence::{SequenceFilter, SequenceGraph};
use std::hint::black_box;

struct Rng(u64);
impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

const M: usize = 10_000;

fn graph(two_sessions: bool) -> SequenceGraph {
    let half = M / 2;
    let (node, session): (Vec<u32>, Vec<u32>) = if two_sessions {
        // the second session drives the same route: same nodes again
        (0..M).map(|j| (((j % half) / 10) as u32, u32::from(j >= half))).unzip()
    } else {
        (0..M).map(|j| ((j / 10) as u32, 0)).unzip()
    };
    let n_nodes = *node.iter().max().unwrap() as usize + 1;
    let edges: Vec<(u32, u32)> = (1..n_nodes as u32).map(|a| (a - 1, a)).collect();
    SequenceGraph::new(&node, &session, &edges, n_nodes).unwrap()
}

fn bench_push(c: &mut Criterion) {
    let mut g = c.benchmark_group("sequence push, 10000 mapping frames");
    g.throughput(Throughput::Elements(1));
    let mut r = Rng(7);
    let rows: Vec<Vec<f64>> = (0..32).map(|_| (0..M).map(|_| r.unit()).collect()).collect();
    for (name, two) in [("one session", false), ("two sessions, junctions", true)] {
        for length in [10usize, 20] {
            let mut f = SequenceFilter::new(graph(two), length, 2, true).unwrap();
            for row in &rows[..length] {
                f.push(row, 1).unwrap();
            }
            let mut k = 0;
            g.bench_function(format!("{name}, length {length}"), |b| {
                b.iter(|| {
                    k = (k + 1) % rows.len();
                    f.push(black_box(&rows[k]), 1).unwrap();
                    black_box(f.costs()[0])
                })
            });
        }
    }
    // a query driving at the mapping speed: after 60 frames the speed prior answers
    // (DP, then the lines), the default's worst case
    for length in [10usize, 20] {
        let mut f = SequenceFilter::new(graph(false), length, 2, true).unwrap();
        let mut pos = 0;
        let row = |pos: usize| -> Vec<f64> {
            let mut d = rows[pos % rows.len()].clone();
            d[pos % M] = -1.0;
            d
        };
        for _ in 0..100 {
            pos += 1;
            f.push(&row(pos), 1).unwrap();
        }
        assert!(f.speed().is_some(), "the speed prior should answer a steady run");
        g.bench_function(format!("one session, speed prior answering, length {length}"), |b| {
            b.iter(|| {
                pos += 1;
                f.push(black_box(&row(pos)), 1).unwrap();
                black_box(f.costs()[0])
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench_push
}
criterion_main!(benches);
