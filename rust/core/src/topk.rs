//! The k best hits of one scan chunk, exact across threads: every index scan (hull
//! and census) keeps one per chunk and shares its k-th best distance.

use crate::hull::index::Hit;
use std::collections::BinaryHeap;
use std::sync::atomic::{AtomicU64, Ordering};

/// `shared` packs `(k-th distance << 32) | chunk` of the best full heap any thread has
/// seen (`u64::MAX`: none yet). A code farther than that distance cannot make the
/// global top k, and one at that distance cannot either when that heap's chunk holds
/// smaller ids (ties go to the smaller id).
pub(crate) struct TopK<'a> {
    heap: BinaryHeap<Hit>,
    k: usize,
    chunk: usize,
    shared: &'a AtomicU64,
}

impl<'a> TopK<'a> {
    pub fn new(k: usize, chunk: usize, shared: &'a AtomicU64) -> TopK<'a> {
        TopK { heap: BinaryHeap::with_capacity(k + 1), k, chunk, shared }
    }

    /// A code must be strictly nearer than this to enter. Ids ascend within a chunk,
    /// so a later code that only ties the local k-th best loses the tie.
    #[inline(always)]
    pub fn cutoff(&self) -> usize {
        let local =
            if self.heap.len() == self.k { self.heap.peek().map_or(usize::MAX, |h| h.distance) } else { usize::MAX };
        let packed = self.shared.load(Ordering::Relaxed);
        let global = if packed == u64::MAX {
            usize::MAX
        } else if ((packed & 0xffff_ffff) as usize) < self.chunk {
            (packed >> 32) as usize
        } else {
            (packed >> 32) as usize + 1
        };
        local.min(global)
    }

    #[inline(always)]
    pub fn offer(&mut self, hit: Hit) {
        self.heap.push(hit);
        if self.heap.len() > self.k {
            self.heap.pop();
        }
        if self.heap.len() == self.k {
            let kth = self.heap.peek().map_or(u32::MAX as usize, |h| h.distance).min(u32::MAX as usize - 1);
            self.shared.fetch_min(((kth as u64) << 32) | self.chunk as u64, Ordering::Relaxed);
        }
    }

    pub fn into_sorted(self) -> Vec<Hit> {
        self.heap.into_sorted_vec()
    }
}
