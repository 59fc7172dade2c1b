//! Census scene codes: binary strings compared by rotation-minimised Hamming distance.
//!
//! Two code kinds live behind one protocol (encode, pack to bytes, distance, exact
//! index scan):
//! - `hull`: the paper's Hull Census Transform, onion-peeled convex layers of
//!   keypoints with one cyclic bit per hull site (decisions in `docs/design.md`);
//! - `census`: ordinal census bits of a cell grid of the image (polar ring,
//!   panorama or plain grid), all rows shifted jointly.
//!
//! No Python here; the PyO3 crate in `rust/python` only converts types and errors.

mod bytes;
pub mod census;
pub mod cpu;
pub mod error;
pub mod hull;
pub mod sequence;
mod topk;

pub use error::{DecodeError, HctError, Result};
pub use hull::code::{Code, Layer};
pub use hull::distance::{LayerAlignment, align, align_layers, distance, lower_bound, similarity};
pub use hull::encode::{Encoded, encode};
pub use hull::index::{Hit, Index};
pub use hull::peel::{Depth, Peeling, peel};
pub use hull::stats::{is_scene_change, omega, phi, psi, rank_product};
