//! Exact k-nearest-neighbour search over many codes by rotation-minimised distance.

use crate::code::{Code, Layer};
use crate::distance::{align_layers, align_words, lower_bound};
use rayon::prelude::*;
use std::collections::BinaryHeap;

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

    /// The stored code with id `id`.
    pub fn get(&self, id: usize) -> Option<Code> {
        if id >= self.len() {
            return None;
        }
        let layers = self.stored(id).iter().map(|p| self.unpack(p)).collect();
        Some(Code::new(layers))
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
    fn distance_to(&self, q: &Query, id: usize, cutoff: usize) -> Option<usize> {
        let stored = self.stored(id);
        let n = q.layers.len().max(stored.len());
        let empty = Packed { len: 0, rank: 0, word: 0 };
        let layer = |l: usize| stored.get(l).unwrap_or(&empty);
        let mut bounds = 0;
        for l in 0..n {
            let (ql, sl) = (q.layer(l), layer(l));
            bounds += lower_bound(ql.len(), ql.rank(), sl.len as usize, sl.rank as usize);
        }
        if bounds >= cutoff {
            return None;
        }
        let mut total = 0;
        for l in 0..n {
            let (ql, sl) = (q.layer(l), layer(l));
            bounds -= lower_bound(ql.len(), ql.rank(), sl.len as usize, sl.rank as usize);
            total += match (ql.word(), sl.len <= 64) {
                (Some(qw), true) => {
                    let (m, k) = (ql.len(), sl.len as usize);
                    if m <= k { align_words(qw, m, sl.word, k).0 } else { align_words(sl.word, k, qw, m).0 }
                }
                _ => align_layers(ql, &self.unpack(sl)).distance,
            };
            if total + bounds >= cutoff {
                return None;
            }
        }
        Some(total)
    }

    fn scan(&self, q: &Query, ids: std::ops::Range<usize>, k: usize) -> Vec<Hit> {
        let mut heap: BinaryHeap<Hit> = BinaryHeap::with_capacity(k + 1);
        for id in ids {
            // Ids ascend, so a later code that only ties the k-th best loses the tie.
            let cutoff = if heap.len() == k { heap.peek().map_or(usize::MAX, |h| h.distance) } else { usize::MAX };
            if let Some(distance) = self.distance_to(q, id, cutoff) {
                heap.push(Hit { distance, id });
                if heap.len() > k {
                    heap.pop();
                }
            }
        }
        heap.into_sorted_vec()
    }

    /// The `k` nearest stored codes, sorted by (distance, id). Uses rayon's threads.
    pub fn search(&self, query: &Code, k: usize) -> Vec<Hit> {
        if k == 0 || self.is_empty() {
            return Vec::new();
        }
        let q = Query::new(query);
        let n = self.len();
        let mut hits: Vec<Hit> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .flat_map_iter(|c| self.scan(&q, c * CHUNK..((c + 1) * CHUNK).min(n), k))
            .collect();
        hits.sort_unstable();
        hits.truncate(k);
        hits
    }

    /// As `search`, on the calling thread only.
    pub fn search_serial(&self, query: &Code, k: usize) -> Vec<Hit> {
        if k == 0 {
            return Vec::new();
        }
        self.scan(&Query::new(query), 0..self.len(), k)
    }

    /// One `search` per query, queries spread over rayon's threads.
    pub fn search_batch(&self, queries: &[Code], k: usize) -> Vec<Vec<Hit>> {
        queries.par_iter().map(|q| self.search_serial(q, k)).collect()
    }
}

struct Query {
    layers: Vec<Layer>,
    empty: Layer,
}

impl Query {
    fn new(code: &Code) -> Query {
        Query { layers: code.layers().to_vec(), empty: Layer::default() }
    }

    fn layer(&self, l: usize) -> &Layer {
        self.layers.get(l).unwrap_or(&self.empty)
    }
}
