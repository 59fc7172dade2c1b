//! Hull Census Transform core: onion-peeled convex layers of keypoints, a cyclic bit
//! per hull vertex, and rotation-minimised comparison and search. No Python here;
//! the PyO3 crate in `rust/python` only converts types and errors.
//!
//! Every rule the paper leaves open is decided in `docs/design.md`.

pub mod code;
pub mod distance;
pub mod encode;
pub mod error;
pub mod index;
pub mod peel;
pub mod stats;

pub use code::{Code, Layer};
pub use distance::{LayerAlignment, align, align_layers, distance, lower_bound, similarity};
pub use encode::{Encoded, encode};
pub use error::{DecodeError, HctError, Result};
pub use index::{Hit, Index};
pub use peel::{Depth, Peeling, peel};
pub use stats::{is_scene_change, omega, phi, psi, rank_product};
