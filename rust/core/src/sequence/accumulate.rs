//! The accumulation: exact best-path costs over the last `length` query frames (the
//! speed prior's lines over the last `LINE_FACTOR x length`).

use super::graph::SequenceGraph;
use super::prior::{LINE_FACTOR, SpeedPrior, line_costs};
use crate::error::{HctError, Result};
use std::collections::VecDeque;

/// Below this spread a row carries no information and is all zeros.
const FLAT: f64 = 1e-9;
/// Windows up to this width are scanned directly; wider ones with a monotone deque.
const DIRECT: usize = 8;

/// Z-scores of one query frame's distances to all mapping frames (population
/// standard deviation, sums in index order); all zeros when the spread is below 1e-9.
pub fn normalise(d: &[f64]) -> Result<Vec<f64>> {
    if let Some(j) = d.iter().position(|x| !x.is_finite()) {
        return Err(HctError::InvalidArgument(format!("distance to mapping frame {j} is not finite")));
    }
    let m = d.len() as f64;
    let mean = d.iter().sum::<f64>() / m;
    let var = d.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / m;
    let sd = var.sqrt();
    if !(sd > FLAT) {
        return Ok(vec![0.0; d.len()]);
    }
    Ok(d.iter().map(|x| (x - mean) / sd).collect())
}

/// Streaming sequence filter: push each query frame's distances, read the cost of the
/// best path ending at each mapping frame.
///
/// ```
/// use hct_core::sequence::{SequenceFilter, SequenceGraph};
/// let g = SequenceGraph::new(&[0, 0, 1, 1], &[0; 4], &[(0, 1)], 2).unwrap();
/// let mut f = SequenceFilter::new(g, 3, 1, true).unwrap();
/// for q in 0..3 {
///     let d: Vec<f64> = (0..4).map(|j| if j == q { 0.0 } else { 1.0 }).collect();
///     f.push(&d, 1).unwrap();
/// }
/// let best = (0..4).min_by(|&a, &b| f.costs()[a].total_cmp(&f.costs()[b])).unwrap();
/// assert_eq!(best, 2);
/// ```
#[derive(Debug, Clone)]
pub struct SequenceFilter {
    graph: SequenceGraph,
    length: usize,
    max_step: usize,
    /// The last query frames' rows: `length` for the DP, and with the prior as many as its
    /// lines read (`LINE_FACTOR x length`).
    rows: VecDeque<Vec<f64>>,
    kept: usize,
    /// `gaps[k]`: query frames elapsed between row `k - 1` and row `k` (`gaps[0]` unused).
    gaps: VecDeque<usize>,
    costs: Vec<f64>,
    /// The online speed prior (None: the DP alone), its sure estimate, line buffers.
    prior: Option<SpeedPrior>,
    speed: Option<f64>,
    lines: (Vec<f64>, Vec<f64>),
}

impl SequenceFilter {
    /// `length` >= 1 query frames per path; `max_step` >= 1 mapping frames per elapsed
    /// query frame; `speed_prior`: answer by straight lines at the run's measured speed
    /// while that estimate is sure (docs/design.md), else by the DP.
    pub fn new(graph: SequenceGraph, length: usize, max_step: usize, speed_prior: bool) -> Result<SequenceFilter> {
        if length == 0 {
            return Err(HctError::InvalidArgument("sequence length must be >= 1".into()));
        }
        if max_step == 0 {
            return Err(HctError::InvalidArgument("max_step must be >= 1".into()));
        }
        let m = graph.len();
        let kept = if speed_prior { length.saturating_mul(LINE_FACTOR) } else { length };
        let cap = kept.min(1 << 16) + 1; // a huge `length` grows the deques only as rows come
        Ok(SequenceFilter {
            graph,
            length,
            max_step,
            rows: VecDeque::with_capacity(cap),
            kept,
            gaps: VecDeque::with_capacity(cap),
            costs: vec![0.0; m],
            prior: speed_prior.then(SpeedPrior::default),
            speed: None,
            lines: (Vec::new(), vec![0.0; m]),
        })
    }

    /// Forget the query frames seen so far.
    pub fn reset(&mut self) {
        self.rows.clear();
        self.gaps.clear();
        self.costs.iter_mut().for_each(|c| *c = 0.0);
        if let Some(p) = &mut self.prior {
            p.reset();
        }
        self.speed = None;
    }

    /// The speed prior's estimate (mapping frames per query frame, negative: backwards)
    /// when the last push answered by it; None when the DP answered.
    pub fn speed(&self) -> Option<f64> {
        self.speed
    }

    /// Query frames the current costs sum over (0 after a reset): up to `length` for the
    /// DP, up to `LINE_FACTOR x length` while the prior's lines answer.
    pub fn rows(&self) -> usize {
        if self.speed.is_some() { self.rows.len() } else { self.rows.len().min(self.length) }
    }

    pub fn len(&self) -> usize {
        self.graph.len()
    }

    pub fn is_empty(&self) -> bool {
        self.graph.is_empty()
    }

    /// The cost of the best path ending at each mapping frame (all 0 before any push);
    /// while the speed prior answers, of the best prior line (infinite where none ends).
    pub fn costs(&self) -> &[f64] {
        &self.costs
    }

    /// Fold in one query frame: its distances to every mapping frame, and `gap` >= 1,
    /// the query frames elapsed since the previous one (widens the step bound).
    pub fn push(&mut self, distances: &[f64], gap: usize) -> Result<()> {
        let m = self.graph.len();
        if distances.len() != m {
            return Err(HctError::LengthMismatch { what: "distances", expected: m, got: distances.len() });
        }
        if gap == 0 {
            return Err(HctError::InvalidArgument("gap must be >= 1".into()));
        }
        self.rows.push_back(normalise(distances)?);
        self.gaps.push_back(gap);
        if self.rows.len() > self.kept {
            self.rows.pop_front();
            self.gaps.pop_front();
        }
        self.accumulate();
        self.speed = None;
        if let Some(p) = &mut self.prior {
            p.record(gap, argmin(&self.costs));
            if let Some(s) = p.estimate(&self.graph, self.max_step) {
                let (tot, out) = &mut self.lines;
                line_costs(&self.rows, &self.gaps, &self.graph, s, tot, out);
                // no line fits in its segment: the DP answers
                if out.iter().any(|c| c.is_finite()) {
                    std::mem::swap(&mut self.costs, out);
                    self.speed = Some(s);
                }
            }
        }
        Ok(())
    }

    /// The DP over the last `length` rows.
    fn accumulate(&mut self) {
        let m = self.graph.len();
        let first = self.rows.len().saturating_sub(self.length);
        let mut fwd = self.rows[first].clone();
        let mut bwd = fwd.clone();
        let mut nf = vec![0.0; m];
        let mut nb = vec![0.0; m];
        let mut any = vec![0.0; m];
        let mut jump = Vec::new();
        for k in first + 1..self.rows.len() {
            let w = self.max_step.saturating_mul(self.gaps[k]).min(m);
            window_min(&fwd, w, &self.graph, true, &mut nf);
            window_min(&bwd, w, &self.graph, false, &mut nb);
            if self.graph.junctions {
                any.iter_mut().zip(fwd.iter().zip(&bwd)).for_each(|(a, (&f, &b))| *a = f.min(b));
                self.jumps(&any, &mut jump);
                let starts = &self.graph.pass_start;
                for (p, &c) in jump.iter().enumerate().filter(|(_, c)| c.is_finite()) {
                    let range = starts[p] as usize..starts[p + 1] as usize;
                    nf[range.clone()].iter_mut().for_each(|x| *x = x.min(c));
                    nb[range].iter_mut().for_each(|x| *x = x.min(c));
                }
            }
            let row = &self.rows[k];
            nf.iter_mut().zip(row).for_each(|(x, &r)| *x += r);
            nb.iter_mut().zip(row).for_each(|(x, &r)| *x += r);
            std::mem::swap(&mut fwd, &mut nf);
            std::mem::swap(&mut bwd, &mut nb);
        }
        for j in 0..m {
            self.costs[j] = fwd[j].min(bwd[j]);
        }
    }

    /// Per pass, the cheapest unit a path can jump from into it (infinite where none).
    fn jumps(&self, any: &[f64], out: &mut Vec<f64>) {
        let g = &self.graph;
        let n_pass = g.pass_node.len();
        // Per node: best pass cost, which pass, and the best cost among its other passes.
        let mut best = vec![(f64::INFINITY, u32::MAX, f64::INFINITY); g.n_nodes];
        for p in 0..n_pass {
            let range = g.pass_start[p] as usize..g.pass_start[p + 1] as usize;
            let c = any[range].iter().copied().fold(f64::INFINITY, f64::min);
            let b = &mut best[g.pass_node[p] as usize];
            if c < b.0 {
                *b = (c, p as u32, b.0);
            } else if c < b.2 {
                b.2 = c;
            }
        }
        out.clear();
        out.extend((0..n_pass).map(|p| {
            let a = g.pass_node[p] as usize;
            let (c1, p1, c2) = best[a];
            let mut c = if p1 == p as u32 { c2 } else { c1 };
            for &b in &g.links[g.link_start[a] as usize..g.link_start[a + 1] as usize] {
                c = c.min(best[b as usize].0);
            }
            c
        }));
    }
}

/// The first index of the smallest value (values are never NaN).
fn argmin(v: &[f64]) -> usize {
    v.iter().enumerate().fold(0, |b, (j, &x)| if x < v[b] { j } else { b })
}

/// `out[j]` = min of `v` over the `w + 1` frames ending (`trailing`) or starting at `j`,
/// clipped to `j`'s segment.
fn window_min(v: &[f64], w: usize, g: &SequenceGraph, trailing: bool, out: &mut [f64]) {
    let m = v.len();
    if w <= DIRECT {
        // w shifted passes over each segment: straight slices, which the compiler vectorises
        out.copy_from_slice(v);
        let mut lo = 0;
        while lo < m {
            let hi = g.seg_hi[lo] as usize + 1;
            for s in 1..=w.min(hi - lo - 1) {
                if trailing {
                    let (dst, src) = (&mut out[lo + s..hi], &v[lo..hi - s]);
                    dst.iter_mut().zip(src).for_each(|(o, &x)| *o = o.min(x));
                } else {
                    let (dst, src) = (&mut out[lo..hi - s], &v[lo + s..hi]);
                    dst.iter_mut().zip(src).for_each(|(o, &x)| *o = o.min(x));
                }
            }
            lo = hi;
        }
        return;
    }
    let mut dq: VecDeque<usize> = VecDeque::new();
    let mut start = 0;
    while start < m {
        let end = g.seg_hi[start] as usize;
        dq.clear();
        if trailing {
            for j in start..=end {
                while dq.back().is_some_and(|&b| v[b] >= v[j]) {
                    dq.pop_back();
                }
                dq.push_back(j);
                while dq.front().is_some_and(|&f| f + w < j) {
                    dq.pop_front();
                }
                out[j] = v[dq[0]];
            }
        } else {
            for j in (start..=end).rev() {
                while dq.back().is_some_and(|&b| v[b] >= v[j]) {
                    dq.pop_back();
                }
                dq.push_back(j);
                while dq.front().is_some_and(|&f| f > j + w) {
                    dq.pop_front();
                }
                out[j] = v[dq[0]];
            }
        }
        start = end + 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_equal_brute_force() {
        let sessions: Vec<u32> = (0..40).map(|j| u32::from(j >= 25)).collect();
        let g = SequenceGraph::new(&vec![0; 40], &sessions, &[], 1).unwrap();
        let v: Vec<f64> = (0..40).map(|j| ((j * 37 % 11) as f64).sin()).collect();
        for trailing in [true, false] {
            for w in [0, 1, 2, DIRECT, DIRECT + 1, DIRECT + 5, 60] {
                let mut a = vec![0.0; 40];
                window_min(&v, w, &g, trailing, &mut a);
                for j in 0..40 {
                    let (lo, hi) = (if j >= 25 { 25 } else { 0 }, g.seg_hi[j] as usize);
                    let (lo, hi) = if trailing { (j.saturating_sub(w).max(lo), j) } else { (j, (j + w).min(hi)) };
                    let want = v[lo..=hi].iter().copied().fold(f64::INFINITY, f64::min);
                    assert_eq!(a[j], want, "w={w} j={j} trailing={trailing}");
                }
            }
        }
    }

    #[test]
    fn lines_read_a_longer_window_than_the_dp() {
        let m = 300;
        let g = SequenceGraph::new(&(0..m as u32).collect::<Vec<_>>(), &vec![0; m], &[], m).unwrap();
        let run = |prior: bool| {
            let mut f = SequenceFilter::new(g.clone(), 10, 2, prior).unwrap();
            let mut seen = Vec::new();
            for q in 0..200usize {
                let d: Vec<f64> = (0..m).map(|j| (j as f64 - q as f64).abs().min(9.0)).collect();
                f.push(&d, 1).unwrap();
                seen.push((f.rows(), f.speed()));
            }
            seen
        };
        let with = run(true);
        // once the estimate is sure the lines answer, over up to 3 x 10 rows
        let (rows, speed) = with[199];
        assert_eq!((rows, speed), (10 * LINE_FACTOR, Some(1.0)));
        assert!(with.iter().all(|&(r, s)| if s.is_some() { r <= 30 } else { r <= 10 }));
        assert!(run(false).iter().all(|&(r, s)| s.is_none() && r <= 10));
    }

    #[test]
    fn flat_rows_are_zero_and_bad_rows_refused() {
        assert_eq!(normalise(&[0.3, 0.3, 0.3]).unwrap(), vec![0.0; 3]);
        assert!(normalise(&[0.3, f64::NAN]).is_err());
        let g = SequenceGraph::new(&[0, 1], &[0, 0], &[], 2).unwrap();
        let mut f = SequenceFilter::new(g, 2, 1, true).unwrap();
        assert!(f.push(&[0.0], 1).is_err());
        assert!(f.push(&[0.0, 1.0], 0).is_err());
    }
}
