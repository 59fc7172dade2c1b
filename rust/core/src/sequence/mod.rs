//! Sequence localisation: the best run of mapping frames behind the last query frames.
//!
//! SeqSLAM-class (Milford & Wyeth 2012), without its straight-line assumption. Each
//! query frame's distances to the `m` mapping frames are z-scored over the row
//! (SeqSLAM's contrast enhancement, over the whole row). A path gives each of the last
//! `n <= length` query frames a mapping frame; its cost is the sum of those frames'
//! z-scores. Between consecutive query frames a path moves, within one mapping
//! segment (a session's frames), monotonically forward by 0..=w frames or
//! monotonically backward by 0..=w frames (`w = max_step * gap`: speeds differ, the
//! robot stops, the query runs the mapping run backwards), or it jumps along a
//! junction of the map's graph (see [`SequenceGraph`]). The exact definition is in
//! docs/design.md; `tests/reference.py` holds a NumPy reference of it. While the
//! run's speed, measured from the DP's own recent answers, is sure, straight lines at
//! that speed answer instead ([`SequenceFilter::new`]'s `speed_prior`).

mod accumulate;
mod graph;
mod prior;

pub use accumulate::{SequenceFilter, normalise};
pub use graph::SequenceGraph;
