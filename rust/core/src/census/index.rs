//! Exact k-nearest search over many census codes of one spec.

use super::code::CensusCode;
use super::distance::{Rotations, best_shift_dispatch, rank_bound, row_ranks};
use super::spec::Spec;
use super::weights::QueryWeights;
use crate::error::{HctError, Result};
use crate::hull::index::Hit;
use crate::topk::TopK;
use rayon::prelude::*;
use std::sync::atomic::AtomicU64;

/// Codes of one spec in flat arrays: `words()` words and `bit_rows()` ranks each.
#[derive(Clone, Debug, Default)]
pub struct CensusIndex {
    spec: Option<Spec>,
    words: Vec<u64>,
    ranks: Vec<u32>,
    len: usize,
}

const CHUNK: usize = 1 << 13;

impl CensusIndex {
    pub fn new() -> CensusIndex {
        CensusIndex::default()
    }

    /// The spec of the stored codes (set by the first one).
    pub fn spec(&self) -> Option<&Spec> {
        self.spec.as_ref()
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Room for `additional` more codes like the stored ones (none while empty).
    pub fn reserve(&mut self, additional: usize) {
        if let Some(s) = &self.spec {
            self.words.reserve(additional * s.words());
            self.ranks.reserve(additional * (s.words() / s.words_per_row()));
        }
    }

    pub fn push(&mut self, code: &CensusCode) -> Result<()> {
        match &self.spec {
            Some(s) => s.check_same(code.spec())?,
            None => self.spec = Some(code.spec().clone()),
        }
        self.words.extend_from_slice(code.words());
        self.ranks.extend(row_ranks(code.words(), code.spec().words_per_row()));
        self.len += 1;
        Ok(())
    }

    pub fn get(&self, id: usize) -> Option<CensusCode> {
        let spec = self.spec.as_ref()?;
        if id >= self.len {
            return None;
        }
        let w = spec.words();
        let rows = spec.bit_rows();
        let strs: Vec<String> = self.words[id * w..(id + 1) * w]
            .chunks(spec.words_per_row())
            .map(|r| (0..spec.row_bits()).map(|c| if (r[c / 64] >> (c % 64)) & 1 == 1 { '1' } else { '0' }).collect())
            .collect();
        debug_assert_eq!(strs.len(), rows);
        CensusCode::from_strs(spec.clone(), &strs).ok()
    }

    fn check_query(&self, query: &CensusCode) -> Result<()> {
        match &self.spec {
            Some(s) => s.check_same(query.spec()),
            None => Ok(()),
        }
    }

    /// The `k` nearest codes by (distance, id), on rayon's threads. `k` larger than
    /// the index returns every code.
    pub fn search(&self, query: &CensusCode, k: usize) -> Result<Vec<Hit>> {
        self.check_query(query)?;
        let k = k.min(self.len);
        if k == 0 {
            return Ok(Vec::new());
        }
        let q = Rotations::new(query);
        let shared = AtomicU64::new(u64::MAX);
        let mut hits: Vec<Hit> = (0..self.len.div_ceil(CHUNK))
            .into_par_iter()
            .flat_map_iter(|c| self.scan(&q, c, c * CHUNK..((c + 1) * CHUNK).min(self.len), k, &shared))
            .collect();
        hits.sort_unstable();
        hits.truncate(k);
        Ok(hits)
    }

    /// The distance of `query` to every stored code, by id (no ranking, no pruning),
    /// on rayon's threads: what a sequence filter needs for each query frame.
    pub fn distances(&self, query: &CensusCode) -> Result<Vec<usize>> {
        self.check_query(query)?;
        let Some(spec) = self.spec.as_ref() else { return Ok(Vec::new()) };
        let w = spec.words();
        let q = Rotations::new(query);
        Ok((0..self.len)
            .into_par_iter()
            .with_min_len(CHUNK)
            .map_init(
                || vec![0u32; q.shifts],
                |acc, id| {
                    best_shift_dispatch(&q, &self.words[id * w..(id + 1) * w], usize::MAX, acc)
                        .map_or(usize::MAX, |(d, _)| d)
                },
            )
            .collect())
    }

    /// The weighted distance (`QueryWeights::distance`) of `query` to every stored code.
    pub fn query_distances(&self, query: &CensusCode, weights: &QueryWeights) -> Result<Vec<u64>> {
        self.check_weighted(query, weights)?;
        let Some(spec) = self.spec.as_ref() else { return Ok(Vec::new()) };
        let w = spec.words();
        Ok((0..self.len)
            .into_par_iter()
            .with_min_len(CHUNK)
            .map(|id| weights.distance(query.words(), &self.words[id * w..(id + 1) * w]))
            .collect())
    }

    /// The `k` nearest codes by (weighted distance, id), on the calling thread.
    pub fn search_weighted(&self, query: &CensusCode, weights: &QueryWeights, k: usize) -> Result<Vec<Hit>> {
        self.check_weighted(query, weights)?;
        let k = k.min(self.len);
        if k == 0 {
            return Ok(Vec::new());
        }
        let w = self.spec.as_ref().expect("a non-empty index has a spec").words();
        let shared = AtomicU64::new(u64::MAX);
        let mut top = TopK::new(k, 0, &shared);
        for id in 0..self.len {
            let distance = weights.distance(query.words(), &self.words[id * w..(id + 1) * w]) as usize;
            if distance < top.cutoff() {
                top.offer(Hit { distance, id });
            }
        }
        Ok(top.into_sorted())
    }

    fn check_weighted(&self, query: &CensusCode, weights: &QueryWeights) -> Result<()> {
        self.check_query(query)?;
        if !weights.fits(query.spec()) {
            return Err(HctError::InvalidArgument(format!(
                "the query weights do not fit a {} code",
                query.spec().describe()
            )));
        }
        Ok(())
    }

    /// As `search`, on the calling thread only.
    pub fn search_serial(&self, query: &CensusCode, k: usize) -> Result<Vec<Hit>> {
        self.check_query(query)?;
        let k = k.min(self.len);
        if k == 0 {
            return Ok(Vec::new());
        }
        Ok(self.scan(&Rotations::new(query), 0, 0..self.len, k, &AtomicU64::new(u64::MAX)))
    }

    /// One search per query, queries spread over rayon's threads.
    pub fn search_batch(&self, queries: &[CensusCode], k: usize) -> Result<Vec<Vec<Hit>>> {
        for q in queries {
            self.check_query(q)?;
        }
        queries.par_iter().map(|q| self.search_serial(q, k)).collect()
    }

    /// See `crate::topk::TopK` for how `shared` keeps the chunks exact together.
    fn scan(&self, q: &Rotations, chunk: usize, ids: std::ops::Range<usize>, k: usize, shared: &AtomicU64) -> Vec<Hit> {
        let spec = self.spec.as_ref().expect("a non-empty index has a spec");
        let (w, r) = (spec.words(), spec.bit_rows());
        let mut acc = vec![0u32; q.shifts];
        let mut top = TopK::new(k, chunk, shared);
        for id in ids {
            let cutoff = top.cutoff();
            if rank_bound(&q.ranks, &self.ranks[id * r..(id + 1) * r]) >= cutoff {
                continue;
            }
            if let Some((distance, _)) = best_shift_dispatch(q, &self.words[id * w..(id + 1) * w], cutoff, &mut acc) {
                top.offer(Hit { distance, id });
            }
        }
        top.into_sorted()
    }
}
