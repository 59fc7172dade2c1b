//! The paper's code kind: onion-peeled convex layers of keypoints, one cyclic bit per
//! hull site, each layer rotated on its own (Eq. 1-11, decisions in docs/design.md).

pub mod code;
pub mod distance;
pub mod encode;
pub mod index;
pub mod peel;
pub mod stats;
