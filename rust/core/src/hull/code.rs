//! The code value: layers of bits, outermost layer first.

use crate::bytes::{pack_bits, read_varint, unpack_bits, write_varint};
use crate::error::{DecodeError, HctError, Result};

/// One cyclic layer of bits. Bit `i` lives at `words[i / 64] >> (i % 64)`.
#[derive(Clone, PartialEq, Eq, Hash, Default)]
pub struct Layer {
    len: usize,
    words: Vec<u64>,
}

impl Layer {
    pub fn from_bools(bits: &[bool]) -> Layer {
        let mut words = vec![0u64; bits.len().div_ceil(64)];
        for (i, &b) in bits.iter().enumerate() {
            if b {
                words[i / 64] |= 1 << (i % 64);
            }
        }
        Layer { len: bits.len(), words }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    #[inline]
    pub fn bit(&self, i: usize) -> bool {
        (self.words[i / 64] >> (i % 64)) & 1 == 1
    }

    pub fn words(&self) -> &[u64] {
        &self.words
    }

    /// The layer as one word, for layers of at most 64 bits.
    #[inline]
    pub fn word(&self) -> Option<u64> {
        match self.len {
            0 => Some(0),
            1..=64 => Some(self.words[0]),
            _ => None,
        }
    }

    /// The layer as one 128-bit word, for layers of at most 128 bits.
    #[inline]
    pub fn wide(&self) -> Option<u128> {
        match self.len {
            0 => Some(0),
            1..=64 => Some(self.words[0] as u128),
            65..=128 => Some(self.words[0] as u128 | (self.words[1] as u128) << 64),
            _ => None,
        }
    }

    /// Number of ones: the rank transform of Eq. 5.
    pub fn rank(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }

    pub fn to_bools(&self) -> Vec<bool> {
        (0..self.len).map(|i| self.bit(i)).collect()
    }

    pub fn to_string01(&self) -> String {
        (0..self.len).map(|i| if self.bit(i) { '1' } else { '0' }).collect()
    }

    /// The layer read from position `start` on, cyclically.
    pub fn rotated(&self, start: usize) -> Layer {
        if self.len == 0 {
            return self.clone();
        }
        let bits: Vec<bool> = (0..self.len).map(|i| self.bit((start + i) % self.len)).collect();
        Layer::from_bools(&bits)
    }
}

impl std::fmt::Debug for Layer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.to_string01())
    }
}

/// A Hull Census Transform code: one cyclic bit layer per hull layer (Eq. 4).
#[derive(Clone, PartialEq, Eq, Hash, Default, Debug)]
pub struct Code {
    layers: Vec<Layer>,
}

const MAGIC: u8 = b'H';
const VERSION: u8 = 1;

/// Most bits one layer of a code may have. Comparing two layers costs O(m * n), so
/// this bounds every distance, Psi and search step (docs/reliability.md). Real hull
/// layers have tens to hundreds of sites.
pub const MAX_LAYER_BITS: usize = 4096;

fn check_len(layer: usize, len: usize) -> Result<()> {
    if len > MAX_LAYER_BITS {
        return Err(HctError::LayerTooLong { layer, len });
    }
    Ok(())
}

impl Code {
    /// A code from its layers; no layer may exceed `MAX_LAYER_BITS`.
    pub fn new(layers: Vec<Layer>) -> Result<Code> {
        for (l, layer) in layers.iter().enumerate() {
            check_len(l, layer.len())?;
        }
        Ok(Code { layers })
    }

    /// Parse layers written as strings of '0' and '1'.
    pub fn from_strs<S: AsRef<str>>(layers: &[S]) -> Result<Code> {
        let mut out = Vec::with_capacity(layers.len());
        for (l, s) in layers.iter().enumerate() {
            let s = s.as_ref();
            let mut bits = Vec::with_capacity(s.len().min(MAX_LAYER_BITS));
            for (p, c) in s.chars().enumerate() {
                match c {
                    '0' => bits.push(false),
                    '1' => bits.push(true),
                    found => return Err(HctError::InvalidBit { layer: l, position: p, found }),
                }
                // Counted here, not from s.len(): a multi-byte character is an InvalidBit.
                if bits.len() > MAX_LAYER_BITS {
                    return Err(HctError::LayerTooLong { layer: l, len: s.chars().count() });
                }
            }
            out.push(Layer::from_bools(&bits));
        }
        Ok(Code { layers: out })
    }

    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    pub fn num_layers(&self) -> usize {
        self.layers.len()
    }

    pub fn lengths(&self) -> Vec<usize> {
        self.layers.iter().map(Layer::len).collect()
    }

    pub fn ranks(&self) -> Vec<usize> {
        self.layers.iter().map(Layer::rank).collect()
    }

    pub fn total_bits(&self) -> usize {
        self.layers.iter().map(Layer::len).sum()
    }

    /// The empty layer stands in for layers a code does not have.
    pub fn layer_or_empty(&self, l: usize) -> &Layer {
        static EMPTY: Layer = Layer { len: 0, words: Vec::new() };
        self.layers.get(l).unwrap_or(&EMPTY)
    }

    /// Versioned, bit-packed binary form (see docs/design.md).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = vec![MAGIC, VERSION];
        write_varint(&mut out, self.layers.len() as u64);
        for layer in &self.layers {
            write_varint(&mut out, layer.len as u64);
        }
        pack_bits(&mut out, self.layers.iter().flat_map(|l| (0..l.len).map(move |i| l.bit(i))));
        out
    }

    pub fn from_bytes(data: &[u8]) -> Result<Code> {
        let (code, used) = Code::decode_prefix(data)?;
        if used != data.len() {
            return Err(DecodeError::TrailingBytes { extra: data.len() - used }.into());
        }
        Ok(code)
    }

    /// Decode one code from the start of `data`; returns the code and the bytes used.
    pub fn decode_prefix(data: &[u8]) -> Result<(Code, usize)> {
        let magic = *data.first().ok_or(DecodeError::Empty)?;
        if magic != MAGIC {
            return Err(DecodeError::BadMagic(magic).into());
        }
        let version = *data.get(1).ok_or(DecodeError::Truncated { needed: 2, got: 1 })?;
        if version != VERSION {
            return Err(DecodeError::UnsupportedVersion(version).into());
        }
        let mut pos = 2;
        let n_layers = read_varint(data, &mut pos)?;
        // Every layer needs at least one length byte, so this bounds allocation.
        if n_layers > (data.len() - pos) as u64 {
            return Err(DecodeError::Truncated { needed: pos + n_layers as usize, got: data.len() }.into());
        }
        let mut lens = Vec::with_capacity(n_layers as usize);
        let mut total: u64 = 0;
        for l in 0..n_layers as usize {
            let len = read_varint(data, &mut pos)?;
            if len > MAX_LAYER_BITS as u64 {
                return Err(DecodeError::LayerTooLong { layer: l, len }.into());
            }
            total = total.checked_add(len).ok_or(DecodeError::VarintOverflow)?;
            lens.push(len);
        }
        let available_bits = ((data.len() - pos) as u64) * 8;
        if total > available_bits {
            let needed_bytes = total.div_ceil(8);
            if needed_bytes > usize::MAX as u64 / 2 {
                return Err(DecodeError::TooLarge { bits: total }.into());
            }
            return Err(DecodeError::Truncated { needed: pos + needed_bytes as usize, got: data.len() }.into());
        }
        let bits = unpack_bits(&data[pos..], total as usize)?;
        let mut layers = Vec::with_capacity(lens.len());
        let mut start = 0;
        for len in lens {
            layers.push(Layer::from_bools(&bits[start..start + len as usize]));
            start += len as usize;
        }
        Ok((Code { layers }, pos + (total as usize).div_ceil(8)))
    }
}
