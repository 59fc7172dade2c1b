//! A census code: the packed bits of every plane, and its binary form.

use super::spec::{Kind, MAX_BITS, Plane, Spec, Stat};
use crate::bytes::{pack_bits, read_varint, unpack_bits, write_varint};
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
    pub fn from_cells(spec: Spec, cells: &[f64]) -> Result<CensusCode> {
        let n = spec.rows as usize * spec.cols as usize * spec.stat.channels();
        if cells.len() != n {
            return Err(HctError::LengthMismatch { what: "cells", expected: n, got: cells.len() });
        }
        if let Some(i) = cells.iter().position(|v| v.is_nan()) {
            return Err(HctError::InvalidArgument(format!("cell {i} is NaN")));
        }
        let bits = census_bits(&spec, |i, j| cells[i] >= cells[j]);
        Ok(CensusCode::from_bools(spec, &bits))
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
        let bits = unpack_bits(&data[pos..pos + used], total)?;
        Ok((CensusCode::from_bools(spec, &bits), pos + used))
    }
}

/// Per plane, `ge(cell, neighbour)` for every cell that has that neighbour, in row
/// order (columns wrap for cyclic kinds).
fn census_bits(spec: &Spec, ge: impl Fn(usize, usize) -> bool) -> Vec<bool> {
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
