//! The online speed prior (docs/design.md, "Sequence search with an online speed prior").
//!
//! The DP's own answers over the last pushes give the query's speed in mapping frames
//! per query frame; while that estimate is sure, the answer is the end of the cheapest
//! straight line at 0.8-1.2 times it (SeqSLAM's lines, with the speed measured rather
//! than assumed). The estimate reads the DP's answers only, so the lines cannot
//! confirm themselves. The lines sum `LINE_FACTOR` times the DP's window: a line at a
//! measured speed has five slopes, not a free path, so it can carry a longer window
//! without collecting noise (docs/design.md, "Longer lines while the speed is sure").

use super::graph::SequenceGraph;
use std::collections::VecDeque;

/// DP answers kept.
const HISTORY: usize = 100;
/// Pushes between the two answers of a local speed.
const LAG: usize = 10;
/// Local speeds needed for an estimate.
const NEED: usize = 50;
/// Fraction of local speeds within `BAND` of the median for the estimate to be sure.
const AGREE: f64 = 0.6;
const BAND: f64 = 0.2;
/// Slower than this the query is stopped or turning: no prior.
const MIN_SPEED: f64 = 0.3;
/// The lines' window, in multiples of the DP's `length`.
pub(crate) const LINE_FACTOR: usize = 3;
/// The lines' slopes, relative to the estimate.
const SLOPES: [f64; 5] = [0.8, 0.9, 1.0, 1.1, 1.2];

/// The DP's recent answers: (query clock, mapping frame).
#[derive(Debug, Clone, Default)]
pub(crate) struct SpeedPrior {
    answers: VecDeque<(u64, usize)>,
    clock: u64,
}

impl SpeedPrior {
    pub(crate) fn reset(&mut self) {
        self.answers.clear();
        self.clock = 0;
    }

    /// Record the DP's answer `unit` of a push `gap` query frames after the previous one.
    pub(crate) fn record(&mut self, gap: usize, unit: usize) {
        self.clock = self.clock.saturating_add(gap as u64);
        self.answers.push_back((self.clock, unit));
        if self.answers.len() > HISTORY {
            self.answers.pop_front();
        }
    }

    /// The speed (signed: negative runs the mapping run backwards) when the estimate is sure.
    pub(crate) fn estimate(&self, g: &SequenceGraph, max_step: usize) -> Option<f64> {
        let a = &self.answers;
        let mut v: Vec<f64> = (LAG..a.len())
            .filter(|&k| g.seg_hi[a[k].1] == g.seg_hi[a[k - LAG].1])
            .map(|k| (a[k].1 as f64 - a[k - LAG].1 as f64) / (a[k].0 - a[k - LAG].0).max(1) as f64)
            .collect();
        if v.len() < NEED {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let h = v.len() / 2;
        let s = if v.len() % 2 == 1 { v[h] } else { (v[h - 1] + v[h]) / 2.0 };
        let near = v.iter().filter(|&&x| (x - s).abs() <= BAND * s.abs()).count();
        let sure = near as f64 / v.len() as f64 >= AGREE && MIN_SPEED <= s.abs() && s.abs() <= max_step as f64;
        sure.then_some(s)
    }
}

/// `out[j]`: the cheapest straight line over `rows` ending at `j`, at `speed` times each
/// of `SLOPES`; row `k` is read at `j - round(slope x query frames from row k to the
/// last)` (ties to even), which must lie in `j`'s segment, else the line is infinite.
pub(crate) fn line_costs(
    rows: &VecDeque<Vec<f64>>,
    gaps: &VecDeque<usize>,
    g: &SequenceGraph,
    speed: f64,
    tot: &mut Vec<f64>,
    out: &mut [f64],
) {
    let m = out.len();
    let n = rows.len();
    // back[k]: query frames from row k to the last row
    let mut back = vec![0u64; n];
    for k in (0..n.saturating_sub(1)).rev() {
        back[k] = back[k + 1] + gaps[k + 1] as u64;
    }
    // one sum per slope, each row read once for all of them (the rows outgrow the cache)
    tot.clear();
    tot.resize(m * SLOPES.len(), 0.0);
    for (row, &b) in rows.iter().zip(&back) {
        for (rel, t) in SLOPES.iter().zip(tot.chunks_exact_mut(m)) {
            add_shifted(row, (speed * rel * b as f64).round_ties_even(), g, t);
        }
    }
    out.iter_mut().for_each(|x| *x = f64::INFINITY);
    for t in tot.chunks_exact(m) {
        out.iter_mut().zip(t).for_each(|(o, &t)| *o = o.min(t));
    }
}

/// `tot[j] += row[j - off]` where `j - off` lies in `j`'s segment, else `tot[j] = inf`.
fn add_shifted(row: &[f64], off: f64, g: &SequenceGraph, tot: &mut [f64]) {
    let m = row.len() as i64;
    let off = if off.abs() >= m as f64 { m } else { off as i64 };
    let mut lo = 0i64;
    while lo < m {
        // the segment is lo..hi; j in a..b has j - off in it too
        let hi = g.seg_hi[lo as usize] as i64 + 1;
        let (a, b) = ((lo + off).max(lo), (hi + off).min(hi));
        if a < b {
            tot[lo as usize..a as usize].iter_mut().for_each(|x| *x = f64::INFINITY);
            tot[b as usize..hi as usize].iter_mut().for_each(|x| *x = f64::INFINITY);
            let src = &row[(a - off) as usize..(b - off) as usize];
            tot[a as usize..b as usize].iter_mut().zip(src).for_each(|(x, &r)| *x += r);
        } else {
            tot[lo as usize..hi as usize].iter_mut().for_each(|x| *x = f64::INFINITY);
        }
        lo = hi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_equal_brute_force() {
        // two segments (sessions), offsets past the segment and the map, both directions
        let sessions: Vec<u32> = (0..30).map(|j| u32::from(j >= 18)).collect();
        let g = SequenceGraph::new(&vec![0; 30], &sessions, &[], 1).unwrap();
        let rows: VecDeque<Vec<f64>> =
            (0..6).map(|k| (0..30).map(|j| ((j * 7 + k * 3) % 11) as f64 - 5.0).collect()).collect();
        let gaps: VecDeque<usize> = [1, 1, 3, 1, 2, 1].into_iter().collect();
        for speed in [-2.0, -0.75, 0.5, 1.0, 1.3, 2.0, 9.0] {
            let mut out = vec![0.0; 30];
            line_costs(&rows, &gaps, &g, speed, &mut Vec::new(), &mut out);
            for j in 0..30usize {
                let seg = |i: usize| usize::from(i >= 18);
                let want = SLOPES
                    .iter()
                    .map(|rel| {
                        (0..6).fold(0.0, |tot, k| {
                            let back: usize = (k + 1..6).map(|q| gaps[q]).sum();
                            let i = j as i64 - (speed * rel * back as f64).round_ties_even() as i64;
                            let inside = (0..30).contains(&i) && seg(i as usize) == seg(j);
                            if inside { tot + rows[k][i as usize] } else { f64::INFINITY }
                        })
                    })
                    .fold(f64::INFINITY, f64::min);
                assert_eq!(out[j], want, "speed {speed} unit {j}");
            }
        }
    }

    #[test]
    fn estimate_needs_agreement_and_a_moving_query() {
        let g = SequenceGraph::new(&vec![0; 500], &vec![0; 500], &[], 1).unwrap();
        let mut p = SpeedPrior::default();
        for k in 0..59 {
            p.record(1, 2 * k);
        }
        assert_eq!(p.estimate(&g, 2), None); // 49 local speeds
        p.record(1, 118);
        assert_eq!(p.estimate(&g, 2), Some(2.0));
        assert_eq!(p.estimate(&g, 1), None); // faster than max_step
        p.reset();
        for k in 0..100 {
            p.record(1, 200 + k % 3); // standing: speed 0
        }
        assert_eq!(p.estimate(&g, 2), None);
    }
}
