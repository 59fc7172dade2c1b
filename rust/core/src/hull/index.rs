//! Exact k-nearest-neighbour search over many codes by rotation-minimised distance.

use crate::hull::code::{Code, Layer};
use crate::hull::distance::{doubled, layer_distance, lower_bound, min_popcount, window, windows};
use crate::topk::TopK;
use rayon::prelude::*;
use std::sync::atomic::AtomicU64;

/// Layers of at most 64 bits are stored inline; longer ones by reference.
#[derive(Clone, Copy)]
struct Packed {
    len: u32,
    rank: u32,
    /// The bits, or for layers over 64 bits the position in `Index::long`.
    word: u64,
}

/// Many codes in flat arrays, searchable by rotation-minimised distance.
#[derive(Clone, Default)]
pub struct Index {
    starts: Vec<u32>,
    layers: Vec<Packed>,
    long: Vec<Layer>,
}

/// One search result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Hit {
    pub distance: usize,
    pub id: usize,
}

const CHUNK: usize = 1 << 14;

impl Index {
    pub fn new() -> Index {
        Index { starts: vec![0], layers: Vec::new(), long: Vec::new() }
    }

    pub fn from_codes<'a, I: IntoIterator<Item = &'a Code>>(codes: I) -> Index {
        let mut index = Index::new();
        for c in codes {
            index.push(c);
        }
        index
    }

    pub fn push(&mut self, code: &Code) {
        for layer in code.layers() {
            let word = match layer.word() {
                Some(w) => w,
                None => {
                    self.long.push(layer.clone());
                    (self.long.len() - 1) as u64
                }
            };
            self.layers.push(Packed { len: layer.len() as u32, rank: layer.rank() as u32, word });
        }
        self.starts.push(self.layers.len() as u32);
    }

    pub fn len(&self) -> usize {
        self.starts.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Rough cost of one scan in word operations: a long layer against a query
    /// layer of its length costs about `len^2 / 64`.
    pub fn work(&self) -> usize {
        self.layers.len() + self.long.iter().map(|l| l.len() * l.len() / 64).sum::<usize>()
    }

    /// The stored code with id `id`.
    pub fn get(&self, id: usize) -> Option<Code> {
        if id >= self.len() {
            return None;
        }
        let layers = self.stored(id).iter().map(|p| self.unpack(p)).collect();
        // Stored layers came from valid codes, so they are within the limit.
        Some(Code::new(layers).expect("stored codes are valid"))
    }

    fn stored(&self, id: usize) -> &[Packed] {
        &self.layers[self.starts[id] as usize..self.starts[id + 1] as usize]
    }

    fn unpack(&self, p: &Packed) -> Layer {
        if p.len <= 64 {
            Layer::from_bools(&(0..p.len).map(|i| (p.word >> i) & 1 == 1).collect::<Vec<_>>())
        } else {
            self.long[p.word as usize].clone()
        }
    }

    /// Distance from `query` to stored code `id`, or `None` once it is known to be
    /// at least `cutoff`.
    #[inline(always)]
    fn distance_to(&self, q: &Query, id: usize, cutoff: usize) -> Option<usize> {
        let stored = self.stored(id);
        let n = q.layers.len().max(stored.len());
        let empty = Packed { len: 0, rank: 0, word: 0 };
        let layer = |l: usize| stored.get(l).unwrap_or(&empty);
        let mut bounds = 0;
        for l in 0..n {
            let (ql, sl) = (q.layer(l), layer(l));
            bounds += lower_bound(ql.len, ql.rank, sl.len as usize, sl.rank as usize);
        }
        if bounds >= cutoff {
            return None;
        }
        // Cheap layers first (equal lengths cost n popcounts, unequal m*n), so that the
        // cutoff can stop the pair before the expensive layers.
        let cost = |l: usize| {
            let (m, k) = (q.layer(l).len, layer(l).len as usize);
            if m == k { k } else { m * k }
        };
        let mut order = [0usize, 1, 2, 3];
        let n_fast = n.min(4);
        order[..n_fast].sort_unstable_by_key(|&l| cost(l));
        let mut total = 0;
        for l in order[..n_fast].iter().copied().chain(4..n) {
            let (ql, sl) = (q.layer(l), layer(l));
            bounds -= lower_bound(ql.len, ql.rank, sl.len as usize, sl.rank as usize);
            total += if ql.short && sl.len <= 64 {
                ql.distance_short(sl.word, sl.len as usize)
            } else {
                layer_distance(&ql.layer, &self.unpack(sl))
            };
            if total + bounds >= cutoff {
                return None;
            }
        }
        Some(total)
    }

    fn scan(&self, q: &Query, chunk: usize, ids: std::ops::Range<usize>, k: usize, shared: &AtomicU64) -> Vec<Hit> {
        #[cfg(target_arch = "x86_64")]
        {
            if crate::hull::distance::cpu::has_avx2() {
                // SAFETY: the CPU supports the features the function is compiled for.
                return unsafe { self.scan_avx2(q, chunk, ids, k, shared) };
            }
        }
        self.scan_generic(q, chunk, ids, k, shared)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    fn scan_avx2(
        &self,
        q: &Query,
        chunk: usize,
        ids: std::ops::Range<usize>,
        k: usize,
        shared: &AtomicU64,
    ) -> Vec<Hit> {
        self.scan_generic(q, chunk, ids, k, shared)
    }

    /// See `crate::topk::TopK` for how `shared` keeps the chunks exact together.
    #[inline(always)]
    fn scan_generic(
        &self,
        q: &Query,
        chunk: usize,
        ids: std::ops::Range<usize>,
        k: usize,
        shared: &AtomicU64,
    ) -> Vec<Hit> {
        let mut top = TopK::new(k, chunk, shared);
        for id in ids {
            if let Some(distance) = self.distance_to(q, id, top.cutoff()) {
                top.offer(Hit { distance, id });
            }
        }
        top.into_sorted()
    }

    /// The `k` nearest stored codes, sorted by (distance, id): `min(k, len)` hits.
    /// Uses rayon's threads.
    pub fn search(&self, query: &Code, k: usize) -> Vec<Hit> {
        // The heaps are sized from k, so k must not exceed what can be returned.
        let k = k.min(self.len());
        if k == 0 {
            return Vec::new();
        }
        let q = Query::new(query);
        let n = self.len();
        let shared = AtomicU64::new(u64::MAX);
        let mut hits: Vec<Hit> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .flat_map_iter(|c| self.scan(&q, c, c * CHUNK..((c + 1) * CHUNK).min(n), k, &shared))
            .collect();
        hits.sort_unstable();
        hits.truncate(k);
        hits
    }

    /// As `search`, on the calling thread only.
    pub fn search_serial(&self, query: &Code, k: usize) -> Vec<Hit> {
        let k = k.min(self.len());
        if k == 0 {
            return Vec::new();
        }
        self.scan(&Query::new(query), 0, 0..self.len(), k, &AtomicU64::new(u64::MAX))
    }

    /// One `search` per query, queries spread over rayon's threads.
    pub fn search_batch(&self, queries: &[Code], k: usize) -> Vec<Vec<Hit>> {
        queries.par_iter().map(|q| self.search_serial(q, k)).collect()
    }
}

/// A query with its rotations and windows precomputed once, so that the scan only
/// xors and popcounts.
struct Query {
    layers: Vec<QueryLayer>,
    empty: QueryLayer,
}

struct QueryLayer {
    layer: Layer,
    len: usize,
    rank: usize,
    short: bool,
    /// Every rotation of the layer (layers up to 64 bits).
    rots: [u64; 64],
    /// For each shorter length n, the windows of n bits at every start: `wins[n * len + r]`.
    wins: Vec<u64>,
}

impl QueryLayer {
    fn new(layer: &Layer) -> QueryLayer {
        let len = layer.len();
        let mut rots = [0u64; 64];
        let mut wins = Vec::new();
        if let Some(w) = layer.word() {
            windows(w, len, len, &mut rots);
            wins = vec![0u64; len * len];
            let mut buf = [0u64; 64];
            for n in 1..len {
                windows(w, len, n, &mut buf);
                wins[n * len..(n + 1) * len].copy_from_slice(&buf[..len]);
            }
        }
        QueryLayer { layer: layer.clone(), len, rank: layer.rank(), short: len <= 64, rots, wins }
    }

    /// Distance to a stored layer of `n <= 64` bits.
    #[inline(always)]
    fn distance_short(&self, sw: u64, n: usize) -> usize {
        let m = self.len;
        if m == 0 || n == 0 {
            return m.max(n);
        }
        if m == n {
            return min_popcount(sw, &self.rots[..m]);
        }
        let gap = m.abs_diff(n);
        let floor = self.rank.abs_diff(sw.count_ones() as usize).saturating_sub(gap);
        let mut best = usize::MAX;
        if m < n {
            let mut w = [0u64; 64];
            windows(sw, n, m, &mut w);
            for &r in &self.rots[..m] {
                best = best.min(min_popcount(r, &w[..n]));
                if best <= floor {
                    break;
                }
            }
        } else {
            let qw = &self.wins[n * m..(n + 1) * m];
            let ss = doubled(sw, n);
            for s in 0..n {
                best = best.min(min_popcount(window(ss, s, n), qw));
                if best <= floor {
                    break;
                }
            }
        }
        best + gap
    }
}

impl Query {
    fn new(code: &Code) -> Query {
        Query { layers: code.layers().iter().map(QueryLayer::new).collect(), empty: QueryLayer::new(&Layer::default()) }
    }

    fn layer(&self, l: usize) -> &QueryLayer {
        self.layers.get(l).unwrap_or(&self.empty)
    }
}
