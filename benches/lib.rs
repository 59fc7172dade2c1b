//! Nothing here: the benches are `hct.rs`, `census.rs` and `sequence.rs` beside this
//! file (`cargo bench` at the repository root).
