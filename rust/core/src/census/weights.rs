//! Query weights (issue 16, round 4c; docs/design.md "Building the round-4b winner"):
//! the frame at hand weighs its own bits by how clear their comparisons were, so that a
//! near tie -- the bit most likely to flip with light or season -- counts less. The
//! stored code stays as it is; only the query carries weights, in whole fifteenths
//! (four bit planes), so a weighted distance is an exact integer.

use super::code::{census_bits, check_structure, coarse_sums};
use super::layout::StructureSums;
use super::spec::{Kind, Spec};
use crate::error::{HctError, Result};

/// A weight of 1 in the integer units of a weighted distance.
pub const LEVELS: u8 = 15;
const PLANES: usize = 4;

/// Per bit of a grid code a weight `level / LEVELS`, as four bit planes of the code's
/// words: the weighted distance to a stored code is `sum_k 2^k popcount(plane_k &
/// (query ^ stored))`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct QueryWeights {
    bits: usize,
    words: usize,
    planes: Vec<u64>,
    total: u64,
}

impl QueryWeights {
    /// Weights of a grid code's bits, each `0..=LEVELS`.
    pub fn from_levels(spec: &Spec, levels: &[u8]) -> Result<QueryWeights> {
        if spec.kind != Kind::Grid {
            return Err(HctError::InvalidArgument(format!(
                "query weights are for grid codes (no shift), not {}",
                spec.kind.name()
            )));
        }
        if levels.len() != spec.total_bits() {
            return Err(HctError::LengthMismatch { what: "bit weights", expected: spec.total_bits(), got: levels.len() });
        }
        if let Some(i) = levels.iter().position(|&l| l > LEVELS) {
            return Err(HctError::InvalidArgument(format!("weight {i} is {} > {LEVELS}", levels[i])));
        }
        let words = spec.words();
        let mut planes = vec![0u64; PLANES * words];
        for (i, &l) in levels.iter().enumerate() {
            for k in 0..PLANES {
                if (l >> k) & 1 == 1 {
                    planes[k * words + i / 64] |= 1 << (i % 64);
                }
            }
        }
        let total = levels.iter().map(|&l| l as u64).sum();
        Ok(QueryWeights { bits: levels.len(), words, planes, total })
    }

    /// The weights of a structured grid code's bits from the cell sums it was made of
    /// (`CensusCode::from_structure`'s arguments): per bit the contrast `|a - b|` of its
    /// two cells in the units its comparison uses (gray and `|g|` divided by their
    /// band's mean, colour plain; an orientation bit: its cell's mean term), and per
    /// group -- each channel of each plane, each orientation set, each channel and
    /// plane of a two-scale code's coarse part -- `min(1, contrast / group median)`
    /// in fifteenths (`group_levels`).
    pub fn of_structure(spec: &Spec, sums: &StructureSums, colour: &[i64], counts: &[u64]) -> Result<QueryWeights> {
        check_structure(spec, sums, colour, counts)?;
        let mut levels = Vec::with_capacity(spec.total_bits());
        for group in contrast_groups(&spec.fine(), sums, colour, counts, true) {
            levels.extend(group_levels(&group));
        }
        if let Some(coarse) = spec.coarse() {
            let (cs, cn) = coarse_sums(spec, sums, counts);
            for group in contrast_groups(&coarse, &cs, &[], &cn, false) {
                levels.extend(group_levels(&group));
            }
        }
        QueryWeights::from_levels(spec, &levels)
    }

    /// The sum of the levels: the weighted distance to the code's complement.
    pub fn total(&self) -> u64 {
        self.total
    }

    pub fn levels(&self) -> Vec<u8> {
        (0..self.bits)
            .map(|i| (0..PLANES).map(|k| (((self.planes[k * self.words + i / 64] >> (i % 64)) & 1) << k) as u8).sum())
            .collect()
    }

    /// Whether these weights fit codes of `spec`.
    pub fn fits(&self, spec: &Spec) -> bool {
        spec.kind == Kind::Grid && spec.total_bits() == self.bits
    }

    /// The weighted distance of the query's words to stored words of the same spec.
    #[inline]
    pub fn distance(&self, query: &[u64], stored: &[u64]) -> u64 {
        let w = self.words;
        let p = &self.planes;
        let mut d = 0u64;
        for i in 0..w {
            let x = query[i] ^ stored[i];
            d += (x & p[i]).count_ones() as u64
                + (((x & p[w + i]).count_ones() as u64) << 1)
                + (((x & p[2 * w + i]).count_ones() as u64) << 2)
                + (((x & p[3 * w + i]).count_ones() as u64) << 3);
        }
        d
    }
}

/// `round(LEVELS * min(1, c / median))` of one group's contrasts (all `LEVELS` when the
/// median is 0: a flat group has nothing to tell apart).
pub fn group_levels(contrast: &[f64]) -> Vec<u8> {
    if contrast.is_empty() {
        return Vec::new();
    }
    let mut v = contrast.to_vec();
    let n = v.len();
    let (lower, &mut upper, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    // an even count: the mean of the two middle values (the largest of the lower half)
    let med = if n % 2 == 1 { upper } else { (lower.iter().copied().fold(f64::MIN, f64::max) + upper) / 2.0 };
    contrast
        .iter()
        .map(|&c| if med > 0.0 { (LEVELS as f64 * (c / med).min(1.0)).round() as u8 } else { LEVELS })
        .collect()
}

/// The contrasts of a structured spec's bits, one group per channel and plane (in
/// `census_bits` order), then (with `orient`) the two orientation sets.
fn contrast_groups(spec: &Spec, sums: &StructureSums, colour: &[i64], counts: &[u64], orient: bool) -> Vec<Vec<f64>> {
    let (rows, cols) = (spec.rows as usize, spec.cols as usize);
    let cells = rows * cols;
    let band_normalised = |v: &[f64]| -> Vec<f64> {
        let mut out = vec![0.0; cells];
        for r in 0..rows {
            let band = r * cols..(r + 1) * cols;
            let n: u64 = counts[band.clone()].iter().sum();
            let mean = v[band.clone()].iter().sum::<f64>() / n as f64;
            for i in band {
                out[i] = if mean > 0.0 { v[i] / counts[i] as f64 / mean } else { 0.0 };
            }
        }
        out
    };
    let gray: Vec<f64> = sums.gray.iter().map(|&g| g as f64).collect();
    let mut t = band_normalised(&gray);
    t.extend(band_normalised(&sums.grad));
    t.extend(colour.iter().enumerate().map(|(i, &c)| c as f64 / counts[i % cells] as f64));
    let all = census_bits(spec, |i, j| (t[i] - t[j]).abs());
    let mut groups = Vec::new();
    let mut at = 0;
    for _ in 0..spec.stat.channels() {
        for &p in &spec.planes {
            let (pr, pc) = spec.plane_shape(p);
            groups.push(all[at..at + pr * pc].to_vec());
            at += pr * pc;
        }
    }
    if orient {
        for set in sums.orient.chunks(cells) {
            groups.push(set.iter().enumerate().map(|(i, &v)| v.abs() / counts[i] as f64).collect());
        }
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::census::spec::{Plane, Stat};

    #[test]
    fn group_levels_scale_by_the_median() {
        assert_eq!(group_levels(&[0.0, 1.0, 2.0, 4.0]), [0, 10, 15, 15]); // median 1.5
        assert_eq!(group_levels(&[0.0, 0.0, 0.0]), [15, 15, 15]);
        assert_eq!(group_levels(&[3.0]), [15]);
    }

    #[test]
    fn weighted_distance_counts_levels_of_differing_bits() {
        let spec = Spec::new(Kind::Grid, 3, 2, vec![Plane { dr: 1, dc: 0 }], Stat::Mean).unwrap();
        let w = QueryWeights::from_levels(&spec, &[1, 15, 0, 7]).unwrap();
        assert_eq!(w.total(), 23);
        assert_eq!(w.levels(), [1, 15, 0, 7]);
        assert_eq!(w.distance(&[0b1010], &[0b0000]), 15 + 7);
        assert_eq!(w.distance(&[0b1111], &[0b0000]), 23);
        assert_eq!(w.distance(&[0b0101], &[0b0101]), 0);
        assert!(QueryWeights::from_levels(&spec, &[16, 0, 0, 0]).is_err());
        assert!(QueryWeights::from_levels(&spec, &[1, 2, 3]).is_err());
    }
}
