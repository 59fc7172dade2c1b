//! Census code kinds: ordinal bits of a grid of cell means of the image, compared by
//! Hamming distance, minimised over one joint cyclic shift of all rows for the
//! omnidirectional kinds (a turn on the spot shifts every band by the same angle).
//!
//! - `layout`: which pixels make which cell (a ring unwrapped into sectors x bands, a
//!   panorama's columns x rows, or a plain grid), as runs of pixels for fast sums;
//! - `spec`: the parameters that make two codes comparable;
//! - `code`: the packed bits and their binary form;
//! - `distance`, `index`: comparison and exact k-nearest search;
//! - `weights`: a query's weights of its own bits (grid codes), for a weighted distance.

pub mod code;
pub mod distance;
pub mod index;
pub mod layout;
pub mod spec;
pub mod weights;

pub use code::CensusCode;
pub use distance::{align, distance, similarity};
pub use index::CensusIndex;
pub use layout::{Layout, Pixel, StructureSums};
pub use spec::{Kind, Plane, Spec, Stat};
pub use weights::QueryWeights;
