//! The pieces both code kinds' binary forms share: canonical LEB128 varints and
//! bits packed most significant bit first with zero padding.

use crate::error::{DecodeError, Result};

pub(crate) fn write_varint(out: &mut Vec<u8>, mut v: u64) {
    loop {
        let byte = (v & 0x7f) as u8;
        v >>= 7;
        if v == 0 {
            out.push(byte);
            return;
        }
        out.push(byte | 0x80);
    }
}

/// LEB128, refusing redundant forms (a last byte of 0 after the first), so that
/// every code has exactly one binary form and equal codes have equal bytes.
pub(crate) fn read_varint(data: &[u8], pos: &mut usize) -> Result<u64> {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let byte = *data.get(*pos).ok_or(DecodeError::Truncated { needed: *pos + 1, got: data.len() })?;
        *pos += 1;
        let part = (byte & 0x7f) as u64;
        if shift == 63 && part > 1 {
            return Err(DecodeError::VarintOverflow.into());
        }
        v |= part << shift;
        if byte & 0x80 == 0 {
            if byte == 0 && shift > 0 {
                return Err(DecodeError::NonCanonical.into());
            }
            return Ok(v);
        }
    }
    Err(DecodeError::VarintOverflow.into())
}

/// Appends `bits`, most significant bit of each byte first, the last byte padded
/// with zeros.
pub(crate) fn pack_bits(out: &mut Vec<u8>, bits: impl IntoIterator<Item = bool>) {
    let (mut acc, mut filled) = (0u8, 0);
    for b in bits {
        acc = (acc << 1) | b as u8;
        filled += 1;
        if filled == 8 {
            out.push(acc);
            (acc, filled) = (0, 0);
        }
    }
    if filled > 0 {
        out.push(acc << (8 - filled));
    }
}

/// `n` bits packed by `pack_bits` at the start of `payload` (which must hold them),
/// refusing padding that is not zero.
/// Bits `start .. start + len` (len <= 64) of a most-significant-bit-first stream, as
/// `pack_bits` writes it: stream bit `start + c` is bit `c` of the result.
pub(crate) fn read_bits(payload: &[u8], start: usize, len: usize) -> u64 {
    debug_assert!(len <= 64 && start + len <= payload.len() * 8);
    let first = start / 8;
    let mut buf = [0u8; 16];
    let end = payload.len().min(first + 9);
    for (d, s) in buf.iter_mut().zip(&payload[first..end]) {
        *d = s.reverse_bits();
    }
    let v = (u128::from_le_bytes(buf) >> (start % 8)) as u64;
    if len == 64 { v } else { v & ((1u64 << len) - 1) }
}

/// The padding after `n` bits of a packed stream is zero (the canonical form).
pub(crate) fn padding_is_zero(payload: &[u8], n: usize) -> bool {
    n % 8 == 0 || payload[n.div_ceil(8) - 1] & ((1u8 << (8 - n % 8)) - 1) == 0
}

pub(crate) fn unpack_bits(payload: &[u8], n: usize) -> Result<Vec<bool>> {
    if !padding_is_zero(payload, n) {
        return Err(DecodeError::NonZeroPadding.into());
    }
    Ok((0..n).map(|i| (payload[i / 8] >> (7 - i % 8)) & 1 == 1).collect())
}
