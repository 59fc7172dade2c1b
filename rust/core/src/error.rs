//! The one error type of the core. The Python binding maps each variant to one
//! Python exception class, in one place.

use crate::hull::code::MAX_LAYER_BITS;
use std::fmt;

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HctError {
    /// A position is NaN or infinite.
    NonFinitePosition { index: usize },
    /// A strength is NaN (infinite strengths order fine and are accepted).
    NanStrength { index: usize },
    /// Two inputs that must have one entry per keypoint do not.
    LengthMismatch { what: &'static str, expected: usize, got: usize },
    /// A bit string contains something other than '0' and '1'.
    InvalidBit { layer: usize, position: usize, found: char },
    /// A serialised code could not be decoded.
    Decode(DecodeError),
    /// A layer has more than `MAX_LAYER_BITS` bits.
    LayerTooLong { layer: usize, len: usize },
    /// An argument is out of its documented range.
    InvalidArgument(String),
    /// Two codes of different kinds or parameters cannot be compared.
    Incompatible { a: String, b: String },
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DecodeError {
    Empty,
    BadMagic(u8),
    UnsupportedVersion(u8),
    Truncated { needed: usize, got: usize },
    TrailingBytes { extra: usize },
    NonZeroPadding,
    VarintOverflow,
    TooLarge { bits: u64 },
    Malformed(String),
    /// A length field in a redundant (non-shortest) form.
    NonCanonical,
    LayerTooLong { layer: usize, len: u64 },
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DecodeError::Empty => write!(f, "empty input"),
            DecodeError::BadMagic(b) => write!(f, "not an hct code (first byte 0x{b:02x}, expected 0x48 'H' or 0x43 'C')"),
            DecodeError::UnsupportedVersion(v) => {
                write!(f, "unsupported code format version {v} (this library reads version 1)")
            }
            DecodeError::Truncated { needed, got } => {
                write!(f, "truncated: needs {needed} bytes, got {got}")
            }
            DecodeError::TrailingBytes { extra } => write!(f, "{extra} unexpected trailing bytes"),
            DecodeError::NonZeroPadding => write!(f, "padding bits are not zero"),
            DecodeError::VarintOverflow => write!(f, "malformed length field"),
            DecodeError::TooLarge { bits } => write!(f, "declares {bits} bits, more than the data holds"),
            DecodeError::Malformed(msg) => write!(f, "{msg}"),
            DecodeError::NonCanonical => write!(f, "length field not in its shortest form"),
            DecodeError::LayerTooLong { layer, len } => {
                write!(f, "layer {layer} declares {len} bits, more than the limit of {MAX_LAYER_BITS}")
            }
        }
    }
}

impl fmt::Display for HctError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HctError::NonFinitePosition { index } => {
                write!(f, "position of keypoint {index} is not finite (NaN or infinite)")
            }
            HctError::NanStrength { index } => write!(f, "strength of keypoint {index} is NaN"),
            HctError::LengthMismatch { what, expected, got } => {
                write!(f, "{what}: expected {expected} entries (one per keypoint), got {got}")
            }
            HctError::InvalidBit { layer, position, found } => {
                write!(f, "layer {layer}, position {position}: expected '0' or '1', found {found:?}")
            }
            HctError::Decode(e) => write!(f, "cannot decode HCT code: {e}"),
            HctError::LayerTooLong { layer, len } => write!(
                f,
                "layer {layer} has {len} bits, more than the limit of {MAX_LAYER_BITS} bits per layer"
            ),
            HctError::InvalidArgument(msg) => write!(f, "{msg}"),
            HctError::Incompatible { a, b } => {
                write!(f, "cannot compare codes of different kinds or parameters: {a} vs {b}")
            }
        }
    }
}

impl std::error::Error for HctError {}

impl From<DecodeError> for HctError {
    fn from(e: DecodeError) -> Self {
        HctError::Decode(e)
    }
}

pub type Result<T> = std::result::Result<T, HctError>;
