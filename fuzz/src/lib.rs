//! Fuzz targets of the quad workspace (cargo-fuzz, libFuzzer).
//!
//! The checks live in [`harness`], which has no dependency on libFuzzer so
//! that the corpus replays from stable `cargo test` (see `tests/fuzz_corpus.rs`
//! at the workspace root). `scripts/fuzz-smoke` builds and runs every target
//! for a fixed time.

pub mod harness;
