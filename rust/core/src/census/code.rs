//! A census code: the packed bits of every plane, and its binary form.

use super::layout::{Layout, StructureSums};
use super::spec::{Kind, MAX_BITS, Plane, Spec, Stat};
use super::weights::QueryWeights;
use crate::bytes::{pack_bits, padding_is_zero, read_bits, read_varint, write_varint};
use crate::error::{DecodeError, HctError, Result};

/// Bits as rows of `spec.row_bits()`, row `r` bit `c` at
/// `words[r * words_per_row + c / 64] >> (c % 64)`; unused high bits are zero.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct CensusCode {
    spec: Spec,
    words: Vec<u64>,
}

pub const MAGIC: u8 = b'C';
const VERSION: u8 = 1;

impl CensusCode {
    /// The census of a `spec.rows x spec.cols` grid of cell values per channel of the
    /// statistic (channel-major, then row-major): per channel and plane, cell `(r, c)`
    /// >= cell `(r + dr, c + dc)` (columns wrap for cyclic kinds).
    ///
    /// For `Stat::Structure` the cells are `4 x rows x cols` values as
    /// `Layout::means` gives them (gray, gradient magnitude, the two orientation
    /// sums); comparisons across bands are of values divided by their band's mean
    /// over the columns, and the orientation bits are `value >= 0`. For
    /// `Stat::StructureColour`, `6 x rows x cols`: red minus green and `2 B - R - G`
    /// come after the gradient magnitude, compared plainly. For `Stat::TwoScale`, the
    /// same `6 x rows x cols` values; its coarse cells are the means of their 2 x 2
    /// cells (as `from_image` gives them when the cells have equal pixel counts).
    pub fn from_cells(spec: Spec, cells: &[f64]) -> Result<CensusCode> {
        let n = spec.rows as usize * spec.cols as usize * spec.stat.cell_values();
        if cells.len() != n {
            return Err(HctError::LengthMismatch { what: "cells", expected: n, got: cells.len() });
        }
        if let Some(i) = cells.iter().position(|v| v.is_nan()) {
            return Err(HctError::InvalidArgument(format!("cell {i} is NaN")));
        }
        if spec.stat == Stat::TwoScale {
            let m = n / spec.stat.cell_values();
            let mut bits = CensusCode::from_cells(spec.fine(), cells)?.bools();
            let coarse = spec.coarse().expect("a two-scale spec has a coarse part");
            // the coarse cells' gray and |g|: the means of their 2 x 2 cells (no orientation)
            let join = |ch: usize| coarse_cells(&spec, &cells[ch * m..(ch + 1) * m], |a, b| a + b);
            let mut cc: Vec<f64> = join(0).into_iter().chain(join(1)).map(|v| v / 4.0).collect();
            cc.resize(cc.len() * 2, 0.0);
            let cb = CensusCode::from_cells(coarse.clone(), &cc)?.bools();
            bits.extend(&cb[..cb.len() - 2 * m / 4]);
            return Ok(CensusCode::from_bools(spec, &bits));
        }
        if spec.stat.structured() {
            let m = n / spec.stat.cell_values();
            let band = float_band_ge(&spec, &cells[..2 * m], None);
            let planes = spec.stat.channels() * m;
            // gray and gradient band-normalised; the signed colour channels compared plainly
            let ge = |i: usize, j: usize| if i < 2 * m { band(i, j) } else { cells[i] >= cells[j] };
            let mut bits = census_bits(&spec, ge);
            bits.extend(cells[planes..].iter().map(|&v| v >= 0.0));
            return Ok(CensusCode::from_bools(spec, &bits));
        }
        let bits = census_bits(&spec, |i, j| cells[i] >= cells[j]);
        Ok(CensusCode::from_bools(spec, &bits))
    }

    /// The code of an image through `layout` (its cells must be the spec's grid):
    /// the statistic's cell sums, then their census. `pixels` as for `Layout::sums`.
    pub fn from_image<P: super::layout::Pixel>(
        spec: Spec,
        layout: &Layout,
        pixels: &[P],
        channels: usize,
        stride: usize,
    ) -> Result<CensusCode> {
        check_layout(&spec, layout)?;
        if spec.stat.structured() {
            if spec.kind == Kind::Panorama && !layout.wraps() {
                return Err(HctError::InvalidArgument(
                    "a panorama structure code needs a panorama layout (columns wrap at the seam)".into(),
                ));
            }
            let (sums, colour) = structure_sums(&spec, layout, pixels, channels, stride)?;
            return CensusCode::from_structure(spec, &sums, &colour, layout.counts());
        }
        let sums = layout.sums(pixels, channels, stride, spec.stat)?;
        CensusCode::from_sums(spec, &sums, layout.counts())
    }

    /// The `Stat::Structure` code of a layout's cell sums. Gray comparisons are exact
    /// (integers, cross-multiplied by the cell counts and the band sums and pixel
    /// counts, in 256 bits): band normalisation divides each cell mean by the mean
    /// gray of its band's pixels (the mean of its cells' means when they have equal
    /// pixel counts, as 1024 px into 32 sectors). Gradient comparisons are of f64
    /// cell means divided by their band's mean, the band sum taken in sorted order so
    /// that it does not depend on which column comes first. `colour` holds the red
    /// minus green then `2 B - R - G` cell sums for `Stat::StructureColour` (as
    /// `Layout::sums` gives them after gray), compared exactly and plainly; empty for
    /// `Stat::Structure`.
    ///
    /// For `Stat::TwoScale` the sums are those of `Layout::structure_colour_smoothed`;
    /// the coarse part's sums are the exact sums of its 2 x 2 cells.
    pub fn from_structure(spec: Spec, sums: &StructureSums, colour: &[i64], counts: &[u64]) -> Result<CensusCode> {
        let bits = structure_bools(&spec, sums, colour, counts)?;
        Ok(CensusCode::from_bools(spec, &bits))
    }

    /// The code of an image as `from_image`, and the query weights of its bits
    /// (`QueryWeights::of_structure`): for structured grid codes only.
    pub fn from_image_weighted<P: super::layout::Pixel>(
        spec: Spec,
        layout: &Layout,
        pixels: &[P],
        channels: usize,
        stride: usize,
    ) -> Result<(CensusCode, QueryWeights)> {
        if !(spec.stat.structured() && spec.kind == Kind::Grid) {
            return Err(HctError::InvalidArgument(format!(
                "query weights are for grid codes of a structure statistic, not {}",
                spec.describe()
            )));
        }
        check_layout(&spec, layout)?;
        let (sums, colour) = structure_sums(&spec, layout, pixels, channels, stride)?;
        let code = CensusCode::from_structure(spec.clone(), &sums, &colour, layout.counts())?;
        let weights = QueryWeights::of_structure(&spec, &sums, &colour, layout.counts())?;
        Ok((code, weights))
    }

    /// The bits in order (row by row).
    pub fn bools(&self) -> Vec<bool> {
        let rb = self.spec.row_bits();
        (0..self.spec.bit_rows()).flat_map(|r| (0..rb).map(move |c| (r, c))).map(|(r, c)| self.bit(r, c)).collect()
    }

    /// The census of cells given as exact ratios `sums[i] / counts[i % cells]` (as a
    /// layout gives them, channel-major): comparisons by cross-multiplication, so no
    /// rounding can flip a near-tie.
    pub fn from_sums(spec: Spec, sums: &[i64], counts: &[u64]) -> Result<CensusCode> {
        let cells = spec.rows as usize * spec.cols as usize;
        if sums.len() != cells * spec.stat.channels() || counts.len() != cells {
            return Err(HctError::LengthMismatch { what: "cells", expected: cells, got: counts.len() });
        }
        if counts.contains(&0) {
            return Err(HctError::InvalidArgument("a cell with no pixel has no mean".into()));
        }
        let ge = |i: usize, j: usize| {
            sums[i] as i128 * counts[j % cells] as i128 >= sums[j] as i128 * counts[i % cells] as i128
        };
        Ok(CensusCode::from_bools(spec.clone(), &census_bits(&spec, ge)))
    }

    /// `bits` in row order, `spec.total_bits()` of them.
    fn from_bools(spec: Spec, bits: &[bool]) -> CensusCode {
        let (rb, wpr) = (spec.row_bits(), spec.words_per_row());
        let mut words = vec![0u64; spec.words()];
        for (i, &b) in bits.iter().enumerate() {
            if b {
                let (r, c) = (i / rb, i % rb);
                words[r * wpr + c / 64] |= 1 << (c % 64);
            }
        }
        CensusCode { spec, words }
    }

    /// Rows of '0'/'1' strings, as `bit_rows` gives them.
    pub fn from_strs<S: AsRef<str>>(spec: Spec, rows: &[S]) -> Result<CensusCode> {
        if rows.len() != spec.bit_rows() {
            return Err(HctError::LengthMismatch { what: "bit rows", expected: spec.bit_rows(), got: rows.len() });
        }
        let mut bits = Vec::with_capacity(spec.total_bits());
        for (l, s) in rows.iter().enumerate() {
            let s = s.as_ref();
            if s.len() != spec.row_bits() {
                return Err(HctError::LengthMismatch {
                    what: "bits in a row",
                    expected: spec.row_bits(),
                    got: s.len(),
                });
            }
            for (p, c) in s.chars().enumerate() {
                match c {
                    '0' => bits.push(false),
                    '1' => bits.push(true),
                    found => return Err(HctError::InvalidBit { layer: l, position: p, found }),
                }
            }
        }
        Ok(CensusCode::from_bools(spec, &bits))
    }

    pub fn spec(&self) -> &Spec {
        &self.spec
    }

    pub fn words(&self) -> &[u64] {
        &self.words
    }

    pub fn bit(&self, row: usize, c: usize) -> bool {
        (self.words[row * self.spec.words_per_row() + c / 64] >> (c % 64)) & 1 == 1
    }

    pub fn total_bits(&self) -> usize {
        self.spec.total_bits()
    }

    pub fn bit_rows(&self) -> Vec<String> {
        let rb = self.spec.row_bits();
        (0..self.spec.bit_rows()).map(|r| (0..rb).map(|c| if self.bit(r, c) { '1' } else { '0' }).collect()).collect()
    }

    /// Ones per bit row (the same under every shift).
    pub fn ranks(&self) -> Vec<usize> {
        self.words.chunks(self.spec.words_per_row()).map(|r| r.iter().map(|w| w.count_ones() as usize).sum()).collect()
    }

    /// `C`, version, kind, rows, cols (varints), statistic, plane count, planes as
    /// (dr, dc) bytes, then the bits row by row, most significant bit first.
    pub fn to_bytes(&self) -> Vec<u8> {
        let s = &self.spec;
        let mut out = vec![MAGIC, VERSION, s.kind as u8];
        write_varint(&mut out, s.rows as u64);
        write_varint(&mut out, s.cols as u64);
        out.push(s.stat as u8);
        out.push(s.planes.len() as u8);
        for p in &s.planes {
            out.extend([p.dr, p.dc]);
        }
        let (rows, rb) = (s.bit_rows(), s.row_bits());
        pack_bits(&mut out, (0..rows).flat_map(|r| (0..rb).map(move |c| self.bit(r, c))));
        out
    }

    pub fn from_bytes(data: &[u8]) -> Result<CensusCode> {
        let (code, used) = CensusCode::decode_prefix(data)?;
        if used != data.len() {
            return Err(DecodeError::TrailingBytes { extra: data.len() - used }.into());
        }
        Ok(code)
    }

    /// Decode one code from the start of `data`; returns it and the bytes used. Only
    /// the canonical form is accepted, so equal codes have equal bytes.
    pub fn decode_prefix(data: &[u8]) -> Result<(CensusCode, usize)> {
        let byte =
            |pos: usize| data.get(pos).copied().ok_or(DecodeError::Truncated { needed: pos + 1, got: data.len() });
        let magic = *data.first().ok_or(DecodeError::Empty)?;
        if magic != MAGIC {
            return Err(DecodeError::BadMagic(magic).into());
        }
        let version = byte(1)?;
        if version != VERSION {
            return Err(DecodeError::UnsupportedVersion(version).into());
        }
        let kind = byte(2)?;
        let kind = Kind::from_u8(kind).ok_or(DecodeError::Malformed(format!("unknown census kind {kind}")))?;
        let mut pos = 3;
        let rows = read_small(data, &mut pos)?;
        let cols = read_small(data, &mut pos)?;
        let stat = byte(pos)?;
        let stat = Stat::from_u8(stat).ok_or(DecodeError::Malformed(format!("unknown cell statistic {stat}")))?;
        let n_planes = byte(pos + 1)? as usize;
        pos += 2;
        let mut planes = Vec::with_capacity(n_planes);
        for _ in 0..n_planes {
            planes.push(Plane { dr: byte(pos)?, dc: byte(pos + 1)? });
            pos += 2;
        }
        let spec = Spec::new(kind, rows, cols, planes, stat)
            .map_err(|e| DecodeError::Malformed(format!("invalid parameters: {e}")))?;
        let total = spec.total_bits();
        debug_assert!(total <= MAX_BITS);
        let used = total.div_ceil(8);
        if data.len() - pos < used {
            return Err(DecodeError::Truncated { needed: pos + used, got: data.len() }.into());
        }
        let payload = &data[pos..pos + used];
        if !padding_is_zero(payload, total) {
            return Err(DecodeError::NonZeroPadding.into());
        }
        // Word by word, straight from the packed rows: this is the hot path of an
        // index loaded from an archive.
        let (rb, wpr) = (spec.row_bits(), spec.words_per_row());
        let mut words = Vec::with_capacity(spec.words());
        for r in 0..spec.bit_rows() {
            for w in 0..wpr {
                words.push(read_bits(payload, r * rb + w * 64, (rb - w * 64).min(64)));
            }
        }
        Ok((CensusCode { spec, words }, pos + used))
    }
}

fn check_layout(spec: &Spec, layout: &Layout) -> Result<()> {
    if layout.cells() != (spec.rows as usize, spec.cols as usize) {
        return Err(HctError::InvalidArgument(format!(
            "the layout has {:?} (rows, cols) cells, the code {} x {}",
            layout.cells(),
            spec.rows,
            spec.cols
        )));
    }
    Ok(())
}

/// The structure pass a structured spec asks for.
fn structure_sums<P: super::layout::Pixel>(
    spec: &Spec,
    layout: &Layout,
    pixels: &[P],
    channels: usize,
    stride: usize,
) -> Result<(StructureSums, Vec<i64>)> {
    match spec.stat {
        Stat::TwoScale => layout.structure_colour_smoothed(pixels, channels, stride),
        Stat::StructureColour => layout.structure_colour(pixels, channels, stride),
        _ => Ok((layout.structure(pixels, channels, stride)?, Vec::new())),
    }
}

/// Per coarse cell (row-major, `rows/2 x cols/2`), `add` over its 2 x 2 cells of
/// `v` (one channel of the spec's cells), in the order (top left, top right, bottom
/// left, bottom right).
pub(crate) fn coarse_cells<T: Copy>(spec: &Spec, v: &[T], add: impl Fn(T, T) -> T) -> Vec<T> {
    let (rows, cols) = (spec.rows as usize, spec.cols as usize);
    let mut out = Vec::with_capacity(rows * cols / 4);
    for r in (0..rows).step_by(2) {
        for c in (0..cols).step_by(2) {
            let at = |dr: usize, dc: usize| v[(r + dr) * cols + c + dc];
            out.push(add(add(add(at(0, 0), at(0, 1)), at(1, 0)), at(1, 1)));
        }
    }
    out
}

/// The coarse part of a `TwoScale` code's sums: gray and `|g|` of 2 x 2 cells, no
/// orientation (zeros), and the joined pixel counts.
pub(crate) fn coarse_sums(spec: &Spec, sums: &StructureSums, counts: &[u64]) -> (StructureSums, Vec<u64>) {
    let gray = coarse_cells(spec, &sums.gray, |a, b| a + b);
    let grad = coarse_cells(spec, &sums.grad, |a, b| a + b);
    let n = gray.len();
    (StructureSums { gray, grad, orient: vec![0.0; 2 * n] }, coarse_cells(spec, counts, |a, b| a + b))
}

/// The bits of a structured code, in order (`CensusCode::from_structure`).
fn structure_bools(spec: &Spec, sums: &StructureSums, colour: &[i64], counts: &[u64]) -> Result<Vec<bool>> {
    if spec.stat == Stat::TwoScale {
        // the fine part checks the sums (the same cells and colour channels)
        let mut bits = structure_bools(&spec.fine(), sums, colour, counts)?;
        let coarse = spec.coarse().expect("a two-scale spec has a coarse part");
        let (cs, cn) = coarse_sums(spec, sums, counts);
        let cb = structure_bools(&coarse, &cs, &[], &cn)?;
        bits.extend(&cb[..cb.len() - cs.orient.len()]);
        return Ok(bits);
    }
    check_structure(spec, sums, colour, counts)?;
    let (rows, cols) = (spec.rows as usize, spec.cols as usize);
    let cells = rows * cols;
    let band_n: Vec<u128> =
        (0..rows).map(|r| counts[r * cols..(r + 1) * cols].iter().map(|&c| c as u128).sum()).collect();
    let band_s: Vec<u128> =
        (0..rows).map(|r| sums.gray[r * cols..(r + 1) * cols].iter().map(|&g| g as u128).sum()).collect();
    let gray_ge = |i: usize, j: usize| -> bool {
        let (a, b) = (i / cols, j / cols);
        let (si, sj, ni, nj) = (sums.gray[i] as u128, sums.gray[j] as u128, counts[i] as u128, counts[j] as u128);
        if a == b {
            return si * nj >= sj * ni;
        }
        match (band_s[a] == 0, band_s[b] == 0) {
            (true, true) | (false, true) => true,
            (true, false) => sj == 0,
            // s_i N_a / (n_i S_a) >= s_j N_b / (n_j S_b)
            _ => mul_wide(si * band_n[a], nj * band_s[b]) >= mul_wide(sj * band_n[b], ni * band_s[a]),
        }
    };
    let means: Vec<f64> = sums.grad.iter().zip(counts).map(|(&g, &c)| g / c as f64).collect();
    let grad_ge = float_band_ge(spec, &means, Some((&sums.grad, counts)));
    let colour_ge = |i: usize, j: usize| {
        let (a, b) = (i - 2 * cells, j - 2 * cells);
        colour[a] as i128 * counts[b % cells] as i128 >= colour[b] as i128 * counts[a % cells] as i128
    };
    let ge = |i: usize, j: usize| match i / cells {
        0 => gray_ge(i, j),
        1 => grad_ge(i - cells, j - cells),
        _ => colour_ge(i, j),
    };
    let mut bits = census_bits(spec, |i, j| ge(i, j));
    bits.extend(sums.orient.iter().map(|&v| v >= 0.0));
    Ok(bits)
}

/// The lengths and values of a structured code's sums.
pub(crate) fn check_structure(spec: &Spec, sums: &StructureSums, colour: &[i64], counts: &[u64]) -> Result<()> {
    if !spec.stat.structured() {
        return Err(HctError::InvalidArgument(format!("structure sums for a {} code", spec.stat.name())));
    }
    let (rows, cols) = (spec.rows as usize, spec.cols as usize);
    let cells = rows * cols;
    if sums.gray.len() != cells
        || sums.grad.len() != cells
        || sums.orient.len() != 2 * cells
        || counts.len() != cells
    {
        return Err(HctError::LengthMismatch { what: "cells", expected: cells, got: counts.len() });
    }
    let want_colour = if spec.stat.coloured() { 2 * cells } else { 0 };
    if colour.len() != want_colour {
        return Err(HctError::LengthMismatch {
            what: "colour cell sums",
            expected: want_colour,
            got: colour.len(),
        });
    }
    if counts.contains(&0) {
        return Err(HctError::InvalidArgument("a cell with no pixel has no mean".into()));
    }
    if sums.gray.iter().any(|&g| g < 0) || sums.grad.iter().chain(&sums.orient).any(|v| !v.is_finite()) {
        return Err(HctError::InvalidArgument(
            "structure sums must be finite and the gray sums non-negative".into(),
        ));
    }
    Ok(())
}

/// `a * b` in 256 bits as (high, low), compared lexicographically.
fn mul_wide(a: u128, b: u128) -> (u128, u128) {
    const M: u128 = u64::MAX as u128;
    let (a0, a1, b0, b1) = (a & M, a >> 64, b & M, b >> 64);
    let (p00, p01, p10, p11) = (a0 * b0, a0 * b1, a1 * b0, a1 * b1);
    let mid = (p00 >> 64) + (p01 & M) + (p10 & M);
    let lo = (p00 & M) | (mid << 64);
    let hi = p11 + (p01 >> 64) + (p10 >> 64) + (mid >> 64);
    (hi, lo)
}

/// Sum in sorted order: the same for any order of the same values.
fn sorted_sum(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v.iter().sum()
}

/// `ge(i, j)` of channel-major cell means (channels of `rows x cols`) divided by
/// their band's mean: within one band the plain comparison (the mean cancels);
/// a band with mean 0 normalises to 0. With `exact = Some((sums, counts))` the
/// within-band comparison is `sums[i] counts[j] >= sums[j] counts[i]` and a band's
/// mean is its sum over its pixels; else the mean of its cells' values.
fn float_band_ge<'a>(
    spec: &Spec,
    means: &'a [f64],
    exact: Option<(&'a [f64], &'a [u64])>,
) -> impl Fn(usize, usize) -> bool + 'a {
    let cols = spec.cols as usize;
    let bands = means.len() / cols;
    let band_mean: Vec<f64> = (0..bands)
        .map(|r| match exact {
            Some((s, c)) => {
                let n: u64 = c[(r * cols) % c.len()..][..cols].iter().sum();
                sorted_sum(&s[r * cols..(r + 1) * cols]) / n as f64
            }
            None => sorted_sum(&means[r * cols..(r + 1) * cols]) / cols as f64,
        })
        .collect();
    let norm: Vec<f64> = means
        .iter()
        .enumerate()
        .map(|(i, &v)| if band_mean[i / cols] > 0.0 { v / band_mean[i / cols] } else { 0.0 })
        .collect();
    move |i, j| {
        if i / cols == j / cols {
            match exact {
                Some((s, c)) => s[i] * c[j % c.len()] as f64 >= s[j] * c[i % c.len()] as f64,
                None => means[i] >= means[j],
            }
        } else {
            norm[i] >= norm[j]
        }
    }
}

/// Per channel and plane, `ge(cell, neighbour)` for every cell that has that neighbour, in row
/// order (columns wrap for cyclic kinds).
pub(crate) fn census_bits<T>(spec: &Spec, ge: impl Fn(usize, usize) -> T) -> Vec<T> {
    let cols = spec.cols as usize;
    let cells = spec.rows as usize * cols;
    let mut bits = Vec::with_capacity(spec.total_bits());
    for ch in 0..spec.stat.channels() {
        let base = ch * cells;
        for &p in &spec.planes {
            let (pr, pc) = spec.plane_shape(p);
            for r in 0..pr {
                for c in 0..pc {
                    bits.push(ge(base + r * cols + c, base + (r + p.dr as usize) * cols + (c + p.dc as usize) % cols));
                }
            }
        }
    }
    bits
}

/// A canonical varint of at most 16 bits.
fn read_small(data: &[u8], pos: &mut usize) -> Result<u16> {
    let v = read_varint(data, pos)?;
    u16::try_from(v).map_err(|_| DecodeError::VarintOverflow.into())
}
